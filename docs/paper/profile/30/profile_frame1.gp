# Frame 1 of profile.views.json: stall causes stacked over the work units.
# Rerun from this directory: gnuplot profile_frame1.gp   (reads profile_frame1.dat, writes profile_frame1.png)
set terminal pngcairo size 1200,560 enhanced font 'DejaVu Sans,10'
if (!exists("outfile")) outfile = 'profile_frame1.png'
set output outfile
set datafile separator ','
set grid
set key outside right top box
set title 'Frame 1 (paper, timing): cycles per work unit by cause (stacked)' noenhanced
set xlabel 'slice'
set ylabel 'cycles'
set yrange [0:*]
set style fill solid 1.0 noborder
set boxwidth 0.9 relative
plot 'profile_frame1.dat' using 1:($7+$8+$9+$10+$11+$12) with boxes lc rgb '#8c564b' title 'port contention', \
     '' using 1:($7+$8+$9+$10+$11) with boxes lc rgb '#1f77b4' title 'RDRAM bandwidth', \
     '' using 1:($7+$8+$9+$10) with boxes lc rgb '#9467bd' title 'write block', \
     '' using 1:($7+$8+$9) with boxes lc rgb '#ff7f0e' title 'bank wait', \
     '' using 1:($7+$8) with boxes lc rgb '#d62728' title 'demand miss', \
     '' using 1:($7) with boxes lc rgb '#2ca02c' title 'busy (samples / P, P = 2)'
