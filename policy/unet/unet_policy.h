// DP and FP: the shared observation path (one image encoder per
// observation step + agent state) and Diffusion Policy's conditional U-Net, trained as a DDPM
// noise predictor (DP) or a conditional flow-matching velocity field (FP).
#pragma once

#include "policy/policy.h"
#include "policy/unet/unet_net.h"

namespace mtp::policy {

// DP and FP: the shared observation path (image encoder per step + state) and conditional U-Net,
// trained as a DDPM noise predictor (DP) or a flow-matching velocity field (FP).
class UnetPolicy : public Policy {
 public:
  enum class Objective { kDiffusion, kFlowMatching };
  UnetPolicy(const PolicyConfig& config, const at::Device& device, Objective objective);

  torch::nn::Module& network() override { return *net_; }
  ObsUnetNet& net() { return net_; }
  using Policy::PredictChunk;
  at::Tensor PredictChunk(const ObsWindow& window, Generators& gens) override;
  LossOutput ComputeLoss(const Batch& batch, at::Generator& gen) override;
  Objective objective() const { return objective_; }

 private:
  Objective objective_;
  ObsUnetNet net_{nullptr};
  DdpmSchedule schedule_;
};

}  // namespace mtp::policy
