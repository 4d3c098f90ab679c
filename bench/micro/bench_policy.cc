// Policy microbenchmarks (Google Benchmark; run with --benchmark_format=json):
//   BM_UnetCall/<preset>                     one U-Net forward, batch 1
//   BM_FlowEuler/<preset>/<N_step>           FP PredictChunk (encoder + N_step Euler steps), batch
//   1 BM_Ddpm100/<preset>, BM_Ddim10/<preset>  DP PredictChunk with 100 DDPM / 10 DDIM steps
//   BM_Encoder/<preset>/<batch>/<channels_last>/<mkldnn>  encoder forward + backward
//   BM_TrainStep/<policy>/<preset>           loss + backward + AdamW step; counter samples/s
//   BM_Chunk/<policy>/<preset>/<batch>       one PredictChunk of a batch of 1 or 50 episodes
//                                            (both for every registered policy and variant)
//   BM_MtpChunk/<preset>/<cache>             the closed-loop MTP step that predicts a chunk,
//                                            batch 1: one flow estimation (fast, on the frame
//                                            resized to image_size), the flow encoder (1 new
//                                            flow cached, all T uncached), spatial encoder,
//                                            TempoFormer, N_step Euler steps
// Presets: 0 quick, 1 cpu, 2 paper. MTP_BENCH_PRESETS=quick,cpu registers only the named ones
// (the paper preset alone takes ~20 min on 2 cores). MTP_BENCH_SMOKE=1 registers only the quick
// preset with tiny batches (the test suite runs each benchmark once that way).
#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <torch/optim/adamw.h>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "bench/micro/bench_common.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/machine.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "policy/registry.h"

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
      throw InputError(
          Msg("MTP_BENCH_PRESETS: unknown preset '", name, "' (known: ",
              JoinNames(std::vector<std::string>(std::begin(kPresets), std::end(kPresets))), ")"));
    selected.push_back(index);
  }
  return selected;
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

void BM_MtpChunk(benchmark::State& state) {
  auto c = Preset(state.range(0), "mtp");
  c.mtp.cache_flow_features = state.range(1) != 0;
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
  state.SetLabel(Msg(kPresets[state.range(0)], c.mtp.cache_flow_features ? " cached" : " uncached",
                     " T ", c.optical_flow.steps, " N_step ", c.flow_matching.n_steps));
}

void BM_UnetCall(benchmark::State& state) {
  const auto c = Preset(state.range(0), "dp");
  const int g = c.obs.n_obs_steps * (c.encoder.feature_dim + c.state_dim);
  ConditionalUnet1D unet(c.action_dim, g, c.unet);
  at::NoGradGuard no_grad;
  auto x = at::randn({1, c.obs.pred_horizon, c.action_dim});
  auto t = at::full({1}, 50.0f);
  auto cond = at::randn({1, g});
  unet->forward(x, t, cond);  // warm-up
  for (auto _ : state) benchmark::DoNotOptimize(unet->forward(x, t, cond));
  state.SetLabel(kPresets[state.range(0)]);
}

void RunPredict(benchmark::State& state, PolicyConfig c) {
  auto policy = MakePolicy(c, at::kCPU);
  policy->set_normalizer(UnitNormalizer(c));
  const int n = c.obs.n_obs_steps, s = c.obs.image_size;
  auto gen = MakeGenerator(1);
  auto rgb = at::randint(0, 256, {1, n, 3, s, s}, gen, at::kByte);
  auto st = at::rand({1, n, c.state_dim}, gen);
  policy->PredictChunk(rgb, st, gen);  // warm-up
  for (auto _ : state) benchmark::DoNotOptimize(policy->PredictChunk(rgb, st, gen));
}

void BM_FlowEuler(benchmark::State& state) {
  auto c = Preset(state.range(0), "fp");
  c.flow_matching.n_steps = static_cast<int>(state.range(1));
  state.SetLabel(kPresets[state.range(0)]);
  RunPredict(state, c);
}

