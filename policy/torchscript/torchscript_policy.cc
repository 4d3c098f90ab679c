#include "policy/torchscript/torchscript_policy.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include "common/config_fields.h"
#include "common/error.h"

namespace mtp::policy {
namespace fs = std::filesystem;

const PolicyFamily& TorchScriptFamily() {
  static const PolicyFamily kFamily{kTorchScriptPolicy, nullptr, {}, false, false};
  return kFamily;
}

namespace {

const std::vector<std::string>& InputNames() {
  static const std::vector<std::string> kNames = {"rgb", "state", "noise"};
  return kNames;
}

// The first line of a libtorch error (its backtraces follow on later lines).
std::string FirstLine(const std::string& what) { return what.substr(0, what.find('\n')); }

void CheckRange(const std::vector<double>& lo, const std::vector<double>& hi, const char* lo_key,
                const char* hi_key, int dim) {
  if (lo.empty() && hi.empty()) return;
  if (static_cast<int>(lo.size()) != dim || static_cast<int>(hi.size()) != dim)
    throw InputError(Msg("normalization.", lo_key, " and normalization.", hi_key, " must hold ",
                         dim, " numbers each, got ", lo.size(), " and ", hi.size()));
  for (int i = 0; i < dim; ++i)
    if (!(hi[i] >= lo[i]) || !std::isfinite(lo[i]) || !std::isfinite(hi[i]))
      throw InputError(Msg("normalization.", hi_key, "[", i, "] = ", hi[i], " is not a finite ",
                           "number >= ", lo_key, "[", i, "] = ", lo[i]));
}

at::Tensor AsTensor(const std::vector<double>& v) {
  return torch::tensor(std::vector<float>(v.begin(), v.end()), torch::kFloat32);
}

}  // namespace

void TorchScriptNormalization::Describe(ConfigFields* f) {
  f->Add("state_min", &state_min);
  f->Add("state_max", &state_max);
  f->Add("action_min", &action_min);
  f->Add("action_max", &action_max);
}

void TorchScriptSpec::Describe(ConfigFields* f) {
  f->Add("torchscript", &torchscript);
  f->Add("task", &task);
  f->Add("inputs", &inputs);
  f->Add("n_obs_steps", &n_obs_steps);
  f->Add("image_size", &image_size);
  f->Add("crop_size", &crop_size);
  f->Add("action_horizon", &action_horizon);
  f->Add("act_horizon", &act_horizon);
  f->Add("state_dim", &state_dim);
  f->Add("action_dim", &action_dim);
  f->Section("normalization", &normalization);
}

void TorchScriptSpec::Validate() const {
  Require(!torchscript.empty(), "torchscript", "the module's file", "''");
  Require(!inputs.empty(), "inputs", "a non-empty list of rgb, state, noise", "[]");
  for (size_t i = 0; i < inputs.size(); ++i) {
    if (std::find(InputNames().begin(), InputNames().end(), inputs[i]) == InputNames().end())
      throw InputError(UnknownName("input", inputs[i], InputNames(), Msg("inputs[", i, "]")));
    if (std::find(inputs.begin(), inputs.begin() + i, inputs[i]) != inputs.begin() + i)
      throw InputError(Msg("inputs[", i, "]: '", inputs[i], "' is given twice"));
  }
  Require(n_obs_steps >= 1, "n_obs_steps", ">= 1", n_obs_steps);
  Require(image_size >= 8, "image_size", ">= 8", image_size);
  Require(crop_size >= 0 && crop_size <= image_size, "crop_size", "in 0..image_size (0 = none)",
          crop_size);
  Require(action_horizon >= 1, "action_horizon", ">= 1", action_horizon);
  Require(act_horizon >= 1 && act_horizon <= action_horizon, "act_horizon", "in 1..action_horizon",
          act_horizon);
  Require(state_dim >= 1, "state_dim", ">= 1 (the agent state's length)", state_dim);
  Require(action_dim >= 1, "action_dim", ">= 1", action_dim);
  CheckRange(normalization.state_min, normalization.state_max, "state_min", "state_max", state_dim);
  CheckRange(normalization.action_min, normalization.action_max, "action_min", "action_max",
             action_dim);
}

bool IsTorchScriptSpec(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  return ext == ".yaml" || ext == ".yml";
}

TorchScriptSpec ReadTorchScriptSpec(const std::string& path) {
  const std::string what = Msg("torchscript spec '", path, "'");
  if (!fs::is_regular_file(path)) throw InputError(Msg(what, " does not exist"));
  TorchScriptSpec spec;
  try {
    ApplyYaml(LoadYamlFile(path), &spec);
    spec.Validate();
  } catch (const InputError& e) {
    throw InputError(Msg(what, ": ", e.what()));
  }
  return spec;
}

std::string TorchScriptModelPath(const std::string& spec_path, const TorchScriptSpec& spec) {
  const fs::path model(spec.torchscript);
  return model.is_absolute() ? model.string()
                             : (fs::path(spec_path).parent_path() / model).string();
}

PolicyConfig TorchScriptConfig(const TorchScriptSpec& spec) {
  PolicyConfig c;
  c.policy = kTorchScriptPolicy;
  c.task = spec.task;
  c.state_dim = spec.state_dim;
  c.action_dim = spec.action_dim;
  c.obs.n_obs_steps = spec.n_obs_steps;
  c.obs.image_size = spec.image_size;
  c.obs.crop_fraction =
      spec.crop_size > 0 ? static_cast<double>(spec.crop_size) / spec.image_size : 1.0;
  c.obs.act_horizon = spec.act_horizon;
  c.obs.pred_horizon = spec.n_obs_steps - 1 + spec.action_horizon;
  return c;
}

CheckpointMeta TorchScriptMeta(const std::string& spec_path) {
  CheckpointMeta meta;
  meta.config = TorchScriptConfig(ReadTorchScriptSpec(spec_path));
  return meta;
}

std::unique_ptr<Policy> LoadTorchScriptPolicy(const std::string& spec_path,
                                              const at::Device& device) {
  return std::make_unique<TorchScriptPolicy>(spec_path, device);
}

TorchScriptPolicy::TorchScriptPolicy(const std::string& spec_path, const at::Device& device)
    : TorchScriptPolicy(ReadTorchScriptSpec(spec_path), spec_path, device) {}

TorchScriptPolicy::TorchScriptPolicy(TorchScriptSpec spec, const std::string& spec_path,
                                     const at::Device& device)
    : Policy(TorchScriptConfig(spec), device),
      spec_(std::move(spec)),
      model_path_(TorchScriptModelPath(spec_path, spec_)) {
  if (!fs::is_regular_file(model_path_))
    throw InputError(
        Msg("torchscript spec '", spec_path, "': torchscript: '", model_path_, "' does not exist"));
  try {
    module_ = torch::jit::load(model_path_, device);
  } catch (const std::exception& e) {
    throw InputError(Msg("torchscript '", model_path_, "' is not a TorchScript module (",
                         FirstLine(e.what()), ")"));
  }
  module_.eval();
  const auto& n = spec_.normalization;
  if (!n.state_min.empty() || !n.action_min.empty()) {
    // A side without statistics passes through: the range [-1, 1] is the identity scaling.
    const auto side = [](const std::vector<double>& v, int dim, double fill) {
      return v.empty() ? torch::full({dim}, fill, torch::kFloat32) : AsTensor(v);
    };
    set_normalizer(
        {side(n.state_min, spec_.state_dim, -1.0), side(n.state_max, spec_.state_dim, 1.0),
         side(n.action_min, spec_.action_dim, -1.0), side(n.action_max, spec_.action_dim, 1.0)});
  }
}

std::vector<c10::IValue> TorchScriptPolicy::Inputs(const ObsWindow& window,
                                                   Generators& gens) const {
  const int64_t b = window.state.size(0), n = spec_.n_obs_steps;
  if (window.state.dim() != 3 || window.state.size(1) != n ||
      window.state.size(2) != spec_.state_dim)
    throw InputError(Msg("observation window state has shape ", window.state.sizes(),
                         ", expected [B, ", n, ", ", spec_.state_dim, "]"));
  std::vector<c10::IValue> args;
  for (const auto& input : spec_.inputs) {
    if (input == "rgb") {
      // PrepareEvalImages gives [-1, 1]; TorchScript policies take [0, 1], as most exporters do.
      args.emplace_back((PrepareEvalImages(window.rgb) + 1.0) * 0.5);
    } else if (input == "state") {
      at::Tensor state = window.state.to(device_, torch::kFloat32);
      if (normalizer_.defined()) state = normalizer_.NormalizeState(state);
      args.emplace_back(state.contiguous());
    } else {
      const auto like = torch::empty({b, spec_.action_horizon, spec_.action_dim},
                                     torch::TensorOptions().dtype(torch::kFloat32).device(device_));
      args.emplace_back(NoiseLike(like, gens));
    }
  }
  return args;
}

at::Tensor TorchScriptPolicy::PredictChunk(const ObsWindow& window, Generators& gens) {
  torch::InferenceMode guard;
  auto args = Inputs(window, gens);
  const int64_t b = window.state.size(0);
  c10::IValue out;
  try {
    out = module_.forward(std::move(args));
  } catch (const std::exception& e) {
    throw InputError(Msg("torchscript '", model_path_, "': forward() failed on inputs [",
                         JoinNames(spec_.inputs), "] (", FirstLine(e.what()), ")"));
  }
  if (!out.isTensor())
    throw InputError(Msg("torchscript '", model_path_, "': forward() returned a ", out.tagKind(),
                         ", expected a tensor"));
  at::Tensor actions = out.toTensor();
  if (actions.dim() != 3 || actions.size(0) != b || actions.size(1) != spec_.action_horizon ||
      actions.size(2) != spec_.action_dim)
    throw InputError(Msg("torchscript '", model_path_, "': forward() returned shape ",
                         actions.sizes(), ", expected [", b, ", ", spec_.action_horizon, ", ",
                         spec_.action_dim, "] (batch, action_horizon, action_dim)"));
  actions = actions.to(device_, torch::kFloat32);
  if (!torch::isfinite(actions).all().item<bool>())
    throw InputError(Msg("torchscript '", model_path_, "': forward() returned non-finite actions"));
  if (normalizer_.defined()) actions = normalizer_.UnnormalizeAction(actions);
  // The rows before the current step are never executed (SelectActions starts at n_obs - 1).
  if (spec_.n_obs_steps > 1)
    actions = torch::cat(
        {torch::zeros({b, spec_.n_obs_steps - 1, spec_.action_dim}, actions.options()), actions},
        1);
  return actions;
}

LossOutput TorchScriptPolicy::ComputeLoss(const Batch&, at::Generator&) {
  throw InputError(Msg("torchscript '", model_path_, "' is evaluated here, not trained ",
                       "(train it where it was written, then export it again)"));
}

}  // namespace mtp::policy
