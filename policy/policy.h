// The policy contract (design.md, after LeRobot): Reset() at episode start, PredictChunk() from an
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

namespace mtp::policy {

// The training objective's scalar loss (with autograd graph) and named metrics for the log.
struct LossOutput {
  at::Tensor loss;
  std::map<std::string, double> metrics;
};

// One environment step's observation.
struct Observation {
  at::Tensor rgb;    // [H, W, 3] uint8, the camera frame at its native size
  at::Tensor state;  // [state_dim] float, the agent state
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

  // Starts an episode: clears the observation history and the action queue.
  virtual void Reset();
  // Predicts action chunks. rgb [B, n_obs, 3, H, W] uint8 full frames (resized to
  // obs.image_size and centre-cropped here), state [B, n_obs, S] raw -> [B, pred_horizon, A] raw.
  virtual at::Tensor PredictChunk(const at::Tensor& rgb, const at::Tensor& state,
                                  at::Generator& gen) = 0;
  // Appends `obs` to the history (the first observation of an episode fills the whole window)
  // and returns the next action [A]; when the queue is empty it predicts a chunk and queues
  // pred[n_obs-1 : n_obs-1+act_horizon].
  at::Tensor SelectAction(const Observation& obs, at::Generator& gen);
  // Training loss on a batch (images already cropped to obs.CropSize()). Throws InputError on
  // non-finite values or wrong shapes.
  virtual LossOutput ComputeLoss(const Batch& batch, at::Generator& gen) = 0;

 protected:
  // Validates a batch's shapes and finiteness.
  void CheckBatch(const Batch& batch) const;
  // uint8 full frames [B, n, 3, H, W] -> float [-1, 1] [B, n, 3, crop, crop] (evaluation view).
  at::Tensor PrepareEvalImages(const at::Tensor& rgb) const;

  PolicyConfig config_;
  at::Device device_;
  MinMaxNormalizer normalizer_;

 private:
  std::deque<at::Tensor> rgb_history_, state_history_;
  std::deque<at::Tensor> action_queue_;
};

// DP and FP: the shared observation path (image encoder per step + state) and conditional U-Net,
// trained as a DDPM noise predictor (DP) or a flow-matching velocity field (FP).
class UnetPolicy : public Policy {
 public:
  enum class Objective { kDiffusion, kFlowMatching };
  UnetPolicy(const PolicyConfig& config, const at::Device& device, Objective objective);

  torch::nn::Module& network() override { return *net_; }
  ObsUnetNet& net() { return net_; }
  at::Tensor PredictChunk(const at::Tensor& rgb, const at::Tensor& state,
                          at::Generator& gen) override;
  LossOutput ComputeLoss(const Batch& batch, at::Generator& gen) override;
  Objective objective() const { return objective_; }

 private:
  Objective objective_;
  ObsUnetNet net_{nullptr};
  DdpmSchedule schedule_;
};

}  // namespace mtp::policy
