// Policy microbenchmarks (Google Benchmark; run with --benchmark_format=json):
//   BM_UnetCall/<preset>                     one U-Net forward, batch 1
//   BM_FlowEuler/<preset>/<N_step>           FP PredictChunk (encoder + N_step Euler steps),
//                                            batch 1
//   BM_Ddpm100/<preset>, BM_Ddim10/<preset>  DP PredictChunk with 100 DDPM / 10 DDIM steps
//   BM_Encoder/<preset>/<batch>/<channels_last>/<mkldnn>  encoder forward + backward
//   BM_TrainStep/<policy>/<preset>[/per_param]  the trainer's step (loss, backward, clipping,
//                                            AdamW, EMA) on flat buffers, or per parameter
//                                            tensor; counters samples/s, ms per stage
//   BM_Chunk/<policy>/<preset>/<batch>       one PredictChunk of a batch of 1 or 50 episodes
//                                            (both for every registered policy and variant)
//   BM_MtpChunk/<preset>/<cache>             the closed-loop MTP step that predicts a chunk,
//                                            batch 1: one flow estimation (fast, on the frame
//                                            resized to image_size), the flow encoder (1 new
//                                            flow cached, all T uncached), spatial encoder,
//                                            TempoFormer, N_step Euler steps
// Inference variants, each measured in the same run (a suffix is appended to the name of every
// inference benchmark above, i.e. all but BM_Encoder and BM_TrainStep, only when its variable
// is set):
//   MTP_BENCH_GUARDS=nograd,inference   autograd guard of the policies: /guard:<name>
//   MTP_BENCH_THREADS=1,2               intra-op threads (at::set_num_threads): /intra:<n>
//   MTP_BENCH_FILM=1,0                  unet.cache_global_film: /film:<0|1> (BM_UnetCall with
//                                       1: the per-step call on the prepared condition)
// Random interleaving (--benchmark_enable_random_interleaving=true) shuffles the repetitions of
// all variants, so a change in the machine's load hits each variant alike.
// Presets: 0 quick, 1 cpu, 2 paper. MTP_BENCH_PRESETS=quick,cpu registers only the named ones
// (the paper preset alone takes ~20 min on 2 cores). MTP_BENCH_SMOKE=1 registers only the quick
// preset with tiny batches (the test suite runs each benchmark once that way).
// First: torch/nn/utils/clip_grad.h uses torch::Tensor without including its header.
#include <torch/types.h>

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <dlfcn.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adamw.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench/micro/bench_common.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/machine.h"
#include "policy/config.h"
#include "policy/inference_guard.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "policy/unet/unet_net.h"

