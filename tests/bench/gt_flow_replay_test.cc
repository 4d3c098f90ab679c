// Ground-truth flow for training: replaying a demonstration dataset through the renderer gives
// flows that move frame t onto frame t + 1, a dataset that no longer replays is refused, and the
// training windows of a gt policy carry the flows ending at their current frame.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "bench/eval/gt_flow.h"
#include "common/error.h"
#include "policy/config.h"
#include "policy/data.h"
#include "policy/flow_input.h"
#include "sim/render/renderer.h"
#include "tasks/dataset_reader.h"
#include "tasks/demos.h"
#include "tests/temp_dir.h"

namespace mtp::eval {
namespace {
namespace fs = std::filesystem;

class GtFlowTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir("gt_flow_test");
    sim::RendererConfig rc;
    const auto renderer = sim::Renderer::Create(rc);
    tasks::DemoConfig dc;
    dc.task = "PushCube";
    dc.episodes = 2;
    dc.out_dir = tmp_->Path("demos");
    h5_ = tasks::GenerateDemos(dc, renderer.get()).h5_path;
  }
  static void TearDownTestSuite() { delete tmp_; }
  static tasks::Dataset Read() { return tasks::ReadDataset(h5_); }
  static test::TempDir* tmp_;
  static std::string h5_;
};
test::TempDir* GtFlowTest::tmp_ = nullptr;
std::string GtFlowTest::h5_;

cv::Mat Gray(const tasks::EpisodeData& ep, int t, int h, int w) {
  cv::Mat rgb(h, w, CV_8UC3, const_cast<uint8_t*>(ep.frame(t, h, w))), g, f;
  cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
  g.convertTo(f, CV_32F);
  return f;
}

TEST_F(GtFlowTest, FlowsMoveEachFrameOntoTheNext) {
  tasks::Dataset ds = Read();
  AttachGroundTruthFlow(&ds, "auto");
  const int h = ds.info.height, w = ds.info.width;
  int checked = 0;
  for (const auto& ep : ds.episodes) {
    ASSERT_EQ(ep.gt_flow.size(), static_cast<size_t>(ep.num_steps) * h * w * 2);
    for (int t = 0; t < ep.num_steps; ++t) {
      cv::Mat flow(h, w, CV_32FC2, const_cast<float*>(ep.gt_flow.data()) + t * h * w * 2);
      // Pixels that move by more than a pixel: the arm approaching, then the cube pushed.
      cv::Mat parts[2];
      cv::split(flow, parts);
      cv::Mat mag;
      cv::magnitude(parts[0], parts[1], mag);
      const cv::Mat moving = mag > 1.0;
      if (cv::countNonZero(moving) < 20) continue;
      // Backward warp: frame t+1 sampled at x + flow(x) should look like frame t at x.
      cv::Mat mx(h, w, CV_32F), my(h, w, CV_32F);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const auto& f = flow.at<cv::Vec2f>(y, x);
          mx.at<float>(y, x) = x + f[0];
          my.at<float>(y, x) = y + f[1];
        }
      const cv::Mat g0 = Gray(ep, t, h, w), g1 = Gray(ep, t + 1, h, w);
      cv::Mat warped;
      cv::remap(g1, warped, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      const double err_warped = cv::mean(cv::abs(warped - g0), moving)[0];
      const double err_still = cv::mean(cv::abs(g1 - g0), moving)[0];
      // Where the frames barely differ (the arm slowing down: < 5 grey levels) the test has
      // nothing to measure; elsewhere warping removes about half the difference (measured
      // 0.38-0.6).
      if (err_still < 5.0) continue;
      EXPECT_LT(err_warped, 0.65 * err_still) << "episode " << ep.episode_id << " flow " << t;
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);
}

TEST_F(GtFlowTest, ADatasetThatNoLongerReplaysIsRefused) {
  tasks::Dataset ds = Read();
  ds.episodes[1].actions[0] += 0.5f;  // the stored frames no longer follow from the actions
  try {
    AttachGroundTruthFlow(&ds, "auto");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(h5_), std::string::npos) << msg;
    EXPECT_NE(msg.find("episode 1"), std::string::npos) << msg;
    EXPECT_NE(msg.find("does not replay"), std::string::npos) << msg;
  }
}

TEST_F(GtFlowTest, TrainingWindowsCarryTheFlowsEndingAtTheirFrame) {
  policy::ConfigLayers layers;
  layers.policy = "mtp_gt";
  layers.preset = "quick";
  layers.task = "PushCube";
  policy::PolicyConfig c = policy::BuildConfig(layers);
  tasks::Dataset ds = Read();
  policy::ResolveDims(ds, &c);
  // Without the replay the dataset has no ground-truth flow: one error naming it.
  try {
    policy::TrainingData data(ds, c);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("replay the dataset first"), std::string::npos)
        << e.what();
  }
  AttachGroundTruthFlow(&ds, "auto");
  const policy::TrainingData data(ds, c);
  const int t = 10, steps = c.optical_flow.steps, size = c.obs.image_size;
  const int crop = c.obs.CropSize(), off = (size - crop) / 2;
  const policy::Batch b = data.CentreBatch({t});  // episode 0, current step t
  ASSERT_EQ(b.flow.sizes(), at::IntArrayRef({1, steps, 2, crop, crop}));
  const int h = ds.info.height, w = ds.info.width;
  const float clip = static_cast<float>(c.optical_flow.clip_px);
  for (int k = 0; k < steps; ++k) {
    const int j = t - steps + k;  // flow j: frame j -> j + 1
    const at::Tensor got = b.flow[0][k];
    if (j < 0) {
      EXPECT_EQ(got.abs().max().item<float>(), 0.0f) << k;
      continue;
    }
    const auto full = at::from_blob(
        const_cast<float*>(ds.episodes[0].gt_flow.data()) + static_cast<size_t>(j) * h * w * 2,
        {h, w, 2}, at::kFloat);
    const cv::Mat small = policy::ResizeGroundTruthFlow(full, size);
    double max_err = 0.0;
    for (int y = 0; y < crop; ++y)
      for (int x = 0; x < crop; ++x) {
        const auto& f = small.at<cv::Vec2f>(off + y, off + x);
        for (int ch = 0; ch < 2; ++ch) {
          const float want = std::clamp(f[ch], -clip, clip) / clip;
          max_err = std::max(max_err, std::abs(got[ch][y][x].item<double>() - want));
        }
      }
    EXPECT_LT(max_err, 1e-6) << "window slot " << k;
  }
  EXPECT_GT(b.flow.abs().max().item<float>(), 0.0f);
}

}  // namespace
}  // namespace mtp::eval
