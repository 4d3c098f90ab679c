// Ground-truth flow against analytic projections (no physics).
#include "sim/render/gt_flow.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "sim/render/camera.h"
#include "tests/sim/render/example_scene.h"
#include "tests/sim/render/shared_renderer.h"

namespace mtp::sim {
namespace {

// Camera level with the cube's centre, looking along -x at its +x face (a plane at distance
// 0.23 m), 256 x 256 so the face covers some 500 pixels.
Camera FrontCamera() {
  Camera cam;
  cam.width = cam.height = 256;
  cam.eye = Eigen::Vector3d(0.25, 0, 0.02);
  cam.target = Eigen::Vector3d(0, 0, 0.02);
  return cam;
}

TEST(GtFlow, CameraFrameTranslationMatchesTheAnalyticFlow) {
  const ExampleScene ex = MakeExampleScene({0.0, 0.0}, {-0.3, 0.0});
  const Camera cam = FrontCamera();
  Renderer& r = SharedRenderer();
  r.SetScene(ex.scene);
  // Translate the cube by 5 mm along the camera's x axis (world +y here).
  const Eigen::Isometry3d c2w = WorldToCamera(cam).inverse();
  const Eigen::Vector3d delta_cam(0.005, 0, 0);
  ScenePoses p1 = ex.poses;
  p1[ex.cube_body].p += c2w.linear() * delta_cam;
  const GtFlow f = RenderGtFlow(r, ex.scene, ex.poses, p1, cam);
  ASSERT_EQ(f.flow.type(), CV_32FC2);
  ASSERT_EQ(f.valid.type(), CV_8U);

  RenderOutput out;
  r.Render(ex.poses, cam, Lights{}, {false, true, true}, &out);
  const double fx = CameraIntrinsics(cam).fx, z = 0.25 - 0.02;  // the face plane's depth
  int cube_pixels = 0, valid = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const int id = out.segmentation.at<int>(v, u);
      const cv::Vec2f d = f.flow.at<cv::Vec2f>(v, u);
      if (id != 4) {
        // Everything else is static: zero flow (valid unless uncovered by the cube's motion).
        EXPECT_EQ(d[0], 0.f);
        EXPECT_EQ(d[1], 0.f);
        continue;
      }
      ++cube_pixels;
      EXPECT_NEAR(d[0], fx * 0.005 / z, 0.05) << u << "," << v;
      EXPECT_NEAR(d[1], 0.0, 0.05) << u << "," << v;
      if (f.valid.at<uint8_t>(v, u)) ++valid;
    }
  EXPECT_GT(cube_pixels, 100);
  EXPECT_EQ(valid, cube_pixels);  // nothing occludes the moved face, nothing leaves the image
}

// Ray through a pixel centre intersected with the cube (an axis-aligned box): the analytic
// surface point, independent of the depth buffer.
bool RayBox(const Camera& cam, double u, double v, const Eigen::Vector3d& c, double h,
            Eigen::Vector3d* hit) {
  const Eigen::Vector3d dir = UnprojectFromImage(cam, u, v, 1.0) - cam.eye;
  double t0 = 0, t1 = 1e9;
  for (int a = 0; a < 3; ++a) {
    double ta = (c[a] - h - cam.eye[a]) / dir[a], tb = (c[a] + h - cam.eye[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return false;
  *hit = cam.eye + t0 * dir;
  return true;
}

TEST(GtFlow, GeneralCameraFrameTranslationMatchesAnalyticProjection) {
  const ExampleScene ex = MakeExampleScene({0.02, 0.05}, {-0.3, 0.0});
  Camera cam;  // the policy camera's view at 512 px, so the cube covers some 350 pixels
  cam.width = cam.height = 512;
  Renderer& r = SharedRenderer();
  r.SetScene(ex.scene);
  const Eigen::Isometry3d c2w = WorldToCamera(cam).inverse();
  const Eigen::Vector3d delta_world = c2w.linear() * Eigen::Vector3d(0.006, -0.004, 0.01);
  ScenePoses p1 = ex.poses;
  p1[ex.cube_body].p += delta_world;
  const GtFlow f = RenderGtFlow(r, ex.scene, ex.poses, p1, cam);
  RenderOutput out;
  r.Render(ex.poses, cam, Lights{}, {false, true, true}, &out);
  int checked = 0;
  double worst = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      if (out.segmentation.at<int>(v, u) != 4 || !f.valid.at<uint8_t>(v, u)) continue;
      Eigen::Vector3d hit;
      if (!RayBox(cam, u + 0.5, v + 0.5, ex.poses[ex.cube_body].p, 0.02, &hit)) continue;
      const Eigen::Vector3d uv1 = ProjectToImage(cam, hit + delta_world);
      const cv::Vec2f d = f.flow.at<cv::Vec2f>(v, u);
      worst = std::max(
          {worst, std::abs(d[0] - (uv1.x() - u - 0.5)), std::abs(d[1] - (uv1.y() - v - 0.5))});
      ++checked;
    }
  EXPECT_GT(checked, 100);
  EXPECT_LT(worst, 0.05) << "over " << checked << " pixels";
  std::printf("general translation: worst flow error %.4f px over %d pixels\n", worst, checked);
}

TEST(GtFlow, OccludedAndOutOfImagePointsAreInvalid) {
  ExampleScene ex = MakeExampleScene({0.0, 0.0}, {-0.3, 0.0});
  // An occluder between camera and cube, out of view at t, covering the image's left half at t+1.
  Pose away;
  away.p = Eigen::Vector3d(0.15, 2.0, 0.0);
  AddBox(&ex, "wall", 9, Eigen::Vector3d(0.005, 0.05, 0.1), away);
  const Camera cam = FrontCamera();
  Renderer& r = SharedRenderer();
  r.SetScene(ex.scene);
  ScenePoses p1 = ex.poses;
  p1.back().p = Eigen::Vector3d(0.15, -0.05, 0.0);  // covers world y < 0: image left half
  const GtFlow f = RenderGtFlow(r, ex.scene, ex.poses, p1, cam);
  RenderOutput out;
  r.Render(ex.poses, cam, Lights{}, {false, true, true}, &out);
  const double cx = CameraIntrinsics(cam).cx;
  int left = 0, right = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      if (out.segmentation.at<int>(v, u) != 4) continue;
      const bool valid = f.valid.at<uint8_t>(v, u) != 0;
      if (u + 2 < cx) {
        EXPECT_FALSE(valid) << u << "," << v;
        ++left;
      } else if (u > cx + 2) {
        EXPECT_TRUE(valid) << u << "," << v;
        ++right;
      }
    }
  EXPECT_GT(left, 20);
  EXPECT_GT(right, 20);

  // A cube moved far to the side leaves the image: invalid, with the flow still given.
  ScenePoses far = ex.poses;
  far[ex.cube_body].p.y() += 1.0;
  const GtFlow g2 = RenderGtFlow(r, ex.scene, ex.poses, far, cam);
  const cv::Mat cube = out.segmentation == 4;
  EXPECT_EQ(cv::countNonZero(g2.valid & cube), 0);
  EXPECT_GT(g2.flow.at<cv::Vec2f>(128, 128)[0], 128.f);
}

TEST(GtFlow, RejectsMismatchedInput) {
  const ExampleScene ex = MakeExampleScene({0.0, 0.0}, {-0.3, 0.0});
  const Camera cam;
  cv::Mat d = cv::Mat::zeros(10, 10, CV_32FC1), s = cv::Mat::zeros(10, 10, CV_32SC1);
  EXPECT_THROW(ComputeGtFlow(ex.scene, ex.poses, ex.poses, cam, d, s, d, s), InputError);
  SceneDescription dup = ex.scene;
  dup.bodies[1].segmentation_id = dup.bodies[0].segmentation_id;
  cv::Mat d2 = cv::Mat::zeros(128, 128, CV_32FC1), s2 = cv::Mat::zeros(128, 128, CV_32SC1);
  EXPECT_THROW(ComputeGtFlow(dup, ex.poses, ex.poses, cam, d2, s2, d2, s2), InputError);
}

}  // namespace
}  // namespace mtp::sim
