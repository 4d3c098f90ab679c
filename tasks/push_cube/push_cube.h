// PushCube-v1 (ManiSkill3), re-created in Bullet.
//
// Description:
//   A blue cube (half size 0.02 m) lies on the table; the robot must push it in +x into a
//   red/white goal disc of radius 0.1 placed 0.2 m in front of it. The cube must stay on the
//   table (it is pushed, not carried).
//
// Randomisations:
//   - cube x, y ~ U[-0.1, 0.1], z = 0.02, no rotation;
//   - goal = cube xy + (0.2, 0), z = 0.001 (visual only);
//   - robot rest pose + N(0, 0.02) on the 7 arm joints, default base.
//
// Success:
//   cube xy within 0.1 of the goal AND cube z < 0.025.
#pragma once

#include "tasks/task.h"

namespace mtp::tasks {

class PushCube : public Task {
 public:
  static constexpr double kHalfSize = 0.02;
  static constexpr double kGoalRadius = 0.1;

  PushCube();
  void Load(sim::World& world) override;
  void Initialize(sim::World& world, std::mt19937_64& rng) override;
  // Flags: success, cube_to_goal_dist, cube_z, tcp_to_push_dist, reached, placed, on_table.
  Flags Evaluate(const sim::World& world) const override;
  double DenseReward(const Flags& flags) const override;
  std::vector<NamedState> PrivilegedState(const sim::World& world) const override;
  std::optional<Eigen::Vector3d> Goal(const sim::World& world) const override;
  std::unique_ptr<Expert> MakeExpert() const override;

  sim::ActorId cube() const { return cube_; }
  sim::ActorId goal() const { return goal_; }

 private:
  sim::ActorId cube_ = -1;
  sim::ActorId goal_ = -1;
};

}  // namespace mtp::tasks
