// Success flags and dense rewards of each task on constructed states (objects teleported, no
// stepping), just inside and just outside every threshold; and the randomisation
// ranges over 1,000 seeded resets.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "sim/world.h"
#include "tasks/lift_peg_upright/lift_peg_upright.h"
#include "tasks/poke_cube/poke_cube.h"
#include "tasks/pull_cube/pull_cube.h"
#include "tasks/push_cube/push_cube.h"
#include "tasks/registry.h"
#include "tasks/roll_ball/roll_ball.h"

namespace mtp::tasks {
namespace {

using Eigen::Vector3d;

double T(double x) { return 1.0 - std::tanh(x); }

sim::Pose At(const Vector3d& p, const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  sim::Pose pose;
  pose.p = p;
  pose.q = q;
  return pose;
}

// A loaded task in a world with the robot at its rest pose (no noise).
template <typename TaskT>
struct Fixture {
  sim::World world;
  TaskT task;
  Fixture() {
    task.Load(world);
    std::mt19937_64 rng(0);
    task.Initialize(world, rng);
    world.robot().SetQpos(sim::RestQpos());
  }
  Vector3d tcp() const { return world.robot().tcp_pose().p; }
};

constexpr double kEps = 1e-4;

TEST(PushCube, SuccessThresholds) {
  Fixture<PushCube> f;
  const Vector3d goal(0.1, 0.05, 0.001);
  f.world.SetActorPose(f.task.goal(), At(goal));
  f.world.SetActorPose(f.task.cube(), At(goal + Vector3d(0.1 - kEps, 0, 0.019)));
  EXPECT_TRUE(f.task.Evaluate(f.world).success());
  f.world.SetActorPose(f.task.cube(), At(goal + Vector3d(0.1 + kEps, 0, 0.019)));
  EXPECT_FALSE(f.task.Evaluate(f.world).success());
  f.world.SetActorPose(f.task.cube(), At(Vector3d(goal.x(), goal.y(), 0.025 - kEps)));
  EXPECT_TRUE(f.task.Evaluate(f.world).success());
  f.world.SetActorPose(f.task.cube(), At(Vector3d(goal.x(), goal.y(), 0.025 + kEps)));
  const Flags fl = f.task.Evaluate(f.world);
  EXPECT_FALSE(fl.success());
  EXPECT_TRUE(fl.Bool("placed"));
  EXPECT_FALSE(fl.Bool("on_table"));
}

TEST(PushCube, RewardFormula) {
  Fixture<PushCube> f;
  const Vector3d tcp = f.tcp();
  for (double off : {0.01 - kEps, 0.01 + kEps, 0.05}) {
    // Push point P = cube - (0.025, 0, 0) placed `off` from the TCP.
    const Vector3d cube = tcp + Vector3d(0.025, off, 0);
    f.world.SetActorPose(f.task.cube(), At(cube));
    f.world.SetActorPose(f.task.goal(), At(Vector3d(cube.x() + 0.3, cube.y(), 0.001)));
    const Flags fl = f.task.Evaluate(f.world);
    ASSERT_FALSE(fl.success());
    const bool reached = off < 0.01;
    EXPECT_EQ(fl.Bool("reached"), reached) << off;
    const double d = (cube + Vector3d(-0.025, 0, 0) - tcp).norm();
    const double place = T(5 * 0.3);
    const double want = T(5 * d) + (reached ? place + place * T(5 * std::abs(cube.z() - 0.02)) : 0);
    EXPECT_NEAR(f.task.DenseReward(fl), want, 1e-9) << off;
    EXPECT_NEAR(f.task.NormalizedReward(fl), want / 4, 1e-9);
  }
  f.world.SetActorPose(f.task.cube(), At(Vector3d(0, 0, 0.02)));
  f.world.SetActorPose(f.task.goal(), At(Vector3d(0, 0, 0.001)));
  EXPECT_EQ(f.task.DenseReward(f.task.Evaluate(f.world)), 4.0);
}

TEST(PullCube, SuccessAndReward) {
  Fixture<PullCube> f;
  const Vector3d goal(-0.1, 0.0, 0.001);
  f.world.SetActorPose(f.task.goal(), At(goal));
  f.world.SetActorPose(f.task.cube(), At(goal + Vector3d(0, 0.1 - kEps, 0.019)));
  EXPECT_TRUE(f.task.Evaluate(f.world).success());
  EXPECT_EQ(f.task.DenseReward(f.task.Evaluate(f.world)), 3.0);
  f.world.SetActorPose(f.task.cube(), At(goal + Vector3d(0, 0.1 + kEps, 0.019)));
  EXPECT_FALSE(f.task.Evaluate(f.world).success());
  const Vector3d tcp = f.tcp();
  for (double off : {0.01 - kEps, 0.01 + kEps}) {
    const Vector3d cube = tcp - Vector3d(0.03, 0, off);  // pull point P = cube + (0.03, 0, 0)
    f.world.SetActorPose(f.task.cube(), At(cube));
    f.world.SetActorPose(f.task.goal(), At(Vector3d(cube.x() - 0.2, cube.y(), 0.001)));
    const Flags fl = f.task.Evaluate(f.world);
    EXPECT_EQ(fl.Bool("reached"), off < 0.01);
    const double want = T(5 * off) + (off < 0.01 ? T(5 * 0.2) : 0);
    EXPECT_NEAR(f.task.DenseReward(fl), want, 1e-9);
  }
  EXPECT_TRUE(f.task.goal_in_observation());
}

TEST(PokeCube, SuccessNeedsPlacedAndStill) {
  Fixture<PokeCube> f;
  const Vector3d goal(0.2, 0.0, 0.001);
  f.world.SetActorPose(f.task.goal(), At(goal));
  f.world.SetActorPose(f.task.peg(), At(Vector3d(-0.1, 0.1, 0.025)));
  f.world.SetActorPose(f.task.cube(), At(goal + Vector3d(0.05 - kEps, 0, 0.019)));
  EXPECT_TRUE(f.task.Evaluate(f.world).success());
  EXPECT_EQ(f.task.DenseReward(f.task.Evaluate(f.world)), 10.0);
  f.world.SetActorPose(f.task.cube(), At(goal + Vector3d(0.05 + kEps, 0, 0.019)));
  EXPECT_FALSE(f.task.Evaluate(f.world).success());
  // Robot speed: every arm joint <= 0.2 rad/s.
  f.world.SetActorPose(f.task.cube(), At(goal + Vector3d(0, 0, 0.019)));
  for (double v : {0.2 - kEps, 0.2 + kEps}) {
    sim::WorldState s = f.world.GetState();
    s.robot[22 + 3] = v;  // qvel of joint 4
    f.world.SetState(s);
    const Flags fl = f.task.Evaluate(f.world);
    EXPECT_EQ(fl.Bool("is_robot_static"), v <= 0.2) << v;
    EXPECT_EQ(fl.success(), v <= 0.2) << v;
  }
}

TEST(PokeCube, FitThresholds) {
  Fixture<PokeCube> f;
  const Vector3d peg(0.0, 0.0, 0.025);
  f.world.SetActorPose(f.task.peg(), At(peg));
  EXPECT_NEAR((f.task.PegHead(f.world) - Vector3d(0.12, 0, 0.025)).norm(), 0, 1e-12);
  auto yawed = [](double yaw) {
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Vector3d::UnitZ()));
  };
  struct Case {
    double dist, yaw;
    bool close, aligned;
  };
  for (const Case c :
       {Case{0.025 - kEps, 0.05 - kEps, true, true}, Case{0.025 + kEps, 0.05 - kEps, false, true},
        Case{0.025 - kEps, 0.05 + kEps, true, false}, Case{0.02, -(0.05 - kEps), true, true}}) {
    f.world.SetActorPose(f.task.cube(), At(Vector3d(0.12 + c.dist, 0, 0.02), yawed(c.yaw)));
    const Flags fl = f.task.Evaluate(f.world);
    EXPECT_EQ(fl.Bool("is_peg_cube_close"), c.close) << c.dist;
    EXPECT_EQ(fl.Bool("is_peg_cube_aligned"), c.aligned) << c.yaw;
    EXPECT_EQ(fl.Bool("is_peg_cube_fit"), c.close && c.aligned);
    EXPECT_NEAR(fl.Number("angle_diff"), std::abs(c.yaw), 1e-9);
    EXPECT_NEAR(fl.Number("head_to_cube_dist"), c.dist, 1e-9);
  }
  // The flags' head is the centre + (0.12, 0, 0) in world axes (ManiSkill's evaluate()), not the
  // rotated tip: with the peg yawed by 0.3 rad the tip moves, the flags' head does not.
  f.world.SetActorPose(f.task.peg(), At(peg, yawed(0.3)));
  EXPECT_NEAR((f.task.FlagHead(f.world) - Vector3d(0.12, 0, 0.025)).norm(), 0, 1e-12);
  EXPECT_NEAR(
      (f.task.PegHead(f.world) - Vector3d(0.12 * std::cos(0.3), 0.12 * std::sin(0.3), 0.025))
          .norm(),
      0, 1e-12);
  f.world.SetActorPose(f.task.cube(), At(Vector3d(0.12 + 0.02, 0, 0.02), yawed(0.3)));
  const Flags fl = f.task.Evaluate(f.world);
  EXPECT_NEAR(fl.Number("head_to_cube_dist"), 0.02, 1e-9);
  EXPECT_TRUE(fl.Bool("is_peg_cube_fit"));
}

