// The suite plan's cost model: seconds per evaluated episode-step and per training step of a
// (policy, preset), measured from earlier records and training logs, else built-in defaults
// measured on the 2-core build machine (docs/eval.md). Estimates only: nothing it says changes
// what a suite computes.
#pragma once

#include <map>
#include <string>

#include "policy/config.h"

namespace mtp::eval {

struct CostModel {
  static std::string Key(const std::string& policy, const std::string& preset) {
    return policy + "/" + preset;
  }
  std::map<std::string, double> eval_step;   // Key -> s per episode-step of a cell
  std::map<std::string, double> train_step;  // Key -> s per training step
  // Seconds per control step of one episode of a cell of `config` (the method's config on its
  // preset; the default scales with the sampler's steps per chunk, PolicyMaker::chunk_steps, and
  // adds the per-step flow of a temporal stream).
  double EvalStep(const policy::PolicyConfig& config, const std::string& preset) const;
  // Seconds per training step (the default: the RGB frames and flows a sample encodes).
  double TrainStep(const policy::PolicyConfig& config, const std::string& preset) const;
};

// The training time a checkpoint's `.log.csv` shows: seconds and steps summed over each
// (resumed) run's own stretch (a log's `seconds` restart at a resume). Zero for a missing file.
struct TrainingLogTime {
  double seconds = 0.0, steps = 0.0;
};
TrainingLogTime ReadTrainingLogTime(const std::string& log_csv);

// The costs measured from the records under `results_root` (every results/<suite>/records/) and
// the training logs in `store_dir`'s checkpoints.
CostModel MeasureCosts(const std::string& results_root, const std::string& store_dir);

}  // namespace mtp::eval
