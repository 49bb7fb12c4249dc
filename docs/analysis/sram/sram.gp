set terminal pngcairo size 900,560 enhanced font 'DejaVu Sans,10'
set output 'sram.png'
set datafile separator ','
set grid
set key outside right top box
set title 'SRAM cost against sub-cube edge n (N=512, B=3)'
set xlabel 'sub-cube edge n (object voxels)'
set ylabel 'SRAM (KiB)'
set logscale xy 2
set xtics (2,4,8,16,32)
set label 1 'minimum (analytic)' at 4,29440 point pt 6 ps 3 offset 2,1 left
set label 2 'minimum (two banks)' at 4,16512 point pt 6 ps 3 offset 2,-1 left
set label 3 'minimum (one bank)' at 4,23272 point pt 6 ps 3 offset 2,0 left
plot 'sram.csv' skip 1 using 1:($4/8192) with linespoints lw 2 title 'cache banks (analytic N^2·4n)', '' skip 1 using 1:($7/8192) with linespoints lw 2 title 'mapping table (analytic)', '' skip 1 using 1:($8/8192) with linespoints lw 3 title 'total (analytic)', '' skip 1 using 1:($13/8192) with linespoints lw 3 dt 2 title 'total (simulated bank-bound, two banks)', '' skip 1 using 1:($17/8192) with linespoints lw 3 dt 3 title 'total (one-bank bound)'
