set terminal pngcairo size 900,500 font 'sans,10' noenhanced
set output "results/table4_train_seed/plots/table_table4_train_seed_no_image.png"
set title "suite table4_train_seed: no_image success rate (mean +/- std over seeds)"
set style data histograms
set style histogram errorbars gap 2 lw 1
set style fill solid 0.8 border -1
set yrange [0:1.05]
set ylabel 'success rate'
set key outside right top
set grid ytics
set datafile separator '\t'
set datafile missing 'NaN'
plot "results/table4_train_seed/plots/table_table4_train_seed_no_image.dat" using 2:3:xtic(1) title "FP multi-obs-steps (training seed 43)", "results/table4_train_seed/plots/table_table4_train_seed_no_image.dat" using 4:5 title "FP single-obs-step (training seed 43)"
