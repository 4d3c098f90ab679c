// Flow estimators: accuracy on exact synthetic motions, fast vs the OpenCV reference, config
// handling and bad input.
#include "flow/estimator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "common/config.h"
#include "common/error.h"
#include "flow/flo_io.h"
#include "flow/synthetic.h"
#include "flow/tvl1_fast.h"

namespace mtp::flow {
namespace {

MotionSpec Translation(double dx, double dy) {
  MotionSpec m;
  m.kind = MotionSpec::Kind::kTranslation;
  m.dx = dx;
  m.dy = dy;
  m.name = "translation";
  return m;
}

// A constant sub-pixel translation is recovered within 0.1 px on interior pixels (8 px from the
// border, where the moved texture is visible in both frames).
TEST(FlowEstimatorTest, SubPixelTranslationRecoveredByTvl1AndFast) {
  const FlowPair p = MakeSyntheticPair(Translation(0.37, -0.21), 96, 7);
  for (const std::string method : {"tvl1", "fast"}) {
    auto est = MakeFlowEstimator(method);
    const cv::Mat f = est->Compute(p.prev, p.next);
    ASSERT_EQ(f.type(), CV_32FC2);
    ASSERT_EQ(f.size(), p.prev.size());
    const double epe = MeanEndPointError(f, p.truth, {}, 8);
    EXPECT_LT(epe, 0.1) << method;
    // And nearly every interior pixel individually, not just on average.
    int bad = 0, n = 0;
    for (int y = 8; y < f.rows - 8; ++y)
      for (int x = 8; x < f.cols - 8; ++x, ++n) {
        const cv::Vec2f d = f.at<cv::Vec2f>(y, x) - p.truth.at<cv::Vec2f>(y, x);
        bad += std::hypot(d[0], d[1]) > 0.1;
      }
    EXPECT_LT(bad, n / 20) << method << ": pixels off by more than 0.1 px";
  }
}

// The warping works on 8 pixels at a time up to the row's padding; sides that are not a
// multiple of 8 (here every pyramid level) and every warping (bicubic with the gradient taken
// from the warped I1 or warped itself, bilinear) must still give the exact translation away from
// the 8 px border (points pushed out of the image are masked there).
TEST(FlowEstimatorTest, FastRecoversTranslationAtSidesThatAreNotMultiplesOf8) {
  for (const int size : {77, 101}) {
    for (const int mode : {0, 1, 2}) {  // bicubic, bicubic with warped gradient, bilinear
      const bool bicubic = mode != 2;
      FastConfig c;
      c.bicubic = bicubic;
      c.warp_gradient = mode == 1;
      FastTvl1 fast(c);
      const FlowPair p = MakeSyntheticPair(Translation(1.3, -0.6), size, 9);
      cv::Mat f;
      fast.Compute(p.prev, p.next, &f);
      ASSERT_EQ(f.size(), p.prev.size());
      EXPECT_LT(MeanEndPointError(f, p.truth, {}, 8), bicubic ? 0.1 : 0.15)
          << size << " px, mode " << mode;
      EXPECT_TRUE(cv::checkRange(f)) << size << " px, mode " << mode;
    }
  }
}

// Fixed pairs: the synthetic standard motions at 128 px and the rendered expert-rollout pairs
// of tests/data/flow (renderer ground truth): fast's mean EPE is at most 1.1x tvl1's.
TEST(FlowEstimatorTest, FastWithinTenPercentOfTvl1) {
  std::vector<FlowPair> pairs;
  for (const MotionSpec& m : StandardMotions()) pairs.push_back(MakeSyntheticPair(m, 128, 11));
  const std::string dir = ProjectRoot() + "/tests/data/flow/";
  for (int i = 0;; ++i) {
    const std::string stem = dir + "rollout_" + std::to_string(i);
    if (!std::ifstream(stem + "_truth.flo").good()) break;
    FlowPair p;
    p.name = stem;
    cv::cvtColor(cv::imread(stem + "_a.png"), p.prev, cv::COLOR_BGR2RGB);
    cv::cvtColor(cv::imread(stem + "_b.png"), p.next, cv::COLOR_BGR2RGB);
    p.truth = ReadFlo(stem + "_truth.flo");
    p.valid = cv::imread(stem + "_valid.png", cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(p.prev.empty() || p.next.empty() || p.valid.empty()) << stem;
    pairs.push_back(p);
  }
  // The committed rendered pairs (one per task, made by `mtpbench flow-accuracy
  // --write-test-data`) must be there: they are the case the bound is about.
  ASSERT_GE(pairs.size(), StandardMotions().size() + 5) << "no rollout pairs in " << dir;
  auto tvl1 = MakeFlowEstimator("tvl1");
  auto fast = MakeFlowEstimator("fast");
  double sum_ref = 0, sum_fast = 0;
  for (const FlowPair& p : pairs) {
    const double ref = MeanEndPointError(tvl1->Compute(p.prev, p.next), p.truth, p.valid);
    const double our = MeanEndPointError(fast->Compute(p.prev, p.next), p.truth, p.valid);
    sum_ref += ref;
    sum_fast += our;
    // No single pair may be badly off either.
    EXPECT_LT(our, 1.5 * ref + 0.02) << p.name;
  }
  EXPECT_LE(sum_fast, 1.1 * sum_ref)
      << "fast mean EPE " << sum_fast / pairs.size() << ", tvl1 " << sum_ref / pairs.size();
}

TEST(FlowEstimatorTest, EveryMethodRunsAndReturnsFlowOfInputSize) {
  const FlowPair p = MakeSyntheticPair(Translation(1.5, 0.5), 64, 3);
  for (const std::string& method : FlowMethods()) {
    auto est = MakeFlowEstimator(method);
    EXPECT_EQ(est->name(), method);
    const cv::Mat f = est->Compute(p.prev, p.next);
    EXPECT_EQ(f.type(), CV_32FC2) << method;
    EXPECT_EQ(f.size(), p.prev.size()) << method;
    EXPECT_LT(MeanEndPointError(f, p.truth, p.valid, 6), 0.5) << method;
  }
}

TEST(FlowEstimatorTest, GreyAndRgbInputsGiveTheSameFlowForGreyImages) {
  const FlowPair p = MakeSyntheticPair(Translation(0.5, 0.5), 64, 5);
  cv::Mat g0, g1;
  cv::extractChannel(p.prev, g0, 0);
  cv::extractChannel(p.next, g1, 0);
  auto est = MakeFlowEstimator("fast");
  const cv::Mat a = est->Compute(p.prev, p.next);
  const cv::Mat b = est->Compute(g0, g1);
  EXPECT_LT(cv::norm(a, b, cv::NORM_INF), 1e-3);
}

TEST(FlowEstimatorTest, FastIsDeterministicAndReusesItsBuffersAcrossSizes) {
  auto est = MakeFlowEstimator("fast");
  const FlowPair a = MakeSyntheticPair(Translation(1, 0), 64, 1);
  const FlowPair b = MakeSyntheticPair(Translation(1, 0), 96, 1);
  const cv::Mat f1 = est->Compute(a.prev, a.next);
  const cv::Mat f2 = est->Compute(b.prev, b.next);
  const cv::Mat f3 = est->Compute(a.prev, a.next);
  EXPECT_EQ(f2.size(), b.prev.size());
  EXPECT_EQ(cv::norm(f1, f3, cv::NORM_INF), 0.0);
}

TEST(FlowEstimatorTest, IdenticalFramesGiveZeroFlow) {
  const FlowPair p = MakeSyntheticPair(Translation(0, 0), 64, 2);
  for (const std::string method : {"tvl1", "fast"}) {
    const cv::Mat f = MakeFlowEstimator(method)->Compute(p.prev, p.prev);
    EXPECT_LT(cv::norm(f, cv::NORM_INF), 1e-4) << method;
  }
}

// What the no_image condition relies on: two constant frames give zero flow for every method.
TEST(FlowEstimatorTest, ConstantFramesGiveZeroFlow) {
  const cv::Mat grey(48, 48, CV_8UC3, cv::Scalar::all(128));
  for (const std::string method : {"tvl1", "fast", "dis", "farneback"}) {
    const cv::Mat f = MakeFlowEstimator(method)->Compute(grey, grey);
    EXPECT_LT(cv::norm(f, cv::NORM_INF), 1e-6) << method;
  }
}

TEST(FlowEstimatorTest, BadInputIsRejected) {
  auto est = MakeFlowEstimator("fast");
  const cv::Mat a(64, 64, CV_8UC3, cv::Scalar::all(100));
  const cv::Mat b(64, 48, CV_8UC3, cv::Scalar::all(100));
  const cv::Mat grey(64, 64, CV_8UC1, cv::Scalar::all(100));
  const cv::Mat wrong(64, 64, CV_16UC1, cv::Scalar::all(100));
  for (const std::string& method : FlowMethods()) {
    auto e = MakeFlowEstimator(method);
    EXPECT_THROW(e->Compute(a, b), InputError) << method;
    EXPECT_THROW(e->Compute(a, grey), InputError) << method;
    EXPECT_THROW(e->Compute(a, cv::Mat()), InputError) << method;
    EXPECT_THROW(e->Compute(cv::Mat(), a), InputError) << method;
    EXPECT_THROW(e->Compute(wrong, wrong), InputError) << method;
  }
  try {
    est->Compute(a, b);
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("differ in size"), std::string::npos) << e.what();
  }
}

TEST(FlowConfigTest, ReadsYamlAndRejectsUnknownKeysAndBadValues) {
  const FlowConfig c =
      ReadFlowConfig(YAML::Load("{method: fast, fast: {warps: 4, epsilon: 0.02}}"));
  EXPECT_EQ(c.method, "fast");
  EXPECT_EQ(c.fast.warps, 4);
  EXPECT_DOUBLE_EQ(c.fast.epsilon, 0.02);
  EXPECT_THROW(ReadFlowConfig(YAML::Load("{method: fast, fast: {warp: 4}}")), InputError);
  EXPECT_THROW(ReadFlowConfig(YAML::Load("{method: fast, speed: 4}")), InputError);
  EXPECT_THROW(ReadFlowConfig(YAML::Load("{method: raft}")), InputError);
  EXPECT_THROW(ReadFlowConfig(YAML::Load("{method: tvl1, tvl1: {scale_step: 1.5}}")), InputError);
  EXPECT_THROW(ReadFlowConfig(YAML::Load("{method: fast, fast: {median_filtering: 4}}")),
               InputError);
  EXPECT_THROW(ReadFlowConfig(YAML::Load("{method: fast, fast: {warps: many}}")), InputError);
  EXPECT_THROW(MakeFlowEstimator("nope"), InputError);
}

// The cache key of the defaults is pinned: a change here orphans every flow cache on disk.
TEST(FlowConfigTest, CanonicalTextAndHashOfTheDefaultsArePinned) {
  FlowConfig c;
  c.method = "fast";
  EXPECT_EQ(CanonicalFlowParams(c),
            "fast:tau=0.25;lambda=0.14999999999999999;theta=0.29999999999999999;scales=5;"
            "scale_step=0.75;min_size=32;warps=3;iterations=30;epsilon=0.0094999999999999998;"
            "check_every=5;median_filtering=1;bicubic=1;warp_gradient=0;upsample_dual=1;");
  EXPECT_EQ(FlowParamsHash(c), 0x71820b41c9ab0b62ull);
  // The field table round-trips every block (YAML text -> the same canonical text).
  FlowConfig d =
      ReadFlowConfig(YAML::Load("{method: tvl1, tvl1: {warps: 3}, dis: {patch_size: 8}}"));
  EXPECT_EQ(d.tvl1.warps, 3);
  EXPECT_EQ(d.dis.patch_size, 8);
  d.tvl1.warps = 5;
  d.method = "fast";
  EXPECT_EQ(CanonicalFlowParams(d), CanonicalFlowParams(c));
}

TEST(FlowConfigTest, ParamsHashChangesWithMethodAndParameters) {
  FlowConfig a;
  a.method = "fast";
  FlowConfig b = a;
  EXPECT_EQ(FlowParamsHash(a), FlowParamsHash(b));
  b.fast.iterations += 1;
  EXPECT_NE(FlowParamsHash(a), FlowParamsHash(b));
  FlowConfig c = a;
  c.method = "tvl1";
  EXPECT_NE(FlowParamsHash(a), FlowParamsHash(c));
  // Parameters of methods not chosen do not change the key.
  FlowConfig d = a;
  d.tvl1.warps = 1;
  EXPECT_EQ(FlowParamsHash(a), FlowParamsHash(d));
  FlowConfig e = a;
  e.fast.lambda = 0.15000001;
  EXPECT_NE(FlowParamsHash(a), FlowParamsHash(e));
  FlowConfig g = a;
  g.fast.warp_gradient = !g.fast.warp_gradient;
  EXPECT_NE(FlowParamsHash(a), FlowParamsHash(g));
}

// The compile-time sorting-network median equals the exact median (std::nth_element) with
// replicated borders.
TEST(FastTvl1Test, MedianFilterIsTheExactMedian) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-5, 5);
  cv::Mat src(23, 37, CV_32FC1);
  for (int y = 0; y < src.rows; ++y)
    for (int x = 0; x < src.cols; ++x) src.at<float>(y, x) = u(rng);
  for (int k : {3, 5}) {
    cv::Mat dst;
    FastTvl1::MedianFilter(src, k, &dst);
    for (int y = 0; y < src.rows; ++y)
      for (int x = 0; x < src.cols; ++x) {
        std::vector<float> win;
        for (int j = -k / 2; j <= k / 2; ++j)
          for (int i = -k / 2; i <= k / 2; ++i)
            win.push_back(src.at<float>(std::clamp(y + j, 0, src.rows - 1),
                                        std::clamp(x + i, 0, src.cols - 1)));
        std::nth_element(win.begin(), win.begin() + win.size() / 2, win.end());
        ASSERT_EQ(dst.at<float>(y, x), win[win.size() / 2]) << k << " at " << x << "," << y;
      }
  }
}

