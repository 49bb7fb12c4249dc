set terminal pngcairo size 900,560 enhanced font 'DejaVu Sans,10'
set output 'fps_vs_latency.png'
set datafile separator ','
set grid
set key outside right top box
set title 'Frame rate against RDRAM request latency (paper design)'
set xlabel 'RDRAM request latency (ns)'
set ylabel 'frame rate (frames/s)'
set yrange [0:*]
set logscale x 2
plot 'fps_vs_latency.csv' skip 1 using 1:2 with linespoints lw 2 pt 7 title 'replayed fps'
