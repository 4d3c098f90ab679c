// The policy contract (after LeRobot): Reset() at episode start, PredictChunk() from an
// observation window, SelectAction() from a queue of act_horizon actions, ComputeLoss() on a
// training batch. A policy owns its network (a torch module: the optimiser, EMA and checkpoint
// work on it) and its normaliser (statistics stored in the checkpoint). Inputs and outputs are
// raw (un-normalised) values; normalisation happens inside.
#pragma once

#include <ATen/core/Generator.h>
#include <torch/nn/module.h>

#include <deque>
#include <map>
#include <memory>
#include <string>

#include "policy/config.h"
#include "policy/data.h"
#include "policy/networks.h"
#include "policy/samplers.h"
#include "policy/stage_timer.h"

namespace mtp::policy {

// The training objective's scalar loss (with autograd graph) and named metrics for the log.
struct LossOutput {
  at::Tensor loss;
  std::map<std::string, double> metrics;
};

// One environment step's observation of one episode.
struct Observation {
  at::Tensor rgb;    // [H, W, 3] uint8, the camera frame at its native size
  at::Tensor state;  // [state_dim] float, the agent state
  // Optional [H, W, 2] float, px: the exact optical flow from the previous frame to this one
  // (the renderer's ground truth). Only policies whose optical-flow method is "gt" read it;
  // every other method computes flow from the frames itself.
  at::Tensor flow;
};

// A batch of observation windows, raw values, as PredictChunk consumes them.
struct ObsWindow {
  at::Tensor rgb;    // [B, n_obs, 3, H, W] uint8 full frames
  at::Tensor state;  // [B, n_obs, S] float
  // [B, T, 2, h, w] float network input (clipped and scaled flow, policy/optical_flow.h) for
  // policies with a temporal stream; undefined otherwise.
  at::Tensor flow;
};

class Policy {
 public:
  Policy(PolicyConfig config, const at::Device& device);
  virtual ~Policy() = default;

  const PolicyConfig& config() const { return config_; }
  const at::Device& device() const { return device_; }
  // The trainable network.
  virtual torch::nn::Module& network() = 0;
  const MinMaxNormalizer& normalizer() const { return normalizer_; }
  // Installs dataset statistics (moved to the policy's device).
  void set_normalizer(const MinMaxNormalizer& normalizer);

  // Starts `batch` episodes that will be stepped in lockstep: clears the observation history
  // and the action queue.
  virtual void Reset(int batch = 1);
  // Predicts action chunks from raw windows: the frames are resized to obs.image_size and
  // centre-cropped here -> [B, pred_horizon, A] raw. `gens` holds one generator (whole batch)
  // or B (row b's noise from gens[b]).
  virtual at::Tensor PredictChunk(const ObsWindow& window, Generators& gens) = 0;
  // The same for policies without a temporal stream (rgb and state windows only).
  at::Tensor PredictChunk(const at::Tensor& rgb, const at::Tensor& state, at::Generator& gen);
  // One control step of the B episodes started by Reset(B): appends obs[b] to episode b's
  // history (an episode's first observation fills its whole window) and returns the next
  // actions [B, A]. When the queues are empty it predicts a chunk for all B (one batched call,
  // episode b's noise from gens[b]) and queues pred[n_obs-1 : n_obs-1+act_horizon].
  at::Tensor SelectActions(const std::vector<Observation>& obs, Generators& gens);
  // SelectActions for a batch of one.
  at::Tensor SelectAction(const Observation& obs, at::Generator& gen);
  // Number of chunks predicted since Reset (one per act_horizon steps).
  int64_t chunks_predicted() const { return chunks_; }
  // True if the policy reads Observation::flow (its optical-flow method is the renderer's
  // ground truth); the caller must then supply it every step.
  virtual bool needs_gt_flow() const { return false; }
  // Attaches a stage timer (borrowed; null = off): PredictChunk and the per-step hooks record
  // their stages (encoders, fusion, each sampler step) into it.
  void set_stage_times(StageTimes* times) { stage_times_ = times; }
  // Training loss on a batch (images already cropped to obs.CropSize()). Throws InputError on
  // non-finite values or wrong shapes.
  virtual LossOutput ComputeLoss(const Batch& batch, at::Generator& gen) = 0;

 protected:
  // Called by SelectActions after the histories took in `obs` (one per episode): policies with
  // a temporal stream update their flow history here (one new flow per step).
  virtual void Observe(const std::vector<Observation>& obs) { (void)obs; }
  // The chunk SelectActions executes, from the current windows; the default calls
  // PredictChunk(window, gens). Policies that keep per-step state (cached flow features)
  // override it.
  virtual at::Tensor PredictFromHistory(const ObsWindow& window, Generators& gens) {
    return PredictChunk(window, gens);
  }
  int batch() const { return batch_; }
  // The action head's sampler for a batch of `b` chunks: Euler integration of the flow-matching
  // velocity field (flow_matching true) or DDPM / DDIM (diffusion.sampler) with `denoiser`;
  // returns normalised actions [b, pred_horizon, A].
  at::Tensor SampleHead(bool flow_matching, const DdpmSchedule& schedule, const Denoiser& denoiser,
                        int64_t b, Generators& gens) const;
  // Validates a batch's shapes and finiteness.
  void CheckBatch(const Batch& batch) const;
  // uint8 full frames [B, n, 3, H, W] -> float [-1, 1] [B, n, 3, crop, crop] (evaluation view).
  at::Tensor PrepareEvalImages(const at::Tensor& rgb) const;

  PolicyConfig config_;
  at::Device device_;
  MinMaxNormalizer normalizer_;
  StageTimes* stage_times_ = nullptr;

 private:
  int batch_ = 1;
  int64_t chunks_ = 0;
  std::deque<at::Tensor> rgb_history_, state_history_;  // per step: [B, 3, H, W], [B, S]
  std::deque<at::Tensor> action_queue_;                 // per step: [B, A]
};

}  // namespace mtp::policy
