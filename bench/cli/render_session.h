// What `mtpbench render` and `mtpbench video` draw: an episode of a task (tasks::Env driven by the
// task's scripted expert) or a bare physics scene (sim::World, "default" scene of `mtpbench env`
// driven by a fixed action), seen through a Renderer with a visual perturbation applied.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "sim/controller.h"
#include "sim/render/gt_flow.h"
#include "sim/render/perturbation.h"
#include "sim/render/renderer.h"
#include "sim/world.h"
#include "tasks/demos.h"
#include "tasks/env.h"

namespace mtp::cli {

struct RenderSessionOptions {
  std::string task;   // a task name, or
  std::string scene;  // a physics scene name ("default"); exactly one of the two
  uint64_t seed = 0;  // episode seed (task randomisation, arm noise, distractor poses)
  std::string condition = "clean";
  int episode = 0;              // episode index (saturation_jitter's factor is episode mod 10)
  std::string device = "auto";  // EGL device (RendererConfig::device)
};

class RenderSession {
 public:
  // Throws InputError for an unknown task / scene / condition, SystemError without EGL.
  explicit RenderSession(const RenderSessionOptions& options);
  ~RenderSession();

  // One control step: the expert's action (task) or a fixed +x TCP motion (scene). Returns
  // false once the episode has reached its step limit (nothing is stepped then).
  bool Step();
  int steps() const { return steps_; }
  bool success() const { return success_; }

  sim::Camera policy_camera() const;
  sim::Camera human_camera() const;
  // Renders the current state under the condition (lights, distractors, saturation).
  void Render(const sim::Camera& camera, const sim::RenderRequest& request, sim::RenderOutput* out);
  // The rendered scene (world scene + distractors) and its current poses.
  const sim::SceneDescription& scene() const { return scene_; }
  void Poses(sim::ScenePoses* poses) const;
  sim::Renderer& renderer() { return *renderer_; }

 private:
  const sim::World& world() const;
  RenderSessionOptions options_;
  std::unique_ptr<sim::Renderer> renderer_;
  std::unique_ptr<tasks::Env> env_;  // task path
  std::unique_ptr<tasks::ExpertRunner> expert_;
  std::unique_ptr<sim::World> world_;  // scene path
  std::unique_ptr<sim::Controller> controller_;
  sim::VisualPerturbation perturbation_;
  sim::SceneDescription scene_;
  int steps_ = 0, max_steps_ = 0;
  bool success_ = false;
};

}  // namespace mtp::cli
