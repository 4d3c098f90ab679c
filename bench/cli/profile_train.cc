// `mtpbench profile --train`: where a training step's time and arithmetic go. Runs the trainer's
// own step (policy::TrainingStep: state noise, loss, backward, clipping, AdamW, EMA) under an
// OpProfile and prints, per stage and pass, milliseconds, GFLOP (matrix products and
// convolutions) and GFLOP/s, beside what one core reaches on a large matrix product (fp32 and
// bf16) as the achievable peak. With --demos, the batches are the loader's (real frames, random
// crops) and building them is timed as the "data" stage (in training it runs on a background
// thread); without, batches are random tensors of the right shapes.
#include "bench/cli/profile_train.h"

#include <ATen/Parallel.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include "common/error.h"
#include "common/machine.h"
#include "policy/config.h"
#include "policy/data.h"
#include "policy/op_profile.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "tasks/dataset_reader.h"
#include "tasks/env.h"

namespace mtp::cli {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// GFLOP/s of one n x n x n matrix product in `dtype` on the current threads (best of 5).
double GemmGflops(at::ScalarType dtype, int64_t n = 1024) {
  auto a = at::rand({n, n}).to(dtype), b = at::rand({n, n}).to(dtype);
  at::mm(a, b);  // warm-up (oneDNN / BLAS kernel choice)
  double best = 1e30;
  for (int i = 0; i < 5; ++i) {
    const auto t = Clock::now();
    at::mm(a, b);
    best = std::min(best, SecondsSince(t));
  }
  return 2.0 * static_cast<double>(n * n * n) / best / 1e9;
}

policy::Batch RandomTensors(const policy::PolicyConfig& c, at::Generator& gen) {
  const int b = c.train.batch_size, crop = c.obs.CropSize(), n = c.obs.n_obs_steps;
  policy::Batch batch{at::randint(0, 256, {b, n, 3, crop, crop}, gen, at::kByte),
                      at::rand({b, n, c.state_dim}, gen) * 2 - 1,
                      at::rand({b, c.obs.pred_horizon, c.action_dim}, gen) * 2 - 1,
                      {}};
  if (c.HasTemporalStream()) {
    batch.flow = at::rand({b, c.optical_flow.steps, 2, crop, crop}, gen) * 2 - 1;
  }
  return batch;
}

void PrintTable(const std::map<std::pair<std::string, policy::Pass>, policy::StageCost>& stages,
                double untracked_ms, int steps, double wall_ms) {
  std::printf("| stage | pass | ms / step | share | GFLOP / step | GFLOP/s | ops / step |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  double total_flop = 0.0;
  for (const auto& [key, cost] : stages) {
    const double ms = cost.ms / steps, gflop = cost.flop / steps / 1e9;
    total_flop += cost.flop;
    std::printf("| %s | %s | %.2f | %.1f%% | %.4f | %.1f | %.0f |\n", key.first.c_str(),
                key.second == policy::Pass::kForward ? "forward" : "backward", ms,
                100.0 * ms / wall_ms, gflop, ms > 0 ? gflop / (ms / 1e3) : 0.0,
                static_cast<double>(cost.ops) / steps);
  }
  std::printf("| untracked (between ops) | | %.2f | %.1f%% | | | |\n", untracked_ms / steps,
              100.0 * untracked_ms / steps / wall_ms);
  const double gflop = total_flop / steps / 1e9;
  std::printf("| **step** | | **%.2f** | 100%% | **%.4f** | **%.1f** | |\n", wall_ms, gflop,
              gflop / (wall_ms / 1e3));
}

// The `n` ops of most time.
void PrintTopOps(const std::map<std::string, policy::StageCost>& ops, int steps, size_t n) {
  std::vector<std::pair<std::string, policy::StageCost>> v(ops.begin(), ops.end());
  // Ops that do arithmetic by their time with what they call (their kernels), the rest by self.
  auto key = [](const policy::StageCost& c) { return c.flop > 0 ? c.inclusive_ms : c.ms; };
  std::sort(v.begin(), v.end(),
            [&](const auto& x, const auto& y) { return key(x.second) > key(y.second); });
  std::printf(
      "\n| op | self ms / step | with the ops it calls | calls / step | GFLOP/s (with them) "
      "|\n|---|---|---|---|---|\n");
  for (size_t i = 0; i < std::min(n, v.size()); ++i) {
    const auto& c = v[i].second;
    char rate[32] = "";
    if (c.flop > 0 && c.inclusive_ms > 0) {
      std::snprintf(rate, sizeof(rate), "%.1f", c.flop / 1e6 / c.inclusive_ms);
    }
    std::printf("| %s | %.2f | %.2f | %.0f | %s |\n", v[i].first.c_str(), c.ms / steps,
                c.inclusive_ms / steps, static_cast<double>(c.ops) / steps, rate);
  }
}

}  // namespace

void RunTrainProfile(const TrainProfileArgs& a) {
  if (a.policy.empty()) throw InputError("profile --train needs --policy NAME");
  if (a.steps < 1) throw InputError(Msg("--steps must be >= 1, got ", a.steps));
  if (a.warmup < 0) throw InputError(Msg("--warmup must be >= 0, got ", a.warmup));
  CheckThreads(a.threads, "--threads");
  if (a.threads > 0) at::set_num_threads(a.threads);
  policy::ConfigLayers layers;
  layers.policy = a.policy;
  layers.preset = a.preset;
  layers.task = a.task;
  layers.config_file = a.config_file;
  policy::PolicyConfig c = policy::BuildConfig(layers);
  if (a.threads == 0) at::set_num_threads(c.train.num_threads > 0 ? c.train.num_threads : 1);
  std::unique_ptr<tasks::Dataset> dataset;
  if (!a.demos.empty()) {
    dataset = std::make_unique<tasks::Dataset>(tasks::ReadDataset(a.demos));
    if (dataset->info.task != a.task) {
      throw InputError(
          Msg("--demos '", a.demos, "' holds task ", dataset->info.task, ", not ", a.task));
    }
    c.action_dim = dataset->info.action_dim;
    c.state_dim = dataset->info.state_dim;
  } else {
    tasks::EnvConfig ec;
    ec.task = a.task;
    ec.Validate();
    tasks::Env env(ec, nullptr);
    c.action_dim = env.action_dim();
    c.state_dim = static_cast<int>(env.Reset(0).AgentState().size());
  }
  std::unique_ptr<policy::TrainingData> data;
  if (dataset) data = std::make_unique<policy::TrainingData>(*dataset, c);
  if (c.HasTemporalStream() && data == nullptr) {
    spdlog::info("random flows: the flow cache's cost is not part of a step");
  }
  auto policy = policy::MakePolicy(c, at::kCPU);
  auto ema = policy::MakePolicy(c, at::kCPU);
  const auto norm =
      data ? data->FitNormalizer()
           : policy::MinMaxNormalizer{-at::ones({c.state_dim}), at::ones({c.state_dim}),
                                      -at::ones({c.action_dim}), at::ones({c.action_dim})};
  policy->set_normalizer(norm);
  ema->set_normalizer(norm);
  policy::TrainingStep trainer(policy.get(), ema.get(), c.train);
  auto gen = policy::MakeGenerator(c.train.seed);
  const auto fixed = RandomTensors(c, gen);

  auto next_batch = [&](int64_t step) {
    MTP_STAGE("data");
    return data ? data->RandomBatch(c.train.seed, step, c.train.batch_size) : fixed;
  };
  for (int s = 0; s < a.warmup; ++s) trainer.Run(next_batch(s), s, gen);
  // Unprofiled steps first (the observer's own cost is not in these), then the profiled ones.
  trainer.stages() = policy::TrainStageSeconds();
  auto t = Clock::now();
  for (int s = 0; s < a.steps; ++s) trainer.Run(next_batch(a.warmup + s), a.warmup + s, gen);
  const double plain_ms = 1e3 * SecondsSince(t) / a.steps;
  const policy::TrainStageSeconds plain = trainer.stages();
  std::map<std::pair<std::string, policy::Pass>, policy::StageCost> stages;
  std::map<std::string, policy::StageCost> ops;
  double untracked = 0.0, profiled_ms = 0.0;
  {
    policy::OpProfile profile(a.by_shape);
    t = Clock::now();
    for (int s = 0; s < a.steps; ++s) {
      const int64_t step = a.warmup + a.steps + s;
      trainer.Run(next_batch(step), step, gen);
    }
    profiled_ms = 1e3 * SecondsSince(t) / a.steps;
    stages = profile.Stages();
    untracked = profile.UntrackedMs();
    ops = profile.Ops();
  }
  const MachineInfo machine = CurrentMachine();
  std::printf("training step: %s/%s on %s, batch %d, %d steps after %d warm-up, %s batches\n",
              c.policy.c_str(), a.preset.c_str(), a.task.c_str(), c.train.batch_size, a.steps,
              a.warmup, data ? "loader" : "random");
  std::printf("machine: %s, %d cores, torch threads %d, BLAS %s\n", machine.cpu.c_str(),
              machine.cores, at::get_num_threads(), machine.blas.c_str());
  const double per = 1e3 / a.steps;
  std::printf(
      "step: %.2f ms (%.0f samples/s) unprofiled: forward %.2f, backward %.2f, optimizer "
      "%.2f, EMA %.2f; %.2f ms profiled\n",
      plain_ms, 1e3 * c.train.batch_size / plain_ms, per * plain.forward, per * plain.backward,
      per * plain.optimizer, per * plain.ema, profiled_ms);
  std::printf("peak of %d thread(s) on a 1024^3 matrix product: fp32 %.1f GFLOP/s, bf16 %.1f\n\n",
              at::get_num_threads(), GemmGflops(at::kFloat), GemmGflops(at::kBFloat16));
  PrintTable(stages, untracked, a.steps, profiled_ms);
  PrintTopOps(ops, a.steps, a.by_shape ? 40 : 20);
}

}  // namespace mtp::cli
