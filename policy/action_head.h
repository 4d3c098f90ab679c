// The training objective of the U-Net action heads, shared by DP/FP and MTP: conditional flow
// matching (MSE to the velocity a - e at z_t) or DDPM noise prediction (MSE to the noise).
#pragma once

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>

#include "policy/samplers.h"

namespace mtp::policy {

// Loss on normalised actions [B, T, A]; `net(x, time)` is the U-Net conditioned on the batch's
// observation feature. Random draws (t, noise) come from `gen`.
at::Tensor ActionHeadLoss(bool flow_matching, const DdpmSchedule& schedule, double time_scale,
                          const at::Tensor& actions, const Denoiser& net, at::Generator& gen);

}  // namespace mtp::policy
