set terminal pngcairo size 900,500 font 'sans,10' noenhanced
set output "results/table2/plots/table_II_saturation_jitter.png"
set title "Table II: saturation_jitter success rate (mean +/- std over seeds)"
set style data histograms
set style histogram errorbars gap 2 lw 1
set style fill solid 0.8 border -1
set yrange [0:1.05]
set ylabel 'success rate'
set key outside below center horizontal
set grid ytics
set datafile separator '\t'
set datafile missing 'NaN'
plot "results/table2/plots/table_II_saturation_jitter.dat" using 2:3:xtic(1) title "ACT", "results/table2/plots/table_II_saturation_jitter.dat" using 4:5 title "DP", "results/table2/plots/table_II_saturation_jitter.dat" using 6:7 title "FP", "results/table2/plots/table_II_saturation_jitter.dat" using 8:9 title "MTP"