TEST(PokeCube, RewardStages) {
  Fixture<PokeCube> f;
  f.world.SetActorPose(f.task.peg(), At(f.tcp() + Vector3d(0.3, 0, 0)));
  Flags fl = f.task.Evaluate(f.world);
  ASSERT_FALSE(fl.Bool("is_peg_grasped"));  // nothing touches the peg
  EXPECT_NEAR(f.task.DenseReward(fl), 2 * T(5 * 0.3), 1e-9);
  // The later stages read the flags (grasp needs contacts): set them as a grasp would.
  fl.SetBool("success", false);
  fl.SetBool("is_peg_grasped", true);
  fl.SetBool("reached", true);
  fl.SetBool("is_peg_cube_fit", false);
  fl.SetBool("is_cube_placed", false);
  fl.SetNumber("head_to_cube_dist", 0.1);
  fl.SetNumber("angle_diff", 0.2);
  fl.SetNumber("cube_to_goal_dist", 0.07);     // xy: decides "placed", not the reward
  fl.SetNumber("cube_to_goal_dist_3d", 0.08);  // the place term's distance
  fl.SetNumber("arm_qvel_norm", 0.3);
  EXPECT_NEAR(f.task.DenseReward(fl), 4 + T(0.5) + T(1.0), 1e-9);
  fl.SetBool("reached", false);  // grasped but TCP not at the peg centre: reach stage only
  EXPECT_NEAR(f.task.DenseReward(fl), 2 * T(5 * fl.Number("tcp_to_peg_dist")), 1e-9);
  fl.SetBool("reached", true);
  fl.SetBool("is_peg_cube_fit", true);
  EXPECT_NEAR(f.task.DenseReward(fl), 7 + T(0.4), 1e-9);
  fl.SetBool("is_cube_placed", true);
  EXPECT_NEAR(f.task.DenseReward(fl), 7 + T(0.4) + T(1.5), 1e-9);
  // The stillness bonus comes whenever the cube is placed, at any stage.
  fl.SetBool("reached", false);
  EXPECT_NEAR(f.task.DenseReward(fl), 2 * T(5 * fl.Number("tcp_to_peg_dist")) + T(1.5), 1e-9);
  fl.SetBool("reached", true);
  fl.SetBool("is_peg_cube_fit", false);
  EXPECT_NEAR(f.task.DenseReward(fl), 4 + T(0.5) + T(1.0) + T(1.5), 1e-9);
  fl.SetBool("success", true);
  EXPECT_EQ(f.task.DenseReward(fl), 10.0);
}

