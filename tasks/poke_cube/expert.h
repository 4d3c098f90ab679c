// PokeCube's scripted expert (pd_ee_delta_pos): open the gripper over the peg (8-10 cm behind
// its centre, so that the head reaches the farthest goals within the arm's reach), lower, close
// on the peg, raise it a few millimetres, bring the peg head behind the cube on the cube-goal line,
// poke the cube along +x (steering the head on the cube's y) until the cube is near the goal, then
// hold still so that the arm settles (success needs a still robot).
#pragma once

#include "tasks/poke_cube/poke_cube.h"

namespace mtp::tasks {

class PokeCubeExpert : public Expert {
 public:
  explicit PokeCubeExpert(const PokeCube& task) : task_(task) {}
  void Reset(const sim::World& world, std::mt19937_64& rng) override;
  Eigen::VectorXd Act(const sim::World& world) override;

 private:
  enum class Phase { kAbove, kDescend, kClose, kLift, kAlign, kPoke, kHold };
  const PokeCube& task_;
  Phase phase_ = Phase::kAbove;
  int phase_steps_ = 0;
  double grasp_offset_ = 0.0;  // m along the peg's x from its centre (seeded)
  double approach_height_ = 0.08;
  double lift_ = 0.003;  // m the TCP rises above the peg's resting height
  double speed_ = 0.035;
  double stop_dist_ = 0.01;  // m cube-to-goal distance at which poking stops
};

}  // namespace mtp::tasks
