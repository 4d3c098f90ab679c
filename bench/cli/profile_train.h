// `mtpbench profile --train`: per-stage time, FLOPs and GFLOP/s of one training step.
#pragma once

#include <string>

namespace mtp::cli {

struct TrainProfileArgs {
  std::string policy, preset = "quick", task, demos;
  std::string config_file;  // YAML overrides of the preset ("" = none)
  int steps = 20;           // profiled steps (and as many unprofiled ones before them)
  int warmup = 5;           // steps run before timing
  bool by_shape = false;    // list ops that do arithmetic per argument shapes
  int threads = 0;          // torch intra-op threads; 0 = the preset's train.num_threads
};

// Prints the stage table to stdout; InputError for bad arguments or a dataset of another task.
void RunTrainProfile(const TrainProfileArgs& args);

}  // namespace mtp::cli
