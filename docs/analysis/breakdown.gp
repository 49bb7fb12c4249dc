set terminal pngcairo size 1100,600 enhanced font 'DejaVu Sans,10'
set output 'breakdown.png'
set datafile separator ','
set grid
set key outside right top box
set title 'Frame time by cause (stacked), per configuration'
set ylabel 'time per frame (ms)'
set xlabel 'memory configuration'
set style data histograms
set style histogram rowstacked
set style fill solid 0.85 border -1
set boxwidth 0.7
set xtics rotate by -35 left
set yrange [0:*]
set bmargin 9
plot 'breakdown.csv' skip 1 using 2:xtic(1) title 'compute (1 sample/cycle/pipeline)', '' skip 1 using 3 title 'demand miss', '' skip 1 using 4 title 'bank wait', '' skip 1 using 5 title 'write block', '' skip 1 using 6 title 'RDRAM bandwidth', '' skip 1 using 7 title 'port contention'
