#include "policy/sampler_config.h"

#include "common/config_fields.h"

namespace mtp::policy {

void DiffusionConfig::Describe(ConfigFields* f) {
  f->Add("train_steps", &train_steps);
  f->Add("sampler", &sampler);
  f->Add("ddim_steps", &ddim_steps);
  f->Add("ddim_eta", &ddim_eta);
  f->Add("clip_sample", &clip_sample);
}

void FlowMatchingConfig::Describe(ConfigFields* f) {
  f->Add("n_steps", &n_steps);
  f->Add("time_scale", &time_scale);
}

}  // namespace mtp::policy
