// The tasks' table (m), one definition for the physics world, the render scene and the
// placement of distractors: a static box spanning x in [kTableXMin, kTableXMax] and y in
// [-kTableHalfY, kTableHalfY], its top face at z = 0; the ground plane lies at
// z = -kTableThickness. ManiSkill's TableSceneBuilder numbers.
#pragma once

#include <Eigen/Core>

namespace mtp::sim {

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

}  // namespace mtp::sim
