// Where a suite finds its checkpoints: the name hashes what the config trains (not how fast),
// and a checkpoint named under an earlier definition is found by the config it stores.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "bench/eval/store_names.h"
#include "bench/eval/suite.h"
#include "bench/eval/suite_costs.h"
#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "policy/config.h"
#include "policy/registry.h"
#include "tests/temp_dir.h"

namespace mtp::eval {
namespace {

namespace fs = std::filesystem;

// The plan's default costs come from what a config computes, not from its name: a chunk costs
// by the sampler's network evaluations (DDPM's 100, DDIM's ddim_steps, CFM's Euler steps) plus
// the flow a temporal stream computes, a training step by the frames and flows a sample
// encodes; measured costs win.
TEST(CostModelTest, DefaultCostsFollowTheConfigNotThePolicyName) {
  const auto config = [](const std::string& name) {
    policy::PolicyConfig c;
    policy::ApplyPolicyVariant(name, &c);
    return c;
  };
  const CostModel m;
  const double dp = m.EvalStep(config("dp"), "cpu"), fp = m.EvalStep(config("fp"), "cpu");
  EXPECT_GT(dp, 2.5 * fp);  // 100 DDPM evaluations against 10 Euler steps
  // MTP's family with a diffusion head samples as DP does, its flow-matching head as FP, each
  // with the same per-step flow on top.
  const double flow = m.EvalStep(config("mtp_dis"), "cpu") - fp;
  EXPECT_GT(flow, 0.0);
  EXPECT_DOUBLE_EQ(m.EvalStep(config("dp_two_stream"), "cpu") - dp, flow);
  auto ddim = config("dp");
  ddim.diffusion.sampler = "ddim";
  ddim.diffusion.ddim_steps = ddim.flow_matching.n_steps;
  EXPECT_DOUBLE_EQ(m.EvalStep(ddim, "cpu"), fp);
  EXPECT_LT(m.EvalStep(config("fp"), "quick"), fp);
  EXPECT_GT(m.TrainStep(config("fp_two_stream"), "cpu"), m.TrainStep(config("dp"), "cpu"));
  // A training step grows with the frames and flows each sample encodes.
  EXPECT_LT(m.TrainStep(config("fp_single_obs"), "cpu"), m.TrainStep(config("fp"), "cpu"));
  EXPECT_GT(m.TrainStep(config("fp_multi_obs"), "cpu"), m.TrainStep(config("fp"), "cpu"));
  EXPECT_LT(m.TrainStep(config("mtp_t2"), "cpu"), m.TrainStep(config("mtp_t6"), "cpu"));
  EXPECT_LT(m.TrainStep(config("mtp_t6"), "cpu"), m.TrainStep(config("mtp"), "cpu"));
  EXPECT_DOUBLE_EQ(m.TrainStep(config("mtp_concat"), "cpu"), m.TrainStep(config("mtp"), "cpu"));
  CostModel measured;
  measured.eval_step[CostModel::Key("dp", "cpu")] = 0.5;
  measured.train_step[CostModel::Key("dp", "cpu")] = 2.0;
  EXPECT_EQ(measured.EvalStep(config("dp"), "cpu"), 0.5);
  EXPECT_EQ(measured.TrainStep(config("dp"), "cpu"), 2.0);
}

// A training log's time sums each run's own stretch: a resumed run restarts `seconds` (and may
// repeat steps the killed run logged after its last checkpoint), so neither the last row nor
// last - first is the time; an unreadable row is skipped, a missing file is zero.
TEST(TrainingLogTimeTest, SumsTheStretchesOfResumedRuns) {
  test::TempDir dir("training_log");
  const std::string log = (dir.path() / "x.ckpt.log.csv").string();
  std::ofstream(log) << "step,loss,lr,grad_norm,seconds\n"
                        "20,1,0.1,1,2\n40,1,0.1,1,4\n60,1,0.1,1,6\n"           // killed after 60
                        "50,1,0.1,1,1\n70,1,0.1,1,3\nbroken\n90,1,0.1,1,5\n";  // resumed at 40
  const TrainingLogTime t = ReadTrainingLogTime(log);
  EXPECT_DOUBLE_EQ(t.seconds, 6.0 + 4.0);  // 0..6 s, then 1..5 s
  EXPECT_DOUBLE_EQ(t.steps, 60.0 + 40.0);  // 0..60, then 50..90
  EXPECT_EQ(ReadTrainingLogTime((dir.path() / "none.log.csv").string()).steps, 0.0);
}

// Every registered policy and preset, hashes that look like the separators ("d..."), and the
// log and sidecar names: parsed back to what wrote them.
TEST(CheckpointNameTest, EveryRegisteredNameRoundTrips) {
  for (const auto& policy : policy::PolicyNames()) {
    for (const auto& preset : policy::PresetNames()) {
      for (const char* hash : {"0123456789", "d50abcdef1", "d0d0d0d0d0"}) {
        const CheckpointName n{policy, preset, hash, 50, 42};
        for (const std::string extra : {"", ".log.csv", ".config.yaml"}) {
          const auto back = CheckpointName::Parse(n.File() + extra);
          ASSERT_TRUE(back) << n.File() << extra;
          EXPECT_EQ(back->policy, policy);
          EXPECT_EQ(back->preset, preset);
          EXPECT_EQ(back->hash, hash);
          EXPECT_EQ(back->demos, 50);
          EXPECT_EQ(back->seed, 42);
        }
      }
    }
  }
  EXPECT_EQ(CheckpointName::Parse("mtp_dis_cpu_d3ad5e1234_d50_s42.ckpt")->policy, "mtp_dis");
  for (const char* bad : {"fp_cpu_0123456789_d50_s42.ckpt.tmp", "zz_cpu_0123456789_d50_s42.ckpt",
                          "fp_fast_0123456789_d50_s42.ckpt", "fp_cpu_01234567xy_d50_s42.ckpt",
                          "fp_cpu_0123456789_d50.ckpt", "fp_cpu_0123456789_d50_s42x.ckpt",
                          ".fp_cpu_0123456789_d50_s42.ckpt.tmp-12", "notes.txt"})
    EXPECT_FALSE(CheckpointName::Parse(bad)) << bad;
}

class SuiteStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    suite_.name = "store_test";
    suite_.tasks = {"PushCube"};
    method_.name = method_.policy = "fp";
    method_.preset = "quick";
    suite_.methods = {method_};
  }

