// The evaluation runner on tiny cells with an untrained FP checkpoint made here: the same seeds
// give the same per-episode outcomes, another sampling seed changes them, an episode's outcome
// does not depend on the batch it ran in (beyond float rounding), and records are complete.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <filesystem>

#include "bench/eval/record.h"
#include "bench/eval/rollout.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "tests/temp_dir.h"

namespace mtp::eval {
namespace {
namespace fs = std::filesystem;

class RolloutTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir("rollout_test");
    ckpt_ = tmp_->Path("fp.ckpt");
    policy::ConfigLayers layers;
    layers.policy = "fp";
    layers.preset = "quick";
    layers.task = "PushCube";
    layers.overrides_yaml = "{flow_matching: {n_steps: 2}, obs: {image_size: 32}}";
    policy::PolicyConfig c = policy::BuildConfig(layers);
    c.action_dim = 4;
    c.state_dim = 25;
    auto p = policy::MakePolicy(c, at::kCPU);
    // Statistics that map the untrained network's outputs onto moderate actions.
    auto gen = policy::MakeGenerator(1);
    const at::Tensor states = at::randn({64, 25}, gen, at::kFloat);
    const at::Tensor actions = at::rand({64, 4}, gen, at::kFloat) * 2 - 1;
    p->set_normalizer(policy::MinMaxNormalizer::Fit(states, actions));
    policy::CheckpointMeta meta;
    meta.config = c;
    policy::SaveCheckpoint(ckpt_, meta, *p, p.get(), nullptr, nullptr);
  }
  static void TearDownTestSuite() { delete tmp_; }

  static CellResult Run(std::uint64_t seed, int batch, const std::string& condition = "clean") {
    auto p = policy::LoadPolicy(ckpt_, at::kCPU);
    EvalSettings s;
    s.episodes = 3;
    s.episode_steps = 12;
    s.batch = batch;
    s.threads = 1;
    return RunCell(*p, {"PushCube", condition, seed}, s);
  }
  static test::TempDir* tmp_;
  static std::string ckpt_;
};
test::TempDir* RolloutTest::tmp_ = nullptr;
std::string RolloutTest::ckpt_;

// The default batch is every episode of a cell, but never more than kMaxDefaultBatch (a cell of
// 100000 episodes used to step them all at once and run out of memory).
TEST(ResolvedBatch, DefaultIsAllEpisodesUpToTheBound) {
  EvalSettings s;
  s.episodes = 50;
  EXPECT_EQ(ResolvedBatch(s), 50);
  s.episodes = 100000;
  EXPECT_EQ(ResolvedBatch(s), kMaxDefaultBatch);
  s.batch = 7;
  EXPECT_EQ(ResolvedBatch(s), 7);
  s.batch = 500;
  s.episodes = 30;
  EXPECT_EQ(ResolvedBatch(s), 30);
}

TEST_F(RolloutTest, SameSeedsGiveSameOutcomes) {
  const CellResult a = Run(22, 0), b = Run(22, 0);
  ASSERT_EQ(a.episodes.size(), 3u);
  EXPECT_EQ(a.batch, 3);
  EXPECT_EQ(a.episode_steps, 12);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.episodes[i].env_seed, 10000u + i);
    EXPECT_EQ(a.episodes[i].steps, 12);
    EXPECT_EQ(a.episodes[i].normalized_return, b.episodes[i].normalized_return) << i;
    EXPECT_EQ(a.episodes[i].success_once, b.episodes[i].success_once);
    EXPECT_EQ(a.episodes[i].first_success_step, b.episodes[i].first_success_step);
    EXPECT_GT(a.episodes[i].normalized_return, 0.0);
    EXPECT_LE(a.episodes[i].normalized_return, 1.0);
  }
  // 12 steps with act_horizon 8: two chunk boundaries, one batched call each.
  EXPECT_EQ(a.chunks, 2);
}

TEST_F(RolloutTest, SamplingSeedChangesTheNoise) {
  const CellResult a = Run(22, 0), b = Run(42, 0);
  bool differ = false;
  for (size_t i = 0; i < 3; ++i)
    differ = differ || a.episodes[i].normalized_return != b.episodes[i].normalized_return;
  EXPECT_TRUE(differ);
}

