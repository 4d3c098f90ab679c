// Each registered task's scripted expert reaches success on 20 fresh seeds (the CI-sized version
// of the 200-seed measurement in docs/tasks.md; no rendering), and the grasp test on a real grasp.
#include <gtest/gtest.h>

#include "tasks/demos.h"
#include "tasks/lift_peg_upright/lift_peg_upright.h"
#include "tasks/registry.h"

namespace mtp::tasks {
namespace {

// Successes required out of 20: every expert is meant to succeed on >= 95% of seeds (200-seed
// rates in docs/tasks.md).
constexpr int kRequiredOf20 = 19;

class ExpertTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ExpertTest, SucceedsOnTwentySeeds) {
  EnvConfig cfg;
  cfg.task = GetParam();
  Env env(cfg);
  int ok = 0;
  for (std::uint64_t seed = 5000; seed < 5020; ++seed) {
    const ExpertEpisode ep = RunExpertEpisode(env, seed, 0);
    EXPECT_LE(ep.steps, env.max_episode_steps());
    if (ep.success) {
      ++ok;
      EXPECT_EQ(ep.steps, ep.first_success_step);  // extra_steps = 0: stops at success
    }
  }
  EXPECT_GE(ok, kRequiredOf20) << GetParam() << ": " << ok << "/20";
}

// The actions of the episode of env seed `seed` with the expert drawing from `expert_rng`, up to
// the first success.
std::vector<Eigen::VectorXd> ExpertActions(Env& env, std::uint64_t seed,
                                           std::mt19937_64 expert_rng) {
  ExpertRunner runner(env, seed, expert_rng);
  std::vector<Eigen::VectorXd> actions;
  while (!runner.done()) {
    const bool success = runner.Step().success;
    actions.push_back(runner.last_action());
    if (success) break;
  }
  return actions;
}

TEST_P(ExpertTest, ExpertVariesWithItsSeedAndIsDeterministic) {
  EnvConfig cfg;
  cfg.task = GetParam();
  Env env(cfg);
  // One env seed (the same task randomisation), two expert generators.
  const auto a = ExpertActions(env, 7, ExpertRng(7));
  const auto b = ExpertActions(env, 7, ExpertRng(7));
  const auto c = ExpertActions(env, 7, ExpertRng(8));
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

INSTANTIATE_TEST_SUITE_P(AllTasks, ExpertTest, ::testing::ValuesIn(TaskNames()),
                         [](const auto& info) { return info.param; });

TEST(GraspTest, ClosedFingersOnThePegGraspOpenFingersDoNot) {
  EnvConfig cfg;
  cfg.task = "LiftPegUpright";
  Env env(cfg);
  env.Reset(0);
  const auto& task = static_cast<const LiftPegUpright&>(env.task());
  auto expert = env.task().MakeExpert();
  std::mt19937_64 rng(0);
  expert->Reset(env.world(), rng);
  bool grasped = false;
  for (int t = 0; t < 20 && !grasped; ++t) {
    const StepResult r = env.Step(expert->Act(env.world()));
    grasped = r.flags.Bool("is_peg_grasped");
  }
  ASSERT_TRUE(grasped);
  EXPECT_TRUE(IsGrasping(env.world(), task.peg()));
  // A stricter force threshold than any finger can apply fails; an open gripper releases.
  EXPECT_FALSE(IsGrasping(env.world(), task.peg(), 1e6));
  Eigen::VectorXd open = Eigen::VectorXd::Zero(env.action_dim());
  open[env.action_dim() - 1] = 1.0;
  for (int t = 0; t < 4; ++t) env.Step(open);
  EXPECT_FALSE(IsGrasping(env.world(), task.peg()));
}

}  // namespace
}  // namespace mtp::tasks
