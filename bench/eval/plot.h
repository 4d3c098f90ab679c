// Plots of a results folder, drawn with gnuplot (Debian package gnuplot-nox, pngcairo or png
// terminal): Fig. 5 (success against flow steps T for methods with a figure_x beside the paper's
// points, the other methods and the paper's as horizontal lines) and one bar chart per table (mean
// success per task and method, error bars = std over the sampling seeds).
#pragma once

#include <string>

namespace mtp::eval {

// True if `gnuplot` runs; otherwise `why` says so in one line.
bool GnuplotAvailable(std::string* why);
// Writes DIR/plots/*.png (and the .gp scripts and .dat data beside them); returns the number of
// plots. Fig. 5 shows the paper's means from `paper_csv` (default results/paper_tables.csv; a
// named file must exist: InputError). SystemError (one line) if gnuplot is missing or fails.
int WritePlots(const std::string& results_dir, const std::string& paper_csv = "");

}  // namespace mtp::eval
