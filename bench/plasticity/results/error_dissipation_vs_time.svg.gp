# loop dissipation error after 20 cycles vs exact (0.046 ms/run), ten-surface example -- run with: gnuplot error_dissipation_vs_time.svg.gp (writes error_dissipation_vs_time.svg.partial)
set terminal svg size 800,560 dynamic enhanced font 'Helvetica,14' background rgb 'white'
set output "bench/plasticity/results/error_dissipation_vs_time.svg.partial"
set encoding utf8
set key below box
set grid
set title "loop dissipation error after 20 cycles vs exact (0.046 ms/run), ten-surface example" noenhanced
set xlabel "run time per model run [s]" noenhanced offset 0,0.6
set ylabel "relative error [1]" noenhanced
set logscale x
set format x '10^{%L}'
set logscale y
set format y '10^{%L}'
$d0 << EOD
0.006521979375 0.01162374075
0.008484719167 0.002123600778
0.0113090524 0.0005984830327
0.0150548945 0.0002309669739
0.019400829 2.509354301e-05
0.02469755267 2.825575214e-06
0.030530319 3.084491085e-07
0.03748476 1.582844167e-08
0.043339547 1.028866709e-08
EOD
$d1 << EOD
0.124139874 0.1238849063
0.13774481 0.01350143585
0.139142664 0.001361687915
0.149515556 1.308968264e-05
EOD
$d2 << EOD
0.003525620333 0.005628079205
0.00454344775 0.001830291316
0.005669068333 0.0004141817482
0.006926242875 5.19727399e-05
0.0088741035 5.079934429e-06
0.0112704364 3.044463222e-07
0.01396402575 1.931266596e-07
0.01600584525 4.411052906e-08
0.01869471233 6.702563088e-09
EOD
$d3 << EOD
0.048232588 0.1238849307
0.168278666 0.01350179401
1.029646019 0.001360687947
97.89663469 1.793425368e-05
EOD
plot $d0 using 1:2 with linespoints lw 2 title "cvode-bdf rate-independent (rtol varies)" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 dt 2 title "cvode-bdf viscoplastic (rtol 1e-8, tau/period varies)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "cvode-adams rate-independent (rtol varies)" noenhanced, \
     $d3 using 1:2 with linespoints lw 2 dt 2 title "cvode-adams viscoplastic (rtol 1e-8, tau/period varies)" noenhanced
unset output
