// Each subcommand of `mtpbench` lives in its own cmd_<name>.cc and registers itself on the app
// through one of these functions; bench/cli/main.cc lists them (the explicit command registry).
#pragma once

#include <CLI/CLI.hpp>

#include "bench/eval/suite.h"

namespace mtp::cli {

void AddEnvCommand(CLI::App& app);           // physics / task stepping as JSON lines
void AddRenderCommand(CLI::App& app);        // render one frame (+ depth, segmentation, GT flow)
void AddVideoCommand(CLI::App& app);         // MP4 of an episode
void AddDemosCommand(CLI::App& app);         // scripted-expert datasets
void AddReplayCommand(CLI::App& app);        // re-simulate a dataset
void AddFlowCommand(CLI::App& app);          // optical flow between two images
void AddTrainCommand(CLI::App& app);         // train a policy
void AddFlowAccuracyCommand(CLI::App& app);  // flow-accuracy suite -> results/flow_accuracy.md
void AddProfileCommand(CLI::App& app);       // per-stage inference latency, closed loop

// Evaluation (bench/eval): rollouts, suites, tables, plots, the main job.
void AddEvalCommand(CLI::App& app);    // roll a checkpoint out: one record per sampling seed
void AddSuiteCommand(CLI::App& app);   // a suite: demos, training, evaluation, tables, plots
void AddTablesCommand(CLI::App& app);  // results tables from records
void AddPlotCommand(CLI::App& app);    // gnuplot figures from records
void AddRunCommand(CLI::App& app);     // the main job: the quick suite

// A seed on the command line: the decimal digits of a value that fits 64 bits unsigned (left to
// itself CLI11 wraps "-1" to 2^64 - 1 and saturates larger values).
inline const CLI::Validator kSeedValue(
    [](std::string& text) -> std::string {
      if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
        return "'" + text + "' is not a seed (a whole number >= 0)";
      if (text.size() > 20 || (text.size() == 20 && text > "18446744073709551615"))
        return "'" + text + "' is larger than the largest seed, 2^64 - 1";
      return "";
    },
    "SEED");

// Shared by `suite` and `run`: the suite file, its options and the run itself.
struct SuiteArgs {
  std::string file;
  eval::SuiteOptions options;
  bool no_progress = false;
};
void AddSuiteOptions(CLI::App* cmd, SuiteArgs* args);
void RunSuiteCommand(const SuiteArgs& args);

}  // namespace mtp::cli
