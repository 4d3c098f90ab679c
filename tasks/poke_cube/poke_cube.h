// PokeCube-v1 (ManiSkill3), re-created in Bullet.
//
// Description:
//   A blue peg (box of half size 0.12 x 0.025 x 0.025) lies along world x with a red cube
//   (half size 0.02) 0.22 m in front of the peg's centre. The robot must grasp the peg and use
//   it as a tool to poke the cube into a red/white goal disc (radius 0.05) 0.1 m beyond the
//   cube, then hold still.
//
// Randomisations:
//   - peg x, y ~ U[-0.1, 0.1], z = 0.025, along world x;
//   - cube x = peg x + 0.22, y ~ U[-0.1, 0.1], z = 0.02, yaw ~ U[-pi/6, pi/6];
//   - goal = cube xy + (0.1, 0), z = 0.001 (visual only);
//   - robot rest pose + N(0, 0.02) on the 7 arm joints, default base.
//
// Success:
//   cube xy within 0.05 of the goal AND the robot is still (every arm joint speed <= 0.2 rad/s).
//   Helper flags (reward only): peg grasped, head-to-cube distance, yaw difference, "fit" =
//   yaw difference < 0.05 and head-to-cube xy distance <= 0.025. The peg head is the point
//   (0.12, 0, 0) of the peg's frame (ManiSkill's peg_head_pose), expressed in world coordinates.
#pragma once

#include "tasks/task.h"

namespace mtp::tasks {

class PokeCube : public Task {
 public:
  static constexpr double kCubeHalf = 0.02;
  static constexpr double kPegHalfLength = 0.12;
  static constexpr double kPegHalfWidth = 0.025;
  static constexpr double kGoalRadius = 0.05;

  PokeCube();
  void Load(sim::World& world) override;
  void Initialize(sim::World& world, std::mt19937_64& rng) override;
  // Flags: success, is_cube_placed, is_robot_static, is_peg_grasped, is_peg_cube_close,
  // is_peg_cube_aligned, is_peg_cube_fit, reached, tcp_to_peg_dist, head_to_cube_dist,
  // angle_diff, cube_to_goal_dist (xy: placed), cube_to_goal_dist_3d (the reward's place term),
  // arm_qvel_norm. As ManiSkill, the head of the close/fit flags is FlagHead(), not PegHead().
  Flags Evaluate(const sim::World& world) const override;
  double DenseReward(const Flags& flags) const override;
  std::vector<NamedState> PrivilegedState(const sim::World& world) const override;
  std::optional<Eigen::Vector3d> Goal(const sim::World& world) const override;
  std::unique_ptr<Expert> MakeExpert() const override;

  // World position of the peg's head: the point (kPegHalfLength, 0, 0) of the peg's frame
  // (ManiSkill's peg_head_pose; the expert and the peghead_to_cube state use it).
  Eigen::Vector3d PegHead(const sim::World& world) const;
  // The head as ManiSkill's evaluate() computes it for the close/fit flags and the reward: the
  // centre plus (kPegHalfLength, 0, 0) in world axes, the peg's rotation left out. Equal to
  // PegHead() while the peg points along +x, as it does when grasped and aimed at the cube.
  Eigen::Vector3d FlagHead(const sim::World& world) const;
  sim::ActorId cube() const { return cube_; }
  sim::ActorId peg() const { return peg_; }
  sim::ActorId goal() const { return goal_; }

 private:
  sim::ActorId cube_ = -1;
  sim::ActorId peg_ = -1;
  sim::ActorId goal_ = -1;
};

}  // namespace mtp::tasks
