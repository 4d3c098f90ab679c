// HDF5 dataset round trip, replay from stored states, and bad-input handling of the reader.
#include "tasks/dataset_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <utility>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "tasks/demos.h"
#include "tests/temp_dir.h"

namespace mtp::tasks {
namespace {

namespace fs = std::filesystem;

class DatasetTest : public ::testing::Test {
 protected:
  // Writes `n` expert episodes of `task` from seeds seed_start, seed_start + 1, ... (images: a
  // deterministic pattern, no renderer).
  std::string Write(const std::string& task, int n, std::vector<EpisodeRecord>* records,
                    std::uint64_t seed_start = 100, double action_noise = 0.0) {
    EnvConfig cfg;
    cfg.task = task;
    Env env(cfg);
    DatasetInfo info;
    info.task = task;
    info.env_id = env.task().env_id();
    info.control_mode = env.control_mode();
    info.action_dim = env.action_dim();
    info.max_episode_steps = env.max_episode_steps();
    info.height = info.width = 8;
    for (int a = 0; a < env.world().num_actors(); ++a)
      info.actor_names.push_back(env.world().actor_name(a));
    DatasetWriter writer(dir_.string(), info);
    for (int i = 0; i < n; ++i) {
      EpisodeRecord r;
      RunExpertEpisode(env, seed_start + i, 2, &r, action_noise);
      r.episode_id = i;
      r.rgb.resize(static_cast<size_t>(r.num_steps + 1) * 8 * 8 * 3);
      for (size_t k = 0; k < r.rgb.size(); ++k)
        r.rgb[k] = static_cast<std::uint8_t>((k * 7 + i) % 251);
      writer.Add(r);
      records->push_back(r);
    }
    // Nothing under the final name until Finish().
    EXPECT_FALSE(fs::exists(dir_ / DatasetH5Name(info.control_mode)));
    return writer.Finish({{"source_type", "test"}});
  }

