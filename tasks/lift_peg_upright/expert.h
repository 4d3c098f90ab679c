// LiftPegUpright's scripted expert (pd_ee_delta_pose, the hand kept pointing down): grasp the
// lying peg near its -x end (dragging it back towards the robot if its far end lies beyond the
// arm's comfortable reach), then tilt it up about its far (+x) end, which stays on the table
// as a pivot: the TCP follows a circle around that end's edge on the table (re-measured every
// step, as the end slides), the peg turning freely in the grasp about the fingers' closing
// axis, until the peg stands vertical on its far end; then open the gripper and withdraw
// upwards.
//
// Why not rotate the hand by 90 degrees: in this controller a rotation step is only about a
// third achieved per control step (PD lag), so a 90 degree turn alone needs more than the
// episode's 50 steps, and the forward-pointing end pose runs into joint 6's limit. The pivot is
// also how a person would do it with a two-finger grip that cannot hold the peg's torque.
// Under a grip that does hold it (WorldConfig::finger_patch_radius > 0, ManiSkill's) the peg
// cannot pivot; Reset then hands the episode to LiftPegTurnExpert (turn_expert.h).
#pragma once

#include "tasks/lift_peg_upright/lift_peg_upright.h"
#include "tasks/lift_peg_upright/turn_expert.h"

namespace mtp::tasks {

class LiftPegUprightExpert : public Expert {
 public:
  explicit LiftPegUprightExpert(const LiftPegUpright& task) : task_(task), turn_(task) {}
  void Reset(const sim::World& world, std::mt19937_64& rng) override;
  Eigen::VectorXd Act(const sim::World& world) override;

 private:
  enum class Phase { kAbove, kDescend, kClose, kDrag, kTilt, kRelease };
  const LiftPegUpright& task_;
  LiftPegTurnExpert turn_;  // used when the grip holds torque
  bool rigid_ = false;
  Phase phase_ = Phase::kAbove;
  int phase_steps_ = 0;
  double approach_height_ = 0.07;
  double speed_ = 0.08;         // m per step commanded while moving freely
  double grasp_offset_ = 0.09;  // m from the peg centre towards its -x end
  double tilt_rate_ = 0.5;      // rad of elevation commanded ahead per step
  double overshoot_ = 0.3;      // rad past vertical that the TCP's circle aims at most
  double drag_to_x_ = 0.0;      // peg centre x to drag the peg back to before tilting
  Eigen::Vector2d tilt_dir_ = Eigen::Vector2d(-1, 0);  // horizontal, far end -> grasped end
  Eigen::Vector2d pivot_ = Eigen::Vector2d::Zero();    // far end at the grasp (xy)
};

}  // namespace mtp::tasks