Eigen::Quaterniond EulerXYZ(double a, double b, double c) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitX()) *
                            Eigen::AngleAxisd(b, Vector3d::UnitY()) *
                            Eigen::AngleAxisd(c, Vector3d::UnitZ()));
}

TEST(LiftPegUpright, SuccessThresholds) {
  Fixture<LiftPegUpright> f;
  // Upright: XYZ Euler (pi/2, 0, pi/2) puts the peg's long axis (local x) on world z.
  const Eigen::Quaterniond up = EulerXYZ(M_PI / 2, 0, M_PI / 2);
  EXPECT_NEAR(std::abs((up * Vector3d::UnitX()).z()), 1.0, 1e-12);
  f.world.SetActorPose(f.task.peg(), At(Vector3d(0, 0, 0.12 + 0.005 - kEps), up));
  Flags fl = f.task.Evaluate(f.world);
  EXPECT_TRUE(fl.success());
  EXPECT_NEAR(fl.Number("vertical_angle"), 0, 1e-6);
  EXPECT_TRUE(fl.Bool("is_vertical"));
  EXPECT_EQ(f.task.DenseReward(fl), 3.0);
  f.world.SetActorPose(f.task.peg(), At(Vector3d(0, 0, 0.12 + 0.005 + kEps), up));
  EXPECT_FALSE(f.task.Evaluate(f.world).success());
  f.world.SetActorPose(f.task.peg(), At(Vector3d(0, 0, 0.12 - 0.005 + kEps), up));
  EXPECT_TRUE(f.task.Evaluate(f.world).success());
  // ManiSkill's Euler test: |c| within 0.08 of pi/2.
  for (double dc : {0.08 - kEps, 0.08 + kEps}) {
    f.world.SetActorPose(f.task.peg(),
                         At(Vector3d(0, 0, 0.12), EulerXYZ(M_PI / 2, 0, M_PI / 2 - dc)));
    fl = f.task.Evaluate(f.world);
    EXPECT_NEAR(fl.Number("euler_z"), M_PI / 2 - dc, 1e-9);
    EXPECT_EQ(fl.Bool("is_peg_upright"), dc < 0.08) << dc;
    EXPECT_EQ(fl.success(), dc < 0.08);
    // Tilting c by dc about the tilted axis also tilts the long axis by dc from vertical.
    EXPECT_NEAR(fl.Number("vertical_angle"), dc, 1e-6);
    EXPECT_EQ(fl.Bool("is_vertical"), dc < 0.08);
  }
  // The two tests differ: a peg lying along world y passes the Euler test (|c| = pi/2) but is
  // horizontal; only the height check saves ManiSkill's success there.
  f.world.SetActorPose(f.task.peg(), At(Vector3d(0, 0, 0.025), EulerXYZ(0, 0, M_PI / 2)));
  fl = f.task.Evaluate(f.world);
  EXPECT_TRUE(fl.Bool("is_peg_upright"));
  EXPECT_FALSE(fl.Bool("is_vertical"));
  EXPECT_FALSE(fl.success());
}