  test::TempDir tmp_{"dataset_test"};
  const fs::path& dir_ = tmp_.path();
};

TEST_F(DatasetTest, RoundTripKeepsEverything) {
  std::vector<EpisodeRecord> recs;
  const std::string path = Write("PullCube", 2, &recs);
  EXPECT_EQ(fs::path(path).filename(), "trajectory.rgb.pd_ee_delta_pos.bullet.h5");
  ASSERT_TRUE(fs::exists(DatasetJsonPath(path)));
  ReadOptions opt;
  opt.load_env_states = true;
  const Dataset d = ReadDataset(path, opt);
  EXPECT_EQ(d.info.task, "PullCube");
  EXPECT_EQ(d.info.env_id, "PullCube-v1");
  EXPECT_EQ(d.info.control_mode, "pd_ee_delta_pos");
  EXPECT_EQ(d.info.action_dim, 4);
  EXPECT_EQ(d.info.state_dim, 28);  // PullCube observes its goal
  EXPECT_EQ(d.info.height, 8);
  EXPECT_EQ(d.info.max_episode_steps, 50);
  ASSERT_EQ(d.episodes.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const EpisodeData& e = d.episodes[i];
    const EpisodeRecord& r = recs[i];
    EXPECT_EQ(e.episode_id, i);
    EXPECT_EQ(e.seed, r.seed);
    ASSERT_EQ(e.num_steps, r.num_steps);
    EXPECT_EQ(e.actions, r.actions);
    EXPECT_EQ(e.rgb, r.rgb);
    ASSERT_EQ(e.success_flags.size(), r.success.size());
    for (size_t t = 0; t < r.success.size(); ++t) EXPECT_EQ(e.success_flags[t], r.success[t] != 0);
    for (int t = 0; t <= e.num_steps; ++t) {
      const float* s = e.state_at(t, 28);
      for (int k = 0; k < 9; ++k) EXPECT_EQ(s[k], r.qpos[t * 9 + k]);
      for (int k = 0; k < 9; ++k) EXPECT_EQ(s[9 + k], r.qvel[t * 9 + k]);
      for (int k = 0; k < 7; ++k) EXPECT_EQ(s[18 + k], r.tcp_pose[t * 7 + k]);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(s[25 + k], r.goal_pos[t * 3 + k]);
    }
    ASSERT_EQ(d.info.env_state_dim, 13 * 2 + 31);
    for (int t = 0; t <= e.num_steps; ++t) {
      for (int c = 0; c < 13; ++c)
        EXPECT_EQ(e.env_states[t * d.info.env_state_dim + c], r.actor_states[0][t * 13 + c]);
      for (int c = 0; c < 31; ++c)
        EXPECT_EQ(e.env_states[t * d.info.env_state_dim + 26 + c], r.robot_states[t * 31 + c]);
    }
  }
  // JSON metadata in ManiSkill's layout.
  std::ifstream in(DatasetJsonPath(path));
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["env_info"]["env_id"], "PullCube-v1");
  EXPECT_EQ(j["env_info"]["env_kwargs"]["control_mode"], "pd_ee_delta_pos");
  EXPECT_EQ(j["env_info"]["env_kwargs"]["obs_mode"], "rgb");
  EXPECT_EQ(j["env_info"]["env_kwargs"]["sim_backend"], "bullet");
  EXPECT_EQ(j["episodes"][1]["episode_seed"], 101);
  EXPECT_EQ(j["episodes"][1]["reset_kwargs"]["seed"], 101);
  EXPECT_EQ(j["episodes"][1]["elapsed_steps"], recs[1].num_steps);
  EXPECT_EQ(j["source_type"], "test");
  // Partial reads.
  ReadOptions few;
  few.max_episodes = 1;
  few.load_rgb = false;
  const Dataset d1 = ReadDataset(path, few);
  EXPECT_EQ(d1.episodes.size(), 1u);
  EXPECT_TRUE(d1.episodes[0].rgb.empty());
}

TEST_F(DatasetTest, ReplayReproducesStatesAndSuccess) {
  std::vector<EpisodeRecord> recs;
  // PokeCube seeds 5 and 6: yawed cubes whose state read back after Reset() differs from the
  // state Reset() set in the last bits (a dataset that stored the read-back replayed with
  // deviations of ~2e-12 / 5e-12 m there; the first env_state must be the state set).
  const std::pair<const char*, std::uint64_t> cases[] = {
      {"PushCube", 100}, {"PokeCube", 5}, {"RollBall", 100}};
  for (const auto& [task, seed_start] : cases) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    recs.clear();
    const std::string path = Write(task, 2, &recs, seed_start);
    const auto rep = ReplayDataset(path);
    ASSERT_EQ(rep.size(), 2u);
    for (const auto& e : rep) {
      EXPECT_EQ(e.max_state_deviation, 0.0) << task << " episode " << e.episode_id;
      EXPECT_EQ(e.replayed_success, e.stored_success) << task;
    }
  }
}

