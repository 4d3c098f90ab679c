#include "policy/act/act_config.h"

#include <cmath>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "policy/config.h"
#include "policy/registry.h"

namespace mtp::policy {

void ActConfig::Describe(ConfigFields* f) {
  f->Add("d_model", &d_model);
  f->Add("heads", &heads);
  f->Add("ff_dim", &ff_dim);
  f->Add("enc_layers", &enc_layers);
  f->Add("dec_layers", &dec_layers);
  f->Add("cvae_layers", &cvae_layers);
  f->Add("dropout", &dropout);
  f->Add("latent_dim", &latent_dim);
  f->Add("kl_weight", &kl_weight);
  f->Add("temporal_ensemble", &temporal_ensemble);
  f->Add("ensemble_coeff", &ensemble_coeff);
}

void ValidateActConfig(const PolicyConfig& c) {
  const ActConfig& a = c.act;
  Require(a.heads >= 1, "act.heads", ">= 1", a.heads);
  // The 2-D sine embedding splits d_model into (row, column) halves of (sin, cos) pairs.
  Require(a.d_model >= 4 && a.d_model % 4 == 0, "act.d_model", "a multiple of 4", a.d_model);
  Require(a.d_model % a.heads == 0, "act.d_model",
          Msg("divisible by act.heads = ", a.heads).c_str(), a.d_model);
  Require(a.ff_dim >= 1, "act.ff_dim", ">= 1", a.ff_dim);
  Require(a.enc_layers >= 1, "act.enc_layers", ">= 1", a.enc_layers);
  Require(a.dec_layers >= 1, "act.dec_layers", ">= 1", a.dec_layers);
  Require(a.cvae_layers >= 1, "act.cvae_layers", ">= 1", a.cvae_layers);
  Require(a.dropout >= 0.0 && a.dropout < 1.0, "act.dropout", "in [0, 1)", a.dropout);
  Require(a.latent_dim >= 1, "act.latent_dim", ">= 1", a.latent_dim);
  Require(a.kl_weight >= 0.0 && std::isfinite(a.kl_weight), "act.kl_weight", ">= 0", a.kl_weight);
  Require(a.ensemble_coeff >= 0.0 && std::isfinite(a.ensemble_coeff), "act.ensemble_coeff", ">= 0",
          a.ensemble_coeff);
  // Ensembling queries a chunk every step, so the queue of executed actions holds one.
  if (a.temporal_ensemble) {
    Require(c.obs.act_horizon == 1, "obs.act_horizon", "1 when act.temporal_ensemble is on",
            c.obs.act_horizon);
  }
}

// The image encoder (its trunk gives the image tokens) and the transformer block.
const PolicyFamily& ActFamily() {
  static const PolicyFamily kFamily{"act", ValidateActConfig, {"encoder", "act"}};
  return kFamily;
}

}  // namespace mtp::policy
