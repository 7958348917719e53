# gamma_N error after 20 cycles vs exact (0.046 ms/run), ten-surface example -- run with: gnuplot error_gamma_vs_time.svg.gp (writes error_gamma_vs_time.svg.partial)
set terminal svg size 800,560 dynamic enhanced font 'Helvetica,14' background rgb 'white'
set output "bench/plasticity/results/error_gamma_vs_time.svg.partial"
set encoding utf8
set key below box
set grid
set title "gamma_N error after 20 cycles vs exact (0.046 ms/run), ten-surface example" noenhanced
set xlabel "run time per model run [s]" noenhanced offset 0,0.6
set ylabel "relative error [1]" noenhanced
set logscale x
set format x '10^{%L}'
set logscale y
set format y '10^{%L}'
$d0 << EOD
0.006521979375 0.01095107415
0.008484719167 0.0009115432233
0.0113090524 0.0006790963461
0.0150548945 6.054777559e-05
0.019400829 3.95333409e-06
0.02469755267 1.027400846e-06
0.030530319 1.149348195e-07
0.03748476 1.011901144e-07
0.043339547 2.655918415e-09
EOD
$d1 << EOD
0.124139874 0.001973662024
0.13774481 1.992297685e-05
0.139142664 2.643025285e-07
0.149515556 1.128689465e-07
EOD
$d2 << EOD
0.003525620333 0.001779798657
0.00454344775 0.0004949465771
0.005669068333 7.766994678e-06
0.006926242875 3.30736816e-06
0.0088741035 8.00195278e-07
0.0112704364 5.739419597e-07
0.01396402575 1.656556297e-08
0.01600584525 6.870583024e-09
0.01869471233 6.803417506e-10
EOD
$d3 << EOD
0.048232588 0.001973573885
0.168278666 1.981180092e-05
1.029646019 2.308183662e-07
97.89663469 1.020538317e-07
EOD
plot $d0 using 1:2 with linespoints lw 2 title "cvode-bdf rate-independent (rtol varies)" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 dt 2 title "cvode-bdf viscoplastic (rtol 1e-8, tau/period varies)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "cvode-adams rate-independent (rtol varies)" noenhanced, \
     $d3 using 1:2 with linespoints lw 2 dt 2 title "cvode-adams viscoplastic (rtol 1e-8, tau/period varies)" noenhanced
unset output
