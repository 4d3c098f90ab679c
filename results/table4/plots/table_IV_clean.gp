set terminal pngcairo size 900,500 font 'sans,10' noenhanced
set output "results/table4/plots/table_IV_clean.png"
set title "Table IV: clean success rate (mean +/- std over seeds)"
set style data histograms
set style histogram errorbars gap 2 lw 1
set style fill solid 0.8 border -1
set yrange [0:1.05]
set ylabel 'success rate'
set key outside right top
set grid ytics
set datafile separator '\t'
set datafile missing 'NaN'
plot "results/table4/plots/table_IV_clean.dat" using 2:3:xtic(1) title "DP single-obs-step", "results/table4/plots/table_IV_clean.dat" using 4:5 title "DP multi-obs-steps", "results/table4/plots/table_IV_clean.dat" using 6:7 title "DP two-stream", "results/table4/plots/table_IV_clean.dat" using 8:9 title "FP single-obs-step", "results/table4/plots/table_IV_clean.dat" using 10:11 title "FP multi-obs-steps", "results/table4/plots/table_IV_clean.dat" using 12:13 title "FP two-stream"
