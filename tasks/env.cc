#include "tasks/env.h"

#include <cmath>

#include "common/config_fields.h"
#include "common/error.h"
#include "tasks/registry.h"

namespace mtp::tasks {

std::vector<std::string> ConditionNames() { return sim::KnownConditions(); }

void EnvConfig::Describe(ConfigFields* f) {
  f->Add("task", &task);
  f->Add("control_mode", &control_mode);
  f->Add("condition", &condition);
  f->Section("world", &world);
}

void EnvConfig::Validate() const {
  MakeTask(task);  // throws InputError listing known tasks
  if (!control_mode.empty()) {
    const auto modes = sim::ControllerModes();
    if (std::find(modes.begin(), modes.end(), control_mode) == modes.end()) {
      throw InputError(UnknownName("control mode", control_mode, modes, "env.control_mode"));
    }
  }
  const auto conds = ConditionNames();
  if (std::find(conds.begin(), conds.end(), condition) == conds.end()) {
    throw InputError(UnknownName("condition", condition, conds, "env.condition"));
  }
  world.Validate();
}

Eigen::VectorXd EnvObservation::AgentState() const {
  Eigen::VectorXd s(qpos.size() + qvel.size() + tcp_pose.size() + goal_pos.size());
  s << qpos, qvel, tcp_pose, goal_pos;
  return s;
}

Env::Env(const EnvConfig& config, sim::Renderer* renderer) : config_(config), renderer_(renderer) {
  config_.Validate();
  task_ = MakeTask(config_.task);
  control_mode_ =
      config_.control_mode.empty() ? task_->default_control_mode() : config_.control_mode;
  world_ = std::make_unique<sim::World>(config_.world);
  task_->Load(*world_);
  controller_ = sim::MakeController(control_mode_);
  rendered_scene_ = world_->scene();
  if (renderer_ != nullptr) {
    renderer_->SetScene(rendered_scene_);
  }
}

Env::~Env() = default;

int Env::action_dim() const { return controller_->action_dim(); }

EnvObservation Env::Reset(std::uint64_t seed, int episode) {
  seed_ = seed;
  std::mt19937_64 rng(seed);
  task_->Initialize(*world_, rng);
  if (renderer_ != nullptr) PreparePerturbation(episode);
  // Canonicalise: a state restored by SetState() must continue bit-identically to this one, so
  // the episode starts from exactly such a restored state (contact caches cleared).
  reset_state_ = world_->GetState();
  world_->SetState(reset_state_);
  controller_->Reset(world_->robot());
  elapsed_steps_ = 0;
  return Observe();
}

StepResult Env::Step(const Eigen::VectorXd& action, bool render) {
  if (action.size() != controller_->action_dim())
    throw InputError(Msg("action has ", action.size(), " values, control mode '", control_mode_,
                         "' expects ", controller_->action_dim()));
  for (int i = 0; i < action.size(); ++i)
    if (!std::isfinite(action[i]))
      throw InputError(Msg("action[", i, "] is not finite (", action[i], ")"));
  controller_->SetAction(action, world_->robot());
  world_->StepControl();
  ++elapsed_steps_;
  StepResult r;
  r.flags = task_->Evaluate(*world_);
  task_->Update(*world_, r.flags);
  r.reward = task_->DenseReward(r.flags);
  r.normalized_reward = r.reward / task_->max_reward();
  r.success = r.flags.success();
  r.truncated = elapsed_steps_ >= task_->max_episode_steps();
  r.elapsed_steps = elapsed_steps_;
  r.obs = Observe(render);
  return r;
}

Flags Env::Evaluate() const { return task_->Evaluate(*world_); }

EnvObservation Env::Observe(bool render) {
  EnvObservation o;
  const sim::Robot& robot = world_->robot();
  o.qpos = robot.qpos();
  o.qvel = robot.qvel();
  o.tcp_pose = PoseVector(robot.tcp_pose());
  if (task_->goal_in_observation()) o.goal_pos = task_->Goal(*world_).value();
  if (render && renderer_ != nullptr) o.rgb = RenderCamera(task_->policy_camera());
  return o;
}

std::vector<Eigen::Vector3d> DistractorKeepOut(const sim::World& world) {
  std::vector<Eigen::Vector3d> keep_out;
  for (int a = 0; a < world.num_actors(); ++a) keep_out.push_back(world.ActorPose(a).p);
  keep_out.push_back(world.robot().base_pose().p);
  return keep_out;
}

void Env::PreparePerturbation(int episode) {
  if (config_.condition == "clean") {
    perturbation_ = sim::VisualPerturbation();
    perturbation_.condition = "clean";
    return;
  }
  world_->ScenePosesInto(&poses_);  // the episode's first frame: the robot at rest
  perturbation_ = sim::MakePerturbation(config_.condition, episode, seed_, world_->scene(), poses_,
                                        DistractorKeepOut(*world_), task_->policy_camera());
  // The distractors are render-only bodies: the scene is re-uploaded when they change.
  if (!perturbation_.extra_bodies.empty() || scene_has_extras_) {
    sim::SceneDescription scene = world_->scene();
    perturbation_.AddBodiesTo(&scene);
    renderer_->SetScene(scene);
    rendered_scene_ = scene;
    scene_has_extras_ = !perturbation_.extra_bodies.empty();
  }
}

cv::Mat Env::RenderCamera(const sim::Camera& camera) {
  MTP_CHECK(renderer_ != nullptr, "RenderCamera needs a renderer");
  world_->ScenePosesInto(&poses_);
  perturbation_.AddPosesTo(&poses_);
  sim::RenderRequest req;
  sim::RenderOutput out;
  renderer_->Render(poses_, camera, perturbation_.lights, req, &out);
  perturbation_.PostProcess(&out.rgb);
  return out.rgb;
}

void Env::RenderPolicyCamera(const sim::RenderRequest& request, sim::RenderOutput* out,
                             sim::ScenePoses* poses) {
  MTP_CHECK(renderer_ != nullptr, "RenderPolicyCamera needs a renderer");
  world_->ScenePosesInto(poses);
  perturbation_.AddPosesTo(poses);
  renderer_->Render(*poses, task_->policy_camera(), perturbation_.lights, request, out);
  if (request.rgb) perturbation_.PostProcess(&out->rgb);
}

EnvState Env::GetState() const {
  EnvState s;
  s.world = world_->GetState();
  s.task = task_->EpisodeState();
  s.elapsed_steps = elapsed_steps_;
  return s;
}

void Env::SetState(const EnvState& state) {
  if (static_cast<int>(state.world.actors.size()) != world_->num_actors())
    throw InputError(Msg("env state has ", state.world.actors.size(), " actors, task '",
                         task_->name(), "' has ", world_->num_actors()));
  world_->SetState(state.world);
  task_->SetEpisodeState(state.task);
  controller_->Reset(world_->robot());
  elapsed_steps_ = state.elapsed_steps;
}

}  // namespace mtp::tasks
