// Contact behaviour of the tasks' cube (half-size 0.02 m, edge 4 cm, 0.064 kg), robot stability
// under random actions, determinism and exact save/restore, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

#include "common/error.h"
#include "sim/controller.h"
#include "sim/world.h"
#include "tests/temp_dir.h"

namespace mtp::sim {
namespace {

constexpr double kHalf = 0.02;  // cube half size 0.02 (rests at z = 0.02)

ActorSpec Cube(const std::string& name, const Eigen::Vector3d& p) {
  ActorSpec s;
  s.name = name;
  s.shape.type = ShapeType::kBox;
  s.shape.size = Eigen::Vector3d::Constant(kHalf);
  s.color = Color{0, 0, 1, 1};
  s.pose.p = p;
  return s;
}

TEST(Physics, CubeMassFromDensity) {
  World world;
  ActorId c = world.AddActor(Cube("cube", {0.1, 0, kHalf}));
  EXPECT_NEAR(world.actor_mass(c), 0.064, 1e-12);  // 1000 kg/m^3 * (0.04 m)^3
}

TEST(Physics, DroppedCubeRestsWithoutDrift) {
  World world;
  ActorId c = world.AddActor(Cube("cube", {0.1, 0.05, 0.07}));  // bottom 5 cm above the table
  for (int i = 0; i < 200; ++i) world.StepPhysics();            // 2 s to settle
  const Pose settled = world.ActorPose(c);
  EXPECT_NEAR(settled.p.z(), kHalf, 0.0005);
  for (int i = 0; i < 1000; ++i) world.StepPhysics();  // 10 s more
  const Pose later = world.ActorPose(c);
  RecordProperty("rest_z_m", std::to_string(settled.p.z()));
  RecordProperty("drift_10s_m", std::to_string((later.p - settled.p).norm()));
  EXPECT_NEAR(later.p.z(), kHalf, 0.0005);
  EXPECT_LT((later.p - settled.p).norm(), 1e-4) << "drift";
  EXPECT_LT(later.q.angularDistance(settled.q), 1e-3);
  EXPECT_LT(world.ActorLinearVelocity(c).norm(), 1e-3);
}

TEST(Physics, SlidingCubeStopsAfterCoulombDistance) {
  World world;
  ActorId c = world.AddActor(Cube("cube", {-0.3, 0.3, kHalf}));
  for (int i = 0; i < 50; ++i) world.StepPhysics();
  const Eigen::Vector3d start = world.ActorPose(c).p;
  const double v0 = 0.5, mu = 0.3, g = 9.81;
  world.SetActorVelocity(c, Eigen::Vector3d(v0, 0, 0), Eigen::Vector3d::Zero());
  for (int i = 0; i < 100; ++i) world.StepPhysics();  // stops after v/(mu g) = 0.17 s
  const Eigen::Vector3d end = world.ActorPose(c).p;
  const double expected = v0 * v0 / (2 * mu * g);
  RecordProperty("slide_distance_m", std::to_string(end.x() - start.x()));
  EXPECT_NEAR(end.x() - start.x(), expected, 0.15 * expected);
  EXPECT_LT(std::abs(end.y() - start.y()), 1e-3);
  EXPECT_LT(world.ActorLinearVelocity(c).norm(), 1e-3);
  EXPECT_NEAR(end.z(), kHalf, 0.0005);
}

// The closed gripper, lowered behind a cube (TCP 1.5 cm above the table), pushes it 10 cm along
// +x at 0.25 cm per control step.
struct Push {
  double x0 = 0;                // cube x when the push starts
  double z_min = 1, z_max = 0;  // cube height over the push
  Pose end;                     // cube pose at the end
  double tcp_x = 0;             // TCP x at the end
  double tilt_deg() const { return std::acos((end.q * Eigen::Vector3d::UnitZ()).z()) * 180 / M_PI; }
};
Push PushCubeWithTheClosedGripper(const WorldConfig& config) {
  World world(config);
  Robot& robot = world.robot();
  ActorId c = world.AddActor(Cube("cube", {0.05, 0.0, kHalf}));
  auto ctrl = MakeController("pd_ee_delta_pos");
  const Pose base = robot.base_pose();
  auto go_to = [&](const Eigen::Vector3d& goal, int steps) {
    for (int i = 0; i < steps; ++i) {
      Eigen::VectorXd a(4);
      a.head<3>() = (goal - (base.Inverse() * robot.tcp_pose()).p) / 0.1;
      a[3] = -1;  // closed
      ctrl->SetAction(a, robot);
      world.StepControl();
    }
  };
  // Targets are in the base frame: the world shifted by the default base position.
  const double base_x = -DefaultBasePose().p.x();
  go_to(Eigen::Vector3d(base_x - 0.03, 0, 0.05), 15);
  go_to(Eigen::Vector3d(base_x - 0.03, 0, 0.015), 15);
  Push push;
  push.x0 = world.ActorPose(c).p.x();
  for (int i = 0; i < 40; ++i) {
    go_to(Eigen::Vector3d(base_x - 0.03 + 0.0025 * (i + 1), 0, 0.015), 1);
    push.z_min = std::min(push.z_min, world.ActorPose(c).p.z());
    push.z_max = std::max(push.z_max, world.ActorPose(c).p.z());
  }
  push.end = world.ActorPose(c);
  push.tcp_x = robot.tcp_pose().p.x();
  return push;
}

// The cube slides (stays on the table, level, no jitter) and ends ahead of the fingers, in the
// default world (the Franka fingers with a 0.02 m torsional patch) and with the simple fingers.
TEST(Physics, GripperPushesCube) {
  for (const auto& [config, label] : {std::pair{WorldConfig{}, "default world"},
                                      std::pair{StoredWorldDefaults(), "simple fingers"}}) {
    SCOPED_TRACE(label);
    const Push p = PushCubeWithTheClosedGripper(config);
    EXPECT_GT(p.end.p.x() - p.x0, 0.025);  // fingers travel 6 cm before touching, then push
    EXPECT_LT(std::abs(p.end.p.y()), 0.01);
    EXPECT_GT(p.z_min, kHalf - 0.001);  // pressed by the finger edge while pushed
    EXPECT_LT(p.z_max, kHalf + 0.002);
    EXPECT_GT(p.end.p.x(), p.tcp_x);  // did not pass through the fingers
    EXPECT_LT(p.tilt_deg(), 2.0);     // level
  }
}

// ManiSkill's 0.1 m patch rolls the pushed cube about the push direction at the default 50
// solver iterations although the hand does not turn (docs/physics.md, "The grip"): an unconverged
// solve, not a torque. With 1000 iterations the same push leaves it level. Measured tilt:
// 50 iterations 5.8 degrees, 100 6.5, 200 2.4, 500 0.38, 1000 0.01 (r = 0.02: 0.39 at 50).
TEST(Physics, TheRollOfAWidePatchIsAnUnconvergedSolve) {
  WorldConfig wide;
  wide.finger_patch_radius = 0.1;
  const double at_50 = PushCubeWithTheClosedGripper(wide).tilt_deg();
  wide.solver_iterations = 1000;
  const double at_1000 = PushCubeWithTheClosedGripper(wide).tilt_deg();
  RecordProperty("tilt_deg_50_iterations", std::to_string(at_50));
  RecordProperty("tilt_deg_1000_iterations", std::to_string(at_1000));
  EXPECT_GT(at_50, 3.0);
  EXPECT_LT(at_1000, 0.5);
}

// Grasp contacts: lower the open gripper over a cube and close it (target -0.01 squeezes): both
// finger pads report contacts with normal forces. (Lifting a cube of half-size 2 cm is not tested:
// see docs/physics.md "Known limitations", the squeeze does not converge at 50 solver iterations.)
TEST(Physics, GraspContactsReportNormalForces) {
  World world;
  Robot& robot = world.robot();
  ActorId c = world.AddActor(Cube("cube", {0.0, 0.0, kHalf}));
  auto ctrl = MakeController("pd_ee_delta_pos");
  const Pose base = robot.base_pose();
  auto go_to = [&](const Eigen::Vector3d& goal_world, double gripper, int steps) {
    for (int i = 0; i < steps; ++i) {
      Eigen::VectorXd a(4);
      a.head<3>() =
          (base.Inverse().ToIsometry() * goal_world - (base.Inverse() * robot.tcp_pose()).p) / 0.1;
      a[3] = gripper;
      ctrl->SetAction(a, robot);
      world.StepControl();
    }
  };
  go_to(Eigen::Vector3d(0, 0, 0.06), 1, 10);
  go_to(Eigen::Vector3d(0, 0, 0.012), 1, 15);
  go_to(Eigen::Vector3d(0, 0, 0.012), -1, 10);  // close
  const auto left = world.ContactsActorLink(c, robot.left_finger_link());
  const auto right = world.ContactsActorLink(c, robot.right_finger_link());
  ASSERT_FALSE(left.empty());
  ASSERT_FALSE(right.empty());
  double squeeze = 0;
  for (const auto& p : left) squeeze += p.normal_force;
  EXPECT_GT(squeeze, 2.0);  // N; the drive pushes with up to k * (q - q*) = 10 N
  EXPECT_LT(squeeze, 30.0);
  EXPECT_TRUE(world.ActorTouchesRobot(c));
}

TEST(Physics, FastCubeDoesNotTunnelThroughTable) {
  World world;
  ActorId c = world.AddActor(Cube("cube", {0.0, -0.3, 0.3}));
  world.SetActorVelocity(c, Eigen::Vector3d(0, 0, -5.0), Eigen::Vector3d::Zero());
  for (int i = 0; i < 200; ++i) world.StepPhysics();
  EXPECT_NEAR(world.ActorPose(c).p.z(), kHalf, 0.001);
}

TEST(Physics, RandomActionsStayFiniteAboveTableWithinLimits) {
  World world;
  ActorId c = world.AddActor(Cube("cube", {0.0, 0.0, kHalf}));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::vector<std::string> modes = ControllerModes();
  Robot& robot = world.robot();
  const Eigen::VectorXd lo = robot.lower_limits(), hi = robot.upper_limits();
  const int steps = 10000;
  for (int step = 0; step < steps; ++step) {
    // Change mode every 500 steps so every controller is exercised.
    static std::unique_ptr<Controller> ctrl;
    if (step % 500 == 0) ctrl = MakeController(modes[(step / 500) % modes.size()]);
    Eigen::VectorXd a(ctrl->action_dim());
    for (int i = 0; i < a.size(); ++i) a[i] = u(rng);
    // pd_joint_pos takes the same random vector as absolute targets (clipped to the limits).
    ctrl->SetAction(a, robot);
    world.StepControl();
    const Eigen::VectorXd q = robot.qpos(), v = robot.qvel();
    ASSERT_TRUE(q.allFinite() && v.allFinite()) << "step " << step;
    for (int i = 0; i < 9; ++i) {
      ASSERT_GE(q[i], lo[i] - 1e-9)
          << "joint " << i << " step " << step << " mode " << ctrl->name() << " q " << q.transpose()
          << " targets " << robot.drive_targets().transpose() << " tcp "
          << robot.tcp_pose().p.transpose();
      ASSERT_LE(q[i], hi[i] + 1e-9) << "joint " << i << " step " << step;
    }
    const Pose p = world.ActorPose(c);
    ASSERT_TRUE(p.p.allFinite());
    ASSERT_GT(p.p.z(), kHalf - 0.001) << "cube below the table at step " << step;
    // The table ends 11 cm behind the base, so the arm may legitimately reach below z = 0
    // there; over the table (5 cm inside its edges) no link frame may be below its surface by
    // more than 2 cm (link frames sit inside the geometry; primitives have >= 2 cm radius).
    for (int l = 0; l < robot.num_links(); ++l) {
      const Eigen::Vector3d lp = robot.LinkPose(l).p;
      if (lp.x() < -0.7245 + 0.05 || lp.x() > 0.4845 - 0.05 || std::abs(lp.y()) > 1.209 - 0.05)
        continue;
      ASSERT_GT(lp.z(), -0.02) << robot.link_name(l) << " step " << step << " mode " << ctrl->name()
                               << " q " << q.transpose();
    }
    if (std::abs(p.p.x()) > 0.4 || std::abs(p.p.y()) > 0.5 || p.p.z() > 0.3)
      world.SetActorPose(c, Pose{Eigen::Vector3d(0, 0, kHalf), Eigen::Quaterniond::Identity()});
  }
}

// Runs `steps` control steps of seeded random pd_ee_delta_pos actions, recording every state.
std::vector<WorldState> RunRandom(World& world, uint64_t seed, int steps) {
  auto ctrl = MakeController("pd_ee_delta_pos");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<WorldState> out;
  for (int s = 0; s < steps; ++s) {
    Eigen::VectorXd a(4);
    for (int i = 0; i < 4; ++i) a[i] = u(rng);
    a[2] = -std::abs(a[2]) * 0.5;  // push towards the table and the cube
    ctrl->SetAction(a, world.robot());
    world.StepControl();
    out.push_back(world.GetState());
  }
  return out;
}

TEST(Physics, SameSeedSameActionsBitIdentical) {
  World a, b;
  a.AddActor(Cube("cube", {0.0, 0.0, kHalf}));
  b.AddActor(Cube("cube", {0.0, 0.0, kHalf}));
  const auto sa = RunRandom(a, 11, 60), sb = RunRandom(b, 11, 60);
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t i = 0; i < sa.size(); ++i) ASSERT_TRUE(sa[i] == sb[i]) << "step " << i;
}

TEST(Physics, SaveRestoreReplaysBitIdentically) {
  World world;
  world.AddActor(Cube("cube", {0.0, 0.0, kHalf}));
  RunRandom(world, 5, 20);  // history: contacts, velocities
  const WorldState saved = world.GetState();
  const auto first = RunRandom(world, 9, 40);  // the original continuation
  world.SetState(saved);
  EXPECT_TRUE(world.GetState() == saved);
  world.SetState(saved);
  const auto second = RunRandom(world, 9, 40);
  for (size_t i = 0; i < first.size(); ++i) ASSERT_TRUE(first[i] == second[i]) << "step " << i;
  // A fresh world (other history: the cube elsewhere, a few steps) put in the saved state
  // behaves the same: SetState leaves no trace of what came before.
  World fresh;
  fresh.AddActor(Cube("cube", {0.3, 0.3, kHalf}));
  for (int i = 0; i < 7; ++i) fresh.StepPhysics();
  fresh.SetState(saved);
  const auto third = RunRandom(fresh, 9, 40);
  for (size_t i = 0; i < first.size(); ++i) ASSERT_TRUE(first[i] == third[i]) << "step " << i;
  // The stream does depend on the actions (the test could fail).
  world.SetState(saved);
  const auto other = RunRandom(world, 10, 40);
  EXPECT_FALSE(other.back() == first.back());
}

TEST(Physics, StateLayoutIsManiSkills) {
  World world;
  world.AddActor(Cube("cube", {0.05, -0.02, kHalf}));
  const WorldState s = world.GetState();
  ASSERT_EQ(s.actors.size(), 1u);
  EXPECT_DOUBLE_EQ(s.actors[0][0], 0.05);
  EXPECT_DOUBLE_EQ(s.actors[0][3], 1.0);                  // qw
  EXPECT_DOUBLE_EQ(s.robot[0], DefaultBasePose().p.x());  // root x
  EXPECT_DOUBLE_EQ(s.robot[3], 1.0);                      // root qw
  EXPECT_NEAR(s.robot[13 + 3], -5 * M_PI / 8, 1e-12);
  EXPECT_DOUBLE_EQ(s.robot[13 + 7], 0.04);
}

TEST(Physics, VisualOnlyActorHasNoPhysics) {
  World world;
  ActorSpec goal;
  goal.name = "goal";
  goal.type = BodyType::kVisualOnly;
  goal.shape.type = ShapeType::kTarget;
  goal.shape.size = Eigen::Vector3d(0.05, 0, 0);
  goal.pose.p = Eigen::Vector3d(0.05, 0, 0.001);
  ActorId g = world.AddActor(goal);
  ActorId c = world.AddActor(Cube("cube", {0.05, 0.0, 0.03}));
  for (int i = 0; i < 100; ++i) world.StepPhysics();
  EXPECT_NEAR(world.ActorPose(c).p.z(), kHalf, 0.0005);  // fell through the disc
  EXPECT_DOUBLE_EQ(world.ActorPose(g).p.z(), 0.001);
  bool found = false;
  for (const auto& b : world.scene().bodies) found |= b.name == "goal";
  EXPECT_TRUE(found);
}

TEST(Physics, SceneHasTableGroundRobotAndActors) {
  World world;
  world.AddActor(Cube("cube", {0.0, 0.0, kHalf}));
  const SceneDescription& scene = world.scene();
  ScenePoses poses;
  world.ScenePosesInto(&poses);
  ASSERT_EQ(poses.size(), scene.bodies.size());
  EXPECT_EQ(scene.bodies[0].name, "table");
  EXPECT_EQ(scene.bodies[0].geoms[0].texture, "wood");
  EXPECT_EQ(scene.bodies[1].name, "ground");
  EXPECT_EQ(scene.bodies[1].geoms[0].texture, "ground");
  int robot_bodies = 0;
  for (size_t i = 0; i < scene.bodies.size(); ++i) {
    EXPECT_EQ(scene.bodies[i].segmentation_id, static_cast<int>(i) + 1);
    if (scene.bodies[i].name.rfind("panda/", 0) == 0) ++robot_bodies;
  }
  EXPECT_GE(robot_bodies, 10);
  EXPECT_EQ(scene.bodies.back().name, "cube");
  EXPECT_NEAR(poses.back().p.z(), kHalf, 1e-12);
}

TEST(Physics, BadInputIsRejected) {
  World world;
  auto ctrl = MakeController("pd_ee_delta_pos");
  Eigen::VectorXd a = Eigen::VectorXd::Zero(4);
  a[1] = std::nan("");
  try {
    ctrl->SetAction(a, world.robot());
    FAIL() << "NaN accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("action[1]"), std::string::npos) << e.what();
  }
  a[1] = INFINITY;
  EXPECT_THROW(ctrl->SetAction(a, world.robot()), InputError);
  EXPECT_THROW(ctrl->SetAction(Eigen::VectorXd::Zero(7), world.robot()), InputError);
  EXPECT_THROW(MakeController("pd_banana"), InputError);
  EXPECT_THROW(world.AddActor(Cube("", {0, 0, 0})), InputError);
  world.AddActor(Cube("cube", {0, 0, kHalf}));
  EXPECT_THROW(world.AddActor(Cube("cube", {0, 0, kHalf})), InputError);
  ActorSpec bad = Cube("bad", {0, 0, kHalf});
  bad.shape.size.x() = -1;
  EXPECT_THROW(world.AddActor(bad), InputError);
  ActorSpec mesh = Cube("mesh", {0.1, 0, kHalf});
  mesh.shape.type = ShapeType::kMesh;
  mesh.shape.mesh_path = "distractors/no_such_mesh.obj";
  try {
    world.AddActor(mesh);
    FAIL() << "missing mesh file accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_mesh.obj"), std::string::npos) << e.what();
  }
  WorldConfig cfg;
  cfg.sim_freq = 0;
  EXPECT_THROW(World w(cfg), InputError);
  WorldConfig torsion;
  torsion.finger_patch_radius = -0.1;
  try {
    World w(torsion);
    FAIL() << "negative patch radius accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("world.finger_patch_radius"), std::string::npos)
        << e.what();
  }
}

TEST(Physics, MalformedUrdfNamesTheFile) {
  const test::TempDir tmp("physics_test");
  const std::string path = tmp.Path("broken.urdf");
  {
    FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("<robot name=\"x\"><link name=\"a\"/><joint name=\"j\" type=\"revolute\">", f);
    std::fclose(f);
  }
  WorldConfig cfg;
  cfg.robot_urdf = path;
  try {
    World w(cfg);
    FAIL() << "malformed URDF accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  cfg.robot_urdf = "/nonexistent/robot.urdf";
  EXPECT_THROW(World w(cfg), InputError);
}

}  // namespace
}  // namespace mtp::sim