// Action noise (DART): the file keeps the expert's labels and the stepped actions apart; a replay
// steps the stored executed actions and reproduces the episode exactly, and the labels are the
// expert's corrections, not the noisy actions. Without noise nothing extra is stored.
TEST_F(DatasetTest, ActionNoiseStoresExecutedActionsThatReplay) {
  std::vector<EpisodeRecord> clean, noisy;
  Write("PushCube", 1, &clean, 100);
  fs::remove_all(dir_);
  fs::create_directories(dir_);
  const std::string path = Write("PushCube", 2, &noisy, 100, 0.1);
  EXPECT_TRUE(clean[0].executed_actions.empty());
  const Dataset d = ReadDataset(path);
  ASSERT_EQ(d.episodes.size(), 2u);
  const int a_dim = d.info.action_dim;
  for (const auto& e : d.episodes) {
    ASSERT_EQ(e.executed_actions.size(), e.actions.size());
    double max_noise = 0.0, sum_sq = 0.0;
    int n = 0;
    for (int t = 0; t < e.num_steps; ++t) {
      for (int i = 0; i < a_dim; ++i) {
        const double dn = e.executed_action(t, a_dim)[i] - e.action(t, a_dim)[i];
        EXPECT_LE(std::abs(e.executed_action(t, a_dim)[i]), 1.0f);
        if (i == a_dim - 1) {
          EXPECT_EQ(dn, 0.0) << "the gripper is not perturbed";
          continue;
        }
        max_noise = std::max(max_noise, std::abs(dn));
        if (std::abs(e.action(t, a_dim)[i]) < 0.8) {  // away from the clip
          sum_sq += dn * dn;
          ++n;
        }
      }
    }
    ASSERT_GT(n, 20);
    // The unclipped perturbations have about the requested standard deviation.
    EXPECT_NEAR(std::sqrt(sum_sq / n), 0.1, 0.03);
    EXPECT_GT(max_noise, 0.1);
  }
  // The perturbed episode goes elsewhere than the clean one of the same seed.
  EXPECT_NE(noisy[0].actions, clean[0].actions);
  const auto rep = ReplayDataset(path);
  for (const auto& e : rep) EXPECT_EQ(e.max_state_deviation, 0.0) << "episode " << e.episode_id;
  // Same seed, same noise: the dataset is reproducible.
  std::vector<EpisodeRecord> again;
  fs::remove_all(dir_);
  fs::create_directories(dir_);
  Write("PushCube", 1, &again, 100, 0.1);
  EXPECT_EQ(again[0].executed_actions, noisy[0].executed_actions);
  EXPECT_EQ(again[0].actions, noisy[0].actions);
  EXPECT_THROW(CheckActionNoise(-0.1), InputError);
  EXPECT_THROW(CheckActionNoise(std::nan("")), InputError);
}