  // The config CheckpointPath builds for `method_` (the suite's layering and training seed).
  policy::PolicyConfig Built(const std::string& overrides = "") const {
    policy::ConfigLayers layers;
    layers.policy = method_.policy;
    layers.preset = method_.preset;
    layers.overrides_yaml = overrides;
    layers.task = "PushCube";
    auto c = policy::BuildConfig(layers);
    c.train.seed = static_cast<std::uint64_t>(suite_.train_seed);
    return c;
  }
  // A finished-looking checkpoint file of that name with `config_yaml` as its stored config.
  std::string Plant(const std::string& name, const std::string& config_yaml) const {
    const fs::path dir = fs::path(store_) / "checkpoints" / "PushCube";
    fs::create_directories(dir);
    std::ofstream(dir / name) << "weights";
    std::ofstream(dir / (name + ".config.yaml")) << config_yaml;
    return (dir / name).string();
  }
  std::string Path(const SuiteMethod& m) const {
    return CheckpointPath(store_, suite_, m, "PushCube");
  }

  test::TempDir tmp_{"suite_store"};
  const std::string store_ = tmp_.Path("store");
  Suite suite_;
  SuiteMethod method_;
};

TEST_F(SuiteStoreTest, NameChangesWithWhatIsTrainedNotWithHowFast) {
  const std::string base = Path(method_);
  EXPECT_EQ(fs::path(base).parent_path(), fs::path(store_) / "checkpoints" / "PushCube");
  EXPECT_EQ(fs::path(base).filename().string().rfind("fp_quick_", 0), 0u) << base;
  SuiteMethod faster = method_;
  faster.overrides_yaml =
      "{train: {num_threads: 2, checkpoint_every: 7}, unet: {cache_global_film: false}}";
  EXPECT_EQ(Path(faster), base);
  SuiteMethod other = method_;
  other.overrides_yaml = "{train: {lr: 0.002}}";
  EXPECT_NE(Path(other), base);
  Suite more_demos = suite_;
  more_demos.demos = 20;
  EXPECT_NE(CheckpointPath(store_, more_demos, method_, "PushCube"), base);
}

// The optical-flow settings name a checkpoint only where the policy computes flow, and then
// only the chosen estimator's: new defaults of `fast` rename MTP's checkpoints, not FP's, and
// no policy's for a change to an estimator it does not run.
TEST_F(SuiteStoreTest, OnlyTheFlowSettingsAPolicyUsesNameItsCheckpoint) {
  const std::string fast_warps = "{optical_flow: {fast: {warps: 2}}}";
  const std::string tvl1_warps = "{optical_flow: {tvl1: {warps: 2}}}";
  SuiteMethod fp = method_;
  const std::string fp_base = Path(fp);
  fp.overrides_yaml = fast_warps;
  EXPECT_EQ(Path(fp), fp_base);
  SuiteMethod mtp = method_;
  mtp.name = mtp.policy = "mtp";
  const std::string mtp_base = Path(mtp);
  mtp.overrides_yaml = tvl1_warps;
  EXPECT_EQ(Path(mtp), mtp_base);
  mtp.overrides_yaml = fast_warps;
  EXPECT_NE(Path(mtp), mtp_base);
  mtp.overrides_yaml = "{optical_flow: {clip_px: 10}}";
  EXPECT_NE(Path(mtp), mtp_base);
}

