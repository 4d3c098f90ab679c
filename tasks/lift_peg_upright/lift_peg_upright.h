// LiftPegUpright-v1 (ManiSkill3), re-created in Bullet.
//
// Description:
//   A peg (box of half size 0.12 x 0.025 x 0.025; its -x half red, its +x half blue) lies on
//   the table along world x. The robot must pick it up and stand it upright on the table.
//
// Randomisations:
//   - peg x, y ~ U[-0.1, 0.1], z = 0.025, lying along world x (rotated pi/2 about x);
//   - robot rest pose + N(0, 0.02) on the 7 arm joints, default base.
//
// Success:
//   peg upright AND its centre z within 0.005 of 0.12 (the peg's half length: standing on the
//   table). "Upright" is ManiSkill's test: with R the peg's rotation and (a, b, c) its XYZ Euler
//   angles, |c| = |atan2(-R01, R00)| is within 0.08 of pi/2. Beside it the flags report a plain
//   verticality measure, the angle between the peg's long axis and world z (folded to
//   [0, pi/2]), and whether it is below 0.08; the two tests are compared in docs/tasks.md.
#pragma once

#include "tasks/task.h"

namespace mtp::tasks {

class LiftPegUpright : public Task {
 public:
  static constexpr double kHalfLength = 0.12;
  static constexpr double kHalfWidth = 0.025;

  LiftPegUpright();
  void Load(sim::World& world) override;
  void Initialize(sim::World& world, std::mt19937_64& rng) override;
  // Flags: success, is_peg_upright (Euler test), euler_z, is_vertical, vertical_angle,
  // close_to_table, peg_z, is_peg_grasped, tcp_to_peg_dist.
  Flags Evaluate(const sim::World& world) const override;
  double DenseReward(const Flags& flags) const override;
  std::vector<NamedState> PrivilegedState(const sim::World& world) const override;
  std::unique_ptr<Expert> MakeExpert() const override;

  sim::ActorId peg() const { return peg_; }

 private:
  sim::ActorId peg_ = -1;
};

}  // namespace mtp::tasks
