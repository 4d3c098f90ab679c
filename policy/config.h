// Policy and training configuration: plain structs with default values, read from YAML (unknown
// keys rejected), checked by Validate(), and written back with every field of the blocks the
// policy reads (StoredConfigText), so that every run records exactly what it used. No torch here,
// so the CLI and the config tests compile fast.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "policy/act/act_config.h"
#include "policy/mtp/mtp_config.h"
#include "policy/optical_flow.h"
#include "policy/sampler_config.h"
#include "policy/unet/unet_config.h"
#include "sim/world_config.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::policy {

// Observation and action windows.
struct ObsConfig {
  int n_obs_steps = 2;         // observation history length fed to the network
  int pred_horizon = 16;       // actions predicted per chunk
  int act_horizon = 8;         // actions executed from pred[n_obs-1 : n_obs-1+act_horizon]
  int image_size = 128;        // frames are resized (area filter) to image_size x image_size
  double crop_fraction = 0.9;  // random crop (train) / centre crop (eval) to this fraction
  // How the agent state is scaled (policy::MinMaxNormalizer::Fit): "minmax" (each dimension's
  // range to [-1, 1]) | "grouped" (one scale per physical part of the state).
  std::string state_scaling = "minmax";
  // Side of the cropped square the encoder sees, in pixels.
  int CropSize() const;
  void Describe(ConfigFields* f);
};

// Image encoder ("resnet18" / "small", docs/policy.md).
struct EncoderConfig {
  std::string type = "resnet18";              // "resnet18" | "small"
  int in_channels = 3;                        // 3 for RGB, 2 for optical flow
  int feature_dim = 64;                       // width of the linear head after the spatial softmax
  int num_keypoints = 32;                     // spatial-softmax keypoints (2 coordinates each)
  std::vector<int> channels = {32, 64, 128};  // "small" only: one stride-2 conv per entry
  void Describe(ConfigFields* f);
};

// Optimiser, schedule, EMA and the loop.
struct TrainConfig {
  int iterations = 30000;
  int batch_size = 128;
  double lr = 1e-4;
  double beta1 = 0.95;
  double beta2 = 0.999;
  double weight_decay = 1e-6;
  int warmup_steps = 500;
  double ema_power = 0.75;  // EMA decay = 1 - (1 + step)^-ema_power
  double ema_max_decay = 0.9999;
  double grad_clip_norm = 1.0;  // max global L2 norm of the gradient; 0 = off
  int checkpoint_every = 1000;  // steps between checkpoints (the last step always saves)
  int log_every = 10;           // steps between CSV log rows
  std::uint64_t seed = 42;
  int num_threads = 0;         // torch intra-op threads; 0 = all cores
  bool channels_last = false;  // NHWC images and conv weights for the encoder
  // "off", or "bf16": the loss's forward under bf16 autocast (convolutions and matrix products in
  // bf16, master weights, gradients and optimiser in fp32; docs/policy.md "Training throughput").
  std::string autocast = "off";
  // Standard deviation of the Gaussian noise added to every training state, in normalised units
  // (0 = none): blurs what identifies an episode from its state alone.
  double state_noise = 0.0;
  void Describe(ConfigFields* f);
};

// Everything a policy and its training run depend on: the blocks every policy reads (obs, train,
// world; encoder and optical_flow where its family reads them) and the family blocks
// (policy/<family>/<family>_config.h, policy/sampler_config.h). Every block is present, so a
// variant or a preset may set any of them; a policy's family (PolicyFamily::config_blocks) says
// which it reads, and only those are validated, written (StoredConfigText) and hashed
// (IdentityText).
struct PolicyConfig {
  std::string policy = "dp";  // a name from PolicyNames() (policy/registry.h)
  std::string task;           // recorded for the run; "" = any
  int action_dim = 0;         // 0 = taken from the dataset at training time
  int state_dim = 0;          // 0 = taken from the dataset at training time
  ObsConfig obs;
  EncoderConfig encoder;
  UnetConfig unet;
  DiffusionConfig diffusion;
  FlowMatchingConfig flow_matching;
  OpticalFlowConfig optical_flow;  // the temporal stream's flow input (policy/optical_flow.h)
  MtpConfig mtp;
  TrainConfig train;
  ActConfig act;
  // The world its demonstrations were made in and it is evaluated in (sim/world_config.h:
  // physics and robot settings; training takes it from the dataset). Part of the identity, so a
  // checkpoint of one world is never taken for another's.
  sim::WorldConfig world;

