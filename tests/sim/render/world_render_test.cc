// The renderer on a real sim::World scene (URDF link meshes, table, ground, an actor): the
// integration the tasks use. Physics only provides poses here.
#include <gtest/gtest.h>

#include "sim/render/camera.h"
#include "sim/render/gt_flow.h"
#include "sim/render/renderer.h"
#include "sim/world.h"

namespace mtp::sim {
namespace {

TEST(WorldRender, RobotLinksTableAndCubeAppearAndStaticFlowIsValid) {
  World world;
  ActorSpec cube;
  cube.name = "cube";
  cube.shape.type = ShapeType::kBox;
  cube.shape.size = Eigen::Vector3d::Constant(0.02);
  cube.color = {12.f / 255, 42.f / 255, 160.f / 255, 1};
  cube.pose.p = Eigen::Vector3d(0.05, 0.05, 0.02);
  world.AddActor(cube);
  const Eigen::VectorXd rest = RestQpos();
  world.robot().SetQpos(rest);
  world.robot().SetDriveTargets(rest);

  auto renderer = Renderer::Create();
  const SceneDescription& scene = world.scene();
  renderer->SetScene(scene);
  ScenePoses p0, p1;
  world.ScenePosesInto(&p0);
  ASSERT_EQ(p0.size(), scene.bodies.size());
  const Camera cam;
  RenderOutput out;
  renderer->Render(p0, cam, Lights{}, {true, true, true}, &out);

  int cube_id = -1, links = 0, link_bodies = 0;
  for (const SceneBody& b : scene.bodies) {
    if (b.name == "cube") cube_id = b.segmentation_id;
    if (b.name.rfind("panda/", 0) == 0) {
      ++link_bodies;
      links += cv::countNonZero(out.segmentation == b.segmentation_id) > 0;
    }
  }
  EXPECT_GE(link_bodies, 10);
  EXPECT_GE(links, 3);  // the policy camera sees the hand, fingers and lower arm
  ASSERT_GT(cube_id, 0);
  const cv::Scalar c = cv::mean(out.rgb, out.segmentation == cube_id);
  EXPECT_GT(c[2], c[0] + 40);

  // One control step holding the rest pose: the table, ground and cube stay put, so their
  // ground-truth flow is zero and valid.
  world.StepControl();
  world.ScenePosesInto(&p1);
  const GtFlow f = RenderGtFlow(*renderer, scene, p0, p1, cam);
  int table_id = -1;
  for (const SceneBody& b : scene.bodies)
    if (b.name == "table") table_id = b.segmentation_id;
  const cv::Mat table = out.segmentation == table_id;
  const double table_px = cv::countNonZero(table);
  ASSERT_GT(table_px, 1000);
  EXPECT_GT(cv::countNonZero(f.valid & table), 0.95 * table_px);
  double max_table_flow = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u)
      if (table.at<uint8_t>(v, u))
        max_table_flow = std::max<double>(max_table_flow, cv::norm(f.flow.at<cv::Vec2f>(v, u)));
  EXPECT_EQ(max_table_flow, 0.0);
}

}  // namespace
}  // namespace mtp::sim
