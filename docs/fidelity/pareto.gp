# CPU time per frame against the largest error per level (scripts/fidelity_docs.sh; data: pareto.dat)
set terminal pngcairo size 900,560 noenhanced
set output 'pareto.png'
set grid
set key outside right top
set logscale x
set logscale y
set xlabel 'CPU time per frame (ms, log)'
set ylabel 'largest error vs reference (% of cycles, log; 0 shown at 0.001)'
set title 'fidelity levels: time per frame against error, paper preset, one point per scene'
lo(x) = x < 0.001 ? 0.001 : x
plot for [lvl in "data timing subcube analytic"] 'pareto.dat' \
     using (strcol(2) eq lvl ? $3 : NaN):(lo($4)) with points pointsize 1.6 title lvl, \
     'pareto.dat' using 3:(lo($4)):1 with labels offset 0,0.9 font ',7' notitle
