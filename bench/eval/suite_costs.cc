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
  // 2-core defaults of batch-50 cells: 4 ms per step with 10 network evaluations per chunk
  // (FP, MTP: Euler steps), 24 ms with 100 (DP: DDPM), half on the quick preset; plus 1.2 ms of
  // simulation and rendering.
  const double scale = preset != "quick" ? 1.0 : 0.5;
  const int steps = policy::FindPolicy(config.policy).maker.chunk_steps(config);
  return scale * (0.0018 + 0.00022 * steps) + 0.0012;
}

double CostModel::TrainStep(const policy::PolicyConfig& config, const std::string& preset) const {
  auto it = train_step.find(Key(config.policy, preset));
  if (it != train_step.end()) return it->second;
  if (preset != "quick" && preset != "cpu") return 30.0;
  // quick and cpu share their networks (batch 32, one thread): DP/FP/ACT 0.07-0.11 s, the
  // temporal-stream policies (T = 8 flows per sample through the flow encoder) ~0.3 s.
  return config.HasTemporalStream() ? 0.3 : 0.1;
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
    // Rows "step,loss,lr,grad_norm,seconds"; `seconds` counts from the start of each (resumed)
    // run, so the rate is summed over the runs' own stretches.
    std::ifstream in(it->path());
    std::string line;
    std::getline(in, line);
    double last_step = 0, last_seconds = 0;
    while (std::getline(in, line)) {
      double step = 0, loss, lr, gn, seconds = 0;
      if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &step, &loss, &lr, &gn, &seconds) != 5)
        continue;
      if (seconds >= last_seconds && step > last_step) {
        sum.first += seconds - last_seconds;
        sum.second += step - last_step;
      }
      last_step = step;
      last_seconds = seconds;
    }
  }
  for (const auto& [k, v] : train_sum)
    if (v.second > 0) m.train_step[k] = v.first / v.second;
  return m;
}

}  // namespace mtp::eval