TEST_F(RolloutTest, EpisodeOutcomeDoesNotDependOnTheBatch) {
  const CellResult all = Run(22, 0), single = Run(22, 1), pairs = Run(22, 2);
  EXPECT_EQ(single.chunks, 6);
  for (size_t i = 0; i < 3; ++i) {
    // Batched matmuls may round differently; the trajectories stay within float noise here.
    EXPECT_NEAR(all.episodes[i].normalized_return, single.episodes[i].normalized_return, 1e-4) << i;
    EXPECT_NEAR(all.episodes[i].normalized_return, pairs.episodes[i].normalized_return, 1e-4) << i;
  }
}

TEST_F(RolloutTest, PerturbedConditionRunsAndDiffersFromClean) {
  const CellResult clean = Run(22, 0), green = Run(22, 0, "green_light");
  bool differ = false;
  for (size_t i = 0; i < 3; ++i)
    differ = differ || clean.episodes[i].normalized_return != green.episodes[i].normalized_return;
  EXPECT_TRUE(differ);                                           // the policy sees other pixels
  const CellResult distract = Run(22, 0, "static_distractors");  // one renderer per env
  EXPECT_EQ(distract.episodes.size(), 3u);
}

TEST_F(RolloutTest, RecordHoldsEverything) {
  const CellResult r = Run(22, 0);
  CellIdentity id;
  id.task = "PushCube";
  id.method = id.policy = "fp";
  id.sampling_seed = 22;
  EvalSettings s;
  s.episodes = 3;
  s.episode_steps = 12;
  const auto meta = policy::ReadCheckpointMeta(ckpt_);
  const auto j = MakeRecord(id, ToYamlText(meta.config), {ckpt_, HashFile(ckpt_), meta.step}, s, r);
  EXPECT_EQ(j["episodes"].size(), 3u);
  EXPECT_EQ(j["settings"]["episode_steps"], 12);
  EXPECT_EQ(j["settings"]["batch"], 3);
  EXPECT_EQ(j["checkpoint"]["hash"], HashFile(ckpt_));
  EXPECT_EQ(j["checkpoint"]["step"], meta.step);
  EXPECT_NE(j["policy_config"].get<std::string>().find("policy: fp"), std::string::npos);
  for (const char* k : {"commit", "host", "cpu", "cores", "blas", "date", "wall_seconds"})
    EXPECT_TRUE(j["provenance"].contains(k)) << k;
  // The fingerprint changes with the checkpoint and with the settings.
  EXPECT_EQ(j["fingerprint"], RecordFingerprint(meta.config, HashFile(ckpt_), s, 12, 3));
  EXPECT_NE(j["fingerprint"], RecordFingerprint(meta.config, "fnv1a64:x", s, 12, 3));
  EXPECT_NE(j["fingerprint"], RecordFingerprint(meta.config, HashFile(ckpt_), s, 12, 1));
  // Recomputed from the record's own contents, it is the same; speed-only fields do not enter
  // it (a record written before one existed still matches), fields that change results do.
  EXPECT_EQ(RecordFingerprint(j, "record"), j["fingerprint"]);
  auto faster = meta.config;
  faster.train.num_threads = 7;
  faster.unet.cache_global_film = !faster.unet.cache_global_film;
  EXPECT_EQ(RecordFingerprint(faster, HashFile(ckpt_), s, 12, 3), j["fingerprint"]);
  auto other = meta.config;
  other.train.lr *= 2;
  EXPECT_NE(RecordFingerprint(other, HashFile(ckpt_), s, 12, 3), j["fingerprint"]);
  auto old_record = j;
  std::string yaml = j["policy_config"].get<std::string>();
  const auto line = yaml.find("  cache_global_film: ");
  ASSERT_NE(line, std::string::npos);
  yaml.erase(line, yaml.find('\n', line) + 1 - line);
  old_record["policy_config"] = yaml;
  old_record["fingerprint"] = "written under an earlier definition";
  EXPECT_EQ(RecordFingerprint(old_record, "record"), j["fingerprint"]);
  old_record.erase("settings");
  EXPECT_THROW(RecordFingerprint(old_record, "record"), InputError);
  const std::string path = ckpt_ + ".record.json";
  WriteJsonAtomic(path, j);
  EXPECT_EQ(ReadRecord(path), j);
  fs::remove(path);
}

