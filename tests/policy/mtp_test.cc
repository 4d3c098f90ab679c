// MTP and the two-stream variants: shapes under every preset, gradients into the fusion
// parameters, overfitting one demonstration, cached = uncached flow features in closed loop,
// training flows = closed-loop flows, and bad input (gt training, missing frames, a stale flow
// cache, a checkpoint of another policy).
#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "common/config_fields.h"
#include "common/error.h"
#include "flow/cache.h"
#include "policy/checkpoint.h"
#include "policy/flow_input.h"
#include "policy/mtp/mtp_policy.h"
#include "policy/optical_flow.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {
using namespace synthetic;  // NOLINT
using MtpTest = TempDirTest;

bool IsTwoStream(const PolicyInfo& p) { return p.family->temporal_stream; }

TEST(MtpConfigTest, VariantsSetTheirValuesAndTheBlocksRoundTrip) {
  ConfigLayers layers;
  layers.policy = "mtp";
  auto c = BuildConfig(layers);
  EXPECT_TRUE(c.HasTemporalStream());
  EXPECT_EQ(c.obs.n_obs_steps, 1);
  EXPECT_EQ(c.optical_flow.steps, 8);
  EXPECT_EQ(c.optical_flow.method, "fast");
  EXPECT_EQ(c.mtp.fusion, "tempoformer");
  layers.policy = "mtp_t4";
  EXPECT_EQ(BuildConfig(layers).optical_flow.steps, 4);
  layers.policy = "mtp_tvl1";
  EXPECT_EQ(BuildConfig(layers).optical_flow.method, "tvl1");
  layers.policy = "dp_two_stream";
  auto dp2 = BuildConfig(layers);
  EXPECT_EQ(dp2.mtp.head, "diffusion");
  EXPECT_EQ(dp2.mtp.fusion, "two_stream");
  layers.policy = "fp";
  EXPECT_FALSE(BuildConfig(layers).HasTemporalStream());
  // The blocks are part of the one field table.
  layers.policy = "mtp";
  layers.overrides_yaml = "{optical_flow: {clip_px: 10, fast: {warps: 2}}, mtp: {layers: 3}}";
  c = BuildConfig(layers);
  EXPECT_EQ(c.optical_flow.clip_px, 10);
  EXPECT_EQ(c.optical_flow.estimator.fast.warps, 2);
  EXPECT_EQ(c.mtp.layers, 3);
  EXPECT_EQ(FlattenConfig(FromYamlText<PolicyConfig>(ToYamlText(c), "text")), FlattenConfig(c));
  // Bad values name the key.
  for (const std::string bad :
       {"{optical_flow: {method: raft}}", "{optical_flow: {steps: 0}}",
        "{optical_flow: {fast: {median_filtering: 4}}}", "{mtp: {fusion: sum}}",
        "{mtp: {d_model: 30}}", "{obs: {n_obs_steps: 2}}", "{mtp: {headz: 1}}"}) {
    layers.overrides_yaml = bad;
    try {
      BuildConfig(layers);
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      const std::string key = bad.substr(1, bad.find(':') - 1);
      EXPECT_NE(what.find(key), std::string::npos) << bad << " -> " << what;
    }
  }
}

