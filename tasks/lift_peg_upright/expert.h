// LiftPegUpright's scripted expert (pd_ee_delta_pose): open over the peg's centre, lower, close,
// lift, pitch the hand by -pi/2 about world y (the fingers' closing axis, so the grasp is not
// disturbed) until the peg's long axis is vertical, lower it until it stands on the table,
// then open the gripper and back away.
#pragma once

#include "tasks/lift_peg_upright/lift_peg_upright.h"

namespace mtp::tasks {

class LiftPegUprightExpert : public Expert {
 public:
  explicit LiftPegUprightExpert(const LiftPegUpright& task) : task_(task) {}
  void Reset(const sim::World& world, std::mt19937_64& rng) override;
  Eigen::VectorXd Act(const sim::World& world) override;

 private:
  enum class Phase { kAbove, kDescend, kClose, kLiftRotate, kLower, kRelease };
  const LiftPegUpright& task_;
  Phase phase_ = Phase::kAbove;
  int phase_steps_ = 0;
  double approach_height_ = 0.08;
  double lift_height_ = 0.17;   // TCP height while rotating (peg swings down by 0.12)
  double speed_ = 0.035;
  double grasp_offset_ = 0.0;
  double down_sign_ = 1.0;  // which peg end goes down: +1 its +x end, -1 its -x end
};

}  // namespace mtp::tasks
