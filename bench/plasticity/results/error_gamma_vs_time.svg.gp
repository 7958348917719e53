# gamma_N error after 20 cycles vs exact (0.064 ms/run), ten-surface example -- run with: gnuplot error_gamma_vs_time.svg.gp (writes error_gamma_vs_time.svg.partial)
set terminal svg size 800,560 dynamic enhanced font 'Helvetica,14' background rgb 'white'
set output "bench/plasticity/results/error_gamma_vs_time.svg.partial"
set encoding utf8
set key below box
set grid
set title "gamma_N error after 20 cycles vs exact (0.064 ms/run), ten-surface example" noenhanced
set xlabel "run time per model run [s]" noenhanced
set ylabel "relative error [1]" noenhanced
set logscale x
set format x '10^{%L}'
set logscale y
set format y '10^{%L}'
$d0 << EOD
0.008419449333 0.01095030999
0.011169421 0.0009113864856
0.01479357025 0.0006789916445
0.01939670067 6.054068549e-05
0.025422086 3.95279343e-06
0.0328922135 1.027315529e-06
0.039722788 1.148877338e-07
0.048990979 1.011296836e-07
0.057536312 2.648611122e-09
EOD
$d1 << EOD
0.178577537 0.001973005134
0.205686625 1.991587745e-05
0.202057836 2.486760721e-07
0.220084482 1.147601813e-07
EOD
$d2 << EOD
0.004727611 0.001779644961
0.005996238333 0.0004948853716
0.007463699143 7.758497006e-06
0.009230639833 3.305383999e-06
0.011566637 8.002072697e-07
0.01495657475 5.738797152e-07
0.01826542167 1.656520999e-08
0.02084086433 6.8699956e-09
0.02482492567 6.825000063e-10
EOD
$d3 << EOD
0.070472648 0.001972887327
0.249701513 1.97909812e-05
1.742681695 2.269994593e-07
131.8851281 1.783341063e-07
EOD
plot $d0 using 1:2 with linespoints lw 2 title "cvode-bdf rate-independent (rtol varies)" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 dt 2 title "cvode-bdf viscoplastic (rtol 1e-8, tau/period varies)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "cvode-adams rate-independent (rtol varies)" noenhanced, \
     $d3 using 1:2 with linespoints lw 2 dt 2 title "cvode-adams viscoplastic (rtol 1e-8, tau/period varies)" noenhanced
unset output
