// PullCube's scripted expert (pd_ee_delta_pos): close the gripper, go above a point just
// beyond the cube (+x side), lower to cube height, pull in -x (steering on the cube's y) until
// the cube centre is near the goal, then lift slightly.
#pragma once

#include "tasks/pull_cube/pull_cube.h"

namespace mtp::tasks {

class PullCubeExpert : public Expert {
 public:
  explicit PullCubeExpert(const PullCube& task) : task_(task) {}
  void Reset(const sim::World& world, std::mt19937_64& rng) override;
  Eigen::VectorXd Act(const sim::World& world) override;

 private:
  enum class Phase { kAbove, kDescend, kPull, kRetreat };
  const PullCube& task_;
  Phase phase_ = Phase::kAbove;
  double approach_height_ = 0.06;
  double standoff_ = 0.03;
  double speed_ = 0.03;
  double overshoot_ = 0.0;
};

}  // namespace mtp::tasks
