// Policy and training configuration: plain
// structs with default values, read from YAML (unknown keys rejected), checked by Validate(), and
// written back fully expanded so that every run records exactly what it used. No torch here, so
// the CLI and the config tests compile fast.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "policy/optical_flow.h"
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

// Diffusion Policy's ConditionalUnet1D.
struct UnetConfig {
  std::vector<int> down_dims = {256, 512, 1024};
  int kernel_size = 5;
  int n_groups = 8;
  int time_embed_dim = 128;  // diffusion_step_embed_dim of Diffusion Policy
  // Computes the global-condition half of the FiLM projections once per chunk instead of at
  // every sampler step (ConditionalUnet1D::PrepareCondition; same parameters and results up to
  // float rounding, speed only).
  bool cache_global_film = true;
  void Describe(ConfigFields* f);
};

// DDPM/DDIM (DP).
struct DiffusionConfig {
  int train_steps = 100;
  std::string sampler = "ddpm";  // "ddpm" (100 steps) | "ddim"
  int ddim_steps = 10;
  double ddim_eta = 0.0;
  bool clip_sample = true;  // clip the predicted x0 to [-1, 1]
  void Describe(ConfigFields* f);
};

// Conditional flow matching (FP, MTP).
struct FlowMatchingConfig {
  int n_steps = 10;          // Euler steps from t=0 (noise) to t=1
  double time_scale = 20.0;  // t is multiplied by this before the sinusoidal embedding
  void Describe(ConfigFields* f);
};

// MTP and the two-stream variants (policy/mtp/). The flow tokens come from
// one image encoder with 2 input channels shared by the T flows (the encoder block's type,
// channels and keypoints; its output width is d_model).
struct MtpConfig {
  // How the T flow tokens become f_opt: tempoformer (N self-attention blocks, then a learnable
  // [CLS] query cross-attending over the tokens, then an MLP) | concat (the T tokens
  // concatenated, then the MLP) | average (f_opt = sum_i w_i f_i, learnable w of length T) |
  // cross_attention (f_spat as the query over the tokens, then the MLP) | two_stream (the T
  // tokens concatenated straight into the condition: the DP/FP two-stream baselines).
  std::string fusion = "tempoformer";
  // The action head on concat(f_spat, f_opt, state): flow_matching (CFM, Euler sampling, as FP)
  // | diffusion (DDPM/DDIM, as DP; the diffusion block applies).
  std::string head = "flow_matching";
  int layers = 2;          // TempoFormer blocks (N)
  int heads = 8;           // attention heads (d_model must be a multiple)
  int d_model = 64;        // flow-token width (the flow encoder's feature_dim)
  int d_opt = 64;          // width of f_opt (d_o) after the MLP
  double mlp_ratio = 4.0;  // hidden width of the block and pooling MLPs = mlp_ratio * d_model
  double dropout = 0.0;    // in attention and MLPs (training only; draws libtorch's default RNG)
  // Flow-encoder channels ("small" encoder only); [] = the encoder block's channels.
  std::vector<int> flow_channels;
  // Encode each new flow once when it arrives and keep the T features per episode (inference);
  // off = encode all T flows at every chunk. Same result either way.
  bool cache_flow_features = true;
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

// ACT (docs/policy.md "ACT"): the CVAE transformer. Defaults are the paper sizes; its chunk length
// is obs.pred_horizon (the `act` entry sets 30).
struct ActConfig {
  int d_model = 512;        // transformer width (hidden_dim)
  int heads = 8;            // attention heads; d_model must be divisible by it
  int ff_dim = 3200;        // feed-forward width
  int enc_layers = 4;       // transformer encoder layers over [latent, state, image tokens]
  int dec_layers = 1;       // decoder layers of learned queries (original ACT uses 1 of its 7)
  int cvae_layers = 4;      // layers of the CVAE encoder's own transformer encoder
  double dropout = 0.1;     // on attention weights, residual branches and the feed-forward
  int latent_dim = 32;      // CVAE latent width
  double kl_weight = 10.0;  // loss = L1 + kl_weight * KL
  bool temporal_ensemble = false;  // query every step and average the overlapping chunks
  double ensemble_coeff = 0.01;    // weight exp(-ensemble_coeff * i), i = 0 the oldest chunk
  void Describe(ConfigFields* f);
};

// Everything a policy and its training run depend on.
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
