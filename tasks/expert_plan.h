// A private copy of an expert's env in which the expert tries its own candidate plans before it
// acts (a shooting planner on the simulator, as motion-planning experts use the scene model).
// The copy has the live world's task, world config and control mode, no renderer (the physics
// does not depend on pixels or on the visual condition), and steps with actions rounded to
// float32, as ExpertRunner steps the live env.
#pragma once

#include <memory>

#include "tasks/env.h"

namespace mtp::tasks {

class PlanningEnv {
 public:
  PlanningEnv(const Task& task, const sim::World& world);
  // Puts the copy in the live world's current state (task latches included).
  void SyncFrom(const Task& task, const sim::World& world);
  // One control step of the copy with `action` rounded to float32, no rendering.
  StepResult Step(const Eigen::VectorXd& action);
  const sim::World& world() const { return env_->world(); }
  int max_episode_steps() const { return env_->max_episode_steps(); }

 private:
  std::unique_ptr<Env> env_;
};

}  // namespace mtp::tasks
