// A policy trained elsewhere: a TorchScript module (torch.jit.script / trace, saved with
// torch.jit.save) plus a YAML spec saying how to feed it. The spec takes the place of a
// checkpoint everywhere one is read (eval, profile, suite methods with `checkpoint:`):
//
//   torchscript: pushcube_bc.pt   # the module, relative to this file
//   task: PushCube                # optional: the task it was trained on (eval refuses others)
//   inputs: [rgb, state, noise]   # forward()'s arguments, in order (any subset, each once)
//   n_obs_steps: 2                # observation window
//   image_size: 64                # frames resized (area filter) to image_size^2 ...
//   crop_size: 0                  # ... then centre-cropped to crop_size^2 (0 = no crop)
//   action_horizon: 16            # actions forward() returns, the first for the current step
//   act_horizon: 8                # of which this many are executed before the next call
//   state_dim: 25                 # agent state: qpos 9, qvel 9, tcp_pose 7 (+ goal_pos 3)
//   action_dim: 4
//   normalization:                # optional min-max scaling to [-1, 1] (the default: none)
//     state_min: [...]            # state_dim numbers each; forward() then gets scaled states
//     state_max: [...]
//     action_min: [...]           # action_dim numbers each; forward()'s output is unscaled
//     action_max: [...]
//
// forward() receives float32 tensors on the policy's device: rgb [B, n_obs_steps, 3, S, S] in
// [0, 1] (S = crop_size or image_size), state [B, n_obs_steps, state_dim], noise
// [B, action_horizon, action_dim] standard normal drawn from each episode's sampling generator
// (so a stochastic policy is as reproducible as ours), and returns [B, action_horizon,
// action_dim] actions (pd_ee_delta_pos: the TCP displacement in [-1, 1] and the gripper).
#pragma once

#include <torch/nn/module.h>
#include <torch/script.h>

#include <memory>
#include <string>
#include <vector>

#include "policy/checkpoint.h"
#include "policy/policy.h"
#include "policy/registry.h"

namespace mtp::policy {

// The name TorchScript policies carry in configs and records (a registered, untrainable kind).
inline constexpr const char* kTorchScriptPolicy = "torchscript";
// Its family: no config blocks (the spec file says everything), no checks, not trainable.
const PolicyFamily& TorchScriptFamily();

struct TorchScriptNormalization {
  std::vector<double> state_min, state_max, action_min, action_max;  // all empty = none
  void Describe(ConfigFields* f);
};

struct TorchScriptSpec {
  std::string torchscript;
  std::string task;
  std::vector<std::string> inputs = {"rgb", "state"};
  int n_obs_steps = 1;
  int image_size = 128;
  int crop_size = 0;
  int action_horizon = 16;
  int act_horizon = 8;
  int state_dim = 0;
  int action_dim = 0;
  TorchScriptNormalization normalization;
  void Describe(ConfigFields* f);
  // InputError naming the key and the problem.
  void Validate() const;
};

// True when `path` names a TorchScript spec (a .yaml / .yml file) rather than a checkpoint.
bool IsTorchScriptSpec(const std::string& path);
// Reads and validates a spec; InputError naming the file and the key.
TorchScriptSpec ReadTorchScriptSpec(const std::string& path);
// The module file a spec names, resolved against the spec's folder.
std::string TorchScriptModelPath(const std::string& spec_path, const TorchScriptSpec& spec);
// The policy config the evaluation sees: policy "torchscript", the spec's windows and sizes.
PolicyConfig TorchScriptConfig(const TorchScriptSpec& spec);
// What a checkpoint's metadata would hold: TorchScriptConfig of the spec; step 0.
CheckpointMeta TorchScriptMeta(const std::string& spec_path);
// The spec's module loaded on `device`; InputError naming the file if it is missing or not a
// TorchScript archive.
std::unique_ptr<Policy> LoadTorchScriptPolicy(const std::string& spec_path,
                                              const at::Device& device);

class TorchScriptPolicy : public Policy {
 public:
  TorchScriptPolicy(const std::string& spec_path, const at::Device& device);

  // An empty module: nothing here is trained.
  torch::nn::Module& network() override { return empty_; }
  // Calls forward() on the spec's inputs; InputError naming the module file when it fails or
  // returns a tensor of another shape or non-finite values. Returns [B, pred_horizon, A] with
  // pred_horizon = n_obs_steps - 1 + action_horizon (the rows before the current step zero).
  at::Tensor PredictChunk(const ObsWindow& window, Generators& gens) override;
  // InputError: a TorchScript policy is evaluated here, trained elsewhere.
  LossOutput ComputeLoss(const Batch& batch, at::Generator& gen) override;

 private:
  // The spec read once, by the public constructor.
  TorchScriptPolicy(TorchScriptSpec spec, const std::string& spec_path, const at::Device& device);
  std::vector<c10::IValue> Inputs(const ObsWindow& window, Generators& gens) const;

  TorchScriptSpec spec_;
  std::string model_path_;
  torch::jit::Module module_;
  torch::nn::Module empty_;
};

}  // namespace mtp::policy