TEST(LiftPegUpright, RewardFormula) {
  Fixture<LiftPegUpright> f;
  const Eigen::Quaterniond tilt = EulerXYZ(M_PI / 2, 0.4, 0.3);
  const Vector3d p(0.05, 0.02, 0.07);
  f.world.SetActorPose(f.task.peg(), At(p, tilt));
  const Flags fl = f.task.Evaluate(f.world);
  ASSERT_FALSE(fl.success());
  const double dot = std::abs((tilt * Vector3d::UnitX()).z());
  const double reach = T(5 * (p - f.tcp()).norm());
  EXPECT_NEAR(f.task.DenseReward(fl), dot + T(5 * 0.05) + reach / 5, 1e-9);
  Flags grasped = fl;
  grasped.SetBool("is_peg_grasped", true);
  EXPECT_NEAR(f.task.DenseReward(grasped), dot + T(5 * 0.05) + 1.0 / 5, 1e-9);
}

TEST(RollBall, SuccessReachedLatchAndReward) {
  Fixture<RollBall> f;
  const Vector3d goal(0.0, -0.8, 0.001);
  f.world.SetActorPose(f.task.goal(), At(goal));
  f.world.SetActorPose(f.task.ball(), At(goal + Vector3d(0.1 - kEps, 0, 0.034)));
  EXPECT_TRUE(f.task.Evaluate(f.world).success());
  f.world.SetActorPose(f.task.ball(), At(goal + Vector3d(0.1 + kEps, 0, 0.034)));
  EXPECT_FALSE(f.task.Evaluate(f.world).success());

  // Hit point H = ball + unit(ball - goal) * 0.085; reached latches once |H - tcp| < 0.04.
  const Vector3d tcp = f.tcp();
  // With the goal 1.4 m from the ball along -w, unit(ball - goal) = w exactly, so the ball
  // b = tcp + off * e - 0.085 w puts H at off from the TCP (a constructed, floating ball).
  auto place_ball_with_hit_offset = [&](double off) {
    const Vector3d w(0, 1, 0), e(1, 0, 0);
    const Vector3d b = tcp + off * e - 0.085 * w;
    f.world.SetActorPose(f.task.ball(), At(b));
    f.world.SetActorPose(f.task.goal(), At(b - 1.4 * w));
    EXPECT_NEAR((f.task.HitPoint(f.world) - tcp).norm(), off, 1e-12);
  };
  place_ball_with_hit_offset(0.04 + 1e-3);
  Flags fl = f.task.Evaluate(f.world);
  EXPECT_FALSE(fl.Bool("reached"));
  const double d_hit = fl.Number("tcp_to_hit_dist");
  EXPECT_NEAR(f.task.DenseReward(fl), T(2 * d_hit), 1e-9);
  f.task.Update(f.world, fl);
  place_ball_with_hit_offset(0.04 - 1e-3);
  fl = f.task.Evaluate(f.world);
  EXPECT_TRUE(fl.Bool("reached"));
  f.task.Update(f.world, fl);
  // Latched: moving the ball away keeps "reached".
  f.world.SetActorPose(f.task.ball(), At(Vector3d(0.1, 0.0, 0.035)));
  fl = f.task.Evaluate(f.world);
  EXPECT_TRUE(fl.Bool("reached"));
  const double d_goal = fl.Number("ball_to_goal_dist");
  EXPECT_NEAR(f.task.DenseReward(fl), 20 * T(d_goal) + 1, 1e-9);
  EXPECT_EQ(f.task.EpisodeState(), std::vector<double>{1.0});
  // A new episode clears the latch.
  std::mt19937_64 rng(1);
  f.task.Initialize(f.world, rng);
  EXPECT_EQ(f.task.EpisodeState(), std::vector<double>{0.0});
}

