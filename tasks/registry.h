// The explicit task registry (as mujoco_mpc's GetTasks()): tests and benchmarks loop over
// TaskNames(), so a new task is covered by adding one line to registry.cc.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "tasks/task.h"

namespace mtp::tasks {

// "PushCube", "PullCube", "PokeCube", "LiftPegUpright", "RollBall".
std::vector<std::string> TaskNames();
// A fresh task by name; also accepts ManiSkill's env id ("PushCube-v1"). Throws InputError
// listing the known names for an unknown one.
std::unique_ptr<Task> MakeTask(const std::string& name);

}  // namespace mtp::tasks
