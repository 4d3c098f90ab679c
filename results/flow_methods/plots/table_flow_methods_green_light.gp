set terminal pngcairo size 900,500 font 'sans,10' noenhanced
set output "results/flow_methods/plots/table_flow_methods_green_light.png"
set title "suite flow_methods: green_light success rate (mean +/- std over seeds)"
set style data histograms
set style histogram errorbars gap 2 lw 1
set style fill solid 0.8 border -1
set yrange [0:1.05]
set ylabel 'success rate'
set key outside right top
set grid ytics
set datafile separator '\t'
set datafile missing 'NaN'
plot "results/flow_methods/plots/table_flow_methods_green_light.dat" using 2:3:xtic(1) title "MTP tvl1", "results/flow_methods/plots/table_flow_methods_green_light.dat" using 4:5 title "MTP fast", "results/flow_methods/plots/table_flow_methods_green_light.dat" using 6:7 title "MTP dis", "results/flow_methods/plots/table_flow_methods_green_light.dat" using 8:9 title "MTP ground truth"