  // The field table (common/config_fields.h): YAML read/write, flattening, unknown-key errors.
  void Describe(ConfigFields* f);

  // Throws InputError naming the first bad field and its value. With `need_dims`, action_dim
  // and state_dim must already be known (> 0).
  void Validate(bool need_dims = false) const;
  // True if the policy has a temporal stream (reads optical flow: Batch::flow, ObsWindow::flow).
  bool HasTemporalStream() const;
};

// What a run's config is built from, lowest precedence first (see BuildConfig).
struct ConfigLayers {
  std::string policy;            // a registered policy or variant name (required)
  std::string preset = "quick";  // configs/presets/<preset>.yaml
  std::string config_file;       // optional YAML overrides ("" = none)
  std::string overrides_yaml;    // optional YAML text of overrides, e.g. "{train: {iterations: 5}}"
  int iterations = 0;            // > 0 overrides train.iterations
  std::string task;              // recorded in the config
};
// The one layering of every command and benchmark: defaults < preset < the variant's values <
// config file < overrides. Validated; InputError names the bad layer and key.
PolicyConfig BuildConfig(const ConfigLayers& layers);

// Fields that change how fast a run goes, never what it computes: thread counts, inference
// caches, how often checkpoints and log lines are written ("section.key", as FlattenConfig).
const std::set<std::string>& SpeedOnlyKeys();
// Whether a flattened key ("section.key") is part of IdentityText: not a SpeedOnlyKeys() one,
// not another policy family's config block (PolicyInfo::config_blocks: a DP config's act.* and
// mtp.* compute nothing), and of the optical-flow settings only those the policy runs.
bool InIdentity(const PolicyConfig& config, const std::string& key);
// What a config trains and samples: "section.key: value" lines of every field InIdentity keeps
// (the optical-flow settings: none without a temporal stream; with one, the blocks of the
// estimators other than optical_flow.method are left out), sorted by key. Two configs with equal
// texts give the same weights and the same actions; a suite's checkpoint names and the records'
// fingerprints hash it, so a new speed-only field, a new field at a default that keeps the old
// behaviour, or new defaults of an estimator a policy does not run leave existing checkpoints and
// records valid. (A new field whose default changes the behaviour must be listed in
// ReadStoredConfig.)
std::string IdentityText(const PolicyConfig& config);

// The config as a run writes it (checkpoints, their sidecar YAML, records): every field, defaults
// included, of the blocks every policy reads and of its family's (PolicyFamily::config_blocks);
// the other families' blocks, and the optical-flow block of a policy without a temporal stream,
// are left out (ReadStoredConfig gives them their defaults, which no identity holds).
std::string StoredConfigText(const PolicyConfig& config);

// A config read back from a file a run wrote (a checkpoint, its sidecar YAML, a record). A key
// the file lacks (written before the field existed) takes the value that reproduces what that
// build computed: the default, except for fields whose default changed the behaviour when they
// were added (listed in config.cc). Without this an old MTP checkpoint would be evaluated, and
// matched by the suite store, as if it had been trained on today's flow. Unknown keys and bad
// values are an InputError naming `where`.
PolicyConfig ReadStoredConfig(const std::string& yaml_text, const std::string& where);

// configs/presets/<name>.yaml under ProjectRoot(); InputError listing the presets if missing.
std::string PresetPath(const std::string& name);
// "[1, 2, 3]" for error messages.
std::string JoinInts(const std::vector<int>& v);
// Names of the preset files in configs/presets (sorted).
std::vector<std::string> PresetNames();

}  // namespace mtp::policy
