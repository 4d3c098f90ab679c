// A hand-built tabletop scene for the render tests: the tasks' table (top at z = 0) and ground, a
// goal target and the default scene's blue cube (half-size 2 cm, sim/default_scene.h), optionally
// the Panda's link meshes posed by the project's URDF and KDL forward kinematics
// (sim/robot_model.h, sim/kinematics.h), as a World poses them. No physics: this is what a World's
// scene() looks like to the renderer, without the World.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "sim/robot.h"
#include "sim/scene.h"

namespace mtp::sim {

struct ExampleScene {
  SceneDescription scene;
  ScenePoses poses;
  int cube_body = -1;  // index into scene.bodies
  int goal_body = -1;
};

// cube centre (x, y) on the table, goal centre (x, y); with_robot adds the Panda's link bodies
// that have visuals (11: link0..7, hand, left and right finger; URDF order) at joint positions
// `qpos` (7 arm + 2 fingers) on the default base pose.
// Segmentation ids: ground 1, table 2, goal 3, cube 4, robot links 10, 11, ...
ExampleScene MakeExampleScene(const Eigen::Vector2d& cube_xy, const Eigen::Vector2d& goal_xy,
                              bool with_robot = false,
                              const std::array<double, 9>& qpos = kPandaRestQpos);

// Appends a body with `geoms` at `pose` to ex->scene and ex->poses; returns its index.
int AddBody(ExampleScene* ex, const std::string& name, int segmentation_id,
            std::vector<VisualGeom> geoms, const Pose& pose);
// Appends a box of `half_extents` (m) at `pose`; returns its index.
int AddBox(ExampleScene* ex, const std::string& name, int segmentation_id,
           const Eigen::Vector3d& half_extents, const Pose& pose, const Color& color = {});

// Names of the Panda's links that have visuals, in URDF order (the robot bodies of
// MakeExampleScene, without the "panda/" prefix).
const std::vector<std::string>& PandaLinkNames();

}  // namespace mtp::sim
