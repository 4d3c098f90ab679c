// `mtpbench plot --results DIR`: PNG plots of DIR's records with gnuplot (DIR/plots/): a bar
// chart per table with error bars, and Fig. 5 (success against flow steps T) where the suite
// has methods with figure_x, with the paper's points and lines.
#include <cstdio>

#include "bench/cli/commands.h"
#include "bench/eval/plot.h"

namespace mtp::cli {

void AddPlotCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto paper = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("plot", "PNG plots (gnuplot) from run records");
  cmd->add_option("--results", *dir, "results folder (holds records/)")->required();
  cmd->add_option("--paper", *paper,
                  "paper numbers CSV for Fig. 5's paper points (default results/paper_tables.csv)");
  cmd->callback([dir, paper] {
    const int n = eval::WritePlots(*dir, *paper);
    std::printf("%d plots -> %s/plots/\n", n, dir->c_str());
  });
}

}  // namespace mtp::cli