TEST(FlowMetricsTest, EndPointErrorHonoursMaskAndBorder) {
  cv::Mat a(10, 10, CV_32FC2, cv::Scalar(0, 0)), b(10, 10, CV_32FC2, cv::Scalar(3, 4));
  EXPECT_DOUBLE_EQ(MeanEndPointError(a, b), 5.0);
  cv::Mat valid(10, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_TRUE(std::isnan(MeanEndPointError(a, b, valid)));
  b.at<cv::Vec2f>(0, 0) = {0, 0};
  EXPECT_DOUBLE_EQ(MeanEndPointError(a, b, {}, 1), 5.0);
}

// Each pixel's error goes to the band of its true speed (a speed on an edge to the band above),
// masked pixels to none, and sums pool over calls.
TEST(FlowMetricsTest, EndPointErrorBySpeedBandsPixelsByTheirTrueSpeed) {
  // Columns of true speed 0, 0.3, 0.5 (exactly on an edge), 2 and 10 px along x; the estimate
  // is 0 everywhere but in the last column, where it is exact.
  const std::vector<float> speed = {0.f, 0.3f, 0.5f, 2.f, 10.f};
  cv::Mat truth(4, 5, CV_32FC2), est(4, 5, CV_32FC2, cv::Scalar(0, 0));
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) truth.at<cv::Vec2f>(y, x) = {speed[x], 0.f};
  est.col(4) = cv::Scalar(10, 0);
  cv::Mat valid(4, 5, CV_8UC1, cv::Scalar(255));
  valid.at<std::uint8_t>(0, 3) = 0;
  const std::vector<double> edges = {0.1, 0.5, 5.0};
  SpeedBandError bands;
  AccumulateEndPointErrorBySpeed(est, truth, valid, edges, &bands);
  EXPECT_EQ(bands.pixels, (std::vector<long>{4, 4, 7, 4}));
  EXPECT_NEAR(bands.Mean(0), 0.0, 1e-9);
  EXPECT_NEAR(bands.Mean(1), 0.3, 1e-6);
  EXPECT_NEAR(bands.Mean(2), (4 * 0.5 + 3 * 2.0) / 7, 1e-6);
  EXPECT_NEAR(bands.Mean(3), 0.0, 1e-6);
  AccumulateEndPointErrorBySpeed(est, truth, {}, edges, &bands);
  EXPECT_EQ(bands.pixels, (std::vector<long>{8, 8, 15, 8}));
  EXPECT_TRUE(std::isnan(SpeedBandError{}.Mean(0)));
  EXPECT_THROW(AccumulateEndPointErrorBySpeed(est, truth, {}, {0.5, 0.1}, &bands), InputError);
  EXPECT_THROW(AccumulateEndPointErrorBySpeed(est, truth, {}, {0.1, 0.5}, &bands), InputError);
  EXPECT_THROW(AccumulateEndPointErrorBySpeed(est, truth.colRange(0, 4), {}, edges, &bands),
               InputError);
}

}  // namespace
}  // namespace mtp::flow