// Every registered policy under every preset predicts [B, pred_horizon, A] and computes a finite
// loss. Sampling steps are cut to keep this fast; the paper preset runs on a 32 px input.
TEST(MtpShapesTest, EveryPolicyUnderEveryPresetHasTheContractShapes) {
  at::set_num_threads(1);
  for (const std::string preset : {"quick", "cpu", "paper"}) {
    for (const auto& info : RegisteredPolicies()) {
      if (!info.family->trainable) continue;  // loaded from a file (torchscript_policy_test)
      SCOPED_TRACE(preset + " " + info.name);
      ConfigLayers layers;
      layers.policy = info.name;
      layers.preset = preset;
      layers.overrides_yaml =
          "{action_dim: 4, state_dim: 5, flow_matching: {n_steps: 1}, "
          "diffusion: {sampler: ddim, ddim_steps: 1}}";
      if (preset == "paper") {
        layers.overrides_yaml.insert(1, "obs: {image_size: 32}, ");
      }
      const auto c = BuildConfig(layers);
      auto policy = MakePolicy(c, at::kCPU);
      policy->set_normalizer(UnitNormalizer(c));
      const int64_t b = preset == "paper" ? 1 : 2;
      auto window = RandomWindow(c, b, 7);
      Generators gens{MakeGenerator(1)};
      auto chunk = policy->PredictChunk(window, gens);
      EXPECT_EQ(chunk.sizes(), at::IntArrayRef({b, c.obs.pred_horizon, 4}));
      EXPECT_TRUE(at::isfinite(chunk).all().item<bool>());
      if (preset == "paper") continue;
      Batch batch;
      batch.rgb = CentreCrop(window.rgb, c.obs.CropSize()).contiguous();
      batch.state = window.state;
      batch.action = at::rand({b, c.obs.pred_horizon, 4}) * 2 - 1;
      batch.flow = window.flow;
      auto gen = MakeGenerator(2);
      const auto loss = policy->ComputeLoss(batch, gen);
      EXPECT_TRUE(std::isfinite(loss.metrics.at("loss")));
      if (IsTwoStream(info)) {
        // Without its flows the window is refused with one line naming what is missing.
        window.flow = at::Tensor();
        try {
          policy->PredictChunk(window, gens);
          ADD_FAILURE() << "no flow accepted";
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("flow"), std::string::npos) << e.what();
        }
      }
    }
  }
}

TEST(MtpNetTest, GradientsReachAverageWeightsClsQueryAndPositionEmbedding) {
  auto ds = MakeDataset(1, 12);
  for (const std::string name : {"mtp", "mtp_average", "mtp_cross_attention", "mtp_concat"}) {
    SCOPED_TRACE(name);
    auto c = TinyConfig(name);
    ResolveDims(ds, &c);
    TrainingData data(ds, c);
    MtpPolicy policy(c, at::kCPU);
    policy.set_normalizer(data.FitNormalizer());
    auto gen = MakeGenerator(3);
    policy.ComputeLoss(data.RandomBatch(1, 0, 4), gen).loss.backward();
    auto& net = policy.net();
    auto nonzero = [](const at::Tensor& p) {
      return p.grad().defined() && p.grad().abs().sum().item<double>() > 0;
    };
    if (name == "mtp_average") {
      EXPECT_TRUE(nonzero(net->average_weights()));
      EXPECT_FALSE(net->position_embedding().defined());
    } else {
      EXPECT_TRUE(nonzero(net->position_embedding()));
    }
    if (name == "mtp") {
      EXPECT_TRUE(nonzero(net->cls_query()));
    }
    // The flow encoder is trained through the fusion (tied weights over the T flows).
    for (const auto& p : net->flow_encoder()->parameters()) EXPECT_TRUE(p.grad().defined());
  }
}

TEST_F(MtpTest, MtpOverfitsOneDemonstration) {
  ExpectOverfitsOneDemonstration(TinyConfig("mtp"), 450, 3e-3, *this, "mtp.ckpt");
}

