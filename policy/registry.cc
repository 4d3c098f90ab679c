#include "policy/registry.h"

#include <ATen/Context.h>

#include "common/config_fields.h"
#include "common/error.h"
#include "policy/act/act_policy.h"
#include "policy/mtp/mtp_policy.h"
#include "policy/policy.h"
#include "policy/torchscript/torchscript_policy.h"
#include "policy/unet/unet_policy.h"

namespace mtp::policy {

namespace {

template <UnetPolicy::Objective kObjective>
std::unique_ptr<Policy> MakeUnet(const PolicyConfig& config, const at::Device& device) {
  return std::make_unique<UnetPolicy>(config, device, kObjective);
}
int DiffusionSteps(const PolicyConfig& c) { return c.diffusion.ChunkSteps(); }
int FlowSteps(const PolicyConfig& c) { return c.flow_matching.n_steps; }
const PolicyMaker kDp{MakeUnet<UnetPolicy::Objective::kDiffusion>, DiffusionSteps};
const PolicyMaker kFp{MakeUnet<UnetPolicy::Objective::kFlowMatching>, FlowSteps};
void NoChange(PolicyConfig*) {}
// n_obs_steps of the ablations.
std::function<void(PolicyConfig*)> ObsSteps(int n) {
  return [n](PolicyConfig* c) { c->obs.n_obs_steps = n; };
}

std::unique_ptr<Policy> MakeAct(const PolicyConfig& config, const at::Device& device) {
  return std::make_unique<ActPolicy>(config, device);
}
const PolicyMaker kAct{MakeAct, [](const PolicyConfig&) { return 1; }};
// ACT reads one observation step and predicts chunks of 30 (ManiSkill's ACT baseline).
void ActHorizons(PolicyConfig* c) {
  c->obs.n_obs_steps = 1;
  c->obs.pred_horizon = 30;
}

std::unique_ptr<Policy> MakeMtp(const PolicyConfig& config, const at::Device& device) {
  return std::make_unique<MtpPolicy>(config, device);
}
const PolicyMaker kMtp{MakeMtp, [](const PolicyConfig& c) {
                         return c.mtp.head == "diffusion" ? DiffusionSteps(c) : FlowSteps(c);
                       }};
// The two-stream form: RGB and state of the current step, T = `steps` flows, `fusion`, `head`.
std::function<void(PolicyConfig*)> TwoStream(const char* fusion, int steps = 8,
                                             const char* head = "flow_matching",
                                             const char* method = nullptr) {
  return [=](PolicyConfig* c) {
    c->obs.n_obs_steps = 1;
    c->optical_flow.steps = steps;
    c->mtp.fusion = fusion;
    c->mtp.head = head;
    if (method) c->optical_flow.method = method;
  };
}

// A TorchScript policy is loaded from its spec (LoadPolicy), never built from a config.
std::unique_ptr<Policy> RefuseTorchScript(const PolicyConfig&, const at::Device&) {
  throw InputError(Msg("policy '", kTorchScriptPolicy, "' is a module trained elsewhere: ",
                       "evaluate its spec file (mtpbench eval --checkpoint SPEC.yaml)"));
}
const PolicyMaker kTorchScript{RefuseTorchScript, [](const PolicyConfig&) { return 1; }};

}  // namespace

const std::vector<std::string>& FamilyConfigBlocks() {
  static const std::vector<std::string> kBlocks = {"encoder",       "unet", "diffusion",
                                                   "flow_matching", "mtp",  "act"};
  return kBlocks;
}

const std::vector<PolicyInfo>& RegisteredPolicies() {
  const PolicyFamily* unet = &UnetFamily();
  const PolicyFamily* mtp = &MtpFamily();
  // n_obs_steps of the multi-obs variants is T+1 with T = 8 flow steps.
  static const std::vector<PolicyInfo> kPolicies = {
      {"dp", "Diffusion Policy: DDPM U-Net on 2 RGB + state steps", NoChange, kDp, unet},
      {"fp", "Flow Matching Policy: CFM U-Net, Euler sampling", NoChange, kFp, unet},
      {"dp_single_obs", "DP ablation: n_obs_steps = 1", ObsSteps(1), kDp, unet},
      {"fp_single_obs", "FP ablation: n_obs_steps = 1", ObsSteps(1), kFp, unet},
      {"dp_multi_obs", "DP ablation: n_obs_steps = T+1 = 9 RGB frames", ObsSteps(9), kDp, unet},
      {"fp_multi_obs", "FP ablation: n_obs_steps = T+1 = 9 RGB frames", ObsSteps(9), kFp, unet},
      {"act", "ACT: CVAE transformer over image tokens + state, chunk 30, L1 + KL", ActHorizons,
       kAct, &ActFamily()},
      {"mtp", "MTP: RGB + T=8 flows, TempoFormer, CFM U-Net", TwoStream("tempoformer"), kMtp, mtp},
      {"mtp_concat", "MTP ablation: TempoFormer -> concatenated flow features + MLP",
       TwoStream("concat"), kMtp, mtp},
      {"mtp_average", "MTP ablation: TempoFormer -> learnable weighted sum of flow features",
       TwoStream("average"), kMtp, mtp},
      {"mtp_cross_attention", "MTP ablation: spatial feature cross-attends over flow features",
       TwoStream("cross_attention"), kMtp, mtp},
      {"mtp_t2", "MTP with T=2 flow steps", TwoStream("tempoformer", 2), kMtp, mtp},
      {"mtp_t4", "MTP with T=4 flow steps", TwoStream("tempoformer", 4), kMtp, mtp},
      {"mtp_t6", "MTP with T=6 flow steps", TwoStream("tempoformer", 6), kMtp, mtp},
      {"mtp_gt", "MTP on the renderer's ground-truth flow (oracle; evaluation only)",
       TwoStream("tempoformer", 8, "flow_matching", "gt"), kMtp, mtp},
      {"mtp_tvl1", "MTP on OpenCV's TV-L1 flow (the paper's estimator)",
       TwoStream("tempoformer", 8, "flow_matching", "tvl1"), kMtp, mtp},
      {"mtp_dis", "MTP on OpenCV DIS flow", TwoStream("tempoformer", 8, "flow_matching", "dis"),
       kMtp, mtp},
      {"dp_two_stream", "DP two-stream: RGB + T=8 flow features concatenated, DDPM U-Net",
       TwoStream("two_stream", 8, "diffusion"), kMtp, mtp},
      {"fp_two_stream", "FP two-stream: RGB + T=8 flow features concatenated, CFM U-Net",
       TwoStream("two_stream", 8, "flow_matching"), kMtp, mtp},
      {kTorchScriptPolicy,
       "a TorchScript module trained elsewhere, from its spec (evaluation only)", NoChange,
       kTorchScript, &TorchScriptFamily()},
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
  throw InputError(UnknownName("policy", name, PolicyNames()));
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
  return info.maker.make(config, device);
}

}  // namespace mtp::policy