// Another family's config blocks name no checkpoint: an ACT or MTP setting changed leaves FP's
// checkpoint name, and a checkpoint stored under the name of an identity that still held them
// (as every checkpoint before identities were per family) is found by its config.
TEST_F(SuiteStoreTest, AnotherFamilysSettingsNameNoCheckpoint) {
  const std::string base = Path(method_);
  SuiteMethod fp = method_;
  fp.overrides_yaml = "{act: {kl_weight: 3}, mtp: {fusion: concat}}";
  EXPECT_EQ(Path(fp), base);
  fp.overrides_yaml = "{unet: {kernel_size: 3}}";
  EXPECT_NE(Path(fp), base);
  auto c = Built("{act: {kl_weight: 3}}");
  c.action_dim = 4;
  c.state_dim = 28;
  const std::string old = Plant("fp_quick_0123456789_d50_s42.ckpt", ToYamlText(c));
  EXPECT_EQ(Path(method_), old);
}

TEST_F(SuiteStoreTest, ACheckpointNamedBeforeASpeedOnlyFieldExistedIsFoundByItsConfig) {
  const std::string canonical = Path(method_);
  // Its stored config lacks a speed-only field (as one written before that field existed) and
  // was trained with another thread count.
  auto c = Built("{train: {num_threads: 2}}");
  c.action_dim = 4;  // training resolves the dimensions from the data
  c.state_dim = 28;
  std::string yaml = ToYamlText(c);
  const auto line = yaml.find("  cache_global_film: ");
  ASSERT_NE(line, std::string::npos);
  yaml.erase(line, yaml.find('\n', line) + 1 - line);
  const std::string old = Plant("fp_quick_0123456789_d50_s42.ckpt", yaml);
  // Same prefix and suffix, another identity: never taken.
  Plant("fp_quick_00aaaaaaaa_d50_s42.ckpt", ToYamlText(Built("{train: {lr: 0.002}}")));
  // Another demo count: not this suite's.
  Plant("fp_quick_0000000000_d20_s42.ckpt", ToYamlText(c));
  EXPECT_EQ(Path(method_), old);
  // Once a checkpoint of the canonical name exists, it is the one.
  Plant(fs::path(canonical).filename().string(), ToYamlText(Built()));
  EXPECT_EQ(Path(method_), canonical);
}

// A stored config without a key whose default changed the behaviour when it was added reads
// as that build's behaviour: an MTP checkpoint trained before `fast` warped I1 alone (no
// optical_flow.fast.warp_gradient in its sidecar) is not taken for today's MTP, one that spells
// the key out at today's value is; FP, which computes no flow, keeps its checkpoint.
TEST_F(SuiteStoreTest, ACheckpointTrainedOnTheOldWarpingIsNotTakenForTodaysMtp) {
  auto erase_key = [](std::string yaml) {
    const auto line = yaml.find("    warp_gradient: ");
    EXPECT_NE(line, std::string::npos);
    if (line != std::string::npos) yaml.erase(line, yaml.find('\n', line) + 1 - line);
    return yaml;
  };
  SuiteMethod mtp = method_;
  mtp.name = mtp.policy = "mtp";
  const std::string canonical = Path(mtp);
  method_ = mtp;  // Built() layers `method_`
  const auto c = Built();
  Plant("mtp_quick_0123456789_d50_s42.ckpt", erase_key(ToYamlText(c)));
  EXPECT_EQ(Path(mtp), canonical);
  const std::string spelled = Plant("mtp_quick_0aaaaaaaaa_d50_s42.ckpt", ToYamlText(c));
  EXPECT_EQ(Path(mtp), spelled);
  EXPECT_TRUE(policy::ReadStoredConfig(erase_key(ToYamlText(c)), "old")
                  .optical_flow.estimator.fast.warp_gradient);
  EXPECT_FALSE(
      policy::ReadStoredConfig(ToYamlText(c), "new").optical_flow.estimator.fast.warp_gradient);
  SuiteMethod fp;
  fp.name = fp.policy = "fp";
  fp.preset = "quick";
  method_ = fp;
  const std::string fp_old =
      Plant("fp_quick_0123456789_d50_s42.ckpt", erase_key(ToYamlText(Built())));
  EXPECT_EQ(Path(fp), fp_old);
}