// Closed loop over more than T steps: caching the flow features gives the same actions as
// encoding all T flows at each chunk, and the closed-loop flow window equals the training
// data's flows of the same step (same resize, estimator, clip and centre crop).
TEST(MtpClosedLoopTest, CachedAndUncachedFlowFeaturesGiveTheSameChunks) {
  auto ds = MakeDataset(2, 24);
  auto c = TinyConfig("mtp");
  c.obs.act_horizon = 4;  // more chunks per episode
  ResolveDims(ds, &c);
  TrainingData data(ds, c);
  auto cached = MakePolicy(c, at::kCPU);
  auto uc = c;
  uc.mtp.cache_flow_features = false;
  auto uncached = MakePolicy(uc, at::kCPU);
  cached->set_normalizer(data.FitNormalizer());
  uncached->set_normalizer(data.FitNormalizer());
  const int episodes = 2, steps = 20;  // > T = 8
  cached->Reset(episodes);
  uncached->Reset(episodes);
  Generators g1{MakeGenerator(11), MakeGenerator(12)}, g2{MakeGenerator(11), MakeGenerator(12)};
  StageTimes cached_times, uncached_times;
  cached->set_stage_times(&cached_times);
  uncached->set_stage_times(&uncached_times);
  double max_flow = 0.0;
  for (int t = 0; t < steps; ++t) {
    std::vector<Observation> obs;
    for (int e = 0; e < episodes; ++e) {
      const auto& ep = ds.episodes[e];
      obs.push_back(
          {at::from_blob(const_cast<uint8_t*>(ep.frame(t, kHW, kHW)), {kHW, kHW, 3}, at::kByte),
           at::from_blob(const_cast<float*>(ep.state_at(t, kS)), {kS}, at::kFloat),
           {}});
    }
    auto a = cached->SelectActions(obs, g1);
    auto b = uncached->SelectActions(obs, g2);
    ASSERT_EQ(a.sizes(), at::IntArrayRef({episodes, kA}));
    EXPECT_TRUE(at::allclose(a, b, 0.0, 1e-5)) << "step " << t << "\n" << a << "\n" << b;
    // The same flows as training sees for sample (episode, t).
    auto* mtp = dynamic_cast<MtpPolicy*>(cached.get());
    ASSERT_NE(mtp, nullptr);
    const auto train_flow = data.CentreBatch({t, 24 + t}).flow;
    EXPECT_TRUE(at::allclose(mtp->flow_window(), train_flow, 0.0, 1e-3)) << "step " << t;
    max_flow = std::max(max_flow, train_flow.abs().max().item<double>());
  }
  EXPECT_GT(max_flow, 0.01);  // the square moves: the flows are not all zero
  const int chunks = steps / c.obs.act_horizon;
  EXPECT_EQ(cached->chunks_predicted(), chunks);
  auto count = [](const StageTimes& times, const std::string& stage) {
    int n = 0;
    for (const auto& i : times.intervals()) n += i.stage == stage;
    return n;
  };
  // Cached: one flow estimation and one flow encoding per step (batched over the episodes);
  // uncached: the T flows are encoded at each chunk.
  EXPECT_EQ(count(cached_times, "flow"), steps);
  EXPECT_EQ(count(cached_times, "flow_encoder"), steps);
  EXPECT_EQ(count(uncached_times, "flow_encoder"), chunks);
  EXPECT_EQ(count(cached_times, "chunk"), chunks);
  EXPECT_EQ(count(cached_times, "sampler_step"), chunks * c.flow_matching.n_steps);
}

// mtp_gt reads the caller's ground-truth flow: resized to image_size (area filter) with the px
// values scaled, clipped, divided by clip_px and centre-cropped; the first step is zero flow.
TEST(MtpClosedLoopTest, GroundTruthFlowIsResizedAndScaled) {
  const cv::Mat resized = ResizeGroundTruthFlow(
      at::stack({at::full({96, 96}, 3.0f), at::full({96, 96}, -50.0f)}, 2), 48);
  ASSERT_EQ(resized.rows, 48);
  EXPECT_FLOAT_EQ(resized.at<cv::Vec2f>(10, 20)[0], 1.5f);
  EXPECT_FLOAT_EQ(resized.at<cv::Vec2f>(10, 20)[1], -25.0f);
  auto ds = MakeDataset(1, 12);
  auto c = TinyConfig("mtp_gt");
  ResolveDims(ds, &c);
  auto policy = MakePolicy(c, at::kCPU);
  ASSERT_TRUE(policy->needs_gt_flow());
  policy->set_normalizer(UnitNormalizer(c));
  policy->Reset(1);
  Generators gens{MakeGenerator(1)};
  const auto& ep = ds.episodes[0];
  auto frame = [&](int t) {
    return at::from_blob(const_cast<uint8_t*>(ep.frame(t, kHW, kHW)), {kHW, kHW, 3}, at::kByte);
  };
  auto state = at::from_blob(const_cast<float*>(ep.state_at(0, kS)), {kS}, at::kFloat);
  // The camera is twice the policy's size: a 4 px flow there is 2 px at image_size.
  auto flow =
      at::stack({at::full({2 * kHW, 2 * kHW}, 4.0f), at::full({2 * kHW, 2 * kHW}, 60.0f)}, 2);
  policy->SelectActions({{frame(0), state, {}}}, gens);
  policy->SelectActions({{frame(1), state, flow}}, gens);
  const auto& window = dynamic_cast<MtpPolicy&>(*policy).flow_window();
  EXPECT_TRUE(at::equal(window.narrow(1, 0, c.optical_flow.steps - 1),
                        at::zeros_like(window.narrow(1, 0, c.optical_flow.steps - 1))));
  auto newest = window.select(1, -1)[0];
  EXPECT_TRUE(at::allclose(newest[0], at::full_like(newest[0], 2.0 / 20.0)));
  EXPECT_TRUE(at::allclose(newest[1], at::ones_like(newest[1])));  // 30 px, clipped to 20
  // Without the flow, a gt policy refuses the step.
  EXPECT_THROW(policy->SelectActions({{frame(2), state, {}}}, gens), InputError);
}