void BM_Ddpm100(benchmark::State& state) {
  auto c = Preset(state.range(0), "dp");
  c.diffusion.sampler = "ddpm";
  state.SetLabel(kPresets[state.range(0)]);
  RunPredict(state, c);
}

void BM_Ddim10(benchmark::State& state) {
  auto c = Preset(state.range(0), "dp");
  c.diffusion.sampler = "ddim";
  c.diffusion.ddim_steps = 10;
  state.SetLabel(kPresets[state.range(0)]);
  RunPredict(state, c);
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

// Loss + backward + AdamW step of `name` on `preset`, its preset's batch size.
void BM_TrainStep(benchmark::State& state, const std::string& name, int preset) {
  auto c = Preset(preset, name);
  if (Smoke()) c.train.batch_size = 4;
  auto policy = MakePolicy(c, at::kCPU);
  policy->set_normalizer(UnitNormalizer(c));
  torch::optim::AdamW opt(policy->network().parameters(),
                          torch::optim::AdamWOptions(c.train.lr).betas({0.95, 0.999}));
  auto gen = MakeGenerator(2);
  auto batch = RandomBatch(c, c.train.batch_size, gen);
  auto step = [&] {
    auto out = policy->ComputeLoss(batch, gen);
    opt.zero_grad();
    out.loss.backward();
    opt.step();
  };
  step();  // warm-up
  for (auto _ : state) step();
  state.SetLabel(Msg(name, " ", kPresets[preset], " batch ", c.train.batch_size));
  state.counters["samples_per_second"] = benchmark::Counter(
      static_cast<double>(c.train.batch_size), benchmark::Counter::kIsIterationInvariantRate);
}

// One chunk for a batch of `batch` episodes (the evaluation runner's batched call): frames
// resized and cropped, encoders (every flow of the window encoded: no cache), sampler.
void BM_Chunk(benchmark::State& state, const std::string& name, int preset, int batch) {
  auto c = Preset(preset, name);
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
  state.SetLabel(Msg(name, " ", kPresets[preset], " batch ", batch));
}

void Register() {
  const bool smoke = Smoke();
  auto ms = [](benchmark::internal::Benchmark* b) { return b->Unit(benchmark::kMillisecond); };
  for (int p : SelectedPresets()) {
    ms(benchmark::RegisterBenchmark("BM_UnetCall", BM_UnetCall))->Args({p});
    for (int n : {1, 2, 4, 8, 10, 16}) {
      if (smoke && n > 2) break;
      ms(benchmark::RegisterBenchmark("BM_FlowEuler", BM_FlowEuler))->Args({p, n});
    }
    ms(benchmark::RegisterBenchmark("BM_Ddpm100", BM_Ddpm100))->Args({p});
    ms(benchmark::RegisterBenchmark("BM_Ddim10", BM_Ddim10))->Args({p});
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
      if (smoke && info.name != "dp" && info.name != "mtp" && info.name != "act") continue;
      const std::string suffix = "/" + info.name + "/" + kPresets[p];
      ms(benchmark::RegisterBenchmark(
          ("BM_TrainStep" + suffix).c_str(),
          [name = info.name, p](benchmark::State& st) { BM_TrainStep(st, name, p); }));
      for (int b : {1, 50}) {
        if (smoke && b > 1) break;
        ms(benchmark::RegisterBenchmark(
            ("BM_Chunk" + suffix + "/" + std::to_string(b)).c_str(),
            [name = info.name, p, b](benchmark::State& st) { BM_Chunk(st, name, p, b); }));
      }
    }
    for (int cache : {1, 0}) {
      ms(benchmark::RegisterBenchmark("BM_MtpChunk", BM_MtpChunk))->Args({p, cache});
    }
  }
}

}  // namespace
}  // namespace mtp::policy

int main(int argc, char** argv) {
  try {
    mtp::policy::Register();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  // Which BLAS libtorch calls (the reference BLAS is ~5x slower than OpenBLAS for the U-Net).
  benchmark::AddCustomContext("blas", mtp::LoadedBlas());
  benchmark::AddCustomContext("torch_threads", std::to_string(at::get_num_threads()));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
