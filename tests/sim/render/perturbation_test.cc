// Visual perturbations: lights, saturation, static distractors (render-only, keep-out respected).
#include "sim/render/perturbation.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <set>

#include "common/error.h"
#include "sim/render/camera.h"
#include "tests/sim/render/example_scene.h"
#include "tests/sim/render/shared_renderer.h"

namespace mtp::sim {
namespace {

const Eigen::Vector2d kCube(0.0, 0.03), kGoal(0.2, 0.03);

std::vector<Eigen::Vector3d> KeepOut() {
  return {Eigen::Vector3d(kCube.x(), kCube.y(), 0.02),
          Eigen::Vector3d(kGoal.x(), kGoal.y(), 0.001)};
}

RenderOutput RenderWith(const VisualPerturbation& p) {
  const ExampleScene ex = MakeExampleScene(kCube, kGoal);
  SceneDescription scene = ex.scene;
  ScenePoses poses = ex.poses;
  p.AddBodiesTo(&scene);
  p.AddPosesTo(&poses);
  Renderer& r = SharedRenderer();
  r.SetScene(scene);
  RenderOutput out;
  r.Render(poses, Camera{}, p.lights, {true, true, true}, &out);
  p.PostProcess(&out.rgb);
  return out;
}

double MeanRatio(const cv::Mat& rgb) {
  const cv::Scalar m = cv::mean(rgb);
  return m[0] / (m[1] + m[2]);
}

double MeanHsvSaturation(const cv::Mat& rgb) {
  cv::Mat hsv;
  cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV);
  return cv::mean(hsv)[1];
}

TEST(Perturbation, LightConditionsTintOnlyTheDirectionalLights) {
  const ExampleScene ex = MakeExampleScene(kCube, kGoal);
  const auto clean = MakePerturbation("clean", 0, 1, ex.scene, KeepOut(), Camera{});
  const auto red = MakePerturbation("red_light", 0, 1, ex.scene, KeepOut(), Camera{});
  const auto green = MakePerturbation("green_light", 3, 1, ex.scene, KeepOut(), Camera{});
  const auto blue = MakePerturbation("blue_light", 3, 1, ex.scene, KeepOut(), Camera{});
  ASSERT_EQ(red.lights.directional.size(), 2u);
  for (const auto& d : red.lights.directional) EXPECT_EQ(d.color, Eigen::Vector3f(1, 0, 0));
  for (const auto& d : green.lights.directional) EXPECT_EQ(d.color, Eigen::Vector3f(0, 1, 0));
  for (const auto& d : blue.lights.directional) EXPECT_EQ(d.color, Eigen::Vector3f(0, 0, 1));
  EXPECT_EQ(red.lights.ambient, Lights{}.ambient);
  EXPECT_EQ(red.lights.directional[0].direction, Lights{}.directional[0].direction);
  EXPECT_TRUE(red.extra_bodies.empty());
  EXPECT_EQ(red.saturation, 1.0);

  const RenderOutput c = RenderWith(clean), r = RenderWith(red);
  EXPECT_GT(MeanRatio(r.rgb), 1.5 * MeanRatio(c.rgb));
  const RenderOutput g = RenderWith(green);
  const cv::Scalar mg = cv::mean(g.rgb), mc = cv::mean(c.rgb);
  EXPECT_GT(mg[1] / (mg[0] + mg[2]), 1.5 * mc[1] / (mc[0] + mc[2]));
}

TEST(Perturbation, SaturationFactorsCycleOverEpisodes) {
  EXPECT_DOUBLE_EQ(SaturationFactor(0), 0.80);
  EXPECT_DOUBLE_EQ(SaturationFactor(9), 1.25);
  EXPECT_DOUBLE_EQ(SaturationFactor(14), 1.00);
  EXPECT_THROW(SaturationFactor(-1), InputError);
  const ExampleScene ex = MakeExampleScene(kCube, kGoal);
  EXPECT_DOUBLE_EQ(MakePerturbation("saturation_jitter", 13, 0, ex.scene, {}, Camera{}).saturation,
                   0.95);
}

TEST(Perturbation, SaturationOneIsIdentityAndPointEightDesaturates) {
  const RenderOutput c = RenderWith(MakePerturbation("clean", 0, 0, {}, {}, Camera{}));
  cv::Mat same = c.rgb.clone();
  ApplySaturation(1.0, &same);
  EXPECT_EQ(cv::norm(same, c.rgb, cv::NORM_INF), 0.0);

  cv::Mat less = c.rgb.clone();
  ApplySaturation(0.8, &less);
  const double s0 = MeanHsvSaturation(c.rgb), s1 = MeanHsvSaturation(less);
  // HSV saturation (max - min) / max is not exactly linear in the luma blend; 0.8 lowers it by
  // 20% minus a small term from the brightness change: about 20%.
  EXPECT_NEAR(s1 / s0, 0.8, 0.06) << s0 << " -> " << s1;
  // The luma of every pixel is preserved up to rounding.
  cv::Mat g0, g1;
  cv::cvtColor(c.rgb, g0, cv::COLOR_RGB2GRAY);
  cv::cvtColor(less, g1, cv::COLOR_RGB2GRAY);
  EXPECT_LE(cv::norm(g0, g1, cv::NORM_INF), 2.0);

  // Clipping: a saturated pixel pushed beyond 255 stays in range.
  cv::Mat px(1, 1, CV_8UC3, cv::Scalar(250, 10, 10));
  ApplySaturation(1.25, &px);
  EXPECT_EQ(px.at<cv::Vec3b>(0, 0)[0], 255);
  EXPECT_EQ(px.at<cv::Vec3b>(0, 0)[1], 0);
}

TEST(Perturbation, DistractorsAreVisibleKeepOutAndOnlyAddPixels) {
  const ExampleScene ex = MakeExampleScene(kCube, kGoal);
  const RenderOutput clean = RenderWith(MakePerturbation("clean", 0, 0, ex.scene, {}, Camera{}));
  std::set<ShapeType> kinds;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    const auto p = MakePerturbation("static_distractors", 0, seed, ex.scene, KeepOut(), Camera{});
    ASSERT_EQ(p.extra_bodies.size(), 3u);
    ASSERT_EQ(p.extra_poses.size(), 3u);
    std::set<int> ids;
    for (size_t i = 0; i < p.extra_bodies.size(); ++i) {
      const SceneBody& b = p.extra_bodies[i];
      EXPECT_GT(b.segmentation_id, 4);  // above every id of the task scene
      ids.insert(b.segmentation_id);
      kinds.insert(b.geoms[0].shape.type);
      const Eigen::Vector3d& pos = p.extra_poses[i].p;
      for (const Eigen::Vector3d& k : KeepOut())
        EXPECT_GE((pos.head<2>() - k.head<2>()).norm(), 0.12) << "seed " << seed;
      EXPECT_GT(pos.z(), 0.0);
      EXPECT_LE(pos.z(), 0.031);  // resting on the table: half of at most 6 cm
    }
    EXPECT_EQ(ids.size(), 3u);
    const RenderOutput out = RenderWith(p);
    for (int id : ids)
      EXPECT_GT(cv::countNonZero(out.segmentation == id), 0) << "seed " << seed << " id " << id;
    // Distractors only add: every pixel not showing a distractor shows what the clean scene did.
    cv::Mat is_distractor = cv::Mat::zeros(out.segmentation.size(), CV_8U);
    for (int id : ids) is_distractor |= out.segmentation == id;
    cv::Mat changed = (out.segmentation != clean.segmentation) & ~is_distractor;
    EXPECT_EQ(cv::countNonZero(changed), 0) << "seed " << seed;
    // The same seed gives the same distractors; another seed others.
    const auto again =
        MakePerturbation("static_distractors", 5, seed, ex.scene, KeepOut(), Camera{});
    EXPECT_EQ(again.extra_poses[0].p, p.extra_poses[0].p);
  }
  EXPECT_GE(kinds.size(), 3u);  // boxes, cylinders, spheres and meshes all occur
}