namespace mtp::policy {
namespace {

const char* kPresets[] = {"quick", "cpu", "paper"};

using bench::Smoke;

// Indices into kPresets of the presets to benchmark.
std::vector<int> SelectedPresets() {
  if (Smoke()) return {0};
  const char* env = std::getenv("MTP_BENCH_PRESETS");
  if (env == nullptr || *env == '\0') return {0, 1, 2};
  std::vector<int> selected;
  std::stringstream list(env);
  for (std::string name; std::getline(list, name, ',');) {
    int index = -1;
    for (int p = 0; p < 3; ++p)
      if (name == kPresets[p]) index = p;
    if (index < 0)
      throw InputError(UnknownName(
          "preset", name, std::vector<std::string>(std::begin(kPresets), std::end(kPresets)),
          "MTP_BENCH_PRESETS"));
    selected.push_back(index);
  }
  return selected;
}

// Comma-separated values of an environment variable; empty when unset.
std::vector<std::string> EnvList(const char* name) {
  std::vector<std::string> values;
  const char* env = std::getenv(name);
  if (env == nullptr) return values;
  std::stringstream list(env);
  for (std::string v; std::getline(list, v, ',');) {
    if (!v.empty()) values.push_back(v);
  }
  return values;
}

// One setting of the inference variants (MTP_BENCH_GUARDS, MTP_BENCH_THREADS, MTP_BENCH_FILM);
// `suffix` names the values that were selected explicitly.
struct Variant {
  std::string suffix;
  InferenceGuard guard = GetInferenceGuard();
  int threads = 0;  // 0: leave libtorch's count as it is
  int film = -1;    // unet.cache_global_film; -1: the preset's value
  void Apply(PolicyConfig* c) const {
    if (film >= 0) c->unet.cache_global_film = film != 0;
  }
};

std::vector<Variant> SelectedVariants() {
  std::vector<Variant> variants{Variant{}};
  auto expand = [&](const char* env, auto apply) {
    const auto values = EnvList(env);
    if (values.empty()) return;
    std::vector<Variant> out;
    for (const auto& v : variants) {
      for (const auto& value : values) out.push_back(apply(v, value));
    }
    variants = out;
  };
  expand("MTP_BENCH_GUARDS", [](Variant v, const std::string& name) {
    v.guard = ParseInferenceGuard(name);
    v.suffix += "/guard:" + name;
    return v;
  });
  expand("MTP_BENCH_THREADS", [](Variant v, const std::string& n) {
    v.threads = std::atoi(n.c_str());
    if (v.threads < 1) throw InputError(Msg("MTP_BENCH_THREADS: bad thread count '", n, "'"));
    v.suffix += "/intra:" + n;
    return v;
  });
  expand("MTP_BENCH_FILM", [](Variant v, const std::string& f) {
    if (f != "0" && f != "1") throw InputError(Msg("MTP_BENCH_FILM: '", f, "' is not 0 or 1"));
    v.film = f == "1";
    v.suffix += "/film:" + f;
    return v;
  });
  return variants;
}

// Sets the process-wide settings of `v` for one benchmark and restores them afterwards.
class ScopedVariant {
 public:
  explicit ScopedVariant(const Variant& v)
      : guard_(GetInferenceGuard()), threads_(at::get_num_threads()) {
    SetInferenceGuard(v.guard);
    if (v.threads > 0) at::set_num_threads(v.threads);
  }
  ~ScopedVariant() {
    SetInferenceGuard(guard_);
    at::set_num_threads(threads_);
  }

 private:
  InferenceGuard guard_;
  int threads_;
};

// omp_get_max_threads() of this thread, or -1 without libgomp. libtorch's OpenMP thread count is
// what at::set_num_threads sets, and Debian's OpenMP build of OpenBLAS runs each call with (at
// most) this many threads; openblas_get_num_threads() is no witness: it keeps its start-up value
// while a count of 1 short-cuts every call to one thread.
int OmpMaxThreads() {
  using Fn = int (*)();
  static const auto fn = reinterpret_cast<Fn>(dlsym(RTLD_DEFAULT, "omp_get_max_threads"));
  return fn ? fn() : -1;
}

// Threads of this process now (/proc/self/status): a BLAS call that ran on 2 threads leaves
// libgomp's worker behind, so in a run that only ever set 1 thread this stays at its start value.
int ProcessThreads() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("Threads:", 0) == 0) return std::atoi(line.c_str() + 8);
  }
  return -1;
}

// The settings a benchmark ran with, for its label.
std::string VariantLabel(const PolicyConfig& c) {
  return Msg(c.unet.cache_global_film ? " film cached" : " film per step", " ",
             InferenceGuardName(GetInferenceGuard()), " torch_threads ", at::get_num_threads(),
             " omp_threads ", OmpMaxThreads(), " process_threads ", ProcessThreads());
}

PolicyConfig Preset(int index, const std::string& policy) {
  ConfigLayers layers;
  layers.policy = policy;
  layers.preset = kPresets[index];
  PolicyConfig c = BuildConfig(layers);
  c.action_dim = 4;  // pd_ee_delta_pos
  c.state_dim = 25;  // qpos 9, qvel 9, tcp pose 7
  return c;
}

