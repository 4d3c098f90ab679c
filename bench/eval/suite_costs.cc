#include "bench/eval/suite_costs.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <utility>

#include "bench/eval/record.h"
#include "bench/eval/store_names.h"
#include "policy/registry.h"

namespace mtp::eval {
namespace fs = std::filesystem;

double CostModel::EvalStep(const policy::PolicyConfig& config, const std::string& preset) const {
  auto it = eval_step.find(Key(config.policy, preset));
  if (it != eval_step.end()) return it->second;
  // Fitted to the cpu-preset records of Tables I-III and V (batch-50 cells, two ranks on the 2
  // cores): 1.5 ms per episode-step for physics, rendering and the encoders, 0.045 ms per network
  // evaluation of a chunk (FP's 10 Euler steps 2.0 ms measured, DP's 100 DDPM steps 6.1 ms, ACT's
  // one pass 1.7 ms), 0.9 ms more for the flow a temporal stream computes each step (MTP 2.5 ms);
  // the quick preset's smaller frames about 0.6 of that (DP 3.6 ms, MTP 1.7 ms).
  const double scale = preset != "quick" ? 1.0 : 0.6;
  const int steps = policy::FindPolicy(config.policy).maker.chunk_steps(config);
  return scale * (0.0015 + 0.000045 * steps + (config.HasTemporalStream() ? 0.0009 : 0.0));
}

double CostModel::TrainStep(const policy::PolicyConfig& config, const std::string& preset) const {
  auto it = train_step.find(Key(config.policy, preset));
  if (it != train_step.end()) return it->second;
  if (preset != "quick" && preset != "cpu") return 30.0;
  // quick and cpu share their networks (batch 32, one thread each of two ranks on the 2 cores):
  // 25 ms plus 7.5 ms per RGB frame a sample puts through an encoder and 5.5 ms per optical flow,
  // fitted to the training logs since every thread shares glibc's main heap (common/machine.h):
  // DP single-obs 32.4 ms, multi-obs (9 frames) 93.3 ms, two-stream (1 frame, 8 flows) 78.7 ms;
  // MTP T = 2, 4, 6 48-49, 58-60, 70 ms, the T = 8 fusions 76-77 ms. ACT's transformer 107 ms.
  if (policy::FindPolicy(config.policy).family->name == "act") return 0.107;
  const int flows = config.HasTemporalStream() ? config.optical_flow.steps : 0;
  return 0.025 + 0.0075 * config.obs.n_obs_steps + 0.0055 * flows;
}

TrainingLogTime ReadTrainingLogTime(const std::string& log_csv) {
  // Rows "step,loss,lr,grad_norm,seconds"; `seconds` counts from the start of each (resumed)
  // run, so the time is summed over the runs' own stretches.
  TrainingLogTime t;
  std::ifstream in(log_csv);
  std::string line;
  std::getline(in, line);
  double last_step = 0, last_seconds = 0;
  while (std::getline(in, line)) {
    double step = 0, loss, lr, gn, seconds = 0;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &step, &loss, &lr, &gn, &seconds) != 5)
      continue;
    if (seconds >= last_seconds && step > last_step) {
      t.seconds += seconds - last_seconds;
      t.steps += step - last_step;
    }
    last_step = step;
    last_seconds = seconds;
  }
  return t;
}

CostModel MeasureCosts(const std::string& results_root, const std::string& store_dir) {
  CostModel m;
  std::map<std::string, std::pair<double, double>> eval_sum;  // key -> (seconds, steps)
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(results_root, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const fs::path p = it->path();
    if (p.extension() != ".json" || p.parent_path().filename() != "records") continue;
    try {
      const auto j = ReadRecord(p.string());
      const std::string key = CostModel::Key(j["cell"]["policy"].get<std::string>(),
                                             j["cell"]["preset"].get<std::string>());
      auto& s = eval_sum[key];
      s.first += j["provenance"]["wall_seconds"].get<double>();
      s.second +=
          j["settings"]["episodes"].get<double>() * j["settings"]["episode_steps"].get<double>();
    } catch (const std::exception&) {
    }
  }
  for (const auto& [k, v] : eval_sum)
    if (v.second > 0) m.eval_step[k] = v.first / v.second;
  std::map<std::string, std::pair<double, double>> train_sum;  // key -> (seconds, steps)
  for (auto it = fs::recursive_directory_iterator(fs::path(store_dir) / "checkpoints", ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const std::string file = it->path().filename().string();
    const auto name = CheckpointName::Parse(file);
    if (!name || file != name->File() + ".log.csv") continue;
    auto& sum = train_sum[CostModel::Key(name->policy, name->preset)];
    const TrainingLogTime t = ReadTrainingLogTime(it->path().string());
    sum.first += t.seconds;
    sum.second += t.steps;
  }
  for (const auto& [k, v] : train_sum)
    if (v.second > 0) m.train_step[k] = v.first / v.second;
  return m;
}

}  // namespace mtp::eval