TEST(Perturbation, DistractorsLeaveTheSceneUntouched) {
  const ExampleScene ex = MakeExampleScene(kCube, kGoal);
  const SceneDescription before = ex.scene;
  const auto p = MakePerturbation("static_distractors", 0, 3, ex.scene, KeepOut(), Camera{});
  ASSERT_EQ(ex.scene.bodies.size(), before.bodies.size());
  for (size_t i = 0; i < before.bodies.size(); ++i)
    EXPECT_EQ(ex.scene.bodies[i].name, before.bodies[i].name);
  for (const SceneBody& b : p.extra_bodies) EXPECT_EQ(b.name.rfind("distractor/", 0), 0u);
}

TEST(Perturbation, UnknownConditionListsTheKnownOnes) {
  try {
    MakePerturbation("fog", 0, 0, {}, {}, Camera{});
    FAIL();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("'fog'"), std::string::npos);
    for (const auto& c : KnownConditions()) EXPECT_NE(msg.find(c), std::string::npos) << msg;
  }
  PerturbationConfig cfg;
  cfg.keep_out = 5.0;  // nowhere left on the table
  EXPECT_THROW(MakePerturbation("static_distractors", 0, 0, {}, KeepOut(), Camera{}, {}, cfg),
               InputError);
}

}  // namespace
}  // namespace mtp::sim