// ---- Randomisation ranges: 1,000 seeded resets per task -------------------------------------

struct Range {
  double lo = 1e9, hi = -1e9;
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  // Inside [a, b] and covering it up to `slack` at both ends.
  void Expect(double a, double b, const std::string& what, double slack = 0.02) const {
    EXPECT_GE(lo, a - 1e-9) << what;
    EXPECT_LE(hi, b + 1e-9) << what;
    EXPECT_LE(lo, a + slack * (b - a)) << what << " does not cover its lower end";
    EXPECT_GE(hi, b - slack * (b - a)) << what << " does not cover its upper end";
  }
};

double Yaw(const sim::Pose& p) {
  const Vector3d x = p.q * Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

TEST(Randomisation, ThousandResetsStayInsideAndCoverTheRanges) {
  for (const auto& name : TaskNames()) {
    SCOPED_TRACE(name);
    sim::World world;
    auto task = MakeTask(name);
    task->Load(world);
    std::vector<Range> r(8);
    Range noise;
    double noise_sq = 0;
    int noise_n = 0;
    for (int seed = 0; seed < 1000; ++seed) {
      std::mt19937_64 rng(seed);
      task->Initialize(world, rng);
      const Eigen::VectorXd q = world.robot().qpos();
      const Eigen::VectorXd rest = sim::RestQpos();
      for (int j = 0; j < 7; ++j) {
        noise.Add(q[j] - rest[j]);
        noise_sq += (q[j] - rest[j]) * (q[j] - rest[j]);
        ++noise_n;
      }
      EXPECT_EQ(q[7], 0.04);
      EXPECT_EQ(q[8], 0.04);
      const sim::Pose base = world.robot().base_pose();
      if (name == "RollBall") {
        EXPECT_NEAR((base.p - Vector3d(-0.1, 1.0, 0)).norm(), 0, 1e-12);
        EXPECT_NEAR(Yaw(base), -M_PI / 2, 1e-12);
      } else {
        EXPECT_NEAR((base.p - sim::DefaultBasePose().p).norm(), 0, 1e-12);
        EXPECT_NEAR(base.q.angularDistance(Eigen::Quaterniond::Identity()), 0, 1e-12);
      }
      auto pose = [&](const char* actor) { return world.ActorPose(world.FindActor(actor)); };
      if (name == "PushCube" || name == "PullCube") {
        const sim::Pose c = pose("cube");
        const Vector3d g = pose("goal_region").p;
        r[0].Add(c.p.x());
        r[1].Add(c.p.y());
        EXPECT_DOUBLE_EQ(c.p.z(), 0.02);
        EXPECT_NEAR(g.x() - c.p.x(), name == "PushCube" ? 0.2 : -0.2, 1e-12);
        EXPECT_DOUBLE_EQ(g.y(), c.p.y());
        EXPECT_DOUBLE_EQ(g.z(), 0.001);
      } else if (name == "PokeCube") {
        const sim::Pose peg = pose("peg"), cube = pose("cube");
        const Vector3d g = pose("goal_region").p;
        r[0].Add(peg.p.x());
        r[1].Add(peg.p.y());
        r[2].Add(cube.p.y());
        r[3].Add(Yaw(cube));
        EXPECT_NEAR(cube.p.x() - peg.p.x(), 0.22, 1e-12);
        EXPECT_NEAR(g.x() - cube.p.x(), 0.1, 1e-12);
        EXPECT_DOUBLE_EQ(peg.p.z(), 0.025);
        EXPECT_DOUBLE_EQ(cube.p.z(), 0.02);
        EXPECT_NEAR(Yaw(peg), 0, 1e-12);
      } else if (name == "LiftPegUpright") {
        const sim::Pose peg = pose("peg");
        r[0].Add(peg.p.x());
        r[1].Add(peg.p.y());
        EXPECT_DOUBLE_EQ(peg.p.z(), 0.025);
        EXPECT_NEAR((peg.q * Vector3d::UnitX() - Vector3d::UnitX()).norm(), 0, 1e-12);
        EXPECT_NEAR((peg.q * Vector3d::UnitY() - Vector3d::UnitZ()).norm(), 0, 1e-12);
      } else if (name == "RollBall") {
        const Vector3d b = pose("ball").p, g = pose("goal_region").p;
        r[0].Add(b.x());
        r[1].Add(b.y());
        r[2].Add(g.x());
        r[3].Add(g.y());
        EXPECT_DOUBLE_EQ(b.z(), 0.035);
        EXPECT_DOUBLE_EQ(g.z(), 0.001);
      } else {
        FAIL() << "add the ranges of task " << name << " to this test";
      }
    }
    if (name == "PushCube" || name == "PullCube" || name == "LiftPegUpright") {
      r[0].Expect(-0.1, 0.1, "x");
      r[1].Expect(-0.1, 0.1, "y");
    } else if (name == "PokeCube") {
      r[0].Expect(-0.1, 0.1, "peg x");
      r[1].Expect(-0.1, 0.1, "peg y");
      r[2].Expect(-0.1, 0.1, "cube y");
      r[3].Expect(-M_PI / 6, M_PI / 6, "cube yaw");
    } else if (name == "RollBall") {
      r[0].Expect(-0.4, 0.2, "ball x");
      r[1].Expect(0.5, 0.7, "ball y");
      r[2].Expect(-0.4, 0.2, "goal x");
      r[3].Expect(-0.9, -0.7, "goal y");
    }
    // N(0, 0.02) joint noise: standard deviation within 5% over 7,000 draws.
    EXPECT_NEAR(std::sqrt(noise_sq / noise_n), 0.02, 0.001);
  }
}

}  // namespace
}  // namespace mtp::tasks
