#include "sim/render/example_scene.h"

#include <cmath>

#include "sim/default_scene.h"

namespace mtp::sim {
namespace {

Pose Xyzrpy(double x, double y, double z, double r, double p, double yw) {
  Pose o;
  o.p = Eigen::Vector3d(x, y, z);
  o.q = Eigen::AngleAxisd(yw, Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX());
  return o;
}

Pose RotZ(double a) {
  Pose o;
  o.q = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ());
  return o;
}

VisualGeom Geom(ShapeType type, const Eigen::Vector3d& size, const Color& c,
                const std::string& texture = "", const std::string& mesh = "") {
  VisualGeom g;
  g.shape.type = type;
  g.shape.size = size;
  g.shape.mesh_path = mesh;
  g.color = c;
  g.texture = texture;
  return g;
}

}  // namespace

const std::array<const char*, 11>& PandaLinkNames() {
  static const std::array<const char*, 11> names = {
      "panda_link0", "panda_link1",      "panda_link2",      "panda_link3",
      "panda_link4", "panda_link5",      "panda_link6",      "panda_link7",
      "panda_hand",  "panda_leftfinger", "panda_rightfinger"};
  return names;
}

std::array<Pose, 11> PandaLinkPoses(const Pose& base, const std::array<double, 9>& q) {
  // Joint origins (xyz, rpy) of franka_description's panda_arm: the modified-DH table.
  const double h = M_PI / 2;
  const Pose joint[7] = {Xyzrpy(0, 0, 0.333, 0, 0, 0),        Xyzrpy(0, 0, 0, -h, 0, 0),
                         Xyzrpy(0, -0.316, 0, h, 0, 0),       Xyzrpy(0.0825, 0, 0, h, 0, 0),
                         Xyzrpy(-0.0825, 0.384, 0, -h, 0, 0), Xyzrpy(0, 0, 0, h, 0, 0),
                         Xyzrpy(0.088, 0, 0, h, 0, 0)};
  std::array<Pose, 11> out;
  out[0] = base;
  for (int i = 0; i < 7; ++i) out[i + 1] = out[i] * joint[i] * RotZ(q[i]);
  // Flange 0.107 along link7 z, hand yawed by -pi/4; fingers 0.0584 along hand z, sliding +/-y.
  out[8] = out[7] * Xyzrpy(0, 0, 0.107, 0, 0, -M_PI / 4);
  out[9] = out[8] * Xyzrpy(0, q[7], 0.0584, 0, 0, 0);
  out[10] = out[8] * Xyzrpy(0, -q[8], 0.0584, 0, 0, 0);
  return out;
}

ExampleScene MakeExampleScene(const Eigen::Vector2d& cube_xy, const Eigen::Vector2d& goal_xy,
                              bool with_robot, const std::array<double, 9>& qpos) {
  ExampleScene ex;
  auto add = [&](const std::string& name, int id, VisualGeom g, const Pose& pose) {
    SceneBody b;
    b.name = name;
    b.segmentation_id = id;
    b.geoms.push_back(std::move(g));
    ex.scene.bodies.push_back(b);
    ex.poses.push_back(pose);
    return static_cast<int>(ex.scene.bodies.size()) - 1;
  };
  const double table_thickness = 0.9196;
  Pose ground;
  ground.p = Eigen::Vector3d(0, 0, -table_thickness);
  // Colours as sim::World gives them (sim/scene_description.cc).
  add("ground", 1, Geom(ShapeType::kPlane, Eigen::Vector3d::Ones(), {0.5, 0.5, 0.5, 1}, "ground"),
      ground);
  Pose table;
  table.p = Eigen::Vector3d((-0.7245 + 0.4845) / 2, 0, -table_thickness / 2);
  add("table", 2,
      Geom(ShapeType::kBox, Eigen::Vector3d((0.4845 + 0.7245) / 2, 1.209, table_thickness / 2),
           {0.82f, 0.66f, 0.47f, 1}, "wood"),
      table);
  Pose goal;
  goal.p = Eigen::Vector3d(goal_xy.x(), goal_xy.y(), 0.001);
  ex.goal_body =
      add("goal", 3, Geom(ShapeType::kTarget, Eigen::Vector3d(0.1, 0, 0), {1, 1, 1, 1}), goal);
  const ActorSpec cube =
      DefaultCubeSpec(Eigen::Vector3d(cube_xy.x(), cube_xy.y(), kDefaultCubeHalfSize));
  ex.cube_body = add("cube", 4, Geom(cube.shape.type, cube.shape.size, cube.color), cube.pose);
  if (with_robot) {
    const auto poses = PandaLinkPoses(DefaultBasePose(), qpos);
    for (int i = 0; i < 11; ++i) {
      const std::string link = PandaLinkNames()[i];
      add("panda/" + link, 10 + i,
          Geom(ShapeType::kMesh, Eigen::Vector3d::Ones(), {1, 1, 1, 1}, "",
               "robots/panda/meshes/" + link + ".obj"),
          poses[i]);
    }
  }
  return ex;
}

}  // namespace mtp::sim