TEST_F(SuiteStoreTest, WithoutAMatchingCheckpointTheNameIsTheCanonicalOne) {
  const std::string canonical = Path(method_);
  Plant("fp_quick_00aaaaaaaa_d50_s42.ckpt", ToYamlText(Built("{train: {lr: 0.002}}")));
  Plant("fp_quick_00bbbbbbbb_d50_s42.ckpt", "not: [valid");  // unreadable: skipped, not fatal
  EXPECT_EQ(Path(method_), canonical);
  EXPECT_FALSE(fs::exists(canonical));
}

// The world is part of what a checkpoint and a demonstration set are: a suite with another
// world names other checkpoints and other demos folders. Files without world settings (written
// before the field existed) are of sim::StoredWorldDefaults, the simple fingers: a checkpoint
// whose stored config has no `world` is the simple-fingers suite's, never the default's or the
// grip's, and that suite keeps the demos folder name of that time.
TEST_F(SuiteStoreTest, TheWorldNamesCheckpointsAndDemosAndOldFilesAreOfTheSimpleFingers) {
  auto in_world = [&](const std::string& yaml) {
    Suite s = suite_;
    s.world = yaml;
    ApplyYamlFile(ProjectRoot() + "/" + yaml, &s.world_config);
    return s;
  };
  const Suite simple = in_world("configs/world/simple_fingers.yaml");
  const Suite grip = in_world("configs/world/maniskill_grip.yaml");
  ASSERT_TRUE(sim::SameWorld(simple.world_config, sim::StoredWorldDefaults()));
  ASSERT_GT(grip.world_config.finger_patch_radius, suite_.world_config.finger_patch_radius);
  EXPECT_EQ(fs::path(DemosDir(store_, "PushCube", 50, simple.world_config)).filename(),
            "PushCube_n50");
  const std::string base_demos = DemosDir(store_, "PushCube", 50, suite_.world_config);
  const std::string grip_demos = DemosDir(store_, "PushCube", 50, grip.world_config);
  EXPECT_EQ(fs::path(base_demos).filename().string().rfind("PushCube_n50_w", 0), 0u) << base_demos;
  EXPECT_EQ(fs::path(grip_demos).filename().string().rfind("PushCube_n50_w", 0), 0u) << grip_demos;
  EXPECT_NE(base_demos, grip_demos);
  const std::string base = Path(method_);
  const std::string simple_ckpt = CheckpointPath(store_, simple, method_, "PushCube");
  const std::string grip_ckpt = CheckpointPath(store_, grip, method_, "PushCube");
  EXPECT_NE(base, simple_ckpt);
  EXPECT_NE(base, grip_ckpt);
  EXPECT_NE(simple_ckpt, grip_ckpt);
  // An old checkpoint: its sidecar has no world section.
  auto c = Built();
  std::string yaml = ToYamlText(c);
  const auto at = yaml.find("world:\n");
  ASSERT_NE(at, std::string::npos);
  yaml.erase(at);  // the world section is the last one
  EXPECT_TRUE(
      sim::SameWorld(policy::ReadStoredConfig(yaml, "old").world, sim::StoredWorldDefaults()));
  const std::string old = Plant("fp_quick_0123456789_d50_s42.ckpt", yaml);
  EXPECT_EQ(CheckpointPath(store_, simple, method_, "PushCube"), old);
  EXPECT_EQ(Path(method_), base);
  EXPECT_EQ(CheckpointPath(store_, grip, method_, "PushCube"), grip_ckpt);
}

// A suite's `world:` is read when the suite is: a missing file is a one-line error naming it.
TEST(SuiteWorldTest, ASuiteReadsItsWorldAndRejectsAMissingOne) {
  const test::TempDir tmp("suite_world");
  const fs::path& dir = tmp.path();
  const std::string body =
      "name: w\ntasks: [PushCube]\nmethods: [{policy: fp, preset: quick}]\nworld: ";
  std::ofstream(dir / "grip.yaml") << body << "configs/world/maniskill_grip.yaml\n";
  std::ofstream(dir / "bad.yaml") << body << "configs/world/no_such.yaml\n";
  const Suite s = ReadSuite((dir / "grip.yaml").string());
  EXPECT_GT(s.world_config.finger_patch_radius, 0.0);
  try {
    ReadSuite((dir / "bad.yaml").string());
    ADD_FAILURE() << "a missing world file was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such.yaml"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mtp::eval
