#include "policy/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <set>

#include "common/config.h"
#include "common/error.h"

namespace mtp::policy {
namespace {

// One config field: where it lives, how to read it from YAML and how to write it back. A single
// table keeps reading, writing and comparing in step: a field added here is covered by all three.
struct Field {
  std::string section;  // "" = top level
  std::string key;
  std::function<void(const YAML::Node& section_node, const std::string& where)> read;
  std::function<YAML::Node()> write;
};

template <typename T>
void Add(std::vector<Field>* fields, const std::string& section, const std::string& key, T* ptr) {
  fields->push_back(Field{
      section, key,
      [key, ptr](const YAML::Node& node, const std::string& where) {
        ReadKey(node, where, key, ptr);
      },
      [ptr] {
        YAML::Node n(*ptr);
        if constexpr (!std::is_arithmetic_v<T> && !std::is_same_v<T, std::string>) {
          n.SetStyle(YAML::EmitterStyle::Flow);
        }
        return n;
      }});
}

std::vector<Field> Fields(PolicyConfig* c) {
  std::vector<Field> f;
  Add(&f, "", "policy", &c->policy);
  Add(&f, "", "task", &c->task);
  Add(&f, "", "action_dim", &c->action_dim);
  Add(&f, "", "state_dim", &c->state_dim);
  Add(&f, "obs", "n_obs_steps", &c->obs.n_obs_steps);
  Add(&f, "obs", "pred_horizon", &c->obs.pred_horizon);
  Add(&f, "obs", "act_horizon", &c->obs.act_horizon);
  Add(&f, "obs", "image_size", &c->obs.image_size);
  Add(&f, "obs", "crop_fraction", &c->obs.crop_fraction);
  Add(&f, "encoder", "type", &c->encoder.type);
  Add(&f, "encoder", "in_channels", &c->encoder.in_channels);
  Add(&f, "encoder", "feature_dim", &c->encoder.feature_dim);
  Add(&f, "encoder", "num_keypoints", &c->encoder.num_keypoints);
  Add(&f, "encoder", "channels", &c->encoder.channels);
  Add(&f, "unet", "down_dims", &c->unet.down_dims);
  Add(&f, "unet", "kernel_size", &c->unet.kernel_size);
  Add(&f, "unet", "n_groups", &c->unet.n_groups);
  Add(&f, "unet", "time_embed_dim", &c->unet.time_embed_dim);
  Add(&f, "diffusion", "train_steps", &c->diffusion.train_steps);
  Add(&f, "diffusion", "sampler", &c->diffusion.sampler);
  Add(&f, "diffusion", "ddim_steps", &c->diffusion.ddim_steps);
  Add(&f, "diffusion", "ddim_eta", &c->diffusion.ddim_eta);
  Add(&f, "diffusion", "clip_sample", &c->diffusion.clip_sample);
  Add(&f, "flow", "n_steps", &c->flow.n_steps);
  Add(&f, "flow", "time_scale", &c->flow.time_scale);
  Add(&f, "train", "iterations", &c->train.iterations);
  Add(&f, "train", "batch_size", &c->train.batch_size);
  Add(&f, "train", "lr", &c->train.lr);
  Add(&f, "train", "beta1", &c->train.beta1);
  Add(&f, "train", "beta2", &c->train.beta2);
  Add(&f, "train", "weight_decay", &c->train.weight_decay);
  Add(&f, "train", "warmup_steps", &c->train.warmup_steps);
  Add(&f, "train", "ema_power", &c->train.ema_power);
  Add(&f, "train", "ema_max_decay", &c->train.ema_max_decay);
  Add(&f, "train", "grad_clip_norm", &c->train.grad_clip_norm);
  Add(&f, "train", "checkpoint_every", &c->train.checkpoint_every);
  Add(&f, "train", "log_every", &c->train.log_every);
  Add(&f, "train", "seed", &c->train.seed);
  Add(&f, "train", "num_threads", &c->train.num_threads);
  Add(&f, "train", "channels_last", &c->train.channels_last);
  return f;
}

std::string Join(const std::vector<int>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

}  // namespace

int ObsConfig::CropSize() const {
  return std::max(1, static_cast<int>(std::lround(image_size * crop_fraction)));
}

void PolicyConfig::Validate(bool need_dims) const {
  Require(!policy.empty(), "policy", "a policy name", "''");
  Require(action_dim >= 0, "action_dim", ">= 0 (0 = from the dataset)", action_dim);
  Require(state_dim >= 0, "state_dim", ">= 0 (0 = from the dataset)", state_dim);
  if (need_dims) {
    Require(action_dim > 0, "action_dim", "> 0", action_dim);
    Require(state_dim > 0, "state_dim", "> 0", state_dim);
  }
  Require(obs.n_obs_steps >= 1, "obs.n_obs_steps", ">= 1", obs.n_obs_steps);
  Require(obs.act_horizon >= 1, "obs.act_horizon", ">= 1", obs.act_horizon);
  Require(obs.pred_horizon >= obs.n_obs_steps - 1 + obs.act_horizon, "obs.pred_horizon",
          ">= n_obs_steps - 1 + act_horizon", obs.pred_horizon);
  const int levels = static_cast<int>(unet.down_dims.size());
  Require(levels >= 1, "unet.down_dims", "a non-empty list", Join(unet.down_dims));
  // Every level but the last halves the horizon; the skip connections need exact halving.
  Require(obs.pred_horizon % (1 << (levels - 1)) == 0, "obs.pred_horizon",
          Msg("divisible by 2^(levels-1) = ", 1 << (levels - 1)).c_str(), obs.pred_horizon);
  Require(obs.image_size >= 16, "obs.image_size", ">= 16", obs.image_size);
  Require(obs.crop_fraction > 0.0 && obs.crop_fraction <= 1.0, "obs.crop_fraction", "in (0, 1]",
          obs.crop_fraction);
  Require(encoder.type == "resnet18" || encoder.type == "small", "encoder.type",
          "'resnet18' or 'small'", encoder.type);
  Require(encoder.in_channels >= 1, "encoder.in_channels", ">= 1", encoder.in_channels);
  Require(encoder.feature_dim >= 1, "encoder.feature_dim", ">= 1", encoder.feature_dim);
  Require(encoder.num_keypoints >= 1, "encoder.num_keypoints", ">= 1", encoder.num_keypoints);
  if (encoder.type == "small") {
    Require(!encoder.channels.empty(), "encoder.channels", "a non-empty list", "[]");
    for (int ch : encoder.channels) {
      // GroupNorm uses channels/16 groups (policies.md), so channels must be multiples of 16.
      Require(ch >= 16 && ch % 16 == 0, "encoder.channels", "multiples of 16",
              Join(encoder.channels));
    }
  }
  for (int d : unet.down_dims) {
    Require(d >= unet.n_groups && d % unet.n_groups == 0, "unet.down_dims",
            Msg("multiples of unet.n_groups = ", unet.n_groups).c_str(), Join(unet.down_dims));
  }
  Require(unet.kernel_size >= 1 && unet.kernel_size % 2 == 1, "unet.kernel_size", "odd and >= 1",
          unet.kernel_size);
  Require(unet.n_groups >= 1, "unet.n_groups", ">= 1", unet.n_groups);
  Require(unet.time_embed_dim >= 4 && unet.time_embed_dim % 2 == 0, "unet.time_embed_dim",
          "even and >= 4", unet.time_embed_dim);
  Require(diffusion.train_steps >= 2, "diffusion.train_steps", ">= 2", diffusion.train_steps);
  Require(diffusion.sampler == "ddpm" || diffusion.sampler == "ddim", "diffusion.sampler",
          "'ddpm' or 'ddim'", diffusion.sampler);
  Require(diffusion.ddim_steps >= 1 && diffusion.ddim_steps <= diffusion.train_steps,
          "diffusion.ddim_steps", "in [1, train_steps]", diffusion.ddim_steps);
  Require(diffusion.ddim_eta >= 0.0 && diffusion.ddim_eta <= 1.0, "diffusion.ddim_eta",
          "in [0, 1]", diffusion.ddim_eta);
  Require(flow.n_steps >= 1, "flow.n_steps", ">= 1", flow.n_steps);
  Require(flow.time_scale > 0.0, "flow.time_scale", "> 0", flow.time_scale);
  Require(train.iterations >= 1, "train.iterations", ">= 1", train.iterations);
  Require(train.batch_size >= 1, "train.batch_size", ">= 1", train.batch_size);
  Require(train.lr > 0.0 && std::isfinite(train.lr), "train.lr", "> 0", train.lr);
  Require(train.beta1 >= 0.0 && train.beta1 < 1.0, "train.beta1", "in [0, 1)", train.beta1);
  Require(train.beta2 >= 0.0 && train.beta2 < 1.0, "train.beta2", "in [0, 1)", train.beta2);
  Require(train.weight_decay >= 0.0, "train.weight_decay", ">= 0", train.weight_decay);
  Require(train.warmup_steps >= 0, "train.warmup_steps", ">= 0", train.warmup_steps);
  Require(train.ema_power > 0.0, "train.ema_power", "> 0", train.ema_power);
  Require(train.ema_max_decay >= 0.0 && train.ema_max_decay < 1.0, "train.ema_max_decay",
          "in [0, 1)", train.ema_max_decay);
  Require(train.grad_clip_norm >= 0.0, "train.grad_clip_norm", ">= 0 (0 = off)",
          train.grad_clip_norm);
  Require(train.checkpoint_every >= 1, "train.checkpoint_every", ">= 1", train.checkpoint_every);
  Require(train.log_every >= 1, "train.log_every", ">= 1", train.log_every);
  Require(train.num_threads >= 0, "train.num_threads", ">= 0 (0 = all cores)", train.num_threads);
}

void ApplyYaml(const YAML::Node& node, PolicyConfig* config) {
  if (!node || node.IsNull()) return;
  if (!node.IsMap()) throw InputError("policy config must be a YAML map of keys");
  auto fields = Fields(config);
  std::map<std::string, std::set<std::string>> known;
  for (const auto& f : fields) known[f.section].insert(f.key);
  std::set<std::string> top = known[""];
  for (const auto& [section, keys] : known) {
    if (!section.empty()) top.insert(section);
  }
  RejectUnknownKeys(node, "", top);
  for (const auto& [section, keys] : known) {
    if (section.empty()) continue;
    if (node[section] && !node[section].IsMap() && !node[section].IsNull()) {
      throw InputError(Msg("config key '", section, "' must be a map of keys"));
    }
    RejectUnknownKeys(node[section], section, keys);
  }
  for (const auto& f : fields) {
    if (f.section.empty()) {
      f.read(node, "");
    } else if (node[f.section]) {
      f.read(node[f.section], f.section);
    }
  }
}

void ApplyYamlFile(const std::string& path, PolicyConfig* config) {
  const YAML::Node node = LoadYamlFile(path);
  try {
    ApplyYaml(node, config);
  } catch (const InputError& e) {
    throw InputError(Msg("config '", path, "': ", e.what()));
  }
}

PolicyConfig ConfigFromYamlText(const std::string& text, const std::string& where) {
  PolicyConfig config;
  try {
    ApplyYaml(YAML::Load(text), &config);
  } catch (const YAML::Exception& e) {
    throw InputError(Msg(where, ": stored config is not valid YAML: ", e.what()));
  } catch (const InputError& e) {
    throw InputError(Msg(where, ": ", e.what()));
  }
  return config;
}

std::string ToYamlText(const PolicyConfig& config) {
  PolicyConfig copy = config;
  YAML::Node root(YAML::NodeType::Map);
  for (const auto& f : Fields(&copy)) {
    if (f.section.empty()) {
      root[f.key] = f.write();
    } else {
      root[f.section][f.key] = f.write();
    }
  }
  YAML::Emitter out;
  out.SetDoublePrecision(15);  // decimal inputs of <= 15 digits round-trip exactly
  out << root;
  return std::string(out.c_str()) + "\n";
}

std::map<std::string, std::string> FlattenConfig(const PolicyConfig& config) {
  PolicyConfig copy = config;
  std::map<std::string, std::string> flat;
  for (const auto& f : Fields(&copy)) {
    YAML::Emitter out;
    out.SetDoublePrecision(15);
    out << f.write();
    flat[f.section.empty() ? f.key : f.section + "." + f.key] = out.c_str();
  }
  return flat;
}

std::vector<std::string> PresetNames() {
  std::vector<std::string> names;
  const std::filesystem::path dir = ProjectRoot() + "/configs/presets";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string PresetPath(const std::string& name) {
  const std::string path = ProjectRoot() + "/configs/presets/" + name + ".yaml";
  if (!std::filesystem::exists(path)) {
    std::string list;
    for (const auto& n : PresetNames()) list += (list.empty() ? "" : ", ") + n;
    throw InputError(Msg("unknown preset '", name, "' (known: ", list, ")"));
  }
  return path;
}

}  // namespace mtp::policy