// Statistics spanning [-1, 1] so normalisation is a no-op scale.
MinMaxNormalizer UnitNormalizer(const PolicyConfig& c) {
  return {-at::ones({c.state_dim}), at::ones({c.state_dim}), -at::ones({c.action_dim}),
          at::ones({c.action_dim})};
}

Batch RandomBatch(const PolicyConfig& c, int b, at::Generator& gen) {
  const int crop = c.obs.CropSize(), n = c.obs.n_obs_steps;
  Batch batch{at::randint(0, 256, {b, n, 3, crop, crop}, gen, at::kByte),
              at::rand({b, n, c.state_dim}, gen) * 2 - 1,
              at::rand({b, c.obs.pred_horizon, c.action_dim}, gen) * 2 - 1,
              {}};
  if (c.HasTemporalStream()) {
    batch.flow = at::rand({b, c.optical_flow.steps, 2, crop, crop}, gen) * 2 - 1;
  }
  return batch;
}

// A 128 x 128 camera frame (HWC uint8) with a textured square that moves 1.5 px per step.
at::Tensor MovingFrame(int step) {
  auto frame = at::full({128, 128, 3}, 40, at::kByte);
  auto px = frame.accessor<uint8_t, 3>();
  const int x0 = 20 + (3 * step) / 2, y0 = 40 + step % 7;
  for (int y = y0; y < y0 + 30; ++y) {
    for (int x = x0; x < std::min(128, x0 + 30); ++x) {
      for (int ch = 0; ch < 3; ++ch) px[y][x][ch] = 120 + 60 * ch + 5 * ((x + y) % 9);
    }
  }
  return frame;
}

void BM_MtpChunk(benchmark::State& state, int preset, bool cache, const Variant& v) {
  ScopedVariant scoped(v);
  auto c = Preset(preset, "mtp");
  v.Apply(&c);
  c.mtp.cache_flow_features = cache;
  auto policy = MakePolicy(c, at::kCPU);
  policy->set_normalizer(UnitNormalizer(c));
  policy->Reset(1);
  Generators gens{MakeGenerator(3)};
  const auto obs_state = at::zeros({c.state_dim});
  std::vector<at::Tensor> frames;
  for (int i = 0; i < 60; ++i) frames.push_back(MovingFrame(i));
  int step = 0;
  auto act = [&] { policy->SelectActions({{frames[step++ % 60], obs_state, {}}}, gens); };
  // Past the first T steps, and one step past a chunk: the timed step below is always the
  // one whose empty action queue triggers the next chunk.
  for (int i = 0; i < c.obs.act_horizon * 2 + 1; ++i) act();
  for (auto _ : state) {
    state.PauseTiming();
    for (int i = 0; i < c.obs.act_horizon - 1; ++i) act();  // the steps without a chunk
    state.ResumeTiming();
    const int64_t before = policy->chunks_predicted();
    act();  // this step predicts the next chunk
    if (policy->chunks_predicted() != before + 1) state.SkipWithError("no chunk in the timed step");
  }
  state.SetLabel(Msg(kPresets[preset], c.mtp.cache_flow_features ? " cached" : " uncached", " T ",
                     c.optical_flow.steps, " N_step ", c.flow_matching.n_steps, VariantLabel(c)));
}

void BM_UnetCall(benchmark::State& state, int preset, const Variant& v) {
  ScopedVariant scoped(v);
  auto c = Preset(preset, "dp");
  v.Apply(&c);
  const int g = c.obs.n_obs_steps * (c.encoder.feature_dim + c.state_dim);
  ConditionalUnet1D unet(c.action_dim, g, c.unet);
  InferenceScope guard;
  auto x = at::randn({1, c.obs.pred_horizon, c.action_dim});
  auto t = at::full({1}, 50.0f);
  auto cond = at::randn({1, g});
  if (c.unet.cache_global_film) {
    // The per-step call; the once-per-chunk PrepareCondition is outside the timing.
    const auto prepared = unet->PrepareCondition(cond);
    unet->ForwardPrepared(x, t, prepared);  // warm-up
    for (auto _ : state) benchmark::DoNotOptimize(unet->ForwardPrepared(x, t, prepared));
  } else {
    unet->forward(x, t, cond);  // warm-up
    for (auto _ : state) benchmark::DoNotOptimize(unet->forward(x, t, cond));
  }
  state.SetLabel(Msg(kPresets[preset], VariantLabel(c)));
}

