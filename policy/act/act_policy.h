// The ACT policy (policy/act/act_net.h: its network): L1 + kl_weight * KL training, z = 0
// inference (a chunk is a deterministic function of the observation), optional temporal
// ensembling.
#pragma once

#include <torch/nn/modules/container/modulelist.h>

#include <deque>
#include <utility>
#include <vector>

#include "policy/act/act_net.h"
#include "policy/policy.h"

namespace mtp::policy {

// Temporal ensembling (as the original ACT): every step a new chunk arrives; the action for the
// current step is the weighted mean of every stored chunk's prediction for this step, weights
// exp(-coeff * i) normalised, i = 0 the oldest chunk.
class TemporalEnsembler {
 public:
  explicit TemporalEnsembler(double coeff = 0.01) : coeff_(coeff) {}
  // Forgets every chunk.
  void Reset();
  // Takes this step's chunk [B, H, A] (row 0 = this step) and returns this step's action [B, A];
  // the next call is the next step.
  at::Tensor Add(const at::Tensor& chunk);
  // The normalised weights of n overlapping predictions, oldest first.
  static std::vector<double> Weights(int n, double coeff);

 private:
  double coeff_;
  int64_t step_ = 0;
  std::deque<std::pair<int64_t, at::Tensor>> chunks_;  // (step it arrived, chunk)
};

// The ACT policy: L1 + kl_weight * KL training, z = 0 inference, optional temporal ensembling
// (then obs.act_horizon is 1 and every step's executed action is the ensemble).
class ActPolicy : public Policy {
 public:
  ActPolicy(const PolicyConfig& config, const at::Device& device);

  torch::nn::Module& network() override { return *net_; }
  ActNet& net() { return net_; }
  void Reset(int batch = 1) override;
  using Policy::PredictChunk;
  // z = 0: deterministic, `gens` is not drawn from.
  at::Tensor PredictChunk(const ObsWindow& window, Generators& gens) override;
  // metrics: loss, l1, kl. The reparameterisation noise and the dropout masks come from `gen`.
  LossOutput ComputeLoss(const Batch& batch, at::Generator& gen) override;

 protected:
  at::Tensor PredictFromHistory(const ObsWindow& window, Generators& gens) override;

 private:
  ActNet net_{nullptr};
  TemporalEnsembler ensembler_;
};

}  // namespace mtp::policy
