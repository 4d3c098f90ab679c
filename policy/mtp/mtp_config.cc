#include "policy/mtp/mtp_config.h"

#include <cmath>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "policy/config.h"
#include "policy/registry.h"
#include "policy/unet/unet_config.h"

namespace mtp::policy {

void MtpConfig::Describe(ConfigFields* f) {
  f->Add("fusion", &fusion);
  f->Add("head", &head);
  f->Add("layers", &layers);
  f->Add("heads", &heads);
  f->Add("d_model", &d_model);
  f->Add("d_opt", &d_opt);
  f->Add("mlp_ratio", &mlp_ratio);
  f->Add("dropout", &dropout);
  f->Add("flow_channels", &flow_channels);
  f->Add("cache_flow_features", &cache_flow_features);
}

void ValidateMtpConfig(const PolicyConfig& c) {
  ValidateUnetConfig(c);
  const auto& m = c.mtp;
  Require(m.fusion == "tempoformer" || m.fusion == "concat" || m.fusion == "average" ||
              m.fusion == "cross_attention" || m.fusion == "two_stream",
          "mtp.fusion", "tempoformer, concat, average, cross_attention or two_stream", m.fusion);
  Require(m.head == "flow_matching" || m.head == "diffusion", "mtp.head",
          "'flow_matching' or 'diffusion'", m.head);
  Require(m.layers >= 0, "mtp.layers", ">= 0", m.layers);
  Require(m.heads >= 1, "mtp.heads", ">= 1", m.heads);
  Require(m.d_model >= 1 && m.d_model % m.heads == 0, "mtp.d_model",
          Msg("a positive multiple of mtp.heads = ", m.heads).c_str(), m.d_model);
  Require(m.d_opt >= 1, "mtp.d_opt", ">= 1", m.d_opt);
  Require(m.mlp_ratio > 0.0, "mtp.mlp_ratio", "> 0", m.mlp_ratio);
  Require(m.dropout >= 0.0 && m.dropout < 1.0, "mtp.dropout", "in [0, 1)", m.dropout);
  for (int ch : m.flow_channels) {
    Require(ch >= 16 && ch % 16 == 0, "mtp.flow_channels", "multiples of 16",
            JoinInts(m.flow_channels));
  }
  // The spatial stream sees the current frame only; the flows carry the history.
  Require(c.obs.n_obs_steps == 1, "obs.n_obs_steps", "1 for the two-stream policies",
          c.obs.n_obs_steps);
}

// The spatial stream's encoder and the U-Net head's blocks, and its own; it reads optical flow.
const PolicyFamily& MtpFamily() {
  static const PolicyFamily kFamily{
      "mtp", ValidateMtpConfig, {"encoder", "unet", "diffusion", "flow_matching", "mtp"}, true};
  return kFamily;
}

}  // namespace mtp::policy
