// The policy registry (design.md: one explicit list, no static self-registration). Tests and
// benchmarks loop over it, so a new policy or ablation variant is covered by adding one line in
// registry.cc. Later entries (MTP and its ablations, ACT, DP/FP two-stream) join the same table.
#pragma once

#include <ATen/core/TensorBody.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "policy/config.h"

namespace mtp::policy {

class Policy;

struct PolicyInfo {
  std::string name;         // the value of PolicyConfig::policy, e.g. "dp_single_obs"
  std::string family;       // the implementation: "dp" | "fp"
  std::string description;  // one line for `train --help`
  // The variant's config values, applied over a preset (e.g. n_obs_steps = 1).
  std::function<void(PolicyConfig*)> apply;
};

// Every registered policy and variant, in display order.
const std::vector<PolicyInfo>& RegisteredPolicies();
// Their names.
std::vector<std::string> PolicyNames();
// The entry named `name`; InputError listing the names if unknown.
const PolicyInfo& FindPolicy(const std::string& name);
// Sets config->policy = name and applies the variant's config values.
void ApplyPolicyVariant(const std::string& name, PolicyConfig* config);
// A fresh (untrained, normaliser unset) policy for config.policy on `device`; its initial
// weights depend only on the config (train.seed).
std::unique_ptr<Policy> MakePolicy(const PolicyConfig& config, const at::Device& device);

}  // namespace mtp::policy
