// `mtpbench run`: the main job, the quick suite (configs/suites/quick.yaml) from nothing into
// results/quick/ (records, tables, plots), skipping whatever an earlier run finished and redoing
// records that do not match this run's checkpoints.
#include "bench/cli/commands.h"
#include "common/config.h"

namespace mtp::cli {

void AddRunCommand(CLI::App& app) {
  auto args = std::make_shared<SuiteArgs>();
  auto* cmd = app.add_subcommand(
      "run", "the main job: the quick suite from nothing into results/quick/ (tables, plots)");
  cmd->add_option("--suite", args->file, "suite YAML (default configs/suites/quick.yaml)");
  AddSuiteOptions(cmd, args.get());
  cmd->callback([args] {
    SuiteArgs a = *args;
    if (a.file.empty()) a.file = ProjectRoot() + "/configs/suites/quick.yaml";
    // The main job regenerates its results: a fresh clone has the committed records but no
    // checkpoint store, so records that do not match this run's checkpoints are redone, not
    // refused (`mtpbench suite` refuses them unless --force). Records that match (an
    // interrupted run restarted) are kept.
    a.options.force = true;
    RunSuiteCommand(a);
  });
}

}  // namespace mtp::cli
