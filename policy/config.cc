#include "policy/config.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "policy/registry.h"

namespace mtp::policy {

std::string JoinInts(const std::vector<int>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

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
  Require(obs.image_size >= 16, "obs.image_size", ">= 16", obs.image_size);
  Require(obs.crop_fraction > 0.0 && obs.crop_fraction <= 1.0, "obs.crop_fraction", "in (0, 1]",
          obs.crop_fraction);
  Require(obs.state_scaling == "minmax" || obs.state_scaling == "grouped", "obs.state_scaling",
          "minmax or grouped", obs.state_scaling);
  Require(encoder.type == "resnet18" || encoder.type == "small", "encoder.type",
          "'resnet18' or 'small'", encoder.type);
  Require(encoder.in_channels >= 1, "encoder.in_channels", ">= 1", encoder.in_channels);
  Require(encoder.feature_dim >= 1, "encoder.feature_dim", ">= 1", encoder.feature_dim);
  Require(encoder.num_keypoints >= 1, "encoder.num_keypoints", ">= 1", encoder.num_keypoints);
  if (encoder.type == "small") {
    Require(!encoder.channels.empty(), "encoder.channels", "a non-empty list", "[]");
    for (int ch : encoder.channels) {
      // GroupNorm uses channels/16 groups, so channels must be multiples of 16.
      Require(ch >= 16 && ch % 16 == 0, "encoder.channels", "multiples of 16",
              JoinInts(encoder.channels));
    }
  }
  Require(train.iterations >= 1, "train.iterations", ">= 1", train.iterations);
  Require(train.batch_size >= 1, "train.batch_size", ">= 1", train.batch_size);
  Require(train.lr > 0.0 && std::isfinite(train.lr), "train.lr", "> 0", train.lr);
  Require(train.beta1 >= 0.0 && train.beta1 < 1.0, "train.beta1", "in [0, 1)", train.beta1);
  Require(train.beta2 >= 0.0 && train.beta2 < 1.0, "train.beta2", "in [0, 1)", train.beta2);
  Require(train.weight_decay >= 0.0, "train.weight_decay", ">= 0", train.weight_decay);
  Require(train.autocast == "off" || train.autocast == "bf16", "train.autocast", "off or bf16",
          train.autocast);
  Require(train.state_noise >= 0.0 && std::isfinite(train.state_noise), "train.state_noise", ">= 0",
          train.state_noise);
  Require(train.warmup_steps >= 0, "train.warmup_steps", ">= 0", train.warmup_steps);
  Require(train.ema_power > 0.0, "train.ema_power", "> 0", train.ema_power);
  Require(train.ema_max_decay >= 0.0 && train.ema_max_decay < 1.0, "train.ema_max_decay",
          "in [0, 1)", train.ema_max_decay);
  Require(train.grad_clip_norm >= 0.0, "train.grad_clip_norm", ">= 0 (0 = off)",
          train.grad_clip_norm);
  Require(train.checkpoint_every >= 1, "train.checkpoint_every", ">= 1", train.checkpoint_every);
  Require(train.log_every >= 1, "train.log_every", ">= 1", train.log_every);
  Require(train.num_threads >= 0, "train.num_threads", ">= 0 (0 = all cores)", train.num_threads);
  if (HasTemporalStream()) optical_flow.Validate("optical_flow");
  world.Validate();
  const auto& family_checks = FindPolicy(policy).family->validate;
  if (family_checks) family_checks(*this);
}

bool PolicyConfig::HasTemporalStream() const { return FindPolicy(policy).family->temporal_stream; }

void ObsConfig::Describe(ConfigFields* f) {
  f->Add("n_obs_steps", &n_obs_steps);
  f->Add("pred_horizon", &pred_horizon);
  f->Add("act_horizon", &act_horizon);
  f->Add("image_size", &image_size);
  f->Add("crop_fraction", &crop_fraction);
  f->Add("state_scaling", &state_scaling);
}

void EncoderConfig::Describe(ConfigFields* f) {
  f->Add("type", &type);
  f->Add("in_channels", &in_channels);
  f->Add("feature_dim", &feature_dim);
  f->Add("num_keypoints", &num_keypoints);
  f->Add("channels", &channels);
}

void TrainConfig::Describe(ConfigFields* f) {
  f->Add("iterations", &iterations);
  f->Add("batch_size", &batch_size);
  f->Add("lr", &lr);
  f->Add("beta1", &beta1);
  f->Add("beta2", &beta2);
  f->Add("weight_decay", &weight_decay);
  f->Add("warmup_steps", &warmup_steps);
  f->Add("ema_power", &ema_power);
  f->Add("ema_max_decay", &ema_max_decay);
  f->Add("grad_clip_norm", &grad_clip_norm);
  f->Add("checkpoint_every", &checkpoint_every);
  f->Add("log_every", &log_every);
  f->Add("seed", &seed);
  f->Add("num_threads", &num_threads);
  f->Add("channels_last", &channels_last);
  f->Add("autocast", &autocast);
  f->Add("state_noise", &state_noise);
}

void PolicyConfig::Describe(ConfigFields* f) {
  f->Add("policy", &policy);
  f->Add("task", &task);
  f->Add("action_dim", &action_dim);
  f->Add("state_dim", &state_dim);
  f->Section("obs", &obs);
  f->Section("encoder", &encoder);
  f->Section("unet", &unet);
  f->Section("diffusion", &diffusion);
  f->Section("flow_matching", &flow_matching);
  f->Section("optical_flow", &optical_flow);
  f->Section("mtp", &mtp);
  f->Section("train", &train);
  f->Section("act", &act);
  f->Section("world", &world);
}

PolicyConfig BuildConfig(const ConfigLayers& layers) {
  FindPolicy(layers.policy);  // a bad name fails before any file is read
  PolicyConfig config;
  ApplyYamlFile(PresetPath(layers.preset), &config);
  ApplyPolicyVariant(layers.policy, &config);
  if (!layers.config_file.empty()) ApplyYamlFile(layers.config_file, &config);
  if (!layers.overrides_yaml.empty()) {
    ApplyYaml(ParseYamlText(layers.overrides_yaml, "config overrides"), &config,
              "config overrides");
  }
  if (layers.iterations > 0) config.train.iterations = layers.iterations;
  config.task = layers.task;
  config.Validate();
  return config;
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

const std::set<std::string>& SpeedOnlyKeys() {
  static const std::set<std::string> kKeys = {
      "train.checkpoint_every",  "train.log_every",        "train.num_threads",
      "mtp.cache_flow_features", "unet.cache_global_film", "optical_flow.tvl1.threads"};
  return kKeys;
}

bool InIdentity(const PolicyConfig& config, const std::string& key) {
  if (SpeedOnlyKeys().count(key)) return false;
  const std::string block = key.substr(0, key.find('.'));
  const auto& family = FamilyConfigBlocks();
  if (std::find(family.begin(), family.end(), block) != family.end()) {
    const auto& own = FindPolicy(config.policy).family->config_blocks;
    return std::find(own.begin(), own.end(), block) != own.end();
  }
  static const std::string kFlow = "optical_flow.";
  if (key.compare(0, kFlow.size(), kFlow) != 0) return true;
  if (!config.HasTemporalStream()) return false;  // no flow input: its settings compute nothing
  const std::string rest = key.substr(kFlow.size());
  const size_t dot = rest.find('.');
  // optical_flow.method, .steps, .clip_px; of the estimator blocks only the chosen method's.
  return dot == std::string::npos || rest.substr(0, dot) == config.optical_flow.method;
}

// Keys added after checkpoints were stored, at the value their absence means: left out of the
// identity at that value, so the checkpoints made before them keep their names.
const std::map<std::string, std::string>& AddedLaterKeys() {
  static const std::map<std::string, std::string> kKeys = {{"train.autocast", "off"}};
  return kKeys;
}

std::string IdentityText(const PolicyConfig& config) {
  std::string text;
  for (const auto& [key, value] : FlattenConfig(config)) {
    const auto added = AddedLaterKeys().find(key);
    if (added != AddedLaterKeys().end() && added->second == value) continue;
    if (InIdentity(config, key)) text += key + ": " + value + "\n";
  }
  return text;
}

std::string StoredConfigText(const PolicyConfig& config) {
  PolicyConfig copy = config;
  YAML::Node node = FieldsOf(&copy).ToYaml();
  const auto& own = FindPolicy(config.policy).family->config_blocks;
  for (const auto& block : FamilyConfigBlocks())
    if (std::find(own.begin(), own.end(), block) == own.end()) node.remove(block);
  if (!config.HasTemporalStream()) node.remove("optical_flow");
  return EmitYaml(node) + "\n";
}

PolicyConfig ReadStoredConfig(const std::string& yaml_text, const std::string& where) {
  PolicyConfig config;
  // Fields added with a behaviour-changing default, at the value their absence implies:
  // `fast` warped I1x and I1y (bicubic) before it warped I1 alone and differentiated.
  config.optical_flow.estimator.fast.warp_gradient = true;
  // The world: as sim::ReadStoredWorld reads one (a config without `world` is of the world of
  // that time).
  config.world = sim::StoredWorldDefaults();
  ApplyYaml(ParseYamlText(yaml_text, where), &config, where);
  return config;
}

std::string PresetPath(const std::string& name) {
  const std::string path = ProjectRoot() + "/configs/presets/" + name + ".yaml";
  if (!std::filesystem::exists(path)) {
    throw InputError(UnknownName("preset", name, PresetNames()));
  }
  return path;
}

}  // namespace mtp::policy
