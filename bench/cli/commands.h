// Each subcommand of `mtpbench` lives in its own cmd_<name>.cc and registers itself on the app
// through one of these functions; bench/cli/main.cc lists them (the explicit command registry).
#pragma once

#include <CLI/CLI.hpp>

namespace mtp::cli {

void AddEnvCommand(CLI::App& app);     // physics / task stepping as JSON lines
void AddRenderCommand(CLI::App& app);  // render one frame (+ depth, segmentation, GT flow)
void AddVideoCommand(CLI::App& app);   // MP4 of an episode
void AddDemosCommand(CLI::App& app);   // scripted-expert datasets
void AddReplayCommand(CLI::App& app);  // re-simulate a dataset
void AddFlowCommand(CLI::App& app);    // optical flow between two images
void AddTrainCommand(CLI::App& app);   // train a policy
void AddFlowAccuracyCommand(CLI::App& app);  // flow-accuracy suite -> results/flow_accuracy.md
void AddProfileCommand(CLI::App& app);       // per-stage inference latency, closed loop

}  // namespace mtp::cli
