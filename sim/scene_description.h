// The render-scene description of a World (sim/scene.h): which bodies the renderer draws, in
// which order, with which geometry, and their per-frame poses. Also the fixed table and ground
// geometry that the physics world and this description share. Internal to sim/.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "sim/robot.h"
#include "sim/robot_model.h"
#include "sim/scene.h"
#include "sim/world.h"

namespace mtp::sim::internal {

// The table (m): a static box spanning x in [kTableXMin, kTableXMax], y in [-kTableHalfY,
// kTableHalfY], with its top face at z = 0; the ground plane lies at z = -kTableThickness.
constexpr double kTableXMin = -0.7245, kTableXMax = 0.4845, kTableHalfY = 1.209;
constexpr double kTableThickness = 0.9196;

// Half extents of the table box (m).
inline Eigen::Vector3d TableHalfExtents() {
  return Eigen::Vector3d(0.5 * (kTableXMax - kTableXMin), kTableHalfY, 0.5 * kTableThickness);
}
// Centre of the table box (m).
inline Eigen::Vector3d TableCenter() {
  return Eigen::Vector3d(0.5 * (kTableXMax + kTableXMin), 0, -0.5 * kTableThickness);
}

// Fills `scene` with the bodies of a world: table, ground, every robot link that has visuals
// ("panda/<link>"), then the actors in ActorId order (their visuals, or their collision shape in
// their colour); segmentation ids 1, 2, ... in that order.
void DescribeScene(const RobotModel& robot_model, const std::vector<const ActorSpec*>& actors,
                   SceneDescription* scene);

// Per-frame poses of DescribeScene's bodies, same order, read from `world`.
void DescribeScenePoses(const World& world, const RobotModel& robot_model, ScenePoses* poses);

}  // namespace mtp::sim::internal
