// `mtpbench env`: reset a scene, step it with actions from a file (or zero actions) and print the
// state after every control step as one JSON object per line (ManiSkill-style state layout).
//
//   mtpbench env --scene default --seed 3 --actions acts.csv --json
//
// Scenes (sim/default_scene.h): "default" = the Panda at its rest pose (+ N(0, 0.02) arm noise
// from the seed) and one blue cube (edge 4 cm) on the table at a seeded position. Or a task:
//
//   mtpbench env --task PushCube --seed 3 --actions acts.csv --json
//
// resets the task from the seed (its default control mode unless --control-mode is given) and
// adds to every JSON line: success, reward, normalized_reward, flags (name -> bool or number)
// and goal (where the task has one).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "bench/cli/commands.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "sim/controller.h"
#include "sim/default_scene.h"
#include "sim/world.h"
#include "tasks/env.h"
#include "tasks/registry.h"

namespace mtp::cli {
namespace {

struct EnvOptions {
  std::string scene = "default";
  std::string task;  // "" = use the scene
  bool control_mode_given = false;
  uint64_t seed = 0;
  std::string actions_file;
  int steps = -1;  // -1: number of action lines, or 20 without an actions file
  std::string control_mode = "pd_ee_delta_pos";
  std::string urdf;
  bool json = false;
};

// Reads one action per line (comma separated); blank lines and lines starting with '#' are
// skipped. Throws InputError naming the file, line and value for anything malformed.
std::vector<Eigen::VectorXd> ReadActions(const std::string& path, int dim) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(Msg("actions file '", path, "' is a folder"));
  std::ifstream in(path);
  if (!in) throw InputError(Msg("actions file '", path, "': cannot open"));
  std::vector<Eigen::VectorXd> actions;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos ||
        line[line.find_first_not_of(" \t")] == '#')
      continue;
    std::vector<double> values;
    std::stringstream ss(line);
    std::string field;
    while (std::getline(ss, field, ',')) {
      const size_t b = field.find_first_not_of(" \t\r");
      const size_t e = field.find_last_not_of(" \t\r");
      const std::string tok = b == std::string::npos ? "" : field.substr(b, e - b + 1);
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (tok.empty() || end != tok.c_str() + tok.size())
        throw InputError(Msg("actions file '", path, "' line ", line_no, " value ", values.size(),
                             ": '", tok, "' is not a number"));
      if (!std::isfinite(v))
        throw InputError(Msg("actions file '", path, "' line ", line_no, " value ", values.size(),
                             " is ", tok, " (must be finite)"));
      values.push_back(v);
    }
    if (static_cast<int>(values.size()) != dim)
      throw InputError(Msg("actions file '", path, "' line ", line_no, ": expected ", dim,
                           " comma-separated values, got ", values.size()));
    actions.push_back(Eigen::Map<Eigen::VectorXd>(values.data(), dim));
  }
  if (actions.empty()) throw InputError(Msg("actions file '", path, "' holds no actions"));
  return actions;
}

std::vector<double> ToVector(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

}  // namespace

// One control step's state as a JSON object: step, qpos, qvel, tcp_pose, actors (name -> 13).
nlohmann::json StepJson(int step, const sim::World& world) {
  nlohmann::json j;
  j["step"] = step;
  j["qpos"] = ToVector(world.robot().qpos());
  j["qvel"] = ToVector(world.robot().qvel());
  const auto tcp = world.robot().tcp_pose().ToArray();
  j["tcp_pose"] = std::vector<double>(tcp.begin(), tcp.end());
  const sim::WorldState s = world.GetState();
  nlohmann::json actors = nlohmann::json::object();
  for (int i = 0; i < world.num_actors(); ++i)
    actors[world.actor_name(i)] = std::vector<double>(s.actors[i].begin(), s.actors[i].end());
  j["actors"] = actors;
  return j;
}

