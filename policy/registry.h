// The policy registry (one explicit list, no static self-registration). Tests and
// benchmarks loop over it, so a new policy or ablation variant is covered by adding one line in
// registry.cc. A policy family is one folder (policy/unet/ for DP and FP, policy/mtp/,
// policy/act/, policy/torchscript/) holding its config block and checks (<family>_config.h, no
// torch), its network and its policy class; each entry names its family, its factory and the
// config values of its variant. Of torch only c10's Device.
#pragma once

#include <c10/core/Device.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "policy/config.h"

namespace mtp::policy {

class Policy;

// What every policy of one family shares; each family folder defines its own (UnetFamily() in
// policy/unet/unet_config.h, MtpFamily(), ActFamily(), TorchScriptFamily()).
struct PolicyFamily {
  std::string name;  // its folder under policy/
  // The family's own checks of a config (InputError naming the field); PolicyConfig::Validate
  // calls it after the checks every policy shares. Null: none.
  std::function<void(const PolicyConfig&)> validate;
  // The family's config blocks (of FamilyConfigBlocks()) that its networks, loss and sampler
  // read; the other families' blocks are not part of its identity (policy::IdentityText) and are
  // not written (policy::StoredConfigText), so a changed ACT default leaves every DP
  // checkpoint's name and record valid.
  std::vector<std::string> config_blocks;
  // True for policies with a temporal stream: training reads the dataset's optical flow and
  // inference computes one flow per step (PolicyConfig::HasTemporalStream).
  bool temporal_stream = false;
  // False for a kind that is only evaluated here (a TorchScript module trained elsewhere, loaded
  // from its spec file: policy/torchscript/): `make` refuses, training and suites' trained
  // methods refuse its name.
  bool trainable = true;
};

// How an entry builds its policy and what one chunk costs.
struct PolicyMaker {
  // Builds the policy (its folder's class) from a validated config on a device.
  std::function<std::unique_ptr<Policy>(const PolicyConfig&, const at::Device&)> make;
  // Network evaluations per predicted chunk (the sampler's steps; 1 for a one-pass decoder), as
  // the suite's cost model estimates with.
  std::function<int(const PolicyConfig&)> chunk_steps;
};

struct PolicyInfo {
  std::string name;         // the value of PolicyConfig::policy, e.g. "dp_single_obs"
  std::string description;  // one line for `train --list`
  // The variant's config values, applied over a preset (e.g. n_obs_steps = 1).
  std::function<void(PolicyConfig*)> apply;
  PolicyMaker maker;
  const PolicyFamily* family = nullptr;
};

// The config blocks that belong to one policy family, not to every policy: encoder, unet,
// diffusion, flow_matching, mtp, act.
const std::vector<std::string>& FamilyConfigBlocks();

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
