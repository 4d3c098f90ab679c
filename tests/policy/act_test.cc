// ACT: shapes under every preset, overfitting one demonstration, deterministic z = 0 inference,
// the KL formula, temporal ensembling, checkpoints and exact resume.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/error.h"
#include "policy/act/act_policy.h"
#include "policy/checkpoint.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {
using namespace synthetic;  // NOLINT
using ActTrainingTest = TempDirTest;

PolicyConfig ActPreset(const std::string& preset) {
  ConfigLayers layers;
  layers.policy = "act";
  layers.preset = preset;
  PolicyConfig c = BuildConfig(layers);
  c.action_dim = 4;
  c.state_dim = 25;
  return c;
}

// The window of one frame of episode 0 at step t.
ObsWindow Window(const tasks::Dataset& ds, int t) {
  auto frame = at::from_blob(const_cast<uint8_t*>(ds.episodes[0].frame(t, kHW, kHW)), {kHW, kHW, 3},
                             at::kByte);
  auto state = at::from_blob(const_cast<float*>(ds.episodes[0].state_at(t, kS)), {kS}, at::kFloat);
  return {HwcToChw(frame).unsqueeze(0).unsqueeze(0).clone(), state.view({1, 1, kS}).clone(), {}};
}

TEST(ActTest, RegistryEntrySetsTheHorizonsAndPaperSizes) {
  const auto c = ActPreset("paper");
  EXPECT_EQ(c.obs.n_obs_steps, 1);
  EXPECT_EQ(c.obs.pred_horizon, 30);
  EXPECT_EQ(c.act.d_model, 512);
  EXPECT_EQ(c.act.heads, 8);
  EXPECT_EQ(c.act.ff_dim, 3200);
  EXPECT_EQ(c.act.enc_layers, 4);
  EXPECT_EQ(c.act.dec_layers, 1);
  EXPECT_EQ(c.act.latent_dim, 32);
  EXPECT_EQ(c.act.kl_weight, 10.0);
  EXPECT_FALSE(c.act.temporal_ensemble);
  // PyTorch's layer sizes: attention 4 (D^2 + D), feed-forward 2 D F + F + D, LayerNorm 2 D.
  const int64_t d = 512, f = 3200, attn = 4 * (d * d + d), ff = 2 * d * f + f + d;
  EXPECT_EQ(CountParameters(*ActEncoderLayer(512, 8, 3200, 0.1)), attn + ff + 2 * 2 * d);
  EXPECT_EQ(CountParameters(*ActDecoderLayer(512, 8, 3200, 0.1)), 2 * attn + ff + 3 * 2 * d);
}

