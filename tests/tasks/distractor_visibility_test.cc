// Static distractors are plainly visible on every task's policy camera: rendered at the reset of
// the evaluation env seeds, clean against static_distractors, they change at least 3% of the
// image on average and each one shows at least 0.3% of it on every seed (counted by its
// segmentation id), so none is a speck at the far edge of the table or hidden behind the robot.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "sim/render/renderer.h"
#include "tasks/env.h"
#include "tasks/registry.h"
#include "tests/sim/render/shared_renderer.h"

namespace mtp::tasks {
namespace {

constexpr std::uint64_t kFirstSeed = 10000;  // the evaluation's first env seed
constexpr double kMinMeanChanged = 0.03;     // of the image, mean over seeds
constexpr double kMinEachShown = 0.003;      // of the image, every distractor on every seed

struct Visibility {
  double mean_changed = 0;  // share of pixels that differ from the clean frame, mean over seeds
  double min_changed = 1;   // the smallest per-seed share
  double min_shown = 1;     // the smallest share any one distractor shows, over all seeds
  int failures = 0;         // seeds whose placement threw (rejection sampling found no spot)
  int seeds = 0;
};

// Renders `task`'s policy camera at the reset of env seeds first .. first + n - 1, clean and
// with static distractors, and measures how much of the image the distractors change.
Visibility Measure(const std::string& task, std::uint64_t first, int n) {
  EnvConfig clean_cfg, dist_cfg;
  clean_cfg.task = dist_cfg.task = task;
  dist_cfg.condition = "static_distractors";
  // Each Env uploads its own scene, so the clean and the perturbed one cannot share a renderer.
  Env clean(clean_cfg, &sim::SharedRenderer(0)), dist(dist_cfg, &sim::SharedRenderer(1));
  int scene_max_id = 0;  // distractors take the ids above the world scene's largest
  for (const sim::SceneBody& b : clean.rendered_scene().bodies)
    scene_max_id = std::max(scene_max_id, b.segmentation_id);
  Visibility v;
  sim::RenderOutput a, b;
  sim::ScenePoses poses;
  for (std::uint64_t seed = first; seed < first + n; ++seed) {
    clean.Reset(seed);
    try {
      dist.Reset(seed);
    } catch (const InputError& e) {
      ++v.failures;
      ADD_FAILURE() << task << " seed " << seed << ": " << e.what();
      continue;
    }
    clean.RenderPolicyCamera({true, false, false}, &a, &poses);
    dist.RenderPolicyCamera({true, false, true}, &b, &poses);
    cv::Mat diff;
    cv::absdiff(a.rgb, b.rgb, diff);
    cv::Mat gray;
    cv::transform(diff, gray, cv::Matx13f(1, 1, 1));
    const double pixels = static_cast<double>(a.rgb.total());
    const double changed = cv::countNonZero(gray) / pixels;
    v.mean_changed += changed;
    v.min_changed = std::min(v.min_changed, changed);
    int distractors = 0;
    for (const sim::SceneBody& body : dist.rendered_scene().bodies) {
      if (body.segmentation_id <= scene_max_id) continue;
      ++distractors;
      const double shown = cv::countNonZero(b.segmentation == body.segmentation_id) / pixels;
      v.min_shown = std::min(v.min_shown, shown);
      EXPECT_GE(shown, kMinEachShown) << task << " seed " << seed << " " << body.name;
    }
    EXPECT_EQ(distractors, sim::PerturbationConfig().num_distractors) << task << " seed " << seed;
    ++v.seeds;
  }
  if (v.seeds > 0) v.mean_changed /= v.seeds;
  return v;
}

class DistractorVisibilityTest : public ::testing::TestWithParam<std::string> {};

// Every evaluation env seed (10000-10049); the printed row is docs/render.md's table.
TEST_P(DistractorVisibilityTest, PlainlyVisibleOnThePolicyCamera) {
  const Visibility v = Measure(GetParam(), kFirstSeed, 50);
  std::printf("| %s | %.2f%% | %.2f%% | %.2f%% | %d |\n", GetParam().c_str(), 100 * v.mean_changed,
              100 * v.min_changed, 100 * v.min_shown, v.failures);
  EXPECT_EQ(v.failures, 0);
  EXPECT_EQ(v.seeds, 50);
  EXPECT_GE(v.mean_changed, kMinMeanChanged) << GetParam();
  EXPECT_GE(v.min_shown, kMinEachShown) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(AllTasks, DistractorVisibilityTest, ::testing::ValuesIn(TaskNames()));

}  // namespace
}  // namespace mtp::tasks
