// RollBall's scripted expert (pd_ee_delta_pos, gripper closed): go just above a run-up point
// behind the ball on the goal-ball line (or, where that point is too near the robot base for
// the arm to reach it from above, go down beside the ball and come round behind it at strike
// height), lower to ball height, then strike through the ball towards the goal and stop.
//
// The closed fingers present a flat front face whose normal is fixed (the orientation is
// held), and a sphere leaves a flat face along the face normal. To send the ball along any
// goal direction the expert therefore hits it with the vertical edge of that face, placed on
// the goal-ball line: the contact normal then runs from the edge through the ball centre,
// i.e. along the strike direction.
//
// The run-up tracks its line with a PI correction (the arm drifts sideways at speed) and the
// aim inverts measured outgoing-angle maps; where the base leaves too short a run-up the
// expert pushes from just behind the ball instead (a finger still accelerating at contact
// scatters the direction most).
//
// Under a grip with finger torsional friction (configs/world/maniskill_grip.yaml) the strike's
// outgoing angle scatters twice as much and is sensitive to small changes of the strike, so
// there the expert plans before it acts: at Reset it tries its strike in a private copy of the
// world (PlanningEnv), corrects the aim by the miss it sees (and strikes at full speed where
// the ball stops short), and keeps the first try that succeeds (or the nearest of 8).
#pragma once

#include "tasks/roll_ball/roll_ball.h"

namespace mtp::tasks {

class RollBallExpert : public Expert {
 public:
  explicit RollBallExpert(const RollBall& task) : task_(task) {}
  void Reset(const sim::World& world, std::mt19937_64& rng) override;
  Eigen::VectorXd Act(const sim::World& world) override;

 private:
  enum class Phase { kAbove, kDescend, kAround, kStrike, kStop };
  // TCP xy at the moment of contact and the strike direction (unit, world xy).
  void StrikeGeometry(const sim::World& world, Eigen::Vector2d* contact_tcp,
                      Eigen::Vector2d* dir) const;
  // Chooses aim_offset_ and strike_speed_ by trying strikes in a private copy of the world.
  void PlanAim(const sim::World& world);
  const RollBall& task_;
  Phase phase_ = Phase::kAbove;
  int phase_steps_ = 0;
  double run_up_ = 0.08;  // m of run-up before the contact point
  double approach_height_ = 0.09;
  double strike_z_ = 0.04;     // TCP height during the strike
  double strike_speed_ = 0.1;  // m per control step commanded during the strike
  // Outgoing-angle maps of the grip in use (expert.cc).
  double edge_bias_ = 0.0, edge_slope_ = 1.0, push_slope_ = 1.0;
  // Added to the goal direction's angle before the maps are inverted (rad): PlanAim's result.
  double aim_offset_ = 0.0;
  double plan_speed_ = 0.1;  // PlanAim: the strike speed of the try it keeps
  Eigen::Vector2d strike_dir_ = Eigen::Vector2d::UnitX();
  Eigen::Vector2d contact_tcp_ = Eigen::Vector2d::Zero();
  bool detour_ = false;  // run-up start too near the base: come round at strike height
  bool around_done_ = false;
  bool push_ = false;  // run-up cut short by the base: push from just behind the ball
  double side_ = 0;    // detour side (+1 / -1 across the strike line), latched
  Eigen::Vector2d lateral_sum_ = Eigen::Vector2d::Zero();  // strike: sum of lateral errors
  Eigen::Vector2d waypoint_ = Eigen::Vector2d::Zero();
};

}  // namespace mtp::tasks
