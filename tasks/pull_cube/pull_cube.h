// PullCube-v1 (ManiSkill3), re-created in Bullet.
//
// Description:
//   A blue cube (half size 0.02 m) lies on the table; the robot must pull it back (-x, towards
//   its base) into a red/white goal disc of radius 0.1 placed 0.2 m behind it. The goal
//   position is part of the policy's agent state, as in ManiSkill.
//
// Randomisations:
//   - cube x, y ~ U[-0.1, 0.1], z = 0.02, no rotation;
//   - goal = cube xy - (0.2, 0), z = 0.001 (visual only);
//   - robot rest pose + N(0, 0.02) on the 7 arm joints, default base.
//
// Success:
//   cube xy within 0.1 of the goal.
#pragma once

#include "tasks/task.h"

namespace mtp::tasks {

class PullCube : public Task {
 public:
  static constexpr double kHalfSize = 0.02;
  static constexpr double kGoalRadius = 0.1;

  PullCube();
  void Load(sim::World& world) override;
  void Initialize(sim::World& world, std::mt19937_64& rng) override;
  // Flags: success, cube_to_goal_dist, tcp_to_pull_dist, reached.
  Flags Evaluate(const sim::World& world) const override;
  double DenseReward(const Flags& flags) const override;
  std::vector<NamedState> PrivilegedState(const sim::World& world) const override;
  std::optional<Eigen::Vector3d> Goal(const sim::World& world) const override;
  bool goal_in_observation() const override { return true; }
  std::unique_ptr<Expert> MakeExpert() const override;

  sim::ActorId cube() const { return cube_; }
  sim::ActorId goal() const { return goal_; }

 private:
  sim::ActorId cube_ = -1;
  sim::ActorId goal_ = -1;
};

}  // namespace mtp::tasks