TEST(ActTest, ValidateNamesTheBadField) {
  auto expect_error = [](PolicyConfig c, const std::string& key) {
    try {
      c.Validate();
      FAIL() << "no error for " << key;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  auto c = ActPreset("quick");
  EXPECT_NO_THROW(c.Validate());
  auto bad = c;
  bad.act.d_model = 30;  // not a multiple of 4
  expect_error(bad, "act.d_model");
  bad = c;
  bad.act.heads = 3;
  expect_error(bad, "act.d_model");
  bad = c;
  bad.act.dropout = 1.0;
  expect_error(bad, "act.dropout");
  bad = c;
  bad.act.temporal_ensemble = true;  // act_horizon is 8
  expect_error(bad, "obs.act_horizon");
  bad.obs.act_horizon = 1;
  EXPECT_NO_THROW(bad.Validate());
  // The U-Net's divisibility check does not apply: 30 is not divisible by 4.
  EXPECT_EQ(c.obs.pred_horizon % 4, 2);
}

TEST(ActTest, OutputShapesUnderEveryPreset) {
  for (const auto& preset : PresetNames()) {
    SCOPED_TRACE(preset);
    auto c = ActPreset(preset);
    c.train.num_threads = 1;
    auto policy = MakePolicy(c, at::kCPU);
    policy->set_normalizer(UnitNormalizer(c));
    std::printf("act %s: %lld parameters\n", preset.c_str(),
                static_cast<long long>(CountParameters(policy->network())));
    auto gen = MakeGenerator(1);
    const int s = c.obs.image_size;
    auto rgb = at::randint(0, 256, {2, 1, 3, s, s}, gen, at::kByte);
    auto state = at::rand({2, 1, c.state_dim}, gen);
    StageTimes times;
    policy->set_stage_times(&times);
    auto chunk = policy->PredictChunk(rgb, state, gen);
    EXPECT_EQ(chunk.sizes(), at::IntArrayRef({2, 30, 4}));
    EXPECT_TRUE(at::isfinite(chunk).all().item<bool>());
    std::set<std::string> stages;
    for (const auto& i : times.intervals()) stages.insert(i.stage);
    EXPECT_EQ(stages, (std::set<std::string>{"chunk", "spatial_encoder", "transformer"}));
    if (preset == "paper") continue;  // a paper-size backward pass is slow on a shared CPU
    const int crop = c.obs.CropSize();
    Batch batch{at::randint(0, 256, {3, 1, 3, crop, crop}, gen, at::kByte),
                at::rand({3, 1, c.state_dim}, gen) * 2 - 1,
                at::rand({3, 30, 4}, gen) * 2 - 1,
                {}};
    auto out = policy->ComputeLoss(batch, gen);
    EXPECT_EQ(out.loss.dim(), 0);
    EXPECT_TRUE(std::isfinite(out.metrics.at("l1")) && std::isfinite(out.metrics.at("kl")));
    EXPECT_NEAR(out.metrics.at("loss"), out.metrics.at("l1") + 10.0 * out.metrics.at("kl"), 1e-4);
  }
}

TEST_F(ActTrainingTest, OverfitsOneDemonstration) {
  auto c = TinyConfig("act");
  // Memorising one demonstration: dropout would only add noise to the target (the resume test
  // trains with dropout).
  c.act.dropout = 0.0;
  ExpectOverfitsOneDemonstration(c, 400, 2e-3, *this, "act.ckpt");
}

TEST(ActTest, ZeroLatentInferenceIsDeterministicAndDrawsNothing) {
  auto ds = MakeDataset(1, 12);
  auto c = TinyConfig("act");
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  auto policy = FittedPolicy(c, data);
  policy->network().train();  // dropout must be off at inference whatever the module's mode
  auto window = Window(ds, 3);
  Generators g1{MakeGenerator(1)}, g2{MakeGenerator(2)};
  auto a = policy->PredictChunk(window, g1);
  auto b = policy->PredictChunk(window, g2);
  EXPECT_TRUE(at::equal(a, b));
  // The generator was not drawn from: its next number is a fresh generator's first.
  auto fresh = MakeGenerator(1);
  EXPECT_TRUE(at::equal(at::randn({4}, g1[0]), at::randn({4}, fresh)));
  // A different observation gives a different chunk (the output depends on the input).
  auto other = policy->PredictChunk(Window(ds, 9), g1);
  EXPECT_FALSE(at::equal(a, other));
}

TEST(ActTest, PositionEmbeddingsMatchTheOriginalFormulas) {
  // 2-D: 2 x 3 grid, width 8 -> 4 channels per axis, dim_t = 10000^(2 floor(k/2) / 4) =
  // (1, 1, 100, 100); row r embeds (r + 1) / 2 * 2 pi, column c (c + 1) / 3 * 2 pi.
  const auto pe = SinePositionEmbedding2d(2, 3, 8, at::TensorOptions());
  ASSERT_EQ(pe.sizes(), at::IntArrayRef({6, 8}));
  const double pi = std::acos(-1.0), y = pi, x = 2.0 * pi;  // cell (row 0, column 2)
  const double expect[8] = {std::sin(y), std::cos(y), std::sin(y / 100), std::cos(y / 100),
                            std::sin(x), std::cos(x), std::sin(x / 100), std::cos(x / 100)};
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(pe[2][k].item<double>(), expect[k], 1e-5) << k;
  // 1-D: position 1, width 4 -> (sin 1, cos 1, sin 0.01, cos 0.01).
  const auto table = SinusoidTable(3, 4, at::TensorOptions());
  const double row1[4] = {std::sin(1.0), std::cos(1.0), std::sin(0.01), std::cos(0.01)};
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(table[1][k].item<double>(), row1[k], 1e-6) << k;
}

TEST(ActTest, KlMatchesItsClosedForm) {
  // Posterior = prior: zero.
  EXPECT_EQ(KlDivergence(at::zeros({3, 5}), at::zeros({3, 5})).item<double>(), 0.0);
  // KL(N(m, s2) || N(0, 1)) = 0.5 (s2 + m^2 - 1 - ln s2) per dimension, summed, batch-averaged.
  auto mu = at::tensor({1.0f, -0.5f, 0.0f, 2.0f}).view({2, 2});
  auto logvar = at::tensor({1.0f, 0.0f, -1.0f, 0.5f}).view({2, 2});
  double expect = 0.0;
  const double m[4] = {1.0, -0.5, 0.0, 2.0}, lv[4] = {1.0, 0.0, -1.0, 0.5};
  for (int i = 0; i < 4; ++i) expect += 0.5 * (std::exp(lv[i]) + m[i] * m[i] - 1.0 - lv[i]);
  EXPECT_NEAR(KlDivergence(mu, logvar).item<double>(), expect / 2.0, 1e-6);
}

TEST(ActTest, KlTermIsZeroWhenThePosteriorIsThePrior) {
  auto ds = MakeDataset(1, 12);
  auto c = TinyConfig("act");
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  auto policy = FittedPolicy(c, data);
  auto& act = static_cast<ActPolicy&>(*policy);
  auto gen = MakeGenerator(4);
  auto batch = data.RandomBatch(1, 0, 8);
  EXPECT_GT(act.ComputeLoss(batch, gen).metrics.at("kl"), 0.0);
  {
    // A zero latent projection gives mu = 0, logvar = 0 for every input: the prior.
    at::NoGradGuard no_grad;
    act.net()->latent_proj()->weight.zero_();
    act.net()->latent_proj()->bias.zero_();
  }
  const auto out = act.ComputeLoss(batch, gen);
  EXPECT_EQ(out.metrics.at("kl"), 0.0);
  EXPECT_NEAR(out.metrics.at("loss"), out.metrics.at("l1"), 1e-7);
}

TEST(ActTest, TemporalEnsembleWeightsAndAveragesByHand) {
  const auto w = TemporalEnsembler::Weights(3, 0.01);
  const double z = 1.0 + std::exp(-0.01) + std::exp(-0.02);
  EXPECT_NEAR(w[0], 1.0 / z, 1e-12);  // the oldest chunk weighs most
  EXPECT_NEAR(w[2], std::exp(-0.02) / z, 1e-12);
  // Chunks of 3 steps, one per step: chunk k predicts 10^k * (1, 2, 3).
  TemporalEnsembler ens(0.01);
  std::vector<double> got;
  for (int k = 0; k < 4; ++k) {
    auto chunk = at::tensor({1.0, 2.0, 3.0}, at::kDouble).view({1, 3, 1}) * std::pow(10.0, k);
    got.push_back(ens.Add(chunk).item<double>());
  }
  const double e1 = std::exp(-0.01), e2 = std::exp(-0.02);
  EXPECT_NEAR(got[0], 1.0, 1e-9);
  EXPECT_NEAR(got[1], (2.0 + 10.0 * e1) / (1.0 + e1), 1e-9);
  EXPECT_NEAR(got[2], (3.0 + 20.0 * e1 + 100.0 * e2) / z, 1e-9);
  // Chunk 0 has run out: chunks 1, 2, 3 predict 30, 200, 1000.
  EXPECT_NEAR(got[3], (30.0 + 200.0 * e1 + 1000.0 * e2) / z, 1e-9);
  ens.Reset();
  EXPECT_NEAR(ens.Add(at::full({1, 3, 1}, 7.0, at::kDouble)).item<double>(), 7.0, 1e-12);
}

TEST(ActTest, TemporalEnsemblingInSelectActionsAveragesEveryStepsChunk) {
  auto ds = MakeDataset(1, 12);
  auto c = TinyConfig("act");
  c.act.temporal_ensemble = true;
  c.act.ensemble_coeff = 0.5;  // far from uniform, so the weighting matters
  c.obs.act_horizon = 1;
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  auto policy = FittedPolicy(c, data);
  Generators gens{MakeGenerator(1)};
  std::vector<at::Tensor> chunks;
  for (int t = 0; t < 3; ++t) chunks.push_back(policy->PredictChunk(Window(ds, t), gens)[0]);
  policy->Reset();
  for (int t = 0; t < 3; ++t) {
    auto w = Window(ds, t);
    Observation obs{w.rgb[0][0].permute({1, 2, 0}).contiguous(), w.state[0][0], {}};
    auto a = policy->SelectActions({obs}, gens)[0];
    const auto weights = TemporalEnsembler::Weights(t + 1, 0.5);
    auto expect = at::zeros({kA});
    for (int k = 0; k <= t; ++k) expect += chunks[k][t - k] * weights[k];
    EXPECT_TRUE(at::allclose(a, expect, 1e-5, 1e-6)) << t << ": " << a << " vs " << expect;
    if (t > 0) {
      EXPECT_FALSE(at::allclose(a, chunks[t][0], 1e-4, 1e-5)) << t;
    }
  }
  EXPECT_EQ(policy->chunks_predicted(), 3);  // one query per step
}

TEST_F(ActTrainingTest, CheckpointRoundTripPredictsToTheBitAndDiffersFromAFreshNet) {
  auto ds = MakeDataset(2, 12);
  auto c = TinyConfig("act");
  c.train.iterations = 5;
  Train(c, ds, Options("a.ckpt"));
  auto p1 = LoadPolicy(Path("a.ckpt"), at::kCPU, /*use_ema=*/false);
  CheckpointMeta meta = ReadCheckpointMeta(Path("a.ckpt"));
  SaveCheckpoint(Path("b.ckpt"), meta, *p1, nullptr, nullptr, nullptr);
  auto p2 = LoadPolicy(Path("b.ckpt"), at::kCPU, /*use_ema=*/false);
  Generators g1{MakeGenerator(9)}, g2{MakeGenerator(9)};
  auto window = Window(ds, 4);
  EXPECT_TRUE(at::equal(p1->PredictChunk(window, g1), p2->PredictChunk(window, g2)));
  ResolveDims(ds, &c);
  auto fresh = MakePolicy(c, at::kCPU);
  auto loaded = p2->network().named_parameters();
  // Every trained tensor moved except one that gets no gradient in ACT: the first decoder
  // layer's self-attention values are projections of the all-zero targets.
  for (const auto& p : fresh->network().named_parameters()) {
    SCOPED_TRACE(p.key());
    EXPECT_EQ(at::equal(p.value(), loaded[p.key()]), p.key() == "decoder.0.self_attn.v.weight");
  }
}

TEST_F(ActTrainingTest, ResumeEqualsAnUninterruptedRun) {
  // Dropout masks and the latent noise come from the run's generator, so a resumed run
  // reproduces the uninterrupted one bit for bit.
  auto ds = MakeDataset(2, 12);
  auto c = TinyConfig("act");
  c.train.iterations = 6;
  c.train.checkpoint_every = 3;
  Train(c, ds, Options("full.ckpt"));
  auto o = Options("part.ckpt");
  o.stop_after = 3;
  Train(c, ds, o);
  o.stop_after = -1;
  o.resume = true;
  Train(c, ds, o);
  auto a = LoadPolicy(Path("full.ckpt"), at::kCPU), b = LoadPolicy(Path("part.ckpt"), at::kCPU);
  auto pa = a->network().parameters(), pb = b->network().parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(at::equal(pa[i], pb[i])) << i;
}

}  // namespace
}  // namespace mtp::policy