TEST_F(RolloutTest, BadSettingsAreRejected) {
  auto p = policy::LoadPolicy(ckpt_, at::kCPU);
  EvalSettings s;
  s.episodes = 0;
  EXPECT_THROW(RunCell(*p, {"PushCube", "clean", 1}, s), InputError);
  s.episodes = 2;
  EXPECT_THROW(RunCell(*p, {"NoSuchTask", "clean", 1}, s), InputError);
  EXPECT_THROW(RunCell(*p, {"PushCube", "purple_light", 1}, s), InputError);
}

// A scripted stand-in for a policy with a ground-truth-flow stream: it moves the TCP along +x and
// records the flow the runner supplies every step.
class GtFlowProbe : public policy::Policy {
 public:
  explicit GtFlowProbe(policy::PolicyConfig c) : Policy(std::move(c), at::kCPU) {}
  torch::nn::Module& network() override { return module_; }
  bool needs_gt_flow() const override { return true; }
  at::Tensor PredictChunk(const policy::ObsWindow& w, policy::Generators& /*gens*/) override {
    auto a = at::zeros({w.rgb.size(0), config_.obs.pred_horizon, config_.action_dim});
    a.select(2, 0).fill_(0.8);  // +x at 80% of the controller's range
    return a;
  }
  policy::LossOutput ComputeLoss(const policy::Batch&, at::Generator&) override { return {}; }
  std::vector<double> max_flow;  // per step, over the batch: max |flow| in px
  int undefined = 0;

 protected:
  void Observe(const std::vector<policy::Observation>& obs) override {
    double m = 0.0;
    for (const auto& o : obs) {
      if (!o.flow.defined() || o.flow.dim() != 3 || o.flow.size(0) != o.rgb.size(0) ||
          o.flow.size(1) != o.rgb.size(1) || o.flow.size(2) != 2) {
        ++undefined;
        continue;
      }
      m = std::max(m, o.flow.abs().max().item<double>());
    }
    max_flow.push_back(m);
  }

 private:
  torch::nn::Module module_;
};

TEST(GtFlow, SuppliedEveryStepForPoliciesThatNeedIt) {
  policy::ConfigLayers layers;
  layers.policy = "fp";
  layers.preset = "quick";
  policy::PolicyConfig c = policy::BuildConfig(layers);
  c.action_dim = 4;
  c.state_dim = 25;
  GtFlowProbe probe(c);
  EvalSettings s;
  s.episodes = 2;
  s.episode_steps = 6;
  const CellResult r = RunCell(probe, {"PushCube", "clean", 1}, s);
  EXPECT_EQ(r.episodes.size(), 2u);
  EXPECT_EQ(probe.undefined, 0);
  ASSERT_EQ(probe.max_flow.size(), 6u);
  EXPECT_EQ(probe.max_flow[0], 0.0);  // an episode's first frame has no predecessor
  EXPECT_GT(probe.max_flow[5], 0.5);  // the arm moves several pixels per step
}

TEST(CheckBatchMemory, RefusesABatchBeyondTheAvailableMemoryWithTheEstimate) {
  EvalSettings s;
  s.episodes = 1000;
  s.batch = 1000;
  EXPECT_NO_THROW(CheckBatchMemory(s, "clean", 8000));  // 350 + 1000 x 7 MB
  try {
    CheckBatchMemory(s, "static_distractors", 8000);  // 350 + 1000 x 14 MB
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needs about 14350 MB"), std::string::npos) << e.what();
  }
  s.batch = 0;  // the default batch stays bounded: 100 environments
  EXPECT_NO_THROW(CheckBatchMemory(s, "static_distractors", 2000));
}

TEST(EpisodeNoiseSeed, DependsOnBothInputs) {
  EXPECT_NE(EpisodeNoiseSeed(22, 0), EpisodeNoiseSeed(22, 1));
  EXPECT_NE(EpisodeNoiseSeed(22, 0), EpisodeNoiseSeed(42, 0));
  EXPECT_NE(EpisodeNoiseSeed(22, 1), EpisodeNoiseSeed(23, 0));
  EXPECT_EQ(EpisodeNoiseSeed(62, 7), EpisodeNoiseSeed(62, 7));
}

}  // namespace
}  // namespace mtp::eval
