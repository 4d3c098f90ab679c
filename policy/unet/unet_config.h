// The U-Net family's config block (policy/unet/: DP and FP; MTP's action head reads it too),
// its checks and its family entry. No torch here.
#pragma once

#include <vector>

#include "policy/config_fwd.h"

namespace mtp::policy {

// Diffusion Policy's ConditionalUnet1D.
struct UnetConfig {
  std::vector<int> down_dims = {256, 512, 1024};
  int kernel_size = 5;
  int n_groups = 8;
  int time_embed_dim = 128;  // diffusion_step_embed_dim of Diffusion Policy
  // Computes the global-condition half of the FiLM projections once per chunk instead of at
  // every sampler step (ConditionalUnet1D::PrepareCondition; same parameters and results up to
  // float rounding, speed only).
  bool cache_global_film = true;
  void Describe(ConfigFields* f);
};

// The U-Net family's config checks (unet, diffusion and flow_matching blocks, and the horizon
// the U-Net can halve); InputError naming the field.
void ValidateUnetConfig(const PolicyConfig& config);
// DP and FP: the blocks they read (encoder, unet, diffusion, flow_matching) and their checks.
const PolicyFamily& UnetFamily();

}  // namespace mtp::policy
