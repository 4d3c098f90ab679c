set terminal pngcairo size 900,500 font 'sans,10' noenhanced
set output "results/fig5/plots/table_Fig5_clean.png"
set title "Table Fig5: clean success rate (mean +/- std over seeds)"
set style data histograms
set style histogram errorbars gap 2 lw 1
set style fill solid 0.8 border -1
set yrange [0:1.05]
set ylabel 'success rate'
set key outside below center horizontal
set grid ytics
set datafile separator '\t'
set datafile missing 'NaN'
plot "results/fig5/plots/table_Fig5_clean.dat" using 2:3:xtic(1) title "MTP T=2", "results/fig5/plots/table_Fig5_clean.dat" using 4:5 title "MTP T=4", "results/fig5/plots/table_Fig5_clean.dat" using 6:7 title "MTP T=6", "results/fig5/plots/table_Fig5_clean.dat" using 8:9 title "MTP T=8", "results/fig5/plots/table_Fig5_clean.dat" using 10:11 title "ACT", "results/fig5/plots/table_Fig5_clean.dat" using 12:13 title "DP", "results/fig5/plots/table_Fig5_clean.dat" using 14:15 title "FP"
