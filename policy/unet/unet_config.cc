#include "policy/unet/unet_config.h"

#include <cmath>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "policy/config.h"
#include "policy/registry.h"

namespace mtp::policy {

void UnetConfig::Describe(ConfigFields* f) {
  f->Add("down_dims", &down_dims);
  f->Add("kernel_size", &kernel_size);
  f->Add("n_groups", &n_groups);
  f->Add("time_embed_dim", &time_embed_dim);
  f->Add("cache_global_film", &cache_global_film);
}

void ValidateUnetConfig(const PolicyConfig& c) {
  const int levels = static_cast<int>(c.unet.down_dims.size());
  Require(levels >= 1, "unet.down_dims", "a non-empty list", JoinInts(c.unet.down_dims));
  // Every level but the last halves the horizon; the skip connections need exact halving.
  Require(c.obs.pred_horizon % (1 << (levels - 1)) == 0, "obs.pred_horizon",
          Msg("divisible by 2^(levels-1) = ", 1 << (levels - 1)).c_str(), c.obs.pred_horizon);
  for (int d : c.unet.down_dims) {
    Require(d >= c.unet.n_groups && d % c.unet.n_groups == 0, "unet.down_dims",
            Msg("multiples of unet.n_groups = ", c.unet.n_groups).c_str(),
            JoinInts(c.unet.down_dims));
  }
  Require(c.unet.kernel_size >= 1 && c.unet.kernel_size % 2 == 1, "unet.kernel_size",
          "odd and >= 1", c.unet.kernel_size);
  Require(c.unet.n_groups >= 1, "unet.n_groups", ">= 1", c.unet.n_groups);
  Require(c.unet.time_embed_dim >= 4 && c.unet.time_embed_dim % 2 == 0, "unet.time_embed_dim",
          "even and >= 4", c.unet.time_embed_dim);
  Require(c.diffusion.train_steps >= 2, "diffusion.train_steps", ">= 2", c.diffusion.train_steps);
  Require(c.diffusion.sampler == "ddpm" || c.diffusion.sampler == "ddim", "diffusion.sampler",
          "'ddpm' or 'ddim'", c.diffusion.sampler);
  Require(c.diffusion.ddim_steps >= 1 && c.diffusion.ddim_steps <= c.diffusion.train_steps,
          "diffusion.ddim_steps", "in [1, train_steps]", c.diffusion.ddim_steps);
  Require(c.diffusion.ddim_eta >= 0.0 && c.diffusion.ddim_eta <= 1.0, "diffusion.ddim_eta",
          "in [0, 1]", c.diffusion.ddim_eta);
  Require(c.flow_matching.n_steps >= 1, "flow_matching.n_steps", ">= 1", c.flow_matching.n_steps);
  Require(c.flow_matching.time_scale > 0.0, "flow_matching.time_scale", "> 0",
          c.flow_matching.time_scale);
}

// The U-Net policies pick DDPM or CFM by their entry (registry.cc) and read both heads' blocks.
const PolicyFamily& UnetFamily() {
  static const PolicyFamily kFamily{
      "unet", ValidateUnetConfig, {"encoder", "unet", "diffusion", "flow_matching"}};
  return kFamily;
}

}  // namespace mtp::policy
