#include "bench/eval/gt_flow.h"

#include <cstring>
#include <memory>

#include "common/error.h"
#include "sim/render/renderer.h"
#include "tasks/env.h"

namespace mtp::eval {

at::Tensor GtFlowTracker::Observe(tasks::Env& env, cv::Mat* rgb) {
  sim::RenderRequest req;
  req.depth = req.segmentation = true;
  sim::RenderOutput out;
  sim::ScenePoses poses;
  env.RenderPolicyCamera(req, &out, &poses);
  at::Tensor flow;
  // Under "no_image" the policy sees one constant frame: its exact flow is zero as well.
  if (valid_ && !env.perturbation().constant_image) {
    const sim::GtFlow gt =
        sim::ComputeGtFlow(env.rendered_scene(), poses_, poses, env.task().policy_camera(), depth_,
                           seg_, out.depth, out.segmentation);
    cv::Mat f = gt.flow.isContinuous() ? gt.flow : gt.flow.clone();
    flow = at::from_blob(f.data, {f.rows, f.cols, 2}, at::kFloat).clone();
  } else {
    flow = at::zeros({out.rgb.rows, out.rgb.cols, 2}, at::kFloat);
  }
  depth_ = out.depth.clone();
  seg_ = out.segmentation.clone();
  poses_ = poses;
  valid_ = true;
  *rgb = out.rgb;
  return flow;
}

void AttachGroundTruthFlow(tasks::Dataset* dataset, const std::string& egl_device) {
  const auto& info = dataset->info;
  const std::string name =
      dataset->path.empty() ? std::string("in-memory dataset") : "dataset '" + dataset->path + "'";
  sim::RendererConfig rc;
  rc.device = egl_device;
  const auto renderer = sim::Renderer::Create(rc);
  tasks::EnvConfig ec;
  ec.task = info.task;
  ec.world = info.world;
  ec.Validate();
  tasks::Env env(ec, renderer.get());
  const int h = info.height, w = info.width, a_dim = info.action_dim;
  const size_t frame_bytes = static_cast<size_t>(h) * w * 3;
  for (auto& ep : dataset->episodes) {
    const std::string where = Msg(name, " episode ", ep.episode_id, " (seed ", ep.seed, ")");
    if (ep.rgb.size() != (ep.num_steps + 1) * frame_bytes)
      throw InputError(Msg(where, " has no RGB frames to replay against"));
    env.Reset(ep.seed);
    GtFlowTracker tracker;
    cv::Mat rgb;
    tracker.Observe(env, &rgb);
    ep.gt_flow.assign(static_cast<size_t>(ep.num_steps) * h * w * 2, 0.0f);
    for (int t = 0; t <= ep.num_steps; ++t) {
      if (t > 0) {
        env.Step(Eigen::Map<const Eigen::VectorXf>(ep.executed_action(t - 1, a_dim), a_dim)
                     .cast<double>(),
                 /*render=*/false);
        const at::Tensor f = tracker.Observe(env, &rgb);
        std::memcpy(ep.gt_flow.data() + static_cast<size_t>(t - 1) * h * w * 2, f.data_ptr<float>(),
                    sizeof(float) * h * w * 2);
      }
      if (rgb.rows != h || rgb.cols != w || !rgb.isContinuous() ||
          std::memcmp(rgb.data, ep.frame(t, h, w), frame_bytes) != 0) {
        throw InputError(Msg(where, ": frame ", t,
                             " does not replay exactly in this build (ground-truth flow needs the "
                             "stored frames reproduced; regenerate the demonstrations)"));
      }
    }
  }
}

}  // namespace mtp::eval
