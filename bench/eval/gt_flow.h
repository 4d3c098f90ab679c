// The renderer's exact optical flow between consecutive policy-camera frames: one tracker per
// episode for rollouts, and the same flows for a demonstration dataset by replaying its actions,
// so that ground-truth-flow policies (optical_flow.method gt) train on what they see closed loop.
#pragma once

#include <ATen/ATen.h>

#include <opencv2/core.hpp>
#include <string>

#include "sim/render/gt_flow.h"
#include "tasks/dataset.h"

namespace mtp::tasks {
class Env;
}

namespace mtp::eval {

// Follows one episode: each Observe() renders the env's policy camera with depth and
// segmentation and returns the flow [H, W, 2] float px from the previous Observe()'s frame to
// this one (zeros at the first frame after construction or Reset()).
class GtFlowTracker {
 public:
  void Reset() { valid_ = false; }
  // `rgb` receives the frame (CV_8UC3, the policy observation's post-processing applied).
  at::Tensor Observe(tasks::Env& env, cv::Mat* rgb);

 private:
  cv::Mat depth_, seg_;
  sim::ScenePoses poses_;
  bool valid_ = false;
};

// Fills every episode's `gt_flow` by replaying it: Reset(seed), then its actions, rendering the
// policy camera after each. InputError naming the dataset and episode if a replayed frame
// differs from the stored one (the flows would not belong to the stored frames).
void AttachGroundTruthFlow(tasks::Dataset* dataset, const std::string& egl_device);

}  // namespace mtp::eval
