// `mtpbench video`: an MP4 of one scripted-expert episode, the 512 x 512 human camera beside the
// policy camera (upscaled with nearest-neighbour so its pixels stay visible), one frame per
// control step (20 fps = real time), under an optional visual condition.
//
//   mtpbench video --task PushCube --seed 3 --out ep.mp4 [--condition red_light]
#include <spdlog/spdlog.h>

#include "bench/cli/commands.h"
#include "bench/cli/render_session.h"
#include "bench/eval/video.h"
#include "common/error.h"
#include "common/files.h"

namespace mtp::cli {
namespace {

struct VideoArgs {
  RenderSessionOptions session;
  std::string out;
  double fps = 20.0;
  int extra_steps = 5;  // frames kept after the first success
};

// Human view | policy view of the session's current state.
cv::Mat ComposeFrame(RenderSession& s, const sim::Camera& human, const sim::Camera& policy) {
  sim::RenderOutput a, b;
  s.Render(human, {}, &a);
  s.Render(policy, {}, &b);
  return eval::SideBySideFrame(a.rgb, b.rgb);
}

void RunVideo(const VideoArgs& a) {
  if (!(a.fps > 0 && a.fps <= 240)) throw InputError(Msg("--fps must be in (0, 240], got ", a.fps));
  if (a.extra_steps < 0) throw InputError(Msg("--extra-steps must be >= 0, got ", a.extra_steps));
  CheckOutputFile(a.out, Msg("--out '", a.out, "'"));
  RenderSession s(a.session);
  const sim::Camera human = s.human_camera(), policy = s.policy_camera();
  eval::Mp4Writer writer(a.out, a.fps);
  writer.Write(ComposeFrame(s, human, policy));
  int success_step = -1;
  while (s.Step()) {
    writer.Write(ComposeFrame(s, human, policy));
    if (s.success() && success_step < 0) success_step = s.steps();
    if (success_step >= 0 && s.steps() >= success_step + a.extra_steps) break;
  }
  writer.Close();
  spdlog::info("video: {} frames ({} steps, {}) -> {}", s.steps() + 1, s.steps(),
               success_step >= 0 ? "success at step " + std::to_string(success_step) : "no success",
               a.out);
}

}  // namespace

void AddVideoCommand(CLI::App& app) {
  auto args = std::make_shared<VideoArgs>();
  auto* cmd =
      app.add_subcommand("video", "MP4 of a scripted-expert episode: human | policy camera");
  auto* task = cmd->add_option("--task", args->session.task, "task name (PushCube, ...)");
  auto* scene = cmd->add_option("--scene", args->session.scene, "physics scene name (default)");
  task->excludes(scene);
  cmd->add_option("--seed", args->session.seed, "episode seed")->required()->check(kSeedValue);
  cmd->add_option("--condition", args->session.condition, "visual condition")
      ->capture_default_str();
  cmd->add_option("--episode", args->session.episode, "episode index (saturation factor)")
      ->capture_default_str();
  cmd->add_option("--device", args->session.device, "EGL device")->capture_default_str();
  cmd->add_option("--fps", args->fps, "frames per second")->capture_default_str();
  cmd->add_option("--extra-steps", args->extra_steps, "steps shown after the first success")
      ->capture_default_str();
  cmd->add_option("--out", args->out, "output .mp4")->required();
  cmd->callback([args] { RunVideo(*args); });
}

}  // namespace mtp::cli
