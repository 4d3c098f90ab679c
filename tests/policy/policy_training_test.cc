// Data windows, normaliser, the policy contract, training (overfit one demonstration), exact
// checkpoint round trip and resume, and bad input. Built on small synthetic datasets in memory.
#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/error.h"
#include "policy/checkpoint.h"
#include "policy/data.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {
using namespace synthetic;  // NOLINT
using PolicyTrainingTest = TempDirTest;

// ---------------------------------------------------------------------------------------------
// Data.

TEST(DataTest, WindowsArePaddedAsTheSpecSays) {
  auto ds = MakeDataset(1, 20);
  auto c = TinyConfig("dp");
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  ASSERT_EQ(data.num_samples(), 20);
  auto b = data.CentreBatch({0, 19});
  const auto& ep = ds.episodes[0];
  // t = 0: the history repeats observation 0; action index -1 repeats action 0.
  for (int k = 0; k < 2; ++k) {
    for (int d = 0; d < kS; ++d) EXPECT_EQ(b.state[0][k][d].item<float>(), ep.state[d]);
  }
  for (int d = 0; d < kA; ++d) {
    EXPECT_EQ(b.action[0][0][d].item<float>(), ep.actions[d]);
    EXPECT_EQ(b.action[0][1][d].item<float>(), ep.actions[d]);
    EXPECT_EQ(b.action[0][2][d].item<float>(), ep.actions[kA + d]);
  }
  // t = 19 (last): obs 18, 19; actions 18, 19 then zero arm delta + last gripper command.
  for (int d = 0; d < kS; ++d) EXPECT_EQ(b.state[1][1][d].item<float>(), ep.state[19 * kS + d]);
  for (int d = 0; d < kA; ++d) EXPECT_EQ(b.action[1][1][d].item<float>(), ep.actions[19 * kA + d]);
  for (int j = 2; j < 16; ++j) {
    for (int d = 0; d < kA - 1; ++d) EXPECT_EQ(b.action[1][j][d].item<float>(), 0.0f);
    EXPECT_EQ(b.action[1][j][kA - 1].item<float>(), ep.actions[19 * kA + kA - 1]);
  }
  // The images are the centre crop of the stored frames.
  const int crop = c.obs.CropSize(), off = (kHW - crop) / 2;
  ASSERT_EQ(b.rgb.sizes(), at::IntArrayRef({2, 2, 3, crop, crop}));
  EXPECT_EQ(b.rgb[1][1][0][3][5].item<uint8_t>(),
            ep.rgb[((19 * kHW + 3 + off) * kHW + 5 + off) * 3]);
}

TEST(DataTest, RandomCropsVaryAndTheLoaderMatchesRandomBatch) {
  auto ds = MakeDataset(3, 12);
  auto c = TinyConfig("dp");
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  BatchLoader loader(data, 42, 8, 5, 9);
  for (int step = 5; step < 9; ++step) {
    auto a = loader.Next();
    auto b = data.RandomBatch(42, step, 8);
    EXPECT_TRUE(at::equal(a.rgb, b.rgb) && at::equal(a.action, b.action)) << step;
  }
  EXPECT_FALSE(at::equal(data.RandomBatch(42, 1, 8).rgb, data.RandomBatch(42, 2, 8).rgb));
}

TEST(DataTest, NormalizerMapsToUnitRangeAndCentresConstants) {
  auto states = at::tensor({0.0f, 5.0f, 2.0f, 5.0f, 4.0f, 5.0f}).reshape({3, 2});
  auto actions = at::tensor({-2.0f, 6.0f}).reshape({2, 1});
  auto n = MinMaxNormalizer::Fit(states, actions);
  auto y = n.NormalizeState(states);
  EXPECT_TRUE(at::allclose(y.select(1, 0), at::tensor({-1.0f, 0.0f, 1.0f})));
  EXPECT_TRUE(at::allclose(y.select(1, 1), at::zeros({3})));  // constant: centred only
  auto a = n.NormalizeAction(actions);
  EXPECT_TRUE(at::allclose(a.reshape({-1}), at::tensor({-1.0f, 1.0f})));
  EXPECT_TRUE(at::allclose(n.UnnormalizeAction(a), actions));
}

