# Δσ = 0.5: measures after 15 cycles against the loading period -- run with: gnuplot converge.svg.gp (writes converge.svg.partial)
set terminal svg size 800,560 dynamic enhanced font 'Helvetica,14' background rgb 'white'
set output "bench/quasistatic/results/dsigma_0.5/runs/converge.svg.partial"
set encoding utf8
set key below box
set grid
set title "Δσ = 0.5: measures after 15 cycles against the loading period" noenhanced
set xlabel "loading period t0 [t_s]" noenhanced offset 0,0.6
set ylabel "value / value at the longest period [1]" noenhanced
set logscale x
set format x '10^{%L}'
$d0 << EOD
1000 1.630448902
2000 0.9758217524
4000 0.9639547608
8000 0.9364123632
16000 1.072183494
32000 0.9769995477
64000 1
EOD
$d1 << EOD
1000 24.6708215
2000 1.469684688
4000 1.130348669
8000 1.036898974
16000 1.022984021
32000 0.9700945037
64000 1
EOD
$d2 << EOD
1000 0.4330345263
2000 1.60381468
4000 1.210999673
8000 1.117345385
16000 1.028590211
32000 0.994084713
64000 1
EOD
plot $d0 using 1:2 with linespoints lw 2 title "gamma_K" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 title "Lambda (median of the last third)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "resilient strain (median of the last third)" noenhanced
unset output
