# loop dissipation error after 20 cycles vs exact (0.064 ms/run), ten-surface example -- run with: gnuplot error_dissipation_vs_time.svg.gp (writes error_dissipation_vs_time.svg.partial)
set terminal svg size 800,560 dynamic enhanced font 'Helvetica,14' background rgb 'white'
set output "bench/plasticity/results/error_dissipation_vs_time.svg.partial"
set encoding utf8
set key below box
set grid
set title "loop dissipation error after 20 cycles vs exact (0.064 ms/run), ten-surface example" noenhanced
set xlabel "run time per model run [s]" noenhanced
set ylabel "relative error [1]" noenhanced
set logscale x
set format x '10^{%L}'
set logscale y
set format y '10^{%L}'
$d0 << EOD
0.008419449333 0.01162353282
0.011169421 0.002123494748
0.01479357025 0.0005984645046
0.01939670067 0.0002309596242
0.025422086 2.509179502e-05
0.0328922135 2.825236259e-06
0.039722788 3.084470381e-07
0.048990979 1.578939555e-08
0.057536312 1.0190088e-08
EOD
$d1 << EOD
0.178577537 0.1238812296
0.205686625 0.01350102907
0.202057836 0.001361710835
0.220084482 1.260252645e-05
EOD
$d2 << EOD
0.004727611 0.005627877304
0.005996238333 0.001830219744
0.007463699143 0.0004141657175
0.009230639833 5.197015211e-05
0.011566637 5.079536274e-06
0.01495657475 3.044664474e-07
0.01826542167 1.931181088e-07
0.02084086433 4.411037933e-08
0.02482492567 6.697931627e-09
EOD
$d3 << EOD
0.070472648 0.1238813909
0.249701513 0.01350146046
1.742681695 0.001360656195
131.8851281 1.795771836e-05
EOD
plot $d0 using 1:2 with linespoints lw 2 title "cvode-bdf rate-independent (rtol varies)" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 dt 2 title "cvode-bdf viscoplastic (rtol 1e-8, tau/period varies)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "cvode-adams rate-independent (rtol varies)" noenhanced, \
     $d3 using 1:2 with linespoints lw 2 dt 2 title "cvode-adams viscoplastic (rtol 1e-8, tau/period varies)" noenhanced
unset output
