#include "tests/sim/render/example_scene.h"

#include "common/config.h"
#include "sim/default_scene.h"
#include "sim/kinematics.h"
#include "sim/robot_model.h"
#include "sim/table.h"

namespace mtp::sim {
namespace {

VisualGeom Geom(ShapeType type, const Eigen::Vector3d& size, const Color& c,
                const std::string& texture = "") {
  VisualGeom g;
  g.shape.type = type;
  g.shape.size = size;
  g.color = c;
  g.texture = texture;
  return g;
}

// The project's Panda, parsed once: the URDF World builds its articulation and KDL model from.
const RobotModel& PandaModel() {
  static const RobotModel model = LoadRobotModel(AssetPath("robots/panda/panda.urdf"));
  return model;
}

const Kinematics& PandaKinematics() {
  static const Kinematics kin(PandaModel());
  return kin;
}

}  // namespace

const std::vector<std::string>& PandaLinkNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& l : PandaModel().links)
      if (!l.visuals.empty()) n.push_back(l.name);
    return n;
  }();
  return names;
}

int AddBody(ExampleScene* ex, const std::string& name, int segmentation_id,
            std::vector<VisualGeom> geoms, const Pose& pose) {
  SceneBody b;
  b.name = name;
  b.segmentation_id = segmentation_id;
  b.geoms = std::move(geoms);
  ex->scene.bodies.push_back(std::move(b));
  ex->poses.push_back(pose);
  return static_cast<int>(ex->scene.bodies.size()) - 1;
}

int AddBox(ExampleScene* ex, const std::string& name, int segmentation_id,
           const Eigen::Vector3d& half_extents, const Pose& pose, const Color& color) {
  return AddBody(ex, name, segmentation_id, {Geom(ShapeType::kBox, half_extents, color)}, pose);
}

ExampleScene MakeExampleScene(const Eigen::Vector2d& cube_xy, const Eigen::Vector2d& goal_xy,
                              bool with_robot, const std::array<double, 9>& qpos) {
  ExampleScene ex;
  auto add = [&](const std::string& name, int id, std::vector<VisualGeom> geoms, const Pose& pose) {
    return AddBody(&ex, name, id, std::move(geoms), pose);
  };
  Pose ground;
  ground.p = Eigen::Vector3d(0, 0, -kTableThickness);
  // Colours as sim::World gives them (sim/scene_description.cc).
  add("ground", 1, {Geom(ShapeType::kPlane, Eigen::Vector3d::Ones(), {0.5, 0.5, 0.5, 1}, "ground")},
      ground);
  Pose table;
  table.p = TableCenter();
  add("table", 2, {Geom(ShapeType::kBox, TableHalfExtents(), {0.82f, 0.66f, 0.47f, 1}, "wood")},
      table);
  Pose goal;
  goal.p = Eigen::Vector3d(goal_xy.x(), goal_xy.y(), 0.001);
  ex.goal_body =
      add("goal", 3, {Geom(ShapeType::kTarget, Eigen::Vector3d(0.1, 0, 0), {1, 1, 1, 1})}, goal);
  const ActorSpec cube =
      DefaultCubeSpec(Eigen::Vector3d(cube_xy.x(), cube_xy.y(), kDefaultCubeHalfSize));
  ex.cube_body = add("cube", 4, {Geom(cube.shape.type, cube.shape.size, cube.color)}, cube.pose);
  if (with_robot) {
    const RobotModel& model = PandaModel();
    const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(qpos.data(), qpos.size());
    int id = 10;
    for (size_t l = 0; l < model.links.size(); ++l) {
      if (model.links[l].visuals.empty()) continue;
      add("panda/" + model.links[l].name, id++, model.links[l].visuals,
          DefaultBasePose() * PandaKinematics().LinkPose(q, static_cast<int>(l)));
    }
  }
  return ex;
}

}  // namespace mtp::sim
