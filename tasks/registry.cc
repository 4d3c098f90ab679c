#include "tasks/registry.h"

#include "common/config_fields.h"
#include "common/error.h"
#include "tasks/lift_peg_upright/lift_peg_upright.h"
#include "tasks/poke_cube/poke_cube.h"
#include "tasks/pull_cube/pull_cube.h"
#include "tasks/push_cube/push_cube.h"
#include "tasks/roll_ball/roll_ball.h"

namespace mtp::tasks {

namespace {
struct Entry {
  const char* name;
  std::unique_ptr<Task> (*make)();
};

template <typename T>
std::unique_ptr<Task> Make() {
  return std::make_unique<T>();
}

// The registry: one line per task.
const Entry kTasks[] = {
    {"PushCube", &Make<PushCube>}, {"PullCube", &Make<PullCube>},
    {"PokeCube", &Make<PokeCube>}, {"LiftPegUpright", &Make<LiftPegUpright>},
    {"RollBall", &Make<RollBall>},
};
}  // namespace

std::vector<std::string> TaskNames() {
  std::vector<std::string> names;
  for (const auto& e : kTasks) names.push_back(e.name);
  return names;
}

std::unique_ptr<Task> MakeTask(const std::string& name) {
  std::string n = name;
  if (n.size() > 3 && n.compare(n.size() - 3, 3, "-v1") == 0) n.resize(n.size() - 3);
  for (const auto& e : kTasks)
    if (n == e.name) return e.make();
  throw InputError(UnknownName("task", name, TaskNames(), "", "tasks"));
}

}  // namespace mtp::tasks
