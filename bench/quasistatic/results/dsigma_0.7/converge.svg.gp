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
1000 2.264153092
2000 6.605741303
4000 2.925066295
8000 1.147368028
16000 1.711750861
32000 1.271348831
64000 1
EOD
$d1 << EOD
1000 -15.78119337
2000 4.030052379
4000 2.070885875
8000 1.02526322
16000 1.215094437
32000 1.048047694
64000 1
EOD
$d2 << EOD
1000 0.1660742483
2000 0.3800868069
4000 1.585229963
8000 1.01080997
16000 1.412681454
32000 0.9948197862
64000 1
EOD
plot $d0 using 1:2 with linespoints lw 2 title "gamma_K" noenhanced, \
     $d1 using 1:2 with linespoints lw 2 title "Lambda (median of the last third)" noenhanced, \
     $d2 using 1:2 with linespoints lw 2 title "resilient strain (median of the last third)" noenhanced
unset output
