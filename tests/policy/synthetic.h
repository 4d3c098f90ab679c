// Small synthetic demonstration datasets and configs for the policy tests (in memory, no HDF5).
#pragma once

#include <ATen/ATen.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "policy/checkpoint.h"
#include "policy/data.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "tests/temp_dir.h"

namespace mtp::policy::synthetic {

inline constexpr int kA = 4, kS = 5, kHW = 24;

inline float ActionValue(int e, int t, int d, int len) {
  switch (d) {
    case 0:
      return 0.5f * std::sin(0.3f * t + e);
    case 1:
      return 0.3f * std::cos(0.2f * t);
    case 2:
      return static_cast<float>(t) / len - 0.5f;
    default:
      return t < len / 2 ? 1.0f : -1.0f;  // gripper
  }
}

// Episodes whose image shows a bright square that moves with t, and whose actions are smooth
// functions of t; state dim 4 is constant.
inline tasks::Dataset MakeDataset(int episodes, int len) {
  tasks::Dataset d;
  d.info.task = "Synthetic";
  d.info.control_mode = "pd_ee_delta_pos";
  d.info.action_dim = kA;
  d.info.state_dim = kS;
  d.info.height = d.info.width = kHW;
  d.info.max_episode_steps = len;
  for (int e = 0; e < episodes; ++e) {
    tasks::EpisodeData ep;
    ep.episode_id = e;
    ep.num_steps = len;
    for (int t = 0; t < len; ++t) {
      for (int k = 0; k < kA; ++k) ep.actions.push_back(ActionValue(e, t, k, len));
    }
    for (int t = 0; t <= len; ++t) {
      const float s[kS] = {static_cast<float>(t) / len, std::sin(0.3f * t), 0.1f * e,
                           std::cos(0.5f * t), 0.25f};
      ep.state.insert(ep.state.end(), s, s + kS);
      std::vector<uint8_t> img(kHW * kHW * 3, 20);
      const int x0 = 2 + (t * 14) / len, y0 = 3 + (e * 7) % 14;
      for (int y = y0; y < y0 + 6; ++y) {
        for (int x = x0; x < x0 + 6; ++x) {
          for (int c = 0; c < 3; ++c) img[(y * kHW + x) * 3 + c] = c == 0 ? 250 : 120 + 40 * c;
        }
      }
      ep.rgb.insert(ep.rgb.end(), img.begin(), img.end());
    }
    ep.success_flags.assign(len, false);
    d.episodes.push_back(std::move(ep));
  }
  return d;
}

inline PolicyConfig TinyConfig(const std::string& policy) {
  PolicyConfig c;
  ApplyPolicyVariant(policy, &c);
  c.obs.image_size = kHW;
  c.encoder.type = "small";
  c.encoder.channels = {16, 16};
  c.encoder.feature_dim = 16;
  c.encoder.num_keypoints = 8;
  c.unet.down_dims = {32, 64};
  c.unet.time_embed_dim = 16;
  c.act.d_model = 32;
  c.act.heads = 4;
  c.act.ff_dim = 64;
  c.act.enc_layers = 1;
  c.act.cvae_layers = 1;
  c.act.latent_dim = 8;
  c.train.batch_size = 16;
  c.train.iterations = 30;
  c.train.warmup_steps = 5;
  c.train.lr = 2e-3;
  c.train.log_every = 10;
  c.train.checkpoint_every = 1000;
  // One intra-op thread: these nets are tiny, and under a shared, loaded CPU OpenMP's spinning
  // threads cost far more than they save.
  c.train.num_threads = 1;
  // The temporal stream (MTP and the two-stream variants): narrow flow tokens.
  c.mtp.d_model = 16;
  c.mtp.d_opt = 16;
  c.mtp.heads = 4;
  return c;
}

class TempDirTest : public ::testing::Test {
 public:
  std::string Path(const std::string& name) const { return tmp_.Path(name); }
  TrainOptions Options(const std::string& name) const {
    TrainOptions o;
    o.out_path = Path(name);
    o.progress = false;
    return o;
  }
  const std::filesystem::path& dir() const { return tmp_.path(); }