void RunPredict(benchmark::State& state, int preset, PolicyConfig c) {
  auto policy = MakePolicy(c, at::kCPU);
  policy->set_normalizer(UnitNormalizer(c));
  const int n = c.obs.n_obs_steps, s = c.obs.image_size;
  auto gen = MakeGenerator(1);
  auto rgb = at::randint(0, 256, {1, n, 3, s, s}, gen, at::kByte);
  auto st = at::rand({1, n, c.state_dim}, gen);
  policy->PredictChunk(rgb, st, gen);  // warm-up
  for (auto _ : state) benchmark::DoNotOptimize(policy->PredictChunk(rgb, st, gen));
  state.SetLabel(Msg(kPresets[preset], VariantLabel(c)));
}

void BM_FlowEuler(benchmark::State& state, int preset, int n_steps, const Variant& v) {
  ScopedVariant scoped(v);
  auto c = Preset(preset, "fp");
  v.Apply(&c);
  c.flow_matching.n_steps = n_steps;
  RunPredict(state, preset, c);
}

void BM_Ddpm100(benchmark::State& state, int preset, const Variant& v) {
  ScopedVariant scoped(v);
  auto c = Preset(preset, "dp");
  v.Apply(&c);
  c.diffusion.sampler = "ddpm";
  RunPredict(state, preset, c);
}

void BM_Ddim10(benchmark::State& state, int preset, const Variant& v) {
  ScopedVariant scoped(v);
  auto c = Preset(preset, "dp");
  v.Apply(&c);
  c.diffusion.sampler = "ddim";
  c.diffusion.ddim_steps = 10;
  RunPredict(state, preset, c);
}

void BM_Encoder(benchmark::State& state) {
  const auto c = Preset(state.range(0), "dp");
  const int b = static_cast<int>(state.range(1));
  const bool channels_last = state.range(2) != 0, mkldnn = state.range(3) != 0;
  const bool was = at::globalContext().userEnabledMkldnn();
  at::globalContext().setUserEnabledMkldnn(mkldnn);
  ImageEncoder enc(c.encoder);
  enc->SetChannelsLast(channels_last);
  const int crop = c.obs.CropSize();
  auto x = at::rand({b, c.encoder.in_channels, crop, crop}) * 2 - 1;
  enc->forward(x).sum().backward();  // warm-up
  for (auto _ : state) {
    enc->zero_grad();
    auto y = enc->forward(x);
    y.sum().backward();
    benchmark::DoNotOptimize(y);
  }
  at::globalContext().setUserEnabledMkldnn(was);
  state.SetLabel(Msg(kPresets[state.range(0)], channels_last ? " NHWC" : " NCHW",
                     mkldnn ? " mkldnn" : " no-mkldnn"));
  state.counters["images_per_second"] =
      benchmark::Counter(static_cast<double>(b), benchmark::Counter::kIsIterationInvariantRate);
}

