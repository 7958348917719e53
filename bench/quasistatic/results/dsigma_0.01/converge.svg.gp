# Δσ = 0.01: measures after 15 cycles against the loading period -- run with: gnuplot converge.svg.gp (writes converge.svg.partial)
set terminal svg size 800,560 dynamic enhanced font 'Helvetica,14' background rgb 'white'
set output "bench/quasistatic/results/dsigma_0.01/runs/converge.svg.partial"
set encoding utf8
set key below box
set grid
set title "Δσ = 0.01: measures after 15 cycles against the loading period" noenhanced
set xlabel "loading period t0 [t_s]" noenhanced offset 0,0.6
set ylabel "value / value at the longest period [1]" noenhanced
set logscale x
set format x '10^{%L}'
$d0 << EOD
1000 -1.279324169
2000 0.6611779429
4000 0.9512850121
8000 1
EOD
$d1 << EOD
1000 4.917314574
2000 1.319571381
4000 1.102413786
8000 1
EOD
$d2 << EOD
1000 1.485112379
2000 1.074183292
4000 1.020828144
8000 1
EOD
plot $d0 using 1:2 with linespoints lw 2 title "gamma_K" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 title "Lambda (median of the last third)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "resilient strain (median of the last third)" noenhanced
unset output
