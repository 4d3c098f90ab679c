// The training objective of the U-Net action heads, shared by DP/FP and MTP: conditional flow
// matching (MSE to the velocity a - e at z_t) or DDPM noise prediction (MSE to the noise).
#pragma once

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>

#include "policy/networks.h"
#include "policy/samplers.h"
#include "policy/stage_timer.h"
#include "policy/unet/unet_net.h"

namespace mtp::policy {

// Loss on normalised actions [B, T, A]; `net(x, time)` is the U-Net conditioned on the batch's
// observation feature. Random draws (t, noise) come from `gen`.
at::Tensor ActionHeadLoss(bool flow_matching, const DdpmSchedule& schedule, double time_scale,
                          const at::Tensor& actions, const Denoiser& net, at::Generator& gen);

// The sampler's denoiser / velocity field: `unet` conditioned on `global_cond` [B, G], each call
// recorded as the stage "sampler_step". With `cache_global_film` the global-condition half of
// the FiLM projections is computed here, once for all the sampler's steps
// (ConditionalUnet1D::PrepareCondition). The function shares `unet` (a module holder) and
// borrows `stage_times`.
Denoiser UnetDenoiser(const ConditionalUnet1D& unet, const at::Tensor& global_cond,
                      bool cache_global_film, StageTimes* stage_times);

}  // namespace mtp::policy
