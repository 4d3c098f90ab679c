// LiftPegUpright's scripted expert for a grip that holds torque (finger torsional friction, as
// on ManiSkill's Panda: WorldConfig::finger_patch_radius > 0), where the peg cannot pivot in
// the fingers and the hand has to turn it by 90 degrees. Reach the lying peg near its +x end
// (the hand leant back a little), close the fingers, then turn the hand forward and up while
// the peg's lower end is kept just clear of the table and the TCP moves out to x ~ 0.2, until
// the peg stands vertical on its lower end; then open the fingers.
//
// Why these choices, measured in this controller (pd_ee_delta_pose):
// - A commanded turn is only ~36% achieved per control step (PD lag), so a 90 degree tip about
//   one axis takes ~42 steps of the episode's 50, too many with the reach. But every rotation
//   component is bounded by 0.1 rad on its own: while it tips, the hand also yaws 45 degrees
//   about world z, which puts the tip axis on the diagonal between world x and y, where it
//   gets up to 0.1 x sqrt(2) rad per step. The turn then takes ~33 steps and the episode ~42.
//   The yaw is about the vertical, so the upright peg is only turned about its own axis.
// - The hand points forward at the end; held level that pose needs joint 6 beyond its limit
//   unless the TCP is far out, so the hand leans back ~9 degrees at the grasp (and ends
//   leaning down by as much). Leaning back more puts the wrist of a far peg's grasp out of
//   the arm's reach, and so does the +x end itself: the grasp moves towards the peg's centre
//   when that end lies beyond x = 0.125.
#pragma once

#include <Eigen/Geometry>
#include <random>

#include "tasks/lift_peg_upright/lift_peg_upright.h"

namespace mtp::tasks {

class LiftPegTurnExpert {
 public:
  explicit LiftPegTurnExpert(const LiftPegUpright& task) : task_(task) {}
  void Reset(std::mt19937_64& rng);
  Eigen::VectorXd Act(const sim::World& world);

 private:
  enum class Phase { kReach, kTurn, kRelease };
  const LiftPegUpright& task_;
  Phase phase_ = Phase::kReach;
  double grasp_offset_ = 0.09;  // m from the peg centre towards its +x end
  double lean_ = 0.16;          // rad the hand leans back (towards -x) at the grasp
  double forward_x_ = 0.2;      // m along the peg's direction the TCP moves out to while turning
  Eigen::Vector2d dir_ = Eigen::Vector2d::UnitX();               // the peg's direction at the grasp
  Eigen::Quaterniond grasp_q_ = Eigen::Quaterniond::Identity();  // the hand at the grasp
  double x0_ = 0.0;                                              // the TCP along dir_ at the grasp
};

}  // namespace mtp::tasks
