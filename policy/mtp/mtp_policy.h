// MTP and its variants: the two-stream policy whose
// temporal stream is the optical flow of the last T + 1 frames. One class serves every variant;
// MtpConfig picks the fusion (TempoFormer, concat, average, cross-attention, or the plain
// two-stream concatenation of the DP/FP baselines) and the head (conditional flow matching with
// Euler sampling as FP, or DDPM/DDIM as DP).
//
// Observation window: RGB and state of the current step only (n_obs_steps = 1, the paper's
// two-stream form) plus T flows ending at the current frame. In closed loop Observe() computes
// one new flow per step per episode (a flow::FlowRingBuffer each, on the frame resized to
// obs.image_size) and, with mtp.cache_flow_features, encodes it once on arrival.
#pragma once

#include <memory>
#include <vector>

#include "flow/ring_buffer.h"
#include "policy/mtp/mtp_net.h"
#include "policy/policy.h"
#include "policy/samplers.h"

namespace mtp::policy {

class MtpPolicy : public Policy {
 public:
  MtpPolicy(const PolicyConfig& config, const at::Device& device);

  torch::nn::Module& network() override { return *net_; }
  MtpNet& net() { return net_; }
  void Reset(int batch = 1) override;
  using Policy::PredictChunk;
  // window.flow [B, T, 2, crop, crop] (network input) is required; no history is used.
  at::Tensor PredictChunk(const ObsWindow& window, Generators& gens) override;
  LossOutput ComputeLoss(const Batch& batch, at::Generator& gen) override;
  bool needs_gt_flow() const override { return config_.optical_flow.ground_truth(); }
  // The current flow windows [B, T, 2, crop, crop] of the episodes (after a SelectActions).
  const at::Tensor& flow_window() const { return flow_window_; }

 protected:
  void Observe(const std::vector<Observation>& obs) override;
  at::Tensor PredictFromHistory(const ObsWindow& window, Generators& gens) override;

 private:
  // The chunk from the raw window; `tokens` [B, T, d_model] are the cached flow features or
  // undefined (then window.flow is encoded here).
  at::Tensor Predict(const ObsWindow& window, const at::Tensor& tokens, Generators& gens);
  // One new flow per episode [B, 2, crop, crop] (zero on the episode's first step).
  at::Tensor NextFlows(const std::vector<Observation>& obs, bool first);

  MtpNet net_{nullptr};
  DdpmSchedule schedule_;
  std::vector<std::unique_ptr<flow::FlowRingBuffer>> rings_;  // per episode (estimated flow)
  int64_t steps_seen_ = 0;                                    // observations since Reset
  at::Tensor flow_window_;                                    // [B, T, 2, crop, crop], oldest first
  at::Tensor token_window_;  // [B, T, d_model] cached flow features, oldest first
};

}  // namespace mtp::policy
