#include "policy/registry.h"

#include <ATen/Context.h>

#include "common/error.h"
#include "policy/policy.h"

namespace mtp::policy {

const std::vector<PolicyInfo>& RegisteredPolicies() {
  // n_obs_steps of the multi-obs variants is T+1 with T = 8 flow steps (policies.md).
  static const std::vector<PolicyInfo> kPolicies = {
      {"dp", "dp", "Diffusion Policy: DDPM U-Net on 2 RGB + state steps", [](PolicyConfig*) {}},
      {"fp", "fp", "Flow Matching Policy: CFM U-Net, Euler sampling", [](PolicyConfig*) {}},
      {"dp_single_obs", "dp", "DP ablation: n_obs_steps = 1",
       [](PolicyConfig* c) { c->obs.n_obs_steps = 1; }},
      {"fp_single_obs", "fp", "FP ablation: n_obs_steps = 1",
       [](PolicyConfig* c) { c->obs.n_obs_steps = 1; }},
      {"dp_multi_obs", "dp", "DP ablation: n_obs_steps = T+1 = 9 RGB frames",
       [](PolicyConfig* c) { c->obs.n_obs_steps = 9; }},
      {"fp_multi_obs", "fp", "FP ablation: n_obs_steps = T+1 = 9 RGB frames",
       [](PolicyConfig* c) { c->obs.n_obs_steps = 9; }},
  };
  return kPolicies;
}

std::vector<std::string> PolicyNames() {
  std::vector<std::string> names;
  for (const auto& p : RegisteredPolicies()) names.push_back(p.name);
  return names;
}

const PolicyInfo& FindPolicy(const std::string& name) {
  for (const auto& p : RegisteredPolicies()) {
    if (p.name == name) return p;
  }
  std::string list;
  for (const auto& n : PolicyNames()) list += (list.empty() ? "" : ", ") + n;
  throw InputError(Msg("unknown policy '", name, "' (known: ", list, ")"));
}

void ApplyPolicyVariant(const std::string& name, PolicyConfig* config) {
  const auto& info = FindPolicy(name);
  config->policy = name;
  info.apply(config);
}

std::unique_ptr<Policy> MakePolicy(const PolicyConfig& config, const at::Device& device) {
  const auto& info = FindPolicy(config.policy);
  // libtorch's layer initialisers take no generator and draw from the default CPU generator;
  // seeding it here makes the initial weights a function of the config alone (exact resume and
  // reproducible runs need that). Modules are built on the CPU, then moved to `device`.
  at::manual_seed(config.train.seed);
  if (info.family == "dp") {
    return std::make_unique<UnetPolicy>(config, device, UnetPolicy::Objective::kDiffusion);
  }
  if (info.family == "fp") {
    return std::make_unique<UnetPolicy>(config, device, UnetPolicy::Objective::kFlowMatching);
  }
  MTP_CHECK(false, "policy family '", info.family, "' has no constructor");
  return nullptr;
}

}  // namespace mtp::policy
