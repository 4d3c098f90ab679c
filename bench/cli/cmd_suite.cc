// `mtpbench suite FILE.yaml [--out DIR] [--plan [--ranks N]]`: runs everything a suite still
// misses (demonstrations, training, evaluation cells, tables, plots), skipping what is done; under
// `mpirun -np N` the jobs are spread over the ranks.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "bench/cli/commands.h"
#include "bench/eval/suite.h"
#include "common/config.h"
#include "common/error.h"

namespace mtp::cli {

void RunSuiteCommand(const SuiteArgs& a) {
  const eval::Suite suite = eval::ReadSuite(a.file);
  eval::SuiteOptions o = a.options;
  o.progress = !a.no_progress;
  const auto s = eval::RunSuite(suite, o);
  if (o.plan_only || !s.root) return;
  std::printf(
      "suite %s done in %.1f min: %d demo sets, %d trainings, %d cells run, %d already done -> "
      "%s/tables.md\n",
      suite.name.c_str(), s.seconds / 60.0, s.demos_made, s.trainings_run, s.cells_run,
      s.cells_skipped, s.out_dir.c_str());
}

void AddSuiteOptions(CLI::App* cmd, SuiteArgs* args) {
  cmd->add_option("--out", args->options.out_dir, "results folder (default results/<suite name>)");
  cmd->add_option("--store", args->options.store_dir,
                  "demonstrations and checkpoints shared by suites (default <out>/../store)");
  cmd->add_flag("--plan", args->options.plan_only, "list what would run, with a time estimate");
  cmd->add_option("--ranks", args->options.plan_ranks,
                  "with --plan: simulate the schedule on N MPI ranks (wall time, idle share)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--force", args->options.force,
                "redo cells whose record disagrees with its checkpoint or config");
  cmd->add_option("--threads", args->options.threads,
                  "torch intra-op threads in evaluation (0 = libtorch default)")
      ->capture_default_str();
  cmd->add_option("--egl-device", args->options.egl_device, "EGL device")->capture_default_str();
  cmd->add_flag("--no-progress", args->no_progress, "no progress bars");
}

void AddSuiteCommand(CLI::App& app) {
  auto args = std::make_shared<SuiteArgs>();
  auto* cmd =
      app.add_subcommand("suite", "run a suite: demos, training, evaluation, tables, plots");
  cmd->add_option("file", args->file, "suite YAML (configs/suites/*.yaml)")->required();
  AddSuiteOptions(cmd, args.get());
  cmd->callback([args] { RunSuiteCommand(*args); });
}

}  // namespace mtp::cli
