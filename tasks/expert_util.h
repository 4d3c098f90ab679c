// Small building blocks the scripted experts share: turning a desired TCP motion into a
// pd_ee_delta_pos / pd_ee_delta_pose action, and seeded variation draws.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>

#include "sim/world.h"

namespace mtp::tasks {

// Gripper action values (-1 closed and squeezing, +1 open).
inline constexpr double kGripperOpenAction = 1.0;
inline constexpr double kGripperClosedAction = -1.0;

// World-frame TCP translation `delta_world` (m) -> the normalised arm action of
// pd_ee_delta_pos (base frame, value x 0.1 m), each component clipped to [-1, 1]. The step is
// first limited to `max_step` metres (speed limit per control step).
Eigen::Vector3d DeltaPosAction(const sim::World& world, const Eigen::Vector3d& delta_world,
                               double max_step);
// The TCP-to-target translation limited to max_step, as an action (see DeltaPosAction).
Eigen::Vector3d MoveToward(const sim::World& world, const Eigen::Vector3d& target_world,
                           double max_step);
// Concatenates arm part and gripper value into one action vector.
Eigen::VectorXd MakeAction(const Eigen::VectorXd& arm, double gripper);
// World-frame rotation vector (axis * angle, rad) -> the normalised rotation part of
// pd_ee_delta_pose (base-aligned frame, value x 0.1 rad), limited to max_angle per step.
Eigen::Vector3d DeltaRotAction(const sim::World& world, const Eigen::Vector3d& rotvec_world,
                               double max_angle);

}  // namespace mtp::tasks
