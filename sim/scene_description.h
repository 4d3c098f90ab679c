// The render-scene description of a World (sim/scene.h): which bodies the renderer draws, in
// which order, with which geometry, and their per-frame poses. Also the fixed table and ground
// geometry (sim/table.h) that the physics world and this description share. Internal to sim/.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "sim/robot.h"
#include "sim/robot_model.h"
#include "sim/scene.h"
#include "sim/table.h"
#include "sim/world.h"

namespace mtp::sim::internal {

// Fills `scene` with the bodies of a world: table, ground, every robot link that has visuals
// ("panda/<link>"), then the actors in ActorId order (their visuals, or their collision shape in
// their colour); segmentation ids 1, 2, ... in that order.
void DescribeScene(const RobotModel& robot_model, const std::vector<const ActorSpec*>& actors,
                   SceneDescription* scene);

// Per-frame poses of DescribeScene's bodies, same order, read from `world`.
void DescribeScenePoses(const World& world, const RobotModel& robot_model, ScenePoses* poses);

}  // namespace mtp::sim::internal
