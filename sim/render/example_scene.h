// A hand-built tabletop scene for render tests and benchmarks: the tasks' table (top at z = 0)
// and ground, a goal target and the default scene's blue cube (half-size 2 cm,
// sim/default_scene.h), optionally the Panda's link meshes posed by forward kinematics of Franka's
// published link frames. No physics: this is what a World's scene() looks like to the renderer,
// without the World.
#pragma once

#include <Eigen/Core>
#include <array>

#include "sim/robot.h"
#include "sim/scene.h"

namespace mtp::sim {

struct ExampleScene {
  SceneDescription scene;
  ScenePoses poses;
  int cube_body = -1;  // index into scene.bodies
  int goal_body = -1;
};

// cube centre (x, y) on the table, goal centre (x, y); with_robot adds 11 Panda link bodies
// (meshes from assets/robots/panda/meshes/) at joint positions `qpos` (7 arm + 2 fingers).
// Segmentation ids: ground 1, table 2, goal 3, cube 4, robot links 10, 11, ...
ExampleScene MakeExampleScene(const Eigen::Vector2d& cube_xy, const Eigen::Vector2d& goal_xy,
                              bool with_robot = false,
                              const std::array<double, 9>& qpos = kPandaRestQpos);

// Poses of the Panda's links (base link0 first, then link1..7, hand, left/right finger) for base
// pose `base` and joint positions `qpos`, using Franka's published link frames (modified DH).
std::array<Pose, 11> PandaLinkPoses(const Pose& base, const std::array<double, 9>& qpos);

// Names of the Panda link bodies in PandaLinkPoses order (URDF link names).
const std::array<const char*, 11>& PandaLinkNames();

}  // namespace mtp::sim
