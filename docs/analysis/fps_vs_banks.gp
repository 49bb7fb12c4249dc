set terminal pngcairo size 900,560 enhanced font 'DejaVu Sans,10'
set output 'fps_vs_banks.png'
set datafile separator ','
set grid
set key outside right top box
set title 'Frame rate against the number of cache banks (paper design)'
set xlabel 'cache banks per unit'
set ylabel 'frame rate (frames/s)'
set yrange [0:*]
plot 'fps_vs_banks.csv' skip 1 using 1:2 with linespoints lw 2 pt 7 title 'replayed fps'
