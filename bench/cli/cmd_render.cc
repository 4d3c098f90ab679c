// `mtpbench render`: one frame of a task episode or a physics scene, with optional metric depth,
// segmentation and ground-truth optical flow to the next control step.
//
//   mtpbench render --task PushCube --seed 3 --condition red_light --out img.png
//   mtpbench render --scene default --seed 0 --camera human --out img.png --depth d.png
//       --seg s.png --flow-gt f.flo --flow-png f.png --flow-mask mask.png --at-step 10
//
// Outputs: img.png (RGB), d.png (16-bit, millimetres along the camera axis, 0 = nothing),
// s.png (16-bit segmentation ids, 0 = background), f.flo (Middlebury .flo from the frame at
// --at-step to the next one; pixels whose point is occluded or leaves the image hold the
// Middlebury "unknown" value 1e10), f.png (colour-wheel picture), mask.png (255 = valid).
#include <spdlog/spdlog.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/cli/commands.h"
#include "bench/cli/render_session.h"
#include "common/error.h"
#include "common/files.h"
#include "flow/flo_io.h"
#include "sim/render/gt_flow.h"

namespace mtp::cli {
namespace {

struct RenderArgs {
  RenderSessionOptions session;
  std::string camera = "base";
  int at_step = 0;
  std::string out, depth, seg, flow_gt, flow_png, flow_mask;
};

void WritePng(const std::string& path, const cv::Mat& img, const char* what) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw SystemError(Msg("cannot write ", what, " '", path, "': ", e.what()));
  }
  if (!ok) throw SystemError(Msg("cannot write ", what, " '", path, "'"));
}

void WriteRgb(const std::string& path, const cv::Mat& rgb) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  WritePng(path, bgr, "image");
}

void RunRender(const RenderArgs& a) {
  if (a.camera != "base" && a.camera != "human")
    throw InputError(Msg("--camera must be base or human, got '", a.camera, "'"));
  if (a.at_step < 0) throw InputError(Msg("--at-step must be >= 0, got ", a.at_step));
  const bool want_flow = !a.flow_gt.empty() || !a.flow_png.empty() || !a.flow_mask.empty();
  for (const auto& [path, flag] : {std::pair{a.out, "--out"},
                                   {a.depth, "--depth"},
                                   {a.seg, "--seg"},
                                   {a.flow_gt, "--flow-gt"},
                                   {a.flow_png, "--flow-png"},
                                   {a.flow_mask, "--flow-mask"}})
    if (!path.empty()) CheckOutputFile(path, Msg(flag, " '", path, "'"));
  RenderSession s(a.session);
  for (int t = 0; t < a.at_step; ++t)
    if (!s.Step())
      throw InputError(
          Msg("--at-step ", a.at_step, " is beyond the episode's ", s.steps(), " steps"));
  const sim::Camera cam = a.camera == "base" ? s.policy_camera() : s.human_camera();
  sim::RenderRequest req;
  req.depth = !a.depth.empty() || want_flow;
  req.segmentation = !a.seg.empty() || want_flow;
  sim::RenderOutput f0;
  s.Render(cam, req, &f0);
  WriteRgb(a.out, f0.rgb);
  // After the work, so that an error stays the only line on stderr.
  spdlog::info("render: {}", s.renderer().device_description());
  if (!a.depth.empty()) {
    cv::Mat mm;
    f0.depth.convertTo(mm, CV_16U, 1000.0);  // saturates at 65.535 m
    WritePng(a.depth, mm, "depth image");
  }
  if (!a.seg.empty()) {
    cv::Mat ids;
    f0.segmentation.convertTo(ids, CV_16U);
    WritePng(a.seg, ids, "segmentation image");
  }
  if (want_flow) {
    sim::ScenePoses p0, p1;
    s.Poses(&p0);
    if (!s.Step())
      throw InputError(
          Msg("--flow-gt needs a next step, but step ", a.at_step, " is the episode's last"));
    s.Poses(&p1);
    sim::RenderOutput f1;
    s.Render(cam, {false, true, true}, &f1);
    sim::GtFlow gt = sim::ComputeGtFlow(s.scene(), p0, p1, cam, f0.depth, f0.segmentation, f1.depth,
                                        f1.segmentation);
    const double valid = cv::countNonZero(gt.valid) / static_cast<double>(gt.valid.total());
    spdlog::info("render: ground-truth flow step {} -> {}, {:.1f}% of pixels valid", a.at_step,
                 a.at_step + 1, 100 * valid);
    cv::Mat shown = gt.flow.clone();
    shown.setTo(cv::Scalar(0, 0), gt.valid == 0);
    if (!a.flow_png.empty()) flow::WriteFlowPng(a.flow_png, shown);
    if (!a.flow_mask.empty()) WritePng(a.flow_mask, gt.valid, "flow mask");
    if (!a.flow_gt.empty()) {
      cv::Mat flo = gt.flow.clone();
      flo.setTo(cv::Scalar(1e10, 1e10), gt.valid == 0);  // Middlebury: > 1e9 = unknown
      flow::WriteFlo(a.flow_gt, flo);
    }
  }
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand(
      "render", "render one frame (+ depth, segmentation, ground-truth flow) of a task or scene");
  auto* task = cmd->add_option("--task", args->session.task, "task name (PushCube, ...)");
  auto* scene = cmd->add_option("--scene", args->session.scene, "physics scene name (default)");
  task->excludes(scene);
  cmd->add_option("--seed", args->session.seed, "episode seed")->required()->check(kSeedValue);
  cmd->add_option("--condition", args->session.condition,
                  "visual condition: clean, red_light, green_light, blue_light, "
                  "saturation_jitter, static_distractors, no_image (the vision check)")
      ->capture_default_str();
  cmd->add_option("--episode", args->session.episode,
                  "episode index (saturation_jitter uses factor index episode mod 10)")
      ->capture_default_str();
  cmd->add_option("--camera", args->camera, "base (policy camera) or human")->capture_default_str();
  cmd->add_option("--at-step", args->at_step, "control steps (expert actions) before the frame")
      ->capture_default_str();
  cmd->add_option("--device", args->session.device, "EGL device: auto, nvidia, software, index")
      ->capture_default_str();
  cmd->add_option("--out", args->out, "RGB PNG")->required();
  cmd->add_option("--depth", args->depth, "16-bit PNG of depth in mm");
  cmd->add_option("--seg", args->seg, "16-bit PNG of segmentation ids");
  cmd->add_option("--flow-gt", args->flow_gt,
                  "Middlebury .flo of the ground-truth flow to the next step");
  cmd->add_option("--flow-png", args->flow_png, "colour-wheel PNG of the ground-truth flow");
  cmd->add_option("--flow-mask", args->flow_mask, "PNG of the flow's validity mask (255 = valid)");
  cmd->callback([args] { RunRender(*args); });
}

}  // namespace mtp::cli