 private:
  test::TempDir tmp_{"policy_test"};
};

inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Mean |pred - demo| in normalised action units over a few windows of episode 0.
inline double ChunkError(Policy& policy, const tasks::Dataset& ds, const TrainingData& data) {
  const auto& c = policy.config();
  const int n_obs = c.obs.n_obs_steps, len = ds.episodes[0].num_steps;
  std::vector<int64_t> ts = {0, 5, 11, len - 1};
  std::vector<at::Tensor> rgb, state;
  for (int64_t t : ts) {
    std::vector<at::Tensor> r, s;
    for (int k = 0; k < n_obs; ++k) {
      const int64_t f = std::max<int64_t>(0, t - (n_obs - 1) + k);
      auto frame = at::from_blob(const_cast<uint8_t*>(ds.episodes[0].frame(f, kHW, kHW)),
                                 {kHW, kHW, 3}, at::kByte);
      r.push_back(HwcToChw(frame));
      s.push_back(
          at::from_blob(const_cast<float*>(ds.episodes[0].state_at(f, kS)), {kS}, at::kFloat));
    }
    rgb.push_back(at::stack(r));
    state.push_back(at::stack(s));
  }
  auto gen = MakeGenerator(5);
  const Batch truth_batch = data.CentreBatch(ts);
  Generators gens{gen};
  // Temporal-stream policies get the flows of the same windows (undefined for the others).
  auto pred =
      policy.PredictChunk(ObsWindow{at::stack(rgb), at::stack(state), truth_batch.flow}, gens);
  auto truth = truth_batch.action;
  const auto& n = policy.normalizer();
  return (n.NormalizeAction(pred) - n.NormalizeAction(truth)).abs().mean().item<double>();
}

// An untrained policy of `config` (its dimensions taken from `data`'s dataset) whose normaliser
// is fitted to `data`.
inline std::unique_ptr<Policy> FittedPolicy(const PolicyConfig& config, const TrainingData& data) {
  auto policy = MakePolicy(config, at::kCPU);
  policy->set_normalizer(data.FitNormalizer());
  return policy;
}

// The overfit recipe: `c` on one 24-step demonstration for `iterations` steps at learning rate
// `lr` (batch 32, 20 warm-up steps), trained into `dir`'s `file`. The loss must fall 10x and the
// EMA weights, loaded back from the checkpoint, must reproduce the demonstration's chunks (mean
// error < 0.1 in normalised units). Returns the trained config, dimensions resolved.
inline PolicyConfig ExpectOverfitsOneDemonstration(PolicyConfig c, int iterations, double lr,
                                                   const TempDirTest& dir,
                                                   const std::string& file) {
  auto ds = MakeDataset(1, 24);
  c.train.iterations = iterations;
  c.train.batch_size = 32;
  c.train.lr = lr;
  c.train.warmup_steps = 20;
  c.train.log_every = 20;
  const auto summary = Train(c, ds, dir.Options(file));
  EXPECT_GT(summary.first_loss, 10.0 * summary.last_loss)
      << summary.first_loss << " -> " << summary.last_loss;
  auto policy = LoadPolicy(dir.Path(file), at::kCPU);
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  const double err = ChunkError(*policy, ds, data);
  std::printf("%s: loss %.4f -> %.4f, chunk error %.4f\n", c.policy.c_str(), summary.first_loss,
              summary.last_loss, err);
  EXPECT_LT(err, 0.1);
  return c;
}

// A random raw observation window (frames at image_size) for `c`, with flows if it needs them.
inline ObsWindow RandomWindow(const PolicyConfig& c, int64_t b, uint64_t seed) {
  auto gen = MakeGenerator(seed);
  const int s = c.obs.image_size, n = c.obs.n_obs_steps, crop = c.obs.CropSize();
  ObsWindow w;
  w.rgb = at::randint(0, 256, {b, n, 3, s, s}, gen, at::TensorOptions().dtype(at::kByte));
  w.state = at::randn({b, n, c.state_dim}, gen);
  if (c.HasTemporalStream()) {
    w.flow = at::rand({b, c.optical_flow.steps, 2, crop, crop}, gen) * 2 - 1;
  }
  return w;
}

// Normalisation statistics that map [-1, 1] onto itself (a policy built without data).
inline MinMaxNormalizer UnitNormalizer(const PolicyConfig& c) {
  return {-at::ones({c.state_dim}), at::ones({c.state_dim}), -at::ones({c.action_dim}),
          at::ones({c.action_dim})};
}

}  // namespace mtp::policy::synthetic
