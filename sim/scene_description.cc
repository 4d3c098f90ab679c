#include "sim/scene_description.h"

namespace mtp::sim::internal {

void DescribeScene(const RobotModel& robot_model, const std::vector<const ActorSpec*>& actors,
                   SceneDescription* scene) {
  scene->bodies.clear();
  int seg = 1;
  {
    SceneBody b;
    b.name = "table";
    b.segmentation_id = seg++;
    VisualGeom g;
    g.shape.type = ShapeType::kBox;
    g.shape.size = TableHalfExtents();
    g.color = Color{0.82, 0.66, 0.47, 1};
    g.texture = "wood";
    b.geoms.push_back(g);
    scene->bodies.push_back(b);
  }
  {
    SceneBody b;
    b.name = "ground";
    b.segmentation_id = seg++;
    VisualGeom g;
    g.shape.type = ShapeType::kPlane;
    g.color = Color{0.5, 0.5, 0.5, 1};
    g.texture = "ground";
    b.geoms.push_back(g);
    scene->bodies.push_back(b);
  }
  for (const auto& l : robot_model.links) {
    if (l.visuals.empty()) continue;
    SceneBody b;
    b.name = "panda/" + l.name;
    b.segmentation_id = seg++;
    b.geoms = l.visuals;
    scene->bodies.push_back(b);
  }
  for (const ActorSpec* a : actors) {
    SceneBody b;
    b.name = a->name;
    b.segmentation_id = seg++;
    if (!a->visuals.empty()) {
      b.geoms = a->visuals;
    } else {
      VisualGeom g;
      g.shape = a->shape;
      g.color = a->color;
      b.geoms.push_back(g);
    }
    scene->bodies.push_back(b);
  }
}

void DescribeScenePoses(const World& world, const RobotModel& robot_model, ScenePoses* poses) {
  poses->clear();
  poses->reserve(world.scene().bodies.size());
  poses->push_back(Pose{TableCenter(), Eigen::Quaterniond::Identity()});
  poses->push_back(Pose{Eigen::Vector3d(0, 0, -kTableThickness), Eigen::Quaterniond::Identity()});
  const Robot& robot = world.robot();
  for (size_t l = 0; l < robot_model.links.size(); ++l)
    if (!robot_model.links[l].visuals.empty())
      poses->push_back(robot.LinkPose(static_cast<int>(l)));
  for (ActorId i = 0; i < world.num_actors(); ++i) poses->push_back(world.ActorPose(i));
}

}  // namespace mtp::sim::internal
