// The ACT family's config block (policy/act/), its checks and its family entry. No torch here.
#pragma once

#include "policy/config_fwd.h"

namespace mtp::policy {

// ACT (docs/policy.md "ACT"): the CVAE transformer. Defaults are the paper sizes; its chunk length
// is obs.pred_horizon (the `act` entry sets 30).
struct ActConfig {
  int d_model = 512;        // transformer width (hidden_dim)
  int heads = 8;            // attention heads; d_model must be divisible by it
  int ff_dim = 3200;        // feed-forward width
  int enc_layers = 4;       // transformer encoder layers over [latent, state, image tokens]
  int dec_layers = 1;       // decoder layers of learned queries (original ACT uses 1 of its 7)
  int cvae_layers = 4;      // layers of the CVAE encoder's own transformer encoder
  double dropout = 0.1;     // on attention weights, residual branches and the feed-forward
  int latent_dim = 32;      // CVAE latent width
  double kl_weight = 10.0;  // loss = L1 + kl_weight * KL
  bool temporal_ensemble = false;  // query every step and average the overlapping chunks
  double ensemble_coeff = 0.01;    // weight exp(-ensemble_coeff * i), i = 0 the oldest chunk
  void Describe(ConfigFields* f);
};

// ACT's config checks (the act block, and temporal ensembling's obs.act_horizon 1); InputError
// naming the field.
void ValidateActConfig(const PolicyConfig& config);
// ACT: the blocks it reads (encoder, act) and its checks.
const PolicyFamily& ActFamily();

}  // namespace mtp::policy
