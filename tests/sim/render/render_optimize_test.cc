// The renderer's exact speed-ups (RendererConfig::optimize: frustum and occlusion culling, the
// reused layer of textured geoms, geoms drawn out of order) against the plain path that draws
// every geom in scene order: the same bytes of RGB, depth and ids over random robot poses, object
// positions, cameras (far, close, inside the robot's reach, looking past the near plane), sizes,
// lights and requests, each camera held over several frames as a policy camera is, with the
// robot moving between them. render_golden_test pins the task frames themselves.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <random>
#include <string>

#include "common/error.h"
#include "sim/render/renderer.h"
#include "tests/sim/render/example_scene.h"

namespace mtp::sim {
namespace {

// The number of pixels where two images differ (any channel), or -1 for a size or type mismatch.
int DifferingPixels(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return -1;
  const size_t px = a.elemSize();
  int n = 0;
  for (int r = 0; r < a.rows; ++r)
    for (int c = 0; c < a.cols; ++c) n += std::memcmp(a.ptr(r, c), b.ptr(r, c), px) != 0;
  return n;
}

TEST(RenderOptimize, SameBytesAsDrawingEverythingInOrder) {
  RendererConfig plain_config;
  plain_config.optimize = false;
  std::unique_ptr<Renderer> fast = Renderer::Create(), plain = Renderer::Create(plain_config);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int frames = 0;
  for (int scene = 0; scene < 12; ++scene) {
    // The robot moves between frames, the cube and goal stay: as in an episode.
    const Eigen::Vector2d cube(0.15 * u(rng), 0.15 * u(rng)), goal(0.15 * u(rng), 0.15 * u(rng));
    ExampleScene ex = MakeExampleScene(cube, goal, true);
    if (scene % 3 == 1)  // an extra box, partly below the table top (hidden by it)
      AddBox(
          &ex, "box", 40, Eigen::Vector3d(0.05, 0.04, 0.06),
          Pose{Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.02), Eigen::Quaterniond::Identity()},
          {0.2f, 0.7f, 0.3f, 1});
    fast->SetScene(ex.scene);
    plain->SetScene(ex.scene);
    for (int view = 0; view < 4; ++view) {
      Camera cam;
      if (view > 0) {
        const double r = view == 1 ? 0.25 : view == 2 ? 0.6 : 1.5;  // close, medium, far
        cam.eye = Eigen::Vector3d(r * u(rng), r * u(rng), 0.05 + r * (0.5 + 0.5 * u(rng)));
        cam.target = Eigen::Vector3d(-0.4 + 0.3 * u(rng), 0.2 * u(rng), 0.3 + 0.2 * u(rng));
        cam.fovy = 0.6 + 0.8 * (0.5 + 0.5 * u(rng));
        cam.znear = view == 1 ? 0.1 : 0.01;  // close: the near plane cuts through the robot
      }
      cam.width = scene % 4 == 3 ? 96 : 128;
      cam.height = scene % 4 == 3 ? 160 : 128;
      Lights lights;
      if (scene % 5 == 2) lights.directional[0].color = {1, 0, 0};
      if (scene % 5 == 4) lights.shadows = true;
      for (int step = 0; step < 5; ++step) {
        std::array<double, 9> q = kPandaRestQpos;
        for (int j = 0; j < 7; ++j) q[j] += (step == 0 ? 0 : 0.6) * u(rng);
        const ExampleScene posed = MakeExampleScene(cube, goal, true, q);
        for (size_t b = 0; b < posed.poses.size(); ++b) ex.poses[b] = posed.poses[b];
        const RenderRequest request =
            step % 2 == 0 ? RenderRequest{true, true, true} : RenderRequest{true, false, false};
        RenderOutput a, b;
        fast->Render(ex.poses, cam, lights, request, &a);
        plain->Render(ex.poses, cam, lights, request, &b);
        const std::string what = Msg("scene ", scene, " view ", view, " step ", step);
        EXPECT_EQ(DifferingPixels(a.rgb, b.rgb), 0) << what << ": RGB";
        if (request.depth) {
          EXPECT_EQ(DifferingPixels(a.depth, b.depth), 0) << what << ": depth";
          EXPECT_EQ(DifferingPixels(a.segmentation, b.segmentation), 0) << what << ": ids";
        }
        ++frames;
      }
    }
  }
  EXPECT_EQ(frames, 12 * 4 * 5);
}

}  // namespace
}  // namespace mtp::sim
