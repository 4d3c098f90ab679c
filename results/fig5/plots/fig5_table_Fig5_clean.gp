set terminal pngcairo size 900,500 font 'sans,10' noenhanced
set output "results/fig5/plots/fig5_table_Fig5_clean.png"
set title "mean success rate over tasks against flow steps T (clean)"
set xlabel 'flow steps T'
set ylabel 'mean success rate'
set yrange [0:1.05]
set grid
set key outside right top
set offsets 0.5, 0.5, 0, 0
set datafile separator '\t'
plot "results/fig5/plots/fig5_table_Fig5_clean.dat" using 1:2:3 with yerrorlines lw 2 pt 7 lc 1 title 'MTP (mean +/- std)', "results/fig5/plots/fig5_table_Fig5_clean_paper.dat" using 1:2 with points pt 6 ps 2 lc 1 title 'paper: MTP', 0.472 with lines dt 2 lw 2 lc 2 title "ACT 0.472", 0.384 with lines dt 3 lw 1 lc 2 title "paper: ACT 0.384", 0.529333 with lines dt 2 lw 2 lc 3 title "DP 0.529", 0.593 with lines dt 3 lw 1 lc 3 title "paper: DP 0.593", 0.650667 with lines dt 2 lw 2 lc 4 title "FP 0.651", 0.582 with lines dt 3 lw 1 lc 4 title "paper: FP 0.582"