TEST(DataTest, BadDatasetsAreRejectedByName) {
  auto ds = MakeDataset(2, 10);
  ds.path = "demo.h5";
  auto c = TinyConfig("dp");
  c.action_dim = 7;
  try {
    ResolveDims(ds, &c);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("action size 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("demo.h5"), std::string::npos) << e.what();
  }
  c = TinyConfig("dp");
  ResolveDims(ds, &c);
  ds.episodes[1].actions[13] = std::nanf("");
  try {
    TrainingData data(ds, c);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("episode 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("step 3"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------
// Policy contract.

TEST(PolicyContractTest, SelectActionQueuesTheExecutedSliceOfOneChunk) {
  auto ds = MakeDataset(1, 12);
  for (const std::string name : {"dp", "fp_single_obs", "mtp", "dp_two_stream"}) {
    SCOPED_TRACE(name);
    auto c = TinyConfig(name);
    c.diffusion.sampler = "ddim";
    ResolveDims(ds, &c);
    TrainingData data(ds, c);
    auto policy = FittedPolicy(c, data);
    const int n_obs = c.obs.n_obs_steps;
    auto frame = at::from_blob(ds.episodes[0].rgb.data(), {kHW, kHW, 3}, at::kByte);
    auto state = at::from_blob(ds.episodes[0].state.data(), {kS}, at::kFloat);
    auto window_rgb = HwcToChw(frame).unsqueeze(0).expand({n_obs, 3, kHW, kHW}).unsqueeze(0);
    auto window_state = state.unsqueeze(0).expand({n_obs, kS}).unsqueeze(0);
    auto g1 = MakeGenerator(3), g2 = MakeGenerator(3);
    Generators gens1{g1};
    ObsWindow window{window_rgb, window_state, {}};
    if (c.HasTemporalStream()) {
      // An episode's first step: its missing history repeats the first frame (zero flow).
      const int crop = c.obs.CropSize();
      window.flow = at::zeros({1, c.optical_flow.steps, 2, crop, crop});
    }
    auto chunk = policy->PredictChunk(window, gens1)[0];
    ASSERT_EQ(chunk.sizes(), at::IntArrayRef({16, kA}));
    policy->Reset();
    for (int i = 0; i < c.obs.act_horizon; ++i) {
      auto a = policy->SelectAction({frame, state, {}}, g2);
      EXPECT_TRUE(at::allclose(a, chunk[n_obs - 1 + i], 1e-5, 1e-6)) << i;
    }
  }
}

TEST(PolicyContractTest, NanInABatchIsAnInputError) {
  auto ds = MakeDataset(1, 12);
  auto c = TinyConfig("fp");
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  auto policy = FittedPolicy(c, data);
  auto gen = MakeGenerator(1);
  auto batch = data.RandomBatch(1, 0, 4);
  EXPECT_NO_THROW(policy->ComputeLoss(batch, gen));
  batch.action[2][5][1] = NAN;
  EXPECT_THROW(policy->ComputeLoss(batch, gen), InputError);
  batch = data.RandomBatch(1, 0, 4);
  batch.state[0][1][0] = INFINITY;
  EXPECT_THROW(policy->ComputeLoss(batch, gen), InputError);
}

// ---------------------------------------------------------------------------------------------
// Training.

// The raw window of episode 0 at step 3 (and its flows for temporal-stream policies).
ObsWindow WindowOf(const tasks::Dataset& ds, const PolicyConfig& c) {
  const int n_obs = c.obs.n_obs_steps, t = 3;
  std::vector<at::Tensor> rgb, state;
  for (int k = 0; k < n_obs; ++k) {
    const int f = std::max(0, t - (n_obs - 1) + k);
    auto frame = at::from_blob(const_cast<uint8_t*>(ds.episodes[0].frame(f, kHW, kHW)),
                               {kHW, kHW, 3}, at::kByte);
    rgb.push_back(HwcToChw(frame));
    state.push_back(
        at::from_blob(const_cast<float*>(ds.episodes[0].state_at(f, kS)), {kS}, at::kFloat));
  }
  ObsWindow w{at::stack(rgb).unsqueeze(0), at::stack(state).unsqueeze(0), {}};
  if (c.HasTemporalStream()) {
    auto flow_config = c;
    flow_config.optical_flow.method = "fast";  // gt variants: any flow of the right shape
    w.flow = TrainingData(ds, flow_config).CentreBatch({t}).flow;
  }
  return w;
}

// True if any parameter of `a` differs from the same parameter of `b`.
bool WeightsDiffer(Policy& a, Policy& b) {
  auto pa = a.network().parameters(), pb = b.network().parameters();
  for (size_t i = 0; i < pa.size(); ++i) {
    if (!at::equal(pa[i], pb[i])) return true;
  }
  return false;
}

// Every registered policy trains a few steps, saves, loads and predicts to the bit, and the
// loaded weights are the trained ones (not a fresh policy's). gt variants need a dataset replayed
// through the renderer (tests/bench/gt_flow_replay_test.cc): their weights are perturbed and saved
// here.
TEST_F(PolicyTrainingTest, CheckpointRoundTripGivesTheSamePredictionsToTheBit) {
  auto ds = MakeDataset(2, 12);
  for (const auto& info : RegisteredPolicies()) {
    if (!info.family->trainable) continue;
    SCOPED_TRACE(info.name);
    auto c = TinyConfig(info.name);
    c.train.iterations = 3;
    c.diffusion.sampler = "ddim";
    const std::string a_path = Path(info.name + ".a.ckpt"), b_path = Path(info.name + ".b.ckpt");
    if (c.optical_flow.ground_truth()) {
      ResolveDims(ds, &c);
      auto p = MakePolicy(c, at::kCPU);
      auto data_config = c;
      data_config.optical_flow.method = "fast";
      p->set_normalizer(TrainingData(ds, data_config).FitNormalizer());
      torch::NoGradGuard no_grad;
      for (auto& w : p->network().parameters()) w.add_(0.01);
      SaveCheckpoint(a_path, CheckpointMeta{c, 3, c.train.seed}, *p, p.get(), nullptr, nullptr);
    } else {
      Train(c, ds, Options(info.name + ".a.ckpt"));
      ResolveDims(ds, &c);
    }
    auto p1 = LoadPolicy(a_path, at::kCPU, /*use_ema=*/false);
    CheckpointMeta meta = ReadCheckpointMeta(a_path);
    EXPECT_EQ(meta.step, 3);
    EXPECT_EQ(meta.config.policy, info.name);
    SaveCheckpoint(b_path, meta, *p1, nullptr, nullptr, nullptr);
    auto p2 = LoadPolicy(b_path, at::kCPU, /*use_ema=*/false);
    auto fresh = MakePolicy(c, at::kCPU);
    EXPECT_TRUE(WeightsDiffer(*p2, *fresh)) << "loading restored nothing";
    EXPECT_FALSE(WeightsDiffer(*p1, *p2));
    const ObsWindow window = WindowOf(ds, c);
    Generators g1{MakeGenerator(9)}, g2{MakeGenerator(9)};
    auto a = p1->PredictChunk(window, g1);
    auto b = p2->PredictChunk(window, g2);
    EXPECT_TRUE(at::equal(a, b));
    EXPECT_TRUE(at::equal(p1->normalizer().action_max, p2->normalizer().action_max));
  }
}

// train.autocast bf16: every trainable policy's step runs (GroupNorm and Mish take bf16 input in
// fp32), its loss is that of fp32 within bf16's rounding but not equal to it (the casts happen),
// and the weights, gradients and optimiser stay fp32.
TEST_F(PolicyTrainingTest, Bf16AutocastTrainsEveryPolicyNearItsFp32Loss) {
  auto ds = MakeDataset(2, 12);
  for (const auto& info : RegisteredPolicies()) {
    if (!info.family->trainable) continue;
    auto c = TinyConfig(info.name);
    if (c.optical_flow.ground_truth()) continue;
    SCOPED_TRACE(info.name);
    ResolveDims(ds, &c);
    TrainingData data(ds, c);
    double loss[2] = {0.0, 0.0};
    for (const int bf16 : {0, 1}) {
      c.train.autocast = bf16 ? "bf16" : "off";
      auto policy = MakePolicy(c, at::kCPU), ema = MakePolicy(c, at::kCPU);
      policy->set_normalizer(data.FitNormalizer());
      ema->set_normalizer(data.FitNormalizer());
      TrainingStep step(policy.get(), ema.get(), c.train);
      auto gen = MakeGenerator(5);
      loss[bf16] = step.Run(data.RandomBatch(c.train.seed, 0, c.train.batch_size), 0, gen).loss;
      for (const auto& w : policy->network().parameters()) ASSERT_EQ(w.scalar_type(), at::kFloat);
    }
    EXPECT_TRUE(std::isfinite(loss[1]));
    EXPECT_NE(loss[0], loss[1]) << "autocast changed nothing";
    EXPECT_NEAR(loss[1], loss[0], 0.05 * std::abs(loss[0]) + 1e-3);
  }
}

// For every trainable registered policy: stopping and resuming gives the weights of an
// uninterrupted run, and the log has each step once.
TEST_F(PolicyTrainingTest, ResumeEqualsAnUninterruptedRun) {
  auto ds = MakeDataset(2, 12);
  for (const auto& info : RegisteredPolicies()) {
    if (!info.family->trainable) continue;
    SCOPED_TRACE(info.name);
    auto c = TinyConfig(info.name);
    if (c.optical_flow.ground_truth()) continue;  // needs a replayed dataset (gt_flow_replay_test)
    c.train.iterations = 4;
    c.train.checkpoint_every = 2;
    c.train.log_every = 1;
    const std::string full = info.name + ".full.ckpt", part = info.name + ".part.ckpt";
    Train(c, ds, Options(full));
    auto opts = Options(part);
    opts.stop_after = 1;  // not a checkpoint_every multiple: the stop itself checkpoints
    EXPECT_EQ(Train(c, ds, opts).end_step, 1);
    EXPECT_EQ(ReadCheckpointMeta(Path(part)).step, 1);
    opts.stop_after = -1;
    opts.resume = true;
    const auto s = Train(c, ds, opts);
    EXPECT_EQ(s.start_step, 1);
    EXPECT_EQ(s.end_step, 4);
    for (bool ema : {false, true}) {
      auto a = LoadPolicy(Path(full), at::kCPU, ema);
      auto b = LoadPolicy(Path(part), at::kCPU, ema);
      EXPECT_FALSE(WeightsDiffer(*a, *b)) << "ema " << ema;
      EXPECT_TRUE(WeightsDiffer(*a, *MakePolicy(a->config(), at::kCPU))) << "ema " << ema;
    }
    const std::string log = ReadAll(Path(part + ".log.csv"));
    EXPECT_NE(log.find("\n1,"), std::string::npos);
    EXPECT_EQ(log.find("\n1,"), log.rfind("\n1,"));
    EXPECT_NE(log.find("\n4,"), std::string::npos);
  }
}

// Same config, data and seeds: the same checkpoint file, byte for byte (the optimiser state is
// saved in parameter order, not keyed by memory addresses), so a retrained checkpoint keeps
// its hash and the records that name it. (The archive's root folder is the file's name, so the
// two runs write the same name into two folders.)
TEST_F(PolicyTrainingTest, TwoTrainingsOfOneConfigWriteTheSameBytes) {
  auto ds = MakeDataset(2, 12);
  std::filesystem::create_directories(Path("1"));
  std::filesystem::create_directories(Path("2"));
  for (const std::string name : {"dp", "act"}) {
    SCOPED_TRACE(name);
    auto c = TinyConfig(name);
    c.train.iterations = 3;
    Train(c, ds, Options("1/" + name + ".ckpt"));
    Train(c, ds, Options("2/" + name + ".ckpt"));
    const std::string a = ReadAll(Path("1/" + name + ".ckpt"));
    const std::string b = ReadAll(Path("2/" + name + ".ckpt"));
    EXPECT_GT(a.size(), 1000u);
    EXPECT_TRUE(a == b) << "checkpoint bytes differ (" << a.size() << " vs " << b.size() << ")";
  }
}

TEST_F(PolicyTrainingTest, ResumeIntoAMismatchedConfigNamesTheKey) {
  auto ds = MakeDataset(1, 12);
  auto c = TinyConfig("dp");
  c.train.iterations = 3;
  Train(c, ds, Options("a.ckpt"));
  c.unet.down_dims = {32, 32};
  auto opts = Options("a.ckpt");
  opts.resume = true;
  try {
    Train(c, ds, opts);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unet.down_dims"), std::string::npos) << e.what();
  }
  opts.out_path = Path("missing.ckpt");
  EXPECT_THROW(Train(TinyConfig("dp"), ds, opts), InputError);
}

TEST_F(PolicyTrainingTest, CorruptOrTruncatedCheckpointsNameTheFile) {
  auto ds = MakeDataset(1, 12);
  auto c = TinyConfig("dp");
  c.train.iterations = 2;
  Train(c, ds, Options("good.ckpt"));
  const std::string good = ReadAll(Path("good.ckpt"));
  {
    std::ofstream(Path("garbage.ckpt"), std::ios::binary) << "this is not a checkpoint";
    std::ofstream(Path("short.ckpt"), std::ios::binary) << good.substr(0, good.size() / 2);
    // One flipped bit in the middle (inside a weight tensor): libtorch alone loads it silently.
    std::string flipped = good;
    flipped[flipped.size() / 2] ^= 0x01;
    std::ofstream(Path("flipped.ckpt"), std::ios::binary) << flipped;
  }
  for (const std::string name : {"garbage.ckpt", "short.ckpt", "absent.ckpt", "flipped.ckpt"}) {
    try {
      LoadPolicy(Path(name), at::kCPU);
      FAIL() << name;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(Path(name)), std::string::npos) << e.what();
    }
  }
}

TEST_F(PolicyTrainingTest, BadInputOverwritesNothing) {
  auto ds = MakeDataset(1, 12);
  const std::string out = Path("keep.ckpt");
  std::ofstream(out) << "previous";
  auto c = TinyConfig("dp");
  c.action_dim = 7;  // the dataset has 4
  EXPECT_THROW(Train(c, ds, Options("keep.ckpt")), InputError);
  c = TinyConfig("dp");
  ds.episodes[0].state[7] = NAN;
  EXPECT_THROW(Train(c, ds, Options("keep.ckpt")), InputError);
  EXPECT_EQ(ReadAll(out), "previous");
  EXPECT_FALSE(std::filesystem::exists(out + ".config.yaml"));
  EXPECT_FALSE(std::filesystem::exists(out + ".log.csv"));
}

}  // namespace
}  // namespace mtp::policy
