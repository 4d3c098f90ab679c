#include "policy/trainer.h"

// First: torch/nn/utils/clip_grad.h uses torch::Tensor without including its header.
#include <torch/types.h>

#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adamw.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/config_fields.h"
#include "common/error.h"
#include "common/progress.h"
#include "policy/checkpoint.h"
#include "policy/data.h"
#include "policy/policy.h"
#include "policy/registry.h"

namespace mtp::policy {
namespace {

at::Device ParseDevice(const std::string& name) {
  at::Device device(at::kCPU);
  try {
    device = at::Device(name);
  } catch (const std::exception&) {
    throw InputError(Msg("--device '", name, "' is not a device (use cpu or cuda)"));
  }
  if (device.is_cuda() && !torch::cuda::is_available()) {
    throw InputError(Msg("--device '", name, "': this libtorch build or machine has no CUDA"));
  }
  if (!device.is_cpu() && !device.is_cuda()) {
    throw InputError(Msg("--device '", name, "' is not supported (use cpu or cuda)"));
  }
  return device;
}

void WriteTextFile(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw SystemError(Msg("cannot write '", tmp, "'"));
    out << text;
  }
  std::filesystem::rename(tmp, path);
}

// On resume, keeps the log rows of steps already covered by the checkpoint (a run interrupted
// after its last checkpoint logged steps that will be redone).
void TrimLog(const std::string& path, int64_t upto_step) {
  std::ifstream in(path);
  if (!in) return;
  std::string line, kept;
  bool header = true;
  while (std::getline(in, line)) {
    if (header || std::stoll(line.substr(0, line.find(','))) <= upto_step) kept += line + "\n";
    header = false;
  }
  in.close();
  WriteTextFile(path, kept);
}

}  // namespace

void CheckDevice(const std::string& device) { ParseDevice(device); }

double LearningRate(const TrainConfig& train, int64_t step) {
  if (step < train.warmup_steps) return train.lr * step / std::max(1, train.warmup_steps);
  const double span = std::max<int64_t>(1, train.iterations - train.warmup_steps);
  const double progress = (step - train.warmup_steps) / span;
  return train.lr * 0.5 * (1.0 + std::cos(M_PI * std::min(1.0, progress)));
}

double EmaDecay(const TrainConfig& train, int64_t step) {
  return std::min(1.0 - std::pow(1.0 + step, -train.ema_power), train.ema_max_decay);
}