TEST_F(DatasetTest, BadFilesGiveOneLineInputErrors) {
  std::vector<EpisodeRecord> recs;
  const std::string path = Write("PushCube", 1, &recs);
  auto expect_input_error = [](const std::string& p, const ReadOptions& o,
                               const std::string& what) {
    try {
      ReadDataset(p, o);
      ADD_FAILURE() << "no error for " << what;
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(p), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  };
  ReadOptions other_task;
  other_task.expect_task = "PullCube";
  expect_input_error(path, other_task, "task 'PushCube'");
  ReadOptions other_mode;
  other_mode.expect_control_mode = "pd_ee_delta_pose";
  expect_input_error(path, other_mode, "control mode");

  // Truncated copy (with its JSON).
  const fs::path trunc = dir_ / "trunc" / "trajectory.rgb.pd_ee_delta_pos.bullet.h5";
  fs::create_directories(trunc.parent_path());
  fs::copy_file(DatasetJsonPath(path), DatasetJsonPath(trunc.string()));
  {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream out(trunc, std::ios::binary);
    out.write(bytes.data(), bytes.size() / 2);
  }
  expect_input_error(trunc.string(), {}, "dataset");
  // Corrupt: garbage bytes.
  {
    std::ofstream out(trunc, std::ios::binary);
    for (int i = 0; i < 5000; ++i) out.put(static_cast<char>((i * 131) % 256));
  }
  expect_input_error(trunc.string(), {}, "not an HDF5 file");
  // Wrong shapes: metadata claims another control mode (7-dim actions) for 4-dim actions.
  {
    std::ifstream in(DatasetJsonPath(path));
    auto j = nlohmann::json::parse(in);
    j["env_info"]["env_kwargs"]["control_mode"] = "pd_ee_delta_pose";
    std::ofstream out(DatasetJsonPath(path));
    out << j.dump();
  }
  expect_input_error(path, {}, "has shape");
  // Missing metadata.
  fs::remove(DatasetJsonPath(path));
  expect_input_error(path, {}, "metadata");
  EXPECT_THROW(ReadDataset((dir_ / "nope.h5").string()), InputError);
}

TEST_F(DatasetTest, ExistingOutputFolderNeedsForce) {
  EXPECT_NO_THROW(CheckOutputFolder((dir_ / "fresh").string(), false));
  EXPECT_NO_THROW(CheckOutputFolder(dir_.string(), false));  // exists but empty
  std::ofstream(dir_ / "x.txt") << "x";
  EXPECT_THROW(CheckOutputFolder(dir_.string(), false), InputError);
  EXPECT_NO_THROW(CheckOutputFolder(dir_.string(), true));
  DemoConfig c;
  c.task = "PushCube";
  c.out_dir = dir_.string();
  c.episodes = 1;
  EXPECT_THROW(GenerateDemos(c, nullptr), InputError);
  EXPECT_TRUE(fs::exists(dir_ / "x.txt"));
  c.seed_start = kFirstEvalSeed;  // evaluation seeds are refused
  c.force = true;
  EXPECT_THROW(GenerateDemos(c, nullptr), InputError);
}

// ExpertRunner (what render, video and flow-accuracy step) re-runs exactly the episode
// Demonstrations made in another world record it (physics_yaml) and replay in it: with the
// simple fingers LiftPegUpright's expert pivots the peg in the grip, which the default world's
// torsional grip would not let it do, so replaying in the wrong world would deviate.
TEST_F(DatasetTest, DemosRecordTheirWorldAndReplayInIt) {
  DemoConfig c;
  c.task = "LiftPegUpright";
  c.out_dir = (dir_ / "demos").string();
  c.episodes = 1;
  ApplyYamlFile(ProjectRoot() + "/configs/world/simple_fingers.yaml", &c.world);
  ASSERT_FALSE(sim::SameWorld(c.world, sim::WorldConfig{}));
  const DemoStats stats = GenerateDemos(c, nullptr);
  ReadOptions no_rgb;
  no_rgb.load_rgb = false;
  const Dataset d = ReadDataset(stats.h5_path, no_rgb);
  EXPECT_TRUE(sim::SameWorld(d.info.world, c.world)) << sim::WorldDifference(d.info.world, c.world);
  const auto rep = ReplayDataset(stats.h5_path);
  ASSERT_EQ(rep.size(), 1u);
  EXPECT_EQ(rep[0].max_state_deviation, 0.0);
  EXPECT_TRUE(rep[0].replayed_success);
  // Every writer records its world (DatasetInfo::world), not only the demos generator; a file
  // without physics_yaml (written before worlds were recorded) is of sim::StoredWorldDefaults().
  std::vector<EpisodeRecord> recs;
  const std::string plain = Write("PushCube", 1, &recs);
  nlohmann::json meta;
  std::ifstream(DatasetJsonPath(plain)) >> meta;
  EXPECT_EQ(meta.value("physics_yaml", std::string()), ToYamlText(sim::WorldConfig{}));
  ASSERT_EQ(meta.erase("physics_yaml"), 1u);
  std::ofstream(DatasetJsonPath(plain)) << meta.dump();
  EXPECT_TRUE(sim::SameWorld(ReadDataset(plain, no_rgb).info.world, sim::StoredWorldDefaults()));
}

// GenerateDemos stored for a seed: the same actions, to the float32 value.
TEST_F(DatasetTest, ExpertRunnerStepsTheDatasetsEpisode) {
  DemoConfig c;
  c.task = "PushCube";
  c.out_dir = (dir_ / "demos").string();
  c.episodes = 1;
  c.seed_start = 3;
  const DemoStats stats = GenerateDemos(c, nullptr);
  ReadOptions no_rgb;  // written without a renderer
  no_rgb.load_rgb = false;
  const Dataset d = ReadDataset(stats.h5_path, no_rgb);
  ASSERT_EQ(d.episodes.size(), 1u);
  const EpisodeData& stored = d.episodes[0];
  EnvConfig cfg;
  cfg.task = c.task;
  Env env(cfg);
  ExpertRunner runner(env, stored.seed);
  const int dim = d.info.action_dim;
  for (int t = 0; t < stored.num_steps; ++t) {
    ASSERT_FALSE(runner.done());
    runner.Step();
    for (int i = 0; i < dim; ++i)
      ASSERT_EQ(runner.last_action()[i], static_cast<double>(stored.action(t, dim)[i]))
          << "step " << t << " action " << i;
  }
}

TEST_F(DatasetTest, AbandonedWriterLeavesNoFile) {
  {
    DatasetInfo info;
    info.task = "PushCube";
    info.env_id = "PushCube-v1";
    info.control_mode = "pd_ee_delta_pos";
    DatasetWriter w(dir_.string(), info);
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

}  // namespace
}  // namespace mtp::tasks
