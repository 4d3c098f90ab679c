// `mtpbench tables --results DIR`: Markdown and CSV tables from DIR's records (DIR/tables/,
// DIR/tables.md), the paper's numbers beside ours.
#include <cstdio>

#include "bench/cli/commands.h"
#include "bench/eval/tables.h"
#include "common/error.h"

namespace mtp::cli {

void AddTablesCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto paper = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("tables", "results tables (Markdown + CSV) from run records");
  cmd->add_option("--results", *dir, "results folder (holds records/ and plan.json)")->required();
  cmd->add_option("--paper", *paper, "paper numbers CSV (default results/paper_tables.csv)");
  cmd->callback([dir, paper] {
    const int n = eval::WriteTables(*dir, *paper);
    std::printf("%d tables -> %s/tables.md, %s/tables/\n", n, dir->c_str(), dir->c_str());
  });
}

}  // namespace mtp::cli