TrainSummary Train(PolicyConfig config, const tasks::Dataset& dataset,
                   const TrainOptions& options) {
  // --- Validate everything before anything is written.
  if (options.out_path.empty()) throw InputError("training needs an output checkpoint path");
  config.Validate();
  FindPolicy(config.policy);
  ResolveDims(dataset, &config);
  config.Validate(/*need_dims=*/true);
  const at::Device device = ParseDevice(options.device);
  const auto& tc = config.train;
  const int threads =
      tc.num_threads > 0 ? tc.num_threads : static_cast<int>(std::thread::hardware_concurrency());
  at::set_num_threads(std::max(1, threads));
  TrainingData data(dataset, config, options.progress);
  if (options.resume && !std::filesystem::exists(options.out_path)) {
    throw InputError(Msg("--resume: checkpoint '", options.out_path, "' does not exist"));
  }
  const auto out_dir = std::filesystem::path(options.out_path).parent_path();
  if (!out_dir.empty() && !std::filesystem::is_directory(out_dir)) {
    throw InputError(Msg("output folder '", out_dir.string(), "' does not exist"));
  }

  auto policy = MakePolicy(config, device);
  auto ema = MakePolicy(config, device);
  torch::optim::AdamW optimizer(
      policy->network().parameters(),
      torch::optim::AdamWOptions(tc.lr).betas({tc.beta1, tc.beta2}).weight_decay(tc.weight_decay));
  at::Generator gen = MakeGenerator(tc.seed);
  int64_t start = 0;
  if (options.resume) {
    const CheckpointMeta meta =
        RestoreCheckpoint(options.out_path, *policy, ema.get(), &optimizer, &gen);
    start = meta.step;
  } else {
    policy->set_normalizer(data.FitNormalizer());
    ema->set_normalizer(policy->normalizer());
    torch::NoGradGuard no_grad;
    auto src = policy->network().parameters();
    auto dst = ema->network().parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
  }
  const int64_t end = options.stop_after >= 0 ? std::min<int64_t>(options.stop_after, tc.iterations)
                                              : tc.iterations;

  // --- Outputs.
  WriteTextFile(options.out_path + ".config.yaml", ToYamlText(config));
  const std::string log_path =
      options.log_path.empty() ? options.out_path + ".log.csv" : options.log_path;
  if (options.resume) {
    TrimLog(log_path, start);
  } else {
    WriteTextFile(log_path, "step,loss,lr,grad_norm,seconds\n");
  }
  std::ofstream log(log_path, std::ios::app);

  TrainSummary summary;
  summary.start_step = start;
  summary.end_step = end;
  CheckpointMeta meta{config, start, tc.seed};
  if (start >= end) return summary;

  auto params = policy->network().parameters();
  auto ema_params = ema->network().parameters();
  BatchLoader loader(data, tc.seed, tc.batch_size, start, end);
  ProgressBar bar(Msg("train ", config.policy), end - start);
  const auto t0 = std::chrono::steady_clock::now();
  double window_sum = 0.0;
  int window_n = 0;
  bool first_window = true;
  for (int64_t step = start; step < end; ++step) {
    Batch batch = loader.Next();
    if (tc.state_noise > 0.0)
      AddStateNoise(policy->normalizer(), tc.state_noise, tc.seed, step, &batch.state);
    policy->network().train();
    LossOutput out;
    try {
      out = policy->ComputeLoss(batch, gen);
    } catch (const InputError& e) {
      throw InputError(Msg("step ", step, ": ", e.what()));
    }
    const double loss = out.metrics.at("loss");
    if (!std::isfinite(loss)) {
      throw InputError(
          Msg("step ", step, ": the loss is not finite (", loss, "); the last checkpoint is kept"));
    }
    optimizer.zero_grad();
    out.loss.backward();
    double grad_norm = 0.0;
    if (tc.grad_clip_norm > 0.0) {
      grad_norm = torch::nn::utils::clip_grad_norm_(params, tc.grad_clip_norm);
    }
    const double lr = LearningRate(tc, step);
    for (auto& group : optimizer.param_groups()) {
      static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
    }
    optimizer.step();
    {
      torch::NoGradGuard no_grad;
      const double decay = EmaDecay(tc, step);
      for (size_t i = 0; i < params.size(); ++i) {
        ema_params[i].mul_(decay).add_(params[i].detach(), 1.0 - decay);
      }
    }
    window_sum += loss;
    ++window_n;
    const int64_t done = step + 1;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (done % tc.log_every == 0 || done == end) {
      const double mean = window_sum / window_n;
      if (first_window) summary.first_loss = mean;
      first_window = false;
      summary.last_loss = mean;
      log << done << ',' << mean << ',' << lr << ',' << grad_norm << ',' << seconds << '\n';
      log.flush();
      window_sum = 0.0;
      window_n = 0;
    }
    if (done % tc.checkpoint_every == 0 || done == end) {
      meta.step = done;
      SaveCheckpoint(options.out_path, meta, *policy, ema.get(), &optimizer, &gen);
    }
    if (options.progress) {
      const double rate = (done - start) / std::max(seconds, 1e-9);
      bar.Update(done - start, Msg("loss ", std::to_string(loss).substr(0, 7), " | ",
                                   std::to_string(rate).substr(0, 5), " it/s"));
    }
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  summary.samples_per_second =
      static_cast<double>(end - start) * tc.batch_size / std::max(summary.seconds, 1e-9);
  if (options.progress) bar.Finish(Msg("loss ", summary.last_loss));
  return summary;
}

}  // namespace mtp::policy
