// PushCube's scripted expert (pd_ee_delta_pos): close the gripper, go above a point behind the
// cube, lower to cube height, push in +x along the cube-goal line (steering on the cube's y),
// stop once the cube centre is near the goal, and lift away slightly.
#pragma once

#include "tasks/push_cube/push_cube.h"

namespace mtp::tasks {

class PushCubeExpert : public Expert {
 public:
  explicit PushCubeExpert(const PushCube& task) : task_(task) {}
  void Reset(const sim::World& world, std::mt19937_64& rng) override;
  Eigen::VectorXd Act(const sim::World& world) override;

 private:
  enum class Phase { kAbove, kDescend, kPush, kRetreat };
  const PushCube& task_;
  Phase phase_ = Phase::kAbove;
  // Seeded per-episode variation.
  double approach_height_ = 0.06;  // m above the table while moving over
  double standoff_ = 0.035;        // m, TCP behind cube centre before contact
  double speed_ = 0.03;            // m per control step
  double overshoot_ = 0.0;         // m, where the cube centre should stop relative to goal
};

}  // namespace mtp::tasks
