// Task microbenchmarks (Google Benchmark; run with --benchmark_format=json):
//   BM_TaskReset/<task>          Env::Reset of one seeded episode (task index into TaskNames()),
//                                no rendering: the per-episode cost the runner pays.
//   BM_ExpertEpisode/<task>      one scripted-expert episode to success, no rendering.
//   BM_DemoEpisode/<task>        one recorded expert episode with 128 x 128 rendering (what
//                                `mtpbench demos` does per kept episode): episodes_per_minute.
// Warm-up (world building, EGL context, scene upload) is outside the timed loop. With
// MTP_BENCH_SMOKE=1 only PushCube is registered. BM_DemoEpisode is skipped (SkipWithError)
// when no EGL device exists.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>

#include "bench/micro/bench_common.h"
#include "common/error.h"
#include "sim/render/renderer.h"
#include "tasks/demos.h"
#include "tasks/env.h"
#include "tasks/registry.h"

namespace mtp::tasks {
namespace {

using bench::Smoke;

std::string TaskAt(const benchmark::State& state) { return TaskNames()[state.range(0)]; }

void BM_TaskReset(benchmark::State& state) {
  EnvConfig cfg;
  cfg.task = TaskAt(state);
  Env env(cfg);
  std::uint64_t seed = 0;
  env.Reset(seed++);
  for (auto _ : state) benchmark::DoNotOptimize(env.Reset(seed++));
  state.SetLabel(cfg.task);
}

void BM_ExpertEpisode(benchmark::State& state) {
  EnvConfig cfg;
  cfg.task = TaskAt(state);
  Env env(cfg);
  std::uint64_t seed = 0;
  long steps = 0;
  for (auto _ : state) steps += RunExpertEpisode(env, seed++, 0).steps;
  state.counters["steps_per_episode"] =
      benchmark::Counter(static_cast<double>(steps) / state.iterations());
  state.counters["episodes_per_minute"] =
      benchmark::Counter(60.0 * state.iterations(), benchmark::Counter::kIsRate);
  state.SetLabel(cfg.task);
}

void BM_DemoEpisode(benchmark::State& state) {
  std::unique_ptr<sim::Renderer> renderer;
  try {
    renderer = sim::Renderer::Create();
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  EnvConfig cfg;
  cfg.task = TaskAt(state);
  Env env(cfg, renderer.get());
  EpisodeRecord record;
  RunExpertEpisode(env, 0, 2, &record);  // warm-up: shader compilation, first uploads
  std::uint64_t seed = 1;
  for (auto _ : state) {
    RunExpertEpisode(env, seed++, 2, &record);
    benchmark::DoNotOptimize(record.rgb.data());
  }
  state.counters["episodes_per_minute"] =
      benchmark::Counter(60.0 * state.iterations(), benchmark::Counter::kIsRate);
  state.SetLabel(cfg.task + " " + renderer->device_description());
}

void Register() {
  const int n = Smoke() ? 1 : static_cast<int>(TaskNames().size());
  auto* reset = benchmark::RegisterBenchmark("BM_TaskReset", BM_TaskReset);
  auto* expert = benchmark::RegisterBenchmark("BM_ExpertEpisode", BM_ExpertEpisode);
  auto* demo = benchmark::RegisterBenchmark("BM_DemoEpisode", BM_DemoEpisode);
  for (int i = 0; i < n; ++i) {
    reset->Arg(i);
    expert->Arg(i);
    demo->Arg(i);
  }
  expert->UseRealTime();
  demo->UseRealTime();
  reset->Unit(benchmark::kMicrosecond);
  expert->Unit(benchmark::kMillisecond);
  demo->Unit(benchmark::kMillisecond);
  if (Smoke()) demo->Iterations(1);
}

}  // namespace
}  // namespace mtp::tasks

int main(int argc, char** argv) {
  mtp::tasks::Register();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
