// Each registered task's scripted expert reaches success on 20 fresh seeds (the CI-sized version
// of the 200-seed measurement in docs/tasks.md; no rendering), and the grasp test on a real grasp.
#include <gtest/gtest.h>

#include "common/config.h"
#include "common/config_fields.h"
#include "tasks/demos.h"
#include "tasks/expert_plan.h"
#include "tasks/lift_peg_upright/lift_peg_upright.h"
#include "tasks/registry.h"

namespace mtp::tasks {
namespace {

// Successes required out of 20: every expert is meant to succeed on >= 95% of seeds (200-seed
// rates in docs/tasks.md).
constexpr int kRequiredOf20 = 19;

class ExpertTest : public ::testing::TestWithParam<std::string> {};

// Runs the expert on env seeds 5000..5019 in `world`; returns its successes.
int SuccessesOnTwentySeeds(const std::string& task, const sim::WorldConfig& world) {
  EnvConfig cfg;
  cfg.task = task;
  cfg.world = world;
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
  return ok;
}

TEST_P(ExpertTest, SucceedsOnTwentySeeds) {
  const int ok = SuccessesOnTwentySeeds(GetParam(), sim::WorldConfig{});
  EXPECT_GE(ok, kRequiredOf20) << GetParam() << ": " << ok << "/20";
}

// The same in the simple fingers (configs/world/simple_fingers.yaml: no torsional friction, one
// box per finger), where LiftPegUpright's expert pivots the peg in the grip and RollBall's strikes
// without planning: the world results/table1..3 were made in.
TEST_P(ExpertTest, SucceedsOnTwentySeedsWithSimpleFingers) {
  sim::WorldConfig simple;
  ApplyYamlFile(ProjectRoot() + "/configs/world/simple_fingers.yaml", &simple);
  ASSERT_TRUE(sim::SameWorld(simple, sim::StoredWorldDefaults()));
  const int ok = SuccessesOnTwentySeeds(GetParam(), simple);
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

// Under ManiSkill's grip (configs/world/maniskill_grip.yaml: the finger pads' torsional
// friction, the Franka fingers) the peg cannot pivot in the fingers; LiftPegUpright's expert
// then turns the hand with the peg (turn_expert.h) and still succeeds within the 50 steps. At
// success (ManiSkill's Euler-angle test) the peg's long axis is within 0.12 rad of vertical
// (at most 0.104 on these seeds; the Euler test alone admits more in some directions) and the hand
// has turned with it.
TEST(ExpertInManiSkillGrip, LiftPegUprightTurnsThePegWithTheHand) {
  EnvConfig cfg;
  cfg.task = "LiftPegUpright";
  ApplyYamlFile(ProjectRoot() + "/configs/world/maniskill_grip.yaml", &cfg.world);
  ASSERT_GT(cfg.world.finger_patch_radius, 0.0);
  Env env(cfg);
  const auto& task = dynamic_cast<const LiftPegUpright&>(env.task());
  int ok = 0;
  for (std::uint64_t seed = 5000; seed < 5020; ++seed) {
    ExpertRunner runner(env, seed, ExpertRng(seed));
    const Eigen::Vector3d hand_z0 = env.world().robot().tcp_pose().q * Eigen::Vector3d::UnitZ();
    bool success = false;
    while (!runner.done() && !success) success = runner.Step().success;
    if (!success) continue;
    ++ok;
    const Eigen::Vector3d peg_axis = env.world().ActorPose(task.peg()).q * Eigen::Vector3d::UnitX();
    EXPECT_GT(std::abs(peg_axis.z()), std::cos(0.12)) << "seed " << seed;
    // The hand pointed down at the start and points forward-ish now: it turned >= 60 degrees.
    const Eigen::Vector3d hand_z = env.world().robot().tcp_pose().q * Eigen::Vector3d::UnitZ();
    EXPECT_LT(hand_z.dot(hand_z0), std::cos(60.0 * M_PI / 180)) << "seed " << seed;
  }
  EXPECT_GE(ok, kRequiredOf20) << ok << "/20";
}

// An expert's private copy of the world, synced from the live env, steps exactly as the live env
// does with the same actions (what the planning RollBall expert relies on: a try that succeeds
// in the copy succeeds for real), from the reset and after a resync at step 30.
TEST(PlanningEnvTest, ASyncedCopyStepsExactlyAsTheLiveEnv) {
  EnvConfig cfg;
  cfg.task = "RollBall";
  ApplyYamlFile(ProjectRoot() + "/configs/world/maniskill_grip.yaml", &cfg.world);
  Env env(cfg);
  ExpertRunner runner(env, 3, ExpertRng(3));
  PlanningEnv copy(env.task(), env.world());
  copy.SyncFrom(env.task(), env.world());
  for (int step = 0; step < 60; ++step) {
    const StepResult live = runner.Step();
    const StepResult planned = copy.Step(runner.last_action());
    ASSERT_EQ(env.world().GetState(), copy.world().GetState()) << "step " << step;
    EXPECT_EQ(live.reward, planned.reward) << "step " << step;
    if (step == 30) copy.SyncFrom(env.task(), env.world());
  }
}

// Under ManiSkill's grip RollBall's expert plans its aim in a copy of the world. Seeds 95, 103,
// 156, 1010 and 1165 are ones its strike missed before it planned (too short, or off to one
// side; measured), which now succeed, as do >= 19 of 20 fresh seeds.
TEST(ExpertInManiSkillGrip, RollBallPlansItsAim) {
  EnvConfig cfg;
  cfg.task = "RollBall";
  ApplyYamlFile(ProjectRoot() + "/configs/world/maniskill_grip.yaml", &cfg.world);
  Env env(cfg);
  for (std::uint64_t seed : {95, 103, 156, 1010, 1165})
    EXPECT_TRUE(RunExpertEpisode(env, seed, 0).success) << "seed " << seed;
  int ok = 0;
  for (std::uint64_t seed = 5000; seed < 5020; ++seed) ok += RunExpertEpisode(env, seed, 0).success;
  EXPECT_GE(ok, kRequiredOf20) << ok << "/20";
}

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
