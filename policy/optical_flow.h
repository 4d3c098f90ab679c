// Optical flow as a policy input: the
// `optical_flow:` config block of every policy with a temporal stream. Flows are computed between
// consecutive frames resized to obs.image_size (the RGB path's area filter), cropped exactly like
// the RGB frames, and fed to the network as 2 channels (dx, dy) clipped to +/- clip_px and divided
// by clip_px. No torch or OpenCV here (policy/config.h embeds this block).
#pragma once

#include <string>
#include <vector>

#include "flow/flow_config.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::policy {

struct OpticalFlowConfig {
  // fast (our TV-L1: OpenCV's algorithm, EPE no worse than it at ~40-56x its speed) | tvl1
  // (OpenCV's DualTVL1OpticalFlow, the paper's call) | dis | farneback | gt (the renderer's exact
  // flow, an oracle: evaluation only, the caller supplies Observation::flow).
  std::string method = "fast";
  int steps = 8;          // T: flows in the temporal window (T + 1 frames)
  double clip_px = 20.0;  // flows are clipped to +/- clip_px and divided by it
  // Estimator parameters (only the chosen method's block is used; gt has none).
  flow::FlowConfig estimator;

  // The field table: method, steps, clip_px, then the blocks tvl1/dis/farneback/fast.
  void Describe(ConfigFields* f);
  // InputError naming `where`.key for a bad method, T, clip or estimator parameter.
  void Validate(const std::string& where = "optical_flow") const;
  // The estimator config of `method` (method must not be gt).
  flow::FlowConfig EstimatorConfig() const;
  bool ground_truth() const { return method == "gt"; }
};

// fast, tvl1, dis, farneback, gt.
std::vector<std::string> OpticalFlowMethods();

}  // namespace mtp::policy