// One training step of `name` on `preset` at its preset's batch size, as the trainer runs it
// (policy::TrainingStep: loss, backward, clipping, AdamW and EMA over the flat parameter
// buffers); with `per_param`, the same step written per parameter tensor as the trainer did
// before the flat buffers (AdamW over every parameter, torch::nn::utils::clip_grad_norm_, an EMA
// loop): the reference the flat step is measured against in the same run.
void BM_TrainStep(benchmark::State& state, const std::string& name, int preset, bool per_param) {
  auto c = Preset(preset, name);
  if (Smoke()) c.train.batch_size = 4;
  auto policy = MakePolicy(c, at::kCPU);
  auto ema = MakePolicy(c, at::kCPU);
  policy->set_normalizer(UnitNormalizer(c));
  ema->set_normalizer(UnitNormalizer(c));
  auto gen = MakeGenerator(2);
  const auto batch = RandomBatch(c, c.train.batch_size, gen);
  int64_t k = 0;
  std::function<void()> step;
  std::unique_ptr<TrainingStep> trainer;
  std::unique_ptr<torch::optim::AdamW> opt;
  auto params = policy->network().parameters();
  auto ema_params = ema->network().parameters();
  if (per_param) {
    opt = std::make_unique<torch::optim::AdamW>(params, torch::optim::AdamWOptions(c.train.lr)
                                                            .betas({c.train.beta1, c.train.beta2})
                                                            .weight_decay(c.train.weight_decay));
    step = [&] {
      policy->network().train();
      auto out = policy->ComputeLoss(batch, gen);
      opt->zero_grad();
      out.loss.backward();
      torch::nn::utils::clip_grad_norm_(params, c.train.grad_clip_norm);
      opt->step();
      torch::NoGradGuard no_grad;
      const double decay = EmaDecay(c.train, k++);
      for (size_t i = 0; i < params.size(); ++i)
        ema_params[i].mul_(decay).add_(params[i].detach(), 1.0 - decay);
    };
  } else {
    trainer = std::make_unique<TrainingStep>(policy.get(), ema.get(), c.train);
    step = [&] { trainer->Run(batch, k++, gen); };
  }
  step();  // warm-up
  if (trainer) trainer->stages() = TrainStageSeconds();
  for (auto _ : state) step();
  state.SetLabel(Msg(name, " ", kPresets[preset], " batch ", c.train.batch_size,
                     per_param ? " per-parameter step" : ""));
  state.counters["samples_per_second"] = benchmark::Counter(
      static_cast<double>(c.train.batch_size), benchmark::Counter::kIsIterationInvariantRate);
  if (trainer) {  // per-stage milliseconds per step
    const TrainStageSeconds& st = trainer->stages();
    const double n = static_cast<double>(state.iterations());
    state.counters["forward_ms"] = 1e3 * st.forward / n;
    state.counters["backward_ms"] = 1e3 * st.backward / n;
    state.counters["optimizer_ms"] = 1e3 * st.optimizer / n;
    state.counters["ema_ms"] = 1e3 * st.ema / n;
  }
}

// One chunk for a batch of `batch` episodes (the evaluation runner's batched call): frames
// resized and cropped, encoders (every flow of the window encoded: no cache), sampler.
void BM_Chunk(benchmark::State& state, const std::string& name, int preset, int batch,
              const Variant& v) {
  ScopedVariant scoped(v);
  auto c = Preset(preset, name);
  v.Apply(&c);
  auto policy = MakePolicy(c, at::kCPU);
  policy->set_normalizer(UnitNormalizer(c));
  const int n = c.obs.n_obs_steps, s = c.obs.image_size, crop = c.obs.CropSize();
  Generators gens{MakeGenerator(1)};
  ObsWindow window{at::randint(0, 256, {batch, n, 3, s, s}, gens[0], at::kByte),
                   at::rand({batch, n, c.state_dim}, gens[0]),
                   {}};
  if (c.HasTemporalStream()) {
    window.flow = at::rand({batch, c.optical_flow.steps, 2, crop, crop}, gens[0]) * 2 - 1;
  }
  policy->PredictChunk(window, gens);  // warm-up
  for (auto _ : state) benchmark::DoNotOptimize(policy->PredictChunk(window, gens));
  state.SetLabel(Msg(name, " ", kPresets[preset], " batch ", batch, VariantLabel(c)));
}

