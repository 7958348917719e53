# Δσ = 0.7: measures after 15 cycles against the loading period -- run with: gnuplot converge.svg.gp (writes converge.svg.partial)
set terminal svg size 800,560 dynamic enhanced font 'Helvetica,14' background rgb 'white'
set output "bench/quasistatic/results/dsigma_0.7/runs/converge.svg.partial"
set encoding utf8
set key below box
set grid
set title "Δσ = 0.7: measures after 15 cycles against the loading period" noenhanced
set xlabel "loading period t0 [t_s]" noenhanced offset 0,0.6
set ylabel "value / value at the longest period [1]" noenhanced
set logscale x
set format x '10^{%L}'
$d0 << EOD
1000 0.01941938626
2000 0.02619509746
4000 0.02838852313
8000 0.0300563442
16000 0.03951080556
32000 0.1362148883
64000 1
EOD
$d1 << EOD
1000 0.463969454
2000 0.2701649285
4000 0.2897704874
8000 0.3114044426
16000 0.4859110728
32000 1.769207531
64000 1
EOD
$d2 << EOD
1000 0.07003551412
2000 0.296156904
4000 1.620329056
8000 1.368890778
16000 2.41063386
32000 0.5932634394
64000 1
EOD
plot $d0 using 1:2 with linespoints lw 2 title "gamma_K" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 title "Lambda (median of the last third)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "resilient strain (median of the last third)" noenhanced
unset output
