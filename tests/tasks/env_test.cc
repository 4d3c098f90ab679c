// Every registered task (loop over the registry): seeded reset reproducibility, exact state
// save/restore, NaN-action rejection, observation layout, truncation. (The randomisation ranges
// are covered by task_flags_test.)
#include "tasks/env.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "common/error.h"
#include "tasks/registry.h"

namespace mtp::tasks {
namespace {

class EnvTest : public ::testing::TestWithParam<std::string> {};

TEST_P(EnvTest, SeededResetIsReproducible) {
  EnvConfig cfg;
  cfg.task = GetParam();
  Env a(cfg), b(cfg);
  a.Reset(7);
  b.Reset(123);
  b.Reset(7);  // a previous episode must not leak into the next
  EXPECT_TRUE(a.GetState() == b.GetState());
  a.Reset(8);
  EXPECT_FALSE(a.GetState() == b.GetState());
}

TEST_P(EnvTest, StateSaveRestoreIsExact) {
  EnvConfig cfg;
  cfg.task = GetParam();
  Env env(cfg);
  env.Reset(3);
  auto expert = env.task().MakeExpert();
  std::mt19937_64 rng(1);
  expert->Reset(env.world(), rng);
  for (int t = 0; t < 8; ++t) env.Step(expert->Act(env.world()));
  const EnvState saved = env.GetState();
  std::vector<Eigen::VectorXd> actions;
  std::vector<EnvState> states;
  std::vector<double> rewards;
  for (int t = 0; t < 8; ++t) {
    actions.push_back(expert->Act(env.world()));
    rewards.push_back(env.Step(actions.back()).reward);
    states.push_back(env.GetState());
  }
  env.Reset(99);  // disturb everything, then restore
  env.Step(Eigen::VectorXd::Ones(env.action_dim()));
  env.SetState(saved);
  EXPECT_TRUE(env.GetState() == saved);
  for (int t = 0; t < 8; ++t) {
    const StepResult r = env.Step(actions[t]);
    EXPECT_EQ(r.reward, rewards[t]) << "step " << t;
    EXPECT_TRUE(env.GetState() == states[t]) << "step " << t;
  }
}

TEST_P(EnvTest, RejectsNonFiniteAndWrongLengthActions) {
  EnvConfig cfg;
  cfg.task = GetParam();
  Env env(cfg);
  env.Reset(0);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(env.action_dim());
  a[1] = std::nan("");
  EXPECT_THROW(env.Step(a), InputError);
  a[1] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(env.Step(a), InputError);
  EXPECT_THROW(env.Step(Eigen::VectorXd::Zero(env.action_dim() + 1)), InputError);
  try {
    a[1] = std::nan("");
    env.Step(a);
    FAIL() << "NaN action accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("action[1]"), std::string::npos) << e.what();
  }
  EXPECT_EQ(env.elapsed_steps(), 0);
}

TEST_P(EnvTest, ObservationLayout) {
  EnvConfig cfg;
  cfg.task = GetParam();
  Env env(cfg);
  const EnvObservation o = env.Reset(5);
  EXPECT_TRUE(o.rgb.empty());  // no renderer
  EXPECT_EQ(o.qpos.size(), 9);
  EXPECT_EQ(o.qvel.size(), 9);
  EXPECT_EQ(o.tcp_pose.size(), 7);
  EXPECT_EQ(o.goal_pos.size(), env.task().goal_in_observation() ? 3 : 0);
  EXPECT_EQ(o.AgentState().size(), 25 + (env.task().goal_in_observation() ? 3 : 0));
  EXPECT_DOUBLE_EQ(o.qpos[7], 0.04);
  EXPECT_DOUBLE_EQ(o.qpos[8], 0.04);
  const StepResult r = env.Step(Eigen::VectorXd::Zero(env.action_dim()));
  EXPECT_EQ(r.elapsed_steps, 1);
  EXPECT_TRUE(r.flags.Has("success"));
  EXPECT_NEAR(r.normalized_reward, r.reward / env.task().max_reward(), 1e-12);
  EXPECT_LE(r.normalized_reward, 1.0);
  EXPECT_GE(r.normalized_reward, 0.0);
}

TEST_P(EnvTest, TruncatesAtMaxEpisodeSteps) {
  EnvConfig cfg;
  cfg.task = GetParam();
  Env env(cfg);
  env.Reset(1);
  StepResult r;
  for (int t = 0; t < env.max_episode_steps(); ++t) {
    EXPECT_FALSE(r.truncated);
    r = env.Step(Eigen::VectorXd::Zero(env.action_dim()));
  }
  EXPECT_TRUE(r.truncated);
}

INSTANTIATE_TEST_SUITE_P(AllTasks, EnvTest, ::testing::ValuesIn(TaskNames()),
                         [](const auto& info) { return info.param; });

TEST(Registry, ListsItsTasksAndRejectsUnknownNames) {
  const auto names = TaskNames();
  ASSERT_FALSE(names.empty());
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  for (const auto& n : names) {
    EXPECT_EQ(MakeTask(n)->name(), n);
    EXPECT_EQ(MakeTask(n + "-v1")->name(), n);
  }
  try {
    MakeTask("PushCubes");
    FAIL() << "no throw";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("PushCubes"), std::string::npos);
    for (const auto& n : names) EXPECT_NE(m.find(n), std::string::npos) << m;
  }
}

TEST(Registry, DefaultControlModes) {
  for (const auto& n : TaskNames())
    EXPECT_EQ(MakeTask(n)->default_control_mode(),
              n == "LiftPegUpright" ? "pd_ee_delta_pose" : "pd_ee_delta_pos");
  EXPECT_EQ(MakeTask("RollBall")->max_episode_steps(), 80);
  EXPECT_EQ(MakeTask("PushCube")->max_episode_steps(), 50);
}

TEST(EnvConfig, RejectsUnknownNames) {
  EnvConfig c;
  c.condition = "purple_light";
  EXPECT_THROW(c.Validate(), InputError);
  c.condition = "clean";
  c.control_mode = "pd_fancy";
  EXPECT_THROW(c.Validate(), InputError);
  c.control_mode = "";
  c.task = "Nope";
  EXPECT_THROW(c.Validate(), InputError);
}

}  // namespace
}  // namespace mtp::tasks