TEST_F(MtpTest, BadInputIsOneLineNamingTheFile) {
  auto ds = MakeDataset(2, 10);
  ds.path = Path("demo.h5");  // the flow cache goes beside it (no HDF5 file needed)
  auto expect_error = [](const std::function<void()>& f, const std::string& want) {
    try {
      f();
      ADD_FAILURE() << "no error, wanted " << want;
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      EXPECT_NE(what.find(want), std::string::npos) << what;
    }
  };
  // Ground-truth flow is not in datasets: a gt variant trains only on a replayed dataset.
  auto gt = TinyConfig("mtp_gt");
  expect_error([&] { Train(gt, ds, Options("gt.ckpt")); }, "demo.h5");
  // A dataset without the frames its flows need.
  auto c = TinyConfig("mtp");
  ResolveDims(ds, &c);
  auto no_frames = ds;
  no_frames.episodes[1].rgb.clear();
  expect_error([&] { TrainingData data(no_frames, c); }, "demo.h5");
  // A checkpoint of another policy.
  auto fp = TinyConfig("fp");
  fp.train.iterations = 1;
  Train(fp, ds, Options("fp.ckpt"));
  auto mtp = MakePolicy(c, at::kCPU);
  expect_error([&] { RestoreCheckpoint(Path("fp.ckpt"), *mtp, nullptr, nullptr, nullptr); },
               Path("fp.ckpt"));
}

TEST_F(MtpTest, FlowCacheIsBuiltOnceAndRebuiltForOtherParameters) {
  auto ds = MakeDataset(2, 10);
  ds.path = Path("demo.h5");
  auto c = TinyConfig("mtp");
  ResolveDims(ds, &c);
  const std::string cache =
      flow::FlowCachePath(Path("demo.h5.24px"), c.optical_flow.EstimatorConfig());
  const Batch first = TrainingData(ds, c).CentreBatch({3, 14});
  ASSERT_TRUE(std::filesystem::exists(cache));
  const auto written = std::filesystem::last_write_time(cache);
  EXPECT_TRUE(at::equal(TrainingData(ds, c).CentreBatch({3, 14}).flow, first.flow));
  EXPECT_EQ(std::filesystem::last_write_time(cache), written);  // read back, not rebuilt
  // A cache made with other parameters, put under this name, is not used: it is rebuilt.
  auto other = c;
  other.optical_flow.estimator.fast.warps = 1;
  const auto stale_params = flow::CanonicalFlowParams(other.optical_flow.EstimatorConfig());
  std::vector<flow::FrameSequence> seq;  // image_size = kHW: the frames are used as stored
  for (const auto& ep : ds.episodes) seq.push_back({ep.rgb.data(), ep.num_steps + 1, kHW, kHW});
  flow::WriteFlowCache(cache, flow::ComputeFlowCache(seq, other.optical_flow.EstimatorConfig(), 1));
  EXPECT_EQ(flow::ReadFlowCache(cache).params(), stale_params);
  EXPECT_TRUE(at::equal(TrainingData(ds, c).CentreBatch({3, 14}).flow, first.flow));
  EXPECT_EQ(flow::ReadFlowCache(cache).params(),
            flow::CanonicalFlowParams(c.optical_flow.EstimatorConfig()));
}

}  // namespace
}  // namespace mtp::policy