void Register() {
  const bool smoke = Smoke();
  const auto variants = SelectedVariants();
  auto ms = [](benchmark::internal::Benchmark* b) { return b->Unit(benchmark::kMillisecond); };
  // Registers `fn(state, v)` as `name` + the variant's suffix for every selected variant.
  auto each_variant = [&](const std::string& name, auto fn) {
    for (const auto& v : variants) {
      ms(benchmark::RegisterBenchmark((name + v.suffix).c_str(),
                                      [fn, v](benchmark::State& st) { fn(st, v); }));
    }
  };
  for (int p : SelectedPresets()) {
    const std::string ps = std::to_string(p);
    each_variant("BM_UnetCall/" + ps,
                 [p](benchmark::State& st, const Variant& v) { BM_UnetCall(st, p, v); });
    for (int n : {1, 2, 4, 8, 10, 16}) {
      if (smoke && n > 2) break;
      each_variant("BM_FlowEuler/" + ps + "/" + std::to_string(n),
                   [p, n](benchmark::State& st, const Variant& v) { BM_FlowEuler(st, p, n, v); });
    }
    each_variant("BM_Ddpm100/" + ps,
                 [p](benchmark::State& st, const Variant& v) { BM_Ddpm100(st, p, v); });
    each_variant("BM_Ddim10/" + ps,
                 [p](benchmark::State& st, const Variant& v) { BM_Ddim10(st, p, v); });
    for (int b : {2, 64}) {
      if (smoke && b > 2) break;
      for (int cl : {0, 1}) {
        for (int mk : {1, 0}) {
          ms(benchmark::RegisterBenchmark("BM_Encoder", BM_Encoder))->Args({p, b, cl, mk});
        }
      }
    }
    // Every registered policy and variant: a new registry entry is benchmarked without an edit.
    for (const auto& info : RegisteredPolicies()) {
      if (!info.family->trainable) continue;
      if (smoke && info.name != "dp" && info.name != "mtp" && info.name != "act") continue;
      const std::string suffix = "/" + info.name + "/" + kPresets[p];
      for (const bool per_param : {false, true}) {
        ms(benchmark::RegisterBenchmark(
            ("BM_TrainStep" + suffix + (per_param ? "/per_param" : "")).c_str(),
            [name = info.name, p, per_param](benchmark::State& st) {
              BM_TrainStep(st, name, p, per_param);
            }));
      }
      for (int b : {1, 50}) {
        if (smoke && b > 1) break;
        each_variant("BM_Chunk" + suffix + "/" + std::to_string(b),
                     [name = info.name, p, b](benchmark::State& st, const Variant& v) {
                       BM_Chunk(st, name, p, b, v);
                     });
      }
    }
    for (int cache : {1, 0}) {
      each_variant("BM_MtpChunk/" + ps + "/" + std::to_string(cache),
                   [p, cache](benchmark::State& st, const Variant& v) {
                     BM_MtpChunk(st, p, cache != 0, v);
                   });
    }
  }
}

}  // namespace
}  // namespace mtp::policy

int main(int argc, char** argv) {
  // As mtpbench does (common/machine.h); MTP_BENCH_GLIBC_HEAP=1 keeps glibc's defaults, to
  // measure what the setting buys.
  const char* glibc_heap = std::getenv("MTP_BENCH_GLIBC_HEAP");
  const bool keep_default = glibc_heap != nullptr && std::string(glibc_heap) == "1";
  const bool tuned = !keep_default && mtp::KeepLargeAllocationsInHeap();
  try {
    mtp::policy::Register();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  // Which BLAS libtorch calls (the reference BLAS is ~5x slower than OpenBLAS for the U-Net).
  benchmark::AddCustomContext("blas", mtp::LoadedBlas());
  benchmark::AddCustomContext("torch_threads", std::to_string(at::get_num_threads()));
  benchmark::AddCustomContext("heap", tuned ? "large blocks kept in the heap" : "glibc defaults");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
