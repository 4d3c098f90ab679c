#include "bench/cli/render_session.h"

#include "common/error.h"
#include "sim/default_scene.h"
#include "tasks/demos.h"

namespace mtp::cli {

namespace {

constexpr int kSceneSteps = 50;  // episode length of the bare physics scene

}  // namespace

RenderSession::RenderSession(const RenderSessionOptions& o) : options_(o) {
  if (o.task.empty() == o.scene.empty())
    throw InputError("give exactly one of --task NAME or --scene NAME");
  if (o.episode < 0) throw InputError(Msg("--episode must be >= 0, got ", o.episode));
  sim::RendererConfig rc;
  rc.device = o.device;
  if (!o.task.empty()) {
    tasks::EnvConfig cfg;
    cfg.task = o.task;
    cfg.condition = o.condition;
    cfg.Validate();  // names an unknown task / condition before any EGL work
    env_ = std::make_unique<tasks::Env>(cfg, nullptr);  // pixels come from this session
    expert_ = std::make_unique<tasks::ExpertRunner>(*env_, o.seed);  // the dataset's episode
    max_steps_ = env_->max_episode_steps();
  } else {
    world_ = std::make_unique<sim::World>();
    sim::BuildScene(o.scene, o.seed, world_.get());
    controller_ = sim::MakeController("pd_ee_delta_pos");
    controller_->Reset(world_->robot());
    max_steps_ = kSceneSteps;
  }
  sim::ScenePoses rest;  // the episode's first frame: the robot at rest
  world().ScenePosesInto(&rest);
  perturbation_ = sim::MakePerturbation(o.condition, o.episode, o.seed, world().scene(), rest,
                                        tasks::DistractorKeepOut(world()), policy_camera());
  scene_ = world().scene();
  perturbation_.AddBodiesTo(&scene_);
  renderer_ = sim::Renderer::Create(rc);
  renderer_->SetScene(scene_);
}

RenderSession::~RenderSession() = default;

const sim::World& RenderSession::world() const { return env_ ? env_->world() : *world_; }

bool RenderSession::Step() {
  if (steps_ >= max_steps_) return false;
  if (env_) {
    success_ = expert_->Step().success || success_;
  } else {
    Eigen::VectorXd a(4);
    a << 0.5, 0.0, 0.0, 1.0;  // TCP +x at half speed, gripper open
    controller_->SetAction(a, world_->robot());
    world_->StepControl();
  }
  ++steps_;
  return true;
}

sim::Camera RenderSession::policy_camera() const {
  if (env_) return env_->task().policy_camera();
  return sim::Camera{};  // PushCube's base camera, for the default scene
}

sim::Camera RenderSession::human_camera() const {
  if (env_) return env_->task().human_camera();
  sim::Camera c;
  c.eye = Eigen::Vector3d(0.6, 0.7, 0.6);
  c.target = Eigen::Vector3d(0, 0, 0.35);
  c.width = c.height = 512;
  c.fovy = 1.0;
  return c;
}

void RenderSession::Poses(sim::ScenePoses* poses) const {
  world().ScenePosesInto(poses);
  perturbation_.AddPosesTo(poses);
}

void RenderSession::Render(const sim::Camera& camera, const sim::RenderRequest& request,
                           sim::RenderOutput* out) {
  sim::ScenePoses poses;
  Poses(&poses);
  renderer_->Render(poses, camera, perturbation_.lights, request, out);
  if (request.rgb) perturbation_.PostProcess(&out->rgb);
}

}  // namespace mtp::cli
