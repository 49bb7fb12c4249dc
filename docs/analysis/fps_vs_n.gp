set terminal pngcairo size 900,560 enhanced font 'DejaVu Sans,10'
set output 'fps_vs_n.png'
set datafile separator ','
set grid
set key outside right top box
set title 'Frame rate against sub-cube edge n (paper design, bank = N^2·4n)'
set xlabel 'sub-cube edge n (object voxels)'
set ylabel 'frame rate (frames/s)'
set yrange [0:*]
set logscale x 2
plot 'fps_vs_n.csv' skip 1 using 1:2 with linespoints lw 2 pt 7 title 'replayed fps'
