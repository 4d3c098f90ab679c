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

// The Env's keep-out points: the task objects and the robot base.
std::vector<Eigen::Vector3d> KeepOutWithBase() {
  std::vector<Eigen::Vector3d> k = KeepOut();
  k.push_back(Eigen::Vector3d(-0.615, 0, 0));
  return k;
}

RenderOutput RenderScene(const ExampleScene& ex, const VisualPerturbation& p) {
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

RenderOutput RenderWith(const VisualPerturbation& p) {
  return RenderScene(MakeExampleScene(kCube, kGoal), p);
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
  const auto clean = MakePerturbation("clean", 0, 1, ex.scene, ex.poses, KeepOut(), Camera{});
  const auto red = MakePerturbation("red_light", 0, 1, ex.scene, ex.poses, KeepOut(), Camera{});
  const auto green = MakePerturbation("green_light", 3, 1, ex.scene, ex.poses, KeepOut(), Camera{});
  const auto blue = MakePerturbation("blue_light", 3, 1, ex.scene, ex.poses, KeepOut(), Camera{});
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
  EXPECT_DOUBLE_EQ(
      MakePerturbation("saturation_jitter", 13, 0, ex.scene, ex.poses, {}, Camera{}).saturation,
      0.95);
}

TEST(Perturbation, SaturationOneIsIdentityAndPointEightDesaturates) {
  const RenderOutput c = RenderWith(MakePerturbation("clean", 0, 0, {}, {}, {}, Camera{}));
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
  // The robot at rest is in the scene, as the Env passes it: distractors must not hide behind it.
  const ExampleScene ex = MakeExampleScene(kCube, kGoal, /*with_robot=*/true);
  const RenderOutput clean =
      RenderScene(ex, MakePerturbation("clean", 0, 0, ex.scene, ex.poses, {}, Camera{}));
  const int cube_px = cv::countNonZero(clean.segmentation == 4);
  ASSERT_GT(cube_px, 0);
  const double image_px = static_cast<double>(clean.segmentation.total());
  const PerturbationConfig cfg;
  std::set<ShapeType> kinds;
  for (uint64_t seed = 0; seed < 12; ++seed) {
    const auto p = MakePerturbation("static_distractors", 0, seed, ex.scene, ex.poses,
                                    KeepOutWithBase(), Camera{});
    ASSERT_EQ(p.extra_bodies.size(), 3u);
    ASSERT_EQ(p.extra_poses.size(), 3u);
    std::set<int> ids;
    for (size_t i = 0; i < p.extra_bodies.size(); ++i) {
      const SceneBody& b = p.extra_bodies[i];
      for (const SceneBody& s : ex.scene.bodies) EXPECT_GT(b.segmentation_id, s.segmentation_id);
      ids.insert(b.segmentation_id);
      kinds.insert(b.geoms[0].shape.type);
      const Eigen::Vector3d& pos = p.extra_poses[i].p;
      for (const Eigen::Vector3d& k : KeepOutWithBase())
        EXPECT_GE((pos.head<2>() - k.head<2>()).norm(), 0.12) << "seed " << seed;
      EXPECT_GT(pos.z(), 0.0);
      EXPECT_LE(pos.z(), 0.5 * cfg.max_size + 1e-9);  // resting on the table
    }
    EXPECT_EQ(ids.size(), 3u);
    const RenderOutput out = RenderScene(ex, p);
    // Plainly visible: each shows at least 0.3% of the image (not a speck, not behind the arm).
    for (int id : ids)
      EXPECT_GE(cv::countNonZero(out.segmentation == id), 0.003 * image_px)
          << "seed " << seed << " id " << id;
    // Hiding no task object: the cube shows as many pixels as in the clean frame.
    EXPECT_EQ(cv::countNonZero(out.segmentation == 4), cube_px) << "seed " << seed;
    // Distractors only add: every pixel not showing a distractor shows what the clean scene did.
    cv::Mat is_distractor = cv::Mat::zeros(out.segmentation.size(), CV_8U);
    for (int id : ids) is_distractor |= out.segmentation == id;
    cv::Mat changed = (out.segmentation != clean.segmentation) & ~is_distractor;
    EXPECT_EQ(cv::countNonZero(changed), 0) << "seed " << seed;
    // The same seed gives the same distractors, whatever the episode index.
    const auto again = MakePerturbation("static_distractors", 5, seed, ex.scene, ex.poses,
                                        KeepOutWithBase(), Camera{});
    for (size_t i = 0; i < p.extra_poses.size(); ++i) {
      EXPECT_EQ(again.extra_poses[i].p, p.extra_poses[i].p);
      EXPECT_EQ(again.extra_bodies[i].geoms[0].shape.size, p.extra_bodies[i].geoms[0].shape.size);
    }
  }
  EXPECT_GE(kinds.size(), 3u);  // boxes, cylinders, spheres and meshes all occur
}

TEST(Perturbation, DistractorsAreNeverPlacedBehindAnOccluder) {
  // A wall standing on the table hides the left part of the image: a distractor there would
  // be invisible, so none may be placed where the wall blocks its line of sight.
  ExampleScene ex = MakeExampleScene(kCube, kGoal);
  Pose at;
  at.p = Eigen::Vector3d(0.05, 0.5, 0.2);
  AddBox(&ex, "wall", 20, Eigen::Vector3d(0.01, 0.38, 0.2), at, Color{0.2f, 0.2f, 0.8f, 1.f});
  const double image_px = 128.0 * 128.0;
  int wall_px = 0;
  for (uint64_t seed = 0; seed < 12; ++seed) {
    const auto p =
        MakePerturbation("static_distractors", 0, seed, ex.scene, ex.poses, KeepOut(), Camera{});
    const RenderOutput out = RenderScene(ex, p);
    wall_px = cv::countNonZero(out.segmentation == 20);
    for (const SceneBody& b : p.extra_bodies)
      EXPECT_GE(cv::countNonZero(out.segmentation == b.segmentation_id), 0.003 * image_px)
          << "seed " << seed << " " << b.name;
  }
  EXPECT_GT(wall_px, 0.08 * image_px);  // the wall does hide a large part of the view
}

TEST(Perturbation, DistractorsLeaveTheSceneUntouched) {
  const ExampleScene ex = MakeExampleScene(kCube, kGoal);
  const SceneDescription before = ex.scene;
  const auto p =
      MakePerturbation("static_distractors", 0, 3, ex.scene, ex.poses, KeepOut(), Camera{});
  ASSERT_EQ(ex.scene.bodies.size(), before.bodies.size());
  for (size_t i = 0; i < before.bodies.size(); ++i)
    EXPECT_EQ(ex.scene.bodies[i].name, before.bodies[i].name);
  for (const SceneBody& b : p.extra_bodies) EXPECT_EQ(b.name.rfind("distractor/", 0), 0u);
}

// The vision check's control: the rendered scene is replaced by one flat grey, lights and bodies
// untouched.
TEST(Perturbation, NoImageGivesOneConstantGrey) {
  const ExampleScene ex = MakeExampleScene(kCube, kGoal);
  const auto p = MakePerturbation("no_image", 3, 1, ex.scene, ex.poses, KeepOut(), Camera{});
  EXPECT_TRUE(p.constant_image);
  EXPECT_TRUE(p.extra_bodies.empty());
  const RenderOutput clean = RenderWith(MakePerturbation("clean", 0, 0, {}, {}, {}, Camera{}));
  const RenderOutput out = RenderWith(p);
  ASSERT_EQ(out.rgb.size(), clean.rgb.size());
  cv::Mat diff;
  cv::absdiff(out.rgb, cv::Scalar::all(kConstantGrey), diff);
  EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0);
  // Depth and segmentation are the scene's: only the policy's image is replaced.
  EXPECT_EQ(cv::norm(out.depth, clean.depth, cv::NORM_INF), 0.0);
}

TEST(Perturbation, UnknownConditionListsTheKnownOnes) {
  try {
    MakePerturbation("fog", 0, 0, {}, {}, {}, Camera{});
    FAIL();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("'fog'"), std::string::npos);
    for (const auto& c : KnownConditions()) EXPECT_NE(msg.find(c), std::string::npos) << msg;
  }
  PerturbationConfig cfg;
  cfg.keep_out = 5.0;  // nowhere left on the table
  EXPECT_THROW(MakePerturbation("static_distractors", 0, 0, {}, {}, KeepOut(), Camera{}, {}, cfg),
               InputError);
}

}  // namespace
}  // namespace mtp::sim
