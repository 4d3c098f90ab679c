// RollBall-v1 (ManiSkill3), re-created in Bullet.
//
// Description:
//   A blue ball (radius 0.035) lies on the table between the robot and a red/white goal disc
//   (radius 0.1) about 1.4 m away. The robot, whose base stands at (-0.1, 1.0, 0) facing -y,
//   must hit the ball so that it rolls across the table into the goal.
//
// Randomisations:
//   - ball x ~ U[-0.4, 0.2], y ~ U[0.5, 0.7], z = 0.035;
//   - goal x ~ U[-0.4, 0.2], y ~ U[-0.9, -0.7], z = 0.001 (visual only);
//   - robot rest pose + N(0, 0.02) on the 7 arm joints, base (-0.1, 1.0, 0) with yaw -pi/2.
//
// Success:
//   ball xy within 0.1 of the goal (at any step: the ball may roll on through it).
#pragma once

#include "tasks/task.h"

namespace mtp::tasks {

class RollBall : public Task {
 public:
  static constexpr double kRadius = 0.035;
  static constexpr double kGoalRadius = 0.1;

  RollBall();
  void Load(sim::World& world) override;
  void Initialize(sim::World& world, std::mt19937_64& rng) override;
  // Flags: success, ball_to_goal_dist, tcp_to_hit_dist, reached (latched since the episode
  // start, ManiSkill's reached_status).
  Flags Evaluate(const sim::World& world) const override;
  void Update(const sim::World& world, const Flags& flags) override;
  double DenseReward(const Flags& flags) const override;
  std::vector<NamedState> PrivilegedState(const sim::World& world) const override;
  std::optional<Eigen::Vector3d> Goal(const sim::World& world) const override;
  std::vector<double> EpisodeState() const override { return {reached_ ? 1.0 : 0.0}; }
  void SetEpisodeState(const std::vector<double>& state) override;
  std::unique_ptr<Expert> MakeExpert() const override;

  // The point ManiSkill's reward asks the TCP to reach: behind the ball on the goal-ball line.
  Eigen::Vector3d HitPoint(const sim::World& world) const;
  static sim::Pose Base();
  sim::ActorId ball() const { return ball_; }
  sim::ActorId goal() const { return goal_; }

 private:
  sim::ActorId ball_ = -1;
  sim::ActorId goal_ = -1;
  bool reached_ = false;
};

}  // namespace mtp::tasks
