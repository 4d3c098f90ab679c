// `mtpbench profile`: runs a policy closed loop in its task with real renders and prints a
// per-stage latency table (median and 95th percentile): physics, render, optical flow, the
// encoders, TempoFormer / fusion, each sampler step (one U-Net call), the whole chunk, and the
// control step. Optionally writes a Chrome trace-event JSON (Perfetto, chrome://tracing).
//
//   mtpbench profile --checkpoint runs/mtp.ckpt --task PushCube [--steps 100] [--condition C]
//       [--trace trace.json]
//   mtpbench profile --policy mtp --preset quick --task PushCube     # fresh weights
//   mtpbench profile --train --policy fp --preset cpu --task PushCube [--demos D.h5]
//       # a training step's time, FLOPs and GFLOP/s per stage (bench/cli/profile_train.cc)
#include <ATen/Parallel.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "bench/cli/commands.h"
#include "bench/cli/profile_train.h"
#include "bench/eval/observation.h"
#include "common/error.h"
#include "common/files.h"
#include "common/machine.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/stage_timer.h"
#include "policy/trainer.h"
#include "sim/render/renderer.h"
#include "tasks/env.h"
#include "tasks/registry.h"

namespace mtp::cli {
namespace {

struct ProfileArgs {
  std::string checkpoint, policy, preset = "quick", task, condition = "clean", trace;
  std::string device = "cpu";
  int steps = 100;
  int warmup = 16;  // control steps run before timing starts (first chunks, allocator warm-up)
  uint64_t seed = 10000;
  uint64_t sampling_seed = 42;
  int threads = 0;  // torch intra-op threads; 0 = leave the default
  bool train = false, by_shape = false;
  std::string demos;   // --train: batches from this dataset
  std::string config;  // --train: YAML overrides of the preset
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

std::unique_ptr<policy::Policy> MakeProfiledPolicy(const ProfileArgs& a, int action_dim,
                                                   int state_dim) {
  const at::Device device(a.device);
  if (!a.checkpoint.empty()) return policy::LoadPolicy(a.checkpoint, device);
  policy::ConfigLayers layers;
  layers.policy = a.policy;
  layers.preset = a.preset;
  layers.task = a.task;
  policy::PolicyConfig c = policy::BuildConfig(layers);
  c.action_dim = action_dim;
  c.state_dim = state_dim;
  auto p = policy::MakePolicy(c, device);
  // Fresh weights: statistics spanning [-1, 1] (normalisation is then the identity).
  p->set_normalizer({-at::ones({state_dim}), at::ones({state_dim}), -at::ones({action_dim}),
                     at::ones({action_dim})});
  return p;
}

void RunProfile(const ProfileArgs& a) {
  if (a.checkpoint.empty() == a.policy.empty()) {
    throw InputError("profile needs exactly one of --checkpoint CKPT or --policy NAME");
  }
  if (a.steps < 1) throw InputError(Msg("--steps must be >= 1, got ", a.steps));
  if (a.warmup < 0) throw InputError(Msg("--warmup must be >= 0, got ", a.warmup));
  policy::CheckDevice(a.device);
  CheckThreads(a.threads, "--threads");
  if (!a.trace.empty()) CheckOutputFile(a.trace, Msg("--trace '", a.trace, "'"));
  if (a.threads > 0) at::set_num_threads(a.threads);
  tasks::EnvConfig ec;
  ec.task = a.task;
  ec.condition = a.condition;
  // A checkpoint's policy runs in the world its demonstrations were made in.
  if (!a.checkpoint.empty()) ec.world = policy::ReadCheckpointMeta(a.checkpoint).config.world;
  ec.Validate();
  auto renderer = sim::Renderer::Create();
  tasks::Env env(ec, renderer.get());
  tasks::EnvObservation obs = env.Reset(a.seed);
  auto policy = MakeProfiledPolicy(a, env.action_dim(), static_cast<int>(obs.AgentState().size()));
  if (policy->needs_gt_flow()) {
    throw InputError(Msg("policy '", policy->config().policy,
                         "' reads ground-truth flow; profile it with `mtpbench eval` instead"));
  }
  policy->Reset(1);
  auto gen = policy::MakeGenerator(a.sampling_seed);
  policy::StageTimes times;
  const int total = a.warmup + a.steps;
  for (int step = 0; step < total; ++step) {
    if (step == a.warmup) {
      times.Clear();
      policy->set_stage_times(&times);
    }
    policy::StageTimes* t = step >= a.warmup ? &times : nullptr;
    policy::ScopedStage control(t, "control_step");
    at::Tensor action;
    {
      policy::ScopedStage s(t, "policy");
      action = policy->SelectAction(
          {eval::ImageTensor(obs.rgb), eval::StateTensor(obs.AgentState()), {}}, gen);
    }
    const at::Tensor action_d = action.to(at::kDouble).contiguous();
    const Eigen::VectorXd act =
        Eigen::Map<const Eigen::VectorXd>(action_d.data_ptr<double>(), action_d.numel());
    tasks::StepResult r;
    {
      policy::ScopedStage s(t, "physics");
      r = env.Step(act, /*render=*/false);
    }
    {
      policy::ScopedStage s(t, "render");
      r.obs.rgb = env.RenderCamera(env.task().policy_camera());
    }
    obs = std::move(r.obs);
    if (env.elapsed_steps() >= env.max_episode_steps()) obs = env.Reset(a.seed + step + 1);
  }
  policy->set_stage_times(nullptr);

  // Per-stage statistics, in order of first appearance.
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> ms;
  for (const auto& iv : times.intervals()) {
    if (!ms.count(iv.stage)) order.push_back(iv.stage);
    ms[iv.stage].push_back((iv.end_us - iv.begin_us) / 1000.0);
  }
  // Outer stages first: control step, its parts, then the policy's inner stages.
  const std::vector<std::string> preferred = {"control_step", "physics", "render",
                                              "policy",       "flow",    "chunk"};
  std::stable_sort(order.begin(), order.end(), [&](const std::string& x, const std::string& y) {
    auto rank = [&](const std::string& s) {
      auto it = std::find(preferred.begin(), preferred.end(), s);
      return it == preferred.end() ? preferred.size() : static_cast<size_t>(it - preferred.begin());
    };
    return rank(x) < rank(y);
  });
  const double step_total = [&] {
    double sum = 0;
    for (double v : ms["control_step"]) sum += v;
    return sum;
  }();
  const MachineInfo machine = CurrentMachine();
  std::printf("profile: %s on %s (%s), %d control steps after %d warm-up, %lld chunks\n",
              policy->config().policy.c_str(), a.task.c_str(), a.condition.c_str(), a.steps,
              a.warmup, static_cast<long long>(ms.count("chunk") ? ms["chunk"].size() : 0));
  std::printf("machine: %s, %d cores, torch threads %d, BLAS %s\n\n", machine.cpu.c_str(),
              machine.cores, at::get_num_threads(), machine.blas.c_str());
  std::printf("| stage | calls | median ms | p95 ms | mean ms | per control step ms | share |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& stage : order) {
    const auto& v = ms[stage];
    double sum = 0;
    for (double x : v) sum += x;
    std::printf("| %s | %zu | %.3f | %.3f | %.3f | %.3f | %.1f%% |\n", stage.c_str(), v.size(),
                Percentile(v, 0.5), Percentile(v, 0.95), sum / static_cast<double>(v.size()),
                sum / a.steps, step_total > 0 ? 100.0 * sum / step_total : 0.0);
  }
  if (!a.trace.empty()) {
    nlohmann::json events = nlohmann::json::array();
    for (const auto& iv : times.intervals()) {
      events.push_back({{"name", iv.stage},
                        {"ph", "X"},
                        {"ts", iv.begin_us},
                        {"dur", iv.end_us - iv.begin_us},
                        {"pid", 1},
                        {"tid", 1},
                        {"args", {{"depth", iv.depth}}}});
    }
    const nlohmann::json trace = {{"traceEvents", events}, {"displayTimeUnit", "ms"}};
    std::ofstream out(a.trace);
    if (!out) throw SystemError(Msg("cannot write trace '", a.trace, "'"));
    out << trace.dump() << "\n";
    if (!out) throw SystemError(Msg("cannot write trace '", a.trace, "'"));
    spdlog::info("trace: {} events -> {}", events.size(), a.trace);
  }
}

}  // namespace

void AddProfileCommand(CLI::App& app) {
  auto a = std::make_shared<ProfileArgs>();
  auto* cmd = app.add_subcommand(
      "profile", "per-stage inference latency of a policy run closed loop in its task");
  cmd->add_option("--checkpoint", a->checkpoint, "trained checkpoint to profile");
  cmd->add_option("--policy", a->policy, "or: a registered policy with fresh weights");
  cmd->add_option("--preset", a->preset, "preset of --policy")->capture_default_str();
  cmd->add_option("--task", a->task, "task to run in, e.g. PushCube")->required();
  cmd->add_option("--condition", a->condition, "visual condition")->capture_default_str();
  cmd->add_option("--steps", a->steps, "control steps timed")->capture_default_str();
  cmd->add_option("--warmup", a->warmup, "control steps run before timing")->capture_default_str();
  cmd->add_option("--seed", a->seed, "env seed of the first episode")
      ->check(kSeedValue)
      ->capture_default_str();
  cmd->add_option("--sampling-seed", a->sampling_seed, "policy noise seed")->capture_default_str();
  cmd->add_option("--threads", a->threads, "torch threads (0 = default)")->capture_default_str();
  cmd->add_option("--device", a->device, "cpu | cuda | cuda:N")->capture_default_str();
  cmd->add_option("--trace", a->trace, "write a Chrome trace-event JSON here");
  cmd->add_flag("--train", a->train,
                "profile a training step instead: time, FLOPs and GFLOP/s per stage and pass");
  cmd->add_option("--demos", a->demos, "with --train: batches from this dataset (.h5)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--by-shape", a->by_shape,
                "with --train: list convolutions and matrix products per argument shapes");
  cmd->add_option("--config", a->config, "with --train: YAML overrides of the preset")
      ->check(CLI::ExistingFile);
  cmd->callback([a, steps = cmd->get_option("--steps"), warmup = cmd->get_option("--warmup")] {
    if (!a->train) {
      if (!a->demos.empty() || !a->config.empty() || a->by_shape)
        throw InputError("--demos, --config and --by-shape need --train");
      RunProfile(*a);
      return;
    }
    if (!a->checkpoint.empty())
      throw InputError("profile --train takes --policy, not --checkpoint");
    TrainProfileArgs t;
    t.policy = a->policy;
    t.preset = a->preset;
    t.task = a->task;
    t.demos = a->demos;
    t.config_file = a->config;
    t.by_shape = a->by_shape;
    t.threads = a->threads;
    if (steps->count() > 0) t.steps = a->steps;
    if (warmup->count() > 0) t.warmup = a->warmup;
    RunTrainProfile(t);
  });
}

}  // namespace mtp::cli
