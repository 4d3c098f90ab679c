// Flow microbenchmarks (Google Benchmark; run with --benchmark_format=json):
//   BM_Flow/<method>/<size>        one Compute on a synthetic textured pair (method index into
//                                  FlowMethods(): 0 tvl1, 1 dis, 2 farneback, 3 fast)
//   BM_RingBufferPush/<method>     one control step of FlowRingBuffer at 128 px (method -1: a
//                                  zero-cost estimator, i.e. the buffer's own overhead)
//   BM_FlowCacheBuild/<threads>    dataset cache build rate: flows_per_second counter
// MTP_BENCH_SMOKE=1 registers a tiny subset (64 px, small cache) so ctest's smoke run is quick.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "bench/micro/bench_common.h"
#include "flow/cache.h"
#include "flow/estimator.h"
#include "flow/ring_buffer.h"
#include "flow/synthetic.h"

namespace mtp::flow {
namespace {

using bench::Smoke;

FlowPair BenchPair(int size) {
  MotionSpec m;
  m.kind = MotionSpec::Kind::kObject;
  m.dx = 2.5;
  m.dy = -1.5;
  return MakeSyntheticPair(m, size, 42);
}

void BM_Flow(benchmark::State& state) {
  const std::string method = FlowMethods()[state.range(0)];
  const int size = static_cast<int>(state.range(1));
  const FlowPair p = BenchPair(size);
  auto est = MakeFlowEstimator(method);
  est->Compute(p.prev, p.next);  // warm-up (buffers, thread pool)
  for (auto _ : state) benchmark::DoNotOptimize(est->Compute(p.prev, p.next).data);
  state.SetLabel(method + " " + std::to_string(size) + "px");
  state.counters["pairs_per_second"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

class ZeroEstimator : public FlowEstimator {
 public:
  cv::Mat Compute(const cv::Mat& prev, const cv::Mat& next) override {
    CheckFlowInputs(prev, next);
    return cv::Mat(prev.size(), CV_32FC2, cv::Scalar::all(0));
  }
  std::string name() const override { return "zero"; }
};

void BM_RingBufferPush(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const int size = Smoke() ? 64 : 128;
  std::unique_ptr<FlowEstimator> est;
  if (m < 0) {
    est = std::make_unique<ZeroEstimator>();
  } else {
    est = MakeFlowEstimator(FlowMethods()[m]);
  }
  const FlowPair p = BenchPair(size);
  FlowRingBuffer rb(std::move(est), 8);
  rb.Reset(p.prev);
  bool odd = false;
  for (auto _ : state) {
    rb.Push(odd ? p.prev : p.next);
    odd = !odd;
  }
  state.SetLabel((m < 0 ? std::string("zero-cost estimator") : FlowMethods()[m]) + ", T = 8, " +
                 std::to_string(size) + "px");
}

void BM_FlowCacheBuild(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const int size = Smoke() ? 32 : 128;
  const int episodes = Smoke() ? 2 : 8;
  const int frames = Smoke() ? 2 : 9;
  std::vector<std::vector<std::uint8_t>> data(episodes);
  std::vector<FrameSequence> seqs;
  for (int e = 0; e < episodes; ++e) {
    for (int t = 0; t < frames; ++t) {
      MotionSpec mo;
      mo.dx = 0.7 * t;
      mo.dy = -0.3 * t;
      const FlowPair p = MakeSyntheticPair(mo, size, 7 + e);
      data[e].insert(data[e].end(), p.next.data, p.next.data + p.next.total() * 3);
    }
    seqs.push_back({data[e].data(), frames, size, size});
  }
  FlowConfig c;
  c.method = "fast";
  long flows = 0;
  for (auto _ : state) {
    const FlowCache cache = ComputeFlowCache(seqs, c, threads);
    benchmark::DoNotOptimize(cache.episodes());
    flows += static_cast<long>(episodes) * (frames - 1);
  }
  state.counters["flows_per_second"] =
      benchmark::Counter(static_cast<double>(flows), benchmark::Counter::kIsRate);
  state.SetLabel("fast, " + std::to_string(episodes) + " episodes x " + std::to_string(frames - 1) +
                 " flows, " + std::to_string(size) + "px, " + std::to_string(threads) + " threads");
}

void Register() {
  const bool smoke = Smoke();
  auto* flow = benchmark::RegisterBenchmark("BM_Flow", BM_Flow)->Unit(benchmark::kMillisecond);
  if (smoke) {
    for (int m = 0; m < static_cast<int>(FlowMethods().size()); ++m) flow->Args({m, 64});
  } else {
    flow->ArgsProduct({{0, 1, 2, 3}, {64, 128, 256}})->UseRealTime();
  }
  auto* rb = benchmark::RegisterBenchmark("BM_RingBufferPush", BM_RingBufferPush)
                 ->Unit(benchmark::kMicrosecond);
  rb->Arg(-1)->Arg(3);
  auto* cache = benchmark::RegisterBenchmark("BM_FlowCacheBuild", BM_FlowCacheBuild)
                    ->Unit(benchmark::kMillisecond)
                    ->UseRealTime();
  if (smoke) {
    cache->Arg(2);
  } else {
    cache->Arg(1)->Arg(2);
  }
}

}  // namespace
}  // namespace mtp::flow

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  mtp::flow::Register();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
