// Env = Task + World + Controller + (optional) Renderer + visual perturbation condition: the
// unit the experts, the dataset writer, the evaluation runner and the CLI step (
// "The main path a datum walks"). Without a renderer the observation's rgb is empty, so code
// that needs no pixels (tests, experts, replay) runs without a GL context.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "sim/controller.h"
#include "sim/render/perturbation.h"
#include "sim/render/renderer.h"
#include "sim/world.h"
#include "tasks/task.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::tasks {

// The visual conditions (sim::KnownConditions()); "clean" is unperturbed.
std::vector<std::string> ConditionNames();

struct EnvConfig {
  std::string task = "PushCube";
  std::string control_mode;         // "" = the task's default control mode
  std::string condition = "clean";  // visual perturbation (see ConditionNames())
  sim::WorldConfig world;
  // Throws InputError naming the bad field (unknown task, control mode or condition).
  void Validate() const;
  void Describe(ConfigFields* f);  // its fields for YAML (common/config_fields.h)
};

// What the env observes at a step: what a policy sees, nothing privileged (the policy side's
// input is policy::Observation, built from a window of these).
struct EnvObservation {
  cv::Mat rgb;               // 128 x 128 CV_8UC3 RGB from the policy camera; empty w/o renderer
  Eigen::VectorXd qpos;      // 9
  Eigen::VectorXd qvel;      // 9
  Eigen::VectorXd tcp_pose;  // 7: x, y, z, qw, qx, qy, qz (world frame)
  Eigen::VectorXd goal_pos;  // 3 for tasks whose agent state includes the goal, else empty
  // qpos, qvel, tcp_pose (, goal_pos) concatenated: 25 or 28 values.
  Eigen::VectorXd AgentState() const;
};

struct StepResult {
  EnvObservation obs;
  double reward = 0.0;             // dense reward
  double normalized_reward = 0.0;  // reward / task max reward
  Flags flags;
  bool success = false;
  bool truncated = false;  // elapsed steps reached max_episode_steps
  int elapsed_steps = 0;
};

// Everything needed to continue an episode exactly: world state, task episode state (latches)
// and the step counter.
struct EnvState {
  sim::WorldState world;
  std::vector<double> task;
  int elapsed_steps = 0;
  bool operator==(const EnvState& o) const {
    return world == o.world && task == o.task && elapsed_steps == o.elapsed_steps;
  }
};

// The points distractors of a perturbed condition keep clear of and never hide
// (sim::MakePerturbation's keep_out): every actor of `world` (task objects, goal) and the robot
// base.
std::vector<Eigen::Vector3d> DistractorKeepOut(const sim::World& world);

class Env {
 public:
  // `renderer` is borrowed (may be null: no pixels) and must outlive the Env; the Env uploads
  // its scene to it once.
  explicit Env(const EnvConfig& config, sim::Renderer* renderer = nullptr);
  ~Env();

  // Starts an episode from `seed` (the task's randomisation draws from mt19937_64(seed)).
  // `episode` is the episode's index within its evaluation cell: perturbations that vary per
  // episode (saturation_jitter's factor) use it; distractor placement uses the seed.
  EnvObservation Reset(std::uint64_t seed, int episode = 0);
  // One control step (1 / 20 s). Throws InputError for a wrong-length or non-finite action.
  // With `render` false the observation's rgb is left empty (RenderCamera() draws it later).
  StepResult Step(const Eigen::VectorXd& action, bool render = true);
  // The observation of the current state (renders if a renderer is attached and `render`).
  EnvObservation Observe(bool render = true);
  Flags Evaluate() const;

  EnvState GetState() const;
  // The world state the current episode started from, exactly as it was set at Reset() (a
  // GetState() read-back can differ in the last bit of a quaternion, so datasets store this).
  const sim::WorldState& reset_state() const { return reset_state_; }
  // Restores a state saved by GetState() (same task); the controller is re-initialised.
  void SetState(const EnvState& state);

  const EnvConfig& config() const { return config_; }
  const std::string& control_mode() const { return control_mode_; }
  int action_dim() const;
  int elapsed_steps() const { return elapsed_steps_; }
  int max_episode_steps() const { return task_->max_episode_steps(); }
  std::uint64_t seed() const { return seed_; }
  Task& task() { return *task_; }
  const Task& task() const { return *task_; }
  sim::World& world() { return *world_; }
  const sim::World& world() const { return *world_; }
  // Renders the given camera (e.g. the task's human camera) under the env's condition.
  cv::Mat RenderCamera(const sim::Camera& camera);
  // Renders the policy camera under the env's condition with `request` (the rgb post-processed
  // as Observe() does) and returns the body poses drawn; with rendered_scene() this is what
  // sim::ComputeGtFlow needs (ground-truth flow between two policy frames).
  void RenderPolicyCamera(const sim::RenderRequest& request, sim::RenderOutput* out,
                          sim::ScenePoses* poses);
  // The scene the renderer holds for this env: the world's scene plus this episode's
  // distractor bodies.
  const sim::SceneDescription& rendered_scene() const { return rendered_scene_; }
  // This episode's visual perturbation (lights, render-only bodies, image post-process).
  const sim::VisualPerturbation& perturbation() const { return perturbation_; }

 private:
  // Builds this episode's perturbation (after the task placed its objects).
  void PreparePerturbation(int episode);
  EnvConfig config_;
  std::string control_mode_;
  std::unique_ptr<Task> task_;
  std::unique_ptr<sim::World> world_;
  std::unique_ptr<sim::Controller> controller_;
  sim::Renderer* renderer_ = nullptr;
  sim::VisualPerturbation perturbation_;  // of the current episode (lights, extras, post-process)
  bool scene_has_extras_ = false;         // the renderer's scene includes distractor bodies
  sim::SceneDescription rendered_scene_;  // what the renderer holds
  sim::ScenePoses poses_;
  int elapsed_steps_ = 0;
  std::uint64_t seed_ = 0;
  sim::WorldState reset_state_;
};

}  // namespace mtp::tasks
