// `mtpbench tables --results DIR`: Markdown and CSV tables from DIR's records (DIR/tables/,
// DIR/tables.md), the paper's numbers beside ours and, for a table of flow methods, each
// method's accuracy and time.
#include <cstdio>

#include "bench/cli/commands.h"
#include "bench/eval/tables.h"
#include "common/error.h"

namespace mtp::cli {

void AddTablesCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto paper = std::make_shared<std::string>();
  auto flow = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("tables", "results tables (Markdown + CSV) from run records");
  cmd->add_option("--results", *dir, "results folder (holds records/ and plan.json)")->required();
  cmd->add_option("--paper", *paper, "paper numbers CSV (default results/paper_tables.csv)");
  cmd->add_option("--flow-accuracy", *flow,
                  "flow-accuracy summary CSV for a table whose rows differ in optical-flow method "
                  "(default results/flow_accuracy_<image size>px.csv)");
  cmd->callback([dir, paper, flow] {
    const int n = eval::WriteTables(*dir, *paper, *flow);
    std::printf("%d tables -> %s/tables.md, %s/tables/\n", n, dir->c_str(), dir->c_str());
  });
}

}  // namespace mtp::cli
