#include "policy/trainer.h"

#include <ATen/Parallel.h>
#include <ATen/autocast_mode.h>
#include <torch/autograd.h>
#include <torch/cuda.h>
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
#include "policy/op_profile.h"
#include "policy/policy.h"
#include "policy/registry.h"

namespace mtp::policy {
namespace {

// bf16 autocast on `device` while it lives, when `on` (the weight casts it cached dropped after).
class BfloatAutocast {
 public:
  BfloatAutocast(bool on, const at::Device& device) : on_(on), cuda_(device.is_cuda()) {
    if (!on_) return;
    if (cuda_) {
      at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
      at::autocast::set_enabled(true);
    } else {
      at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
      at::autocast::set_cpu_enabled(true);
    }
  }
  ~BfloatAutocast() {
    if (!on_) return;
    if (cuda_) {
      at::autocast::set_enabled(false);
    } else {
      at::autocast::set_cpu_enabled(false);
    }
    at::autocast::clear_cache();
  }
  BfloatAutocast(const BfloatAutocast&) = delete;
  BfloatAutocast& operator=(const BfloatAutocast&) = delete;

 private:
  bool on_, cuda_;
};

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

// ---------------------------------------------------------------------------------------------

namespace {
using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

TrainingStep::TrainingStep(Policy* policy, Policy* ema, const TrainConfig& train)
    : policy_(policy), train_(train) {
  flat_ = Flatten(policy_->network().parameters());
  ema_flat_ = Flatten(ema->network().parameters());  // the EMA is used only through its buffer
  // One parameter: AdamW's per-parameter loop runs once over the whole buffer.
  at::Tensor param = flat_.values;
  param.set_requires_grad(true);
  param.mutable_grad() = flat_.grads;
  optimizer_ = std::make_unique<torch::optim::AdamW>(std::vector<at::Tensor>{param},
                                                     torch::optim::AdamWOptions(train_.lr)
                                                         .betas({train_.beta1, train_.beta2})
                                                         .weight_decay(train_.weight_decay));
}

TrainingStep::~TrainingStep() = default;

torch::optim::Optimizer& TrainingStep::optimizer() { return *optimizer_; }

TrainingStep::Result TrainingStep::Run(Batch batch, int64_t step, at::Generator& gen) {
  Result r;
  auto t = Clock::now();
  if (train_.state_noise > 0.0) {
    MTP_STAGE("state_noise");
    AddStateNoise(policy_->normalizer(), train_.state_noise, train_.seed, step, &batch.state);
  }
  policy_->network().train();
  LossOutput out;
  try {
    MTP_STAGE("inputs_and_loss");  // what the policy's own stages leave: casts, noise, the loss
    BfloatAutocast autocast(train_.autocast == "bf16", policy_->device());
    out = policy_->ComputeLoss(batch, gen);
  } catch (const InputError& e) {
    throw InputError(Msg("step ", step, ": ", e.what()));
  }
  r.loss = out.metrics.at("loss");
  if (!std::isfinite(r.loss)) {
    throw InputError(
        Msg("step ", step, ": the loss is not finite (", r.loss, "); the last checkpoint is kept"));
  }
  stages_.forward += Since(t);
  t = Clock::now();
  flat_.grads.zero_();
  out.loss.backward();
  stages_.backward += Since(t);
  t = Clock::now();
  torch::NoGradGuard no_grad;
  if (train_.grad_clip_norm > 0.0) {
    MTP_STAGE("grad_clip");
    // torch::nn::utils::clip_grad_norm_ on the one buffer: scale by max / (norm + 1e-6) if < 1.
    r.grad_norm = flat_.grads.norm().item<double>();
    const double coef = train_.grad_clip_norm / (r.grad_norm + 1e-6);
    if (coef < 1.0) flat_.grads.mul_(coef);
  }
  r.lr = LearningRate(train_, step);
  for (auto& group : optimizer_->param_groups())
    static_cast<torch::optim::AdamWOptions&>(group.options()).lr(r.lr);
  {
    MTP_STAGE("optimizer");
    optimizer_->step();
  }
  stages_.optimizer += Since(t);
  t = Clock::now();
  const double decay = EmaDecay(train_, step);
  {
    MTP_STAGE("ema");
    ema_flat_.values.mul_(decay).add_(flat_.values, 1.0 - decay);
  }
  stages_.ema += Since(t);
  return r;
}

// ---------------------------------------------------------------------------------------------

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
  at::Generator gen = MakeGenerator(tc.seed);
  int64_t start = 0;
  if (options.resume) {
    const CheckpointMeta meta =
        RestoreCheckpoint(options.out_path, *policy, ema.get(), nullptr, &gen);
    start = meta.step;
  } else {
    policy->set_normalizer(data.FitNormalizer());
    ema->set_normalizer(policy->normalizer());
    torch::NoGradGuard no_grad;
    auto src = policy->network().parameters();
    auto dst = ema->network().parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
  }
  TrainingStep trainer(policy.get(), ema.get(), tc);  // flattens the restored weights
  if (options.resume) RestoreOptimizerState(options.out_path, &trainer.optimizer());
  const int64_t end = options.stop_after >= 0 ? std::min<int64_t>(options.stop_after, tc.iterations)
                                              : tc.iterations;

  // --- Outputs.
  WriteTextFile(options.out_path + ".config.yaml", StoredConfigText(config));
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

  BatchLoader loader(data, tc.seed, tc.batch_size, start, end);
  ProgressBar bar(Msg("train ", config.policy), end - start);
  const auto t0 = std::chrono::steady_clock::now();
  double window_sum = 0.0;
  int window_n = 0;
  bool first_window = true;
  for (int64_t step = start; step < end; ++step) {
    const auto t_data = Clock::now();
    Batch batch = loader.Next();
    trainer.stages().data += Since(t_data);
    const TrainingStep::Result r = trainer.Run(std::move(batch), step, gen);
    const double loss = r.loss, lr = r.lr, grad_norm = r.grad_norm;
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
      SaveCheckpoint(options.out_path, meta, *policy, ema.get(), &trainer.optimizer(), &gen);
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
  summary.stages = trainer.stages();
  if (options.progress) bar.Finish(Msg("loss ", summary.last_loss));
  return summary;
}

}  // namespace mtp::policy
