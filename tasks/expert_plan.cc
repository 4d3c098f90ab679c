#include "tasks/expert_plan.h"

namespace mtp::tasks {

PlanningEnv::PlanningEnv(const Task& task, const sim::World& world) {
  EnvConfig config;
  config.task = task.name();
  config.world = world.config();
  env_ = std::make_unique<Env>(config);
}

void PlanningEnv::SyncFrom(const Task& task, const sim::World& world) {
  EnvState state;
  state.world = world.GetState();
  state.task = task.EpisodeState();
  env_->SetState(state);
}

StepResult PlanningEnv::Step(const Eigen::VectorXd& action) {
  return env_->Step(action.cast<float>().cast<double>(), /*render=*/false);
}

}  // namespace mtp::tasks
