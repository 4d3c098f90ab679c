// The task interface: a task loads its objects into a sim::World once,
// randomises each episode from a caller-seeded generator, evaluates named flags (success and
// helpers; success logic lives in Evaluate() only), builds its dense reward from those flags,
// exposes privileged state for experts/rewards/tests, and names its cameras.
//
// Helpers shared by the five tasks (robot rest pose, grasp test, goal marker, reward shaping)
// live here too, so every task uses one implementation of each.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "sim/render/renderer.h"
#include "sim/world.h"

namespace mtp::tasks {

// One named evaluation result: a boolean flag or a number (distance, angle, ...).
struct Flag {
  std::string name;
  double value = 0.0;
  bool is_bool = false;
};

// Ordered name -> bool/number map returned by Task::Evaluate(). Always contains "success".
class Flags {
 public:
  void SetBool(const std::string& name, bool value);
  void SetNumber(const std::string& name, double value);
  // Aborts (MTP_CHECK) if the flag is absent or of the other kind: callers are the task's own
  // code, so a missing name is a programming error.
  bool Bool(const std::string& name) const;
  double Number(const std::string& name) const;
  bool Has(const std::string& name) const;
  bool success() const { return Bool("success"); }
  // {"success": true, "cube_to_goal_dist": 0.05, ...}
  nlohmann::json ToJson() const;

 private:
  const Flag* Find(const std::string& name) const;
  std::vector<Flag> items_;
};

// A named vector of privileged state, e.g. {"goal_pos", (x, y, z)} or {"obj_pose", 7 values}.
struct NamedState {
  std::string name;
  Eigen::VectorXd value;
};

// Forward declaration: each task folder provides its scripted expert.
class Expert;

// A task's fixed numbers (ManiSkill's), held by the Task base.
struct TaskInfo {
  std::string name;  // "PushCube", "PullCube", ... (ManiSkill's env id is name + "-v1")
  int max_episode_steps = 50;
  double max_reward = 1.0;    // the dense reward of a success
  sim::Camera policy_camera;  // the policy's image (ManiSkill's base_camera)
  sim::Camera human_camera;   // videos (ManiSkill's render camera)
  std::string default_control_mode = "pd_ee_delta_pos";
};

class Task {
 public:
  explicit Task(TaskInfo info) : info_(std::move(info)) {}
  virtual ~Task() = default;

  const std::string& name() const { return info_.name; }
  std::string env_id() const { return name() + "-v1"; }
  int max_episode_steps() const { return info_.max_episode_steps; }
  const std::string& default_control_mode() const { return info_.default_control_mode; }
  double max_reward() const { return info_.max_reward; }
  const sim::Camera& policy_camera() const { return info_.policy_camera; }
  const sim::Camera& human_camera() const { return info_.human_camera; }

  // Adds the task's actors to the world and resolves their ids (set-up time, once).
  virtual void Load(sim::World& world) = 0;
  // Places robot and objects for a new episode from `rng`. Resets
  // any per-episode task state (e.g. RollBall's "reached" latch).
  virtual void Initialize(sim::World& world, std::mt19937_64& rng) = 0;
  // Success and helper flags of the current world state.
  virtual Flags Evaluate(const sim::World& world) const = 0;
  // Called once per control step after Evaluate(), for tasks whose reward latches state.
  virtual void Update(const sim::World& /*world*/, const Flags& /*flags*/) {}
  // ManiSkill's dense reward from the flags (Evaluate() puts every quantity it needs there);
  // success gives max_reward().
  virtual double DenseReward(const Flags& flags) const = 0;
  double NormalizedReward(const Flags& flags) const { return DenseReward(flags) / max_reward(); }

  // Privileged state for experts, rewards and tests (never for learned policies).
  virtual std::vector<NamedState> PrivilegedState(const sim::World& world) const = 0;
  // World position of the goal marker, if the task has one.
  virtual std::optional<Eigen::Vector3d> Goal(const sim::World& /*world*/) const { return {}; }
  // Whether goal_pos is part of the policy's agent state (PullCube, as in ManiSkill).
  virtual bool goal_in_observation() const { return false; }

  // Per-episode task state beyond the world (e.g. a latch), for exact save/restore.
  virtual std::vector<double> EpisodeState() const { return {}; }
  virtual void SetEpisodeState(const std::vector<double>& /*state*/) {}

  // The task's scripted expert (its default control mode).
  virtual std::unique_ptr<Expert> MakeExpert() const = 0;

 private:
  TaskInfo info_;
};

// A closed-loop scripted expert using privileged state. Reset() starts an episode with its own
// seeded variation; Act() returns one action in the task's default control mode.
class Expert {
 public:
  virtual ~Expert() = default;
  virtual void Reset(const sim::World& world, std::mt19937_64& rng) = 0;
  virtual Eigen::VectorXd Act(const sim::World& world) = 0;
};

// ---- Shared helpers -------------------------------------------------------------------------

// ManiSkill's shaping t(x) = 1 - tanh(x).
inline double ShapedReward(double x) { return 1.0 - std::tanh(x); }

// Sets the robot base and teleports it to the rest pose (sim::RestQpos) + N(0, 0.02) on the 7
// arm joints, fingers exactly 0.04 (ManiSkill's robot_init_qpos_noise).
void InitializeRobot(sim::World& world, std::mt19937_64& rng, const sim::Pose& base);

// Grasp test of ManiSkill's Panda.is_grasping: each finger touches `actor` with a total
// normal force >= min_force (N), directed within max_angle_deg of that finger's closing
// direction.
bool IsGrasping(const sim::World& world, sim::ActorId actor, double min_force = 0.5,
                double max_angle_deg = 85.0);
// Whether every arm joint speed is <= threshold (rad/s), ManiSkill's is_static on the arm.
bool IsRobotStatic(const sim::World& world, double threshold = 0.2);

// A visual-only target disc of `radius` (ShapeType::kTarget) at z = 0.001.
sim::ActorSpec GoalMarkerSpec(const std::string& name, double radius);
// A dynamic box actor of half extents `half` and colour.
sim::ActorSpec BoxSpec(const std::string& name, const Eigen::Vector3d& half, sim::Color color);
// Colour from 0..255 components.
sim::Color Rgb255(double r, double g, double b);

// Uniform draw in [lo, hi).
double Uniform(std::mt19937_64& rng, double lo, double hi);
// Yaw of a pose (rotation about world z of its x axis).
double Yaw(const Eigen::Quaterniond& q);
// Wraps an angle to (-pi, pi].
double WrapAngle(double a);
// Pose as 7 values (x, y, z, qw, qx, qy, qz).
Eigen::VectorXd PoseVector(const sim::Pose& pose);

// The two default cameras.
sim::Camera MakeCamera(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, int size,
                       double fovy);

}  // namespace mtp::tasks