// `mtpbench env --task NAME`: the same stepping through tasks::Env, with the task's flags.
void RunTaskEnv(const EnvOptions& o) {
  tasks::EnvConfig cfg;
  cfg.task = o.task;
  if (o.control_mode_given) cfg.control_mode = o.control_mode;
  if (!o.urdf.empty()) cfg.world.robot_urdf = o.urdf;
  tasks::Env env(cfg, nullptr);  // validates task (listing the known ones) and control mode
  const int dim = env.action_dim();
  std::vector<Eigen::VectorXd> actions;
  if (!o.actions_file.empty()) actions = ReadActions(o.actions_file, dim);
  int steps = o.steps;
  if (steps < 0) steps = o.actions_file.empty() ? 20 : static_cast<int>(actions.size());
  if (!o.actions_file.empty() && steps > static_cast<int>(actions.size()))
    throw InputError(Msg("--steps ", steps, " exceeds the ", actions.size(), " actions in '",
                         o.actions_file, "'"));
  env.Reset(o.seed);
  Eigen::VectorXd hold = Eigen::VectorXd::Zero(dim);
  if (env.control_mode() == "pd_joint_pos") hold.head<7>() = env.world().robot().qpos().head<7>();
  hold[dim - 1] = 1;  // gripper open
  auto emit = [&](int step, const tasks::Flags& flags, double reward) {
    if (o.json) {
      nlohmann::json j = StepJson(step, env.world());
      j["task"] = env.task().name();
      j["control_mode"] = env.control_mode();
      j["success"] = flags.success();
      j["reward"] = reward;
      j["normalized_reward"] = reward / env.task().max_reward();
      j["flags"] = flags.ToJson();
      if (const auto g = env.task().Goal(env.world())) j["goal"] = {g->x(), g->y(), g->z()};
      std::cout << j.dump() << "\n";
    } else {
      const auto tcp = env.world().robot().tcp_pose().p;
      std::cout << "step " << step << " tcp " << tcp.x() << " " << tcp.y() << " " << tcp.z()
                << " success " << flags.success() << " reward " << reward << "\n";
    }
  };
  const tasks::Flags f0 = env.Evaluate();
  emit(0, f0, env.task().DenseReward(f0));
  for (int s = 0; s < steps; ++s) {
    const Eigen::VectorXd& a = actions.empty() ? hold : actions[s];
    tasks::StepResult r;
    try {
      r = env.Step(a);
    } catch (const InputError& e) {
      throw InputError(Msg("step ", s + 1, ": ", e.what()));
    }
    emit(s + 1, r.flags, r.reward);
  }
  std::cout.flush();
}

void RunEnv(const EnvOptions& o) {
  if (!o.task.empty()) {
    RunTaskEnv(o);
    return;
  }
  auto controller = sim::MakeController(o.control_mode);  // validates the mode first
  std::vector<Eigen::VectorXd> actions;
  if (!o.actions_file.empty()) actions = ReadActions(o.actions_file, controller->action_dim());
  int steps = o.steps;
  if (steps < 0) steps = o.actions_file.empty() ? 20 : static_cast<int>(actions.size());
  if (!o.actions_file.empty() && steps > static_cast<int>(actions.size()))
    throw InputError(Msg("--steps ", steps, " exceeds the ", actions.size(), " actions in '",
                         o.actions_file, "'"));
  sim::WorldConfig cfg;
  if (!o.urdf.empty()) cfg.robot_urdf = o.urdf;
  sim::World world(cfg);
  sim::BuildScene(o.scene, o.seed, &world);
  controller->Reset(world.robot());
  Eigen::VectorXd hold = Eigen::VectorXd::Zero(controller->action_dim());
  if (o.control_mode == "pd_joint_pos") hold.head<7>() = world.robot().qpos().head<7>();
  hold[hold.size() - 1] = 1;  // gripper open
  auto emit = [&](int step) {
    if (o.json) {
      std::cout << StepJson(step, world).dump() << "\n";
    } else {
      const auto tcp = world.robot().tcp_pose().p;
      std::cout << "step " << step << " tcp " << tcp.x() << " " << tcp.y() << " " << tcp.z()
                << "\n";
    }
  };
  emit(0);
  for (int s = 0; s < steps; ++s) {
    const Eigen::VectorXd& a = actions.empty() ? hold : actions[s];
    try {
      controller->SetAction(a, world.robot());
    } catch (const InputError& e) {
      throw InputError(Msg("step ", s + 1, ": ", e.what()));
    }
    world.StepControl();
    emit(s + 1);
  }
  std::cout.flush();
}

void AddEnvCommand(CLI::App& app) {
  auto opts = std::make_shared<EnvOptions>();
  auto* cmd =
      app.add_subcommand("env", "Reset a scene, apply actions, print the state per control step");
  auto* scene =
      cmd->add_option("--scene", opts->scene,
                      "scene: " + JoinNames(sim::SceneNames()) + " (the robot and one cube)");
  cmd->add_option("--task", opts->task,
                  "a task instead of a scene: " + JoinNames(tasks::TaskNames()))
      ->excludes(scene);
  cmd->add_option("--seed", opts->seed, "seed for the reset randomisation")->check(kSeedValue);
  cmd->add_option("--actions", opts->actions_file, "file with one comma-separated action per line");
  cmd->add_option("--steps", opts->steps, "control steps (default: all actions, or 20)")
      ->check(CLI::Range(0, 1000000));
  auto* mode =
      cmd->add_option("--control-mode", opts->control_mode,
                      "pd_ee_delta_pos, pd_ee_delta_pose, pd_joint_delta_pos, pd_joint_pos "
                      "(default: pd_ee_delta_pos, or the task's default mode)");
  cmd->add_option(
      "--urdf", opts->urdf,
      "robot URDF (default: the world's, assets/robots/panda/panda_franka_fingers.urdf)");
  cmd->add_flag("--json", opts->json, "one JSON object per control step");
  cmd->callback([opts, mode] {
    opts->control_mode_given = mode->count() > 0;
    RunEnv(*opts);
  });
}

}  // namespace mtp::cli
