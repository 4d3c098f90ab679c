// Grasps that hold: LiftPegUpright's peg (0.24 x 0.05 x 0.05 m, 0.6 kg) is grasped from above,
// lifted, and turned by the arm about the fingers' closing axis (the axis a grasped object
// pivots about). With the finger pads' torsional friction (WorldConfig::finger_patch_radius,
// ManiSkill's 0.1 m) the peg turns with the hand; without it, it pivots in the grip.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "common/config.h"
#include "sim/controller.h"
#include "sim/robot_model.h"
#include "sim/world.h"

namespace mtp::sim {
namespace {

constexpr double kHalfLength = 0.12;
constexpr double kHalfWidth = 0.025;

struct GraspRun {
  double max_slip_deg = 0;   // largest change of the peg's angle relative to the hand
  double hand_turn_deg = 0;  // how far the hand turned
  double peg_lift_m = 0;     // peg height gained (it stayed in the grip)
  double grip_force_n = 0;   // sum of the finger-peg normal forces after the lift
};

// Grasps the peg `offset` m from its centre along its axis, lifts it 12 cm, then turns the hand
// about world y (the closing axis) for 20 control steps at the controller's full rate (the hand
// turns ~35 degrees, where the arm's joints stop it), then holds still for 0.5 s.
// `urdf` "" = panda.urdf (one box per finger).
GraspRun GraspLiftTurn(double patch_radius, double offset, const std::string& urdf = "") {
  constexpr int kTurnSteps = 20;
  WorldConfig config;
  config.finger_patch_radius = patch_radius;
  config.robot_urdf = urdf;
  World world(config);
  Robot& robot = world.robot();
  ActorSpec spec;
  spec.name = "peg";
  spec.shape.type = ShapeType::kBox;
  spec.shape.size = Eigen::Vector3d(kHalfLength, kHalfWidth, kHalfWidth);
  spec.pose.p = Eigen::Vector3d(0.05 - offset, 0, kHalfWidth);
  const ActorId peg = world.AddActor(spec);
  auto ctrl = MakeController("pd_ee_delta_pose");
  const Pose base = robot.base_pose();
  // Moves the TCP toward `goal` (world) with the hand's rotation command `rot` (rad per step /
  // 0.1).
  auto step = [&](const Eigen::Vector3d& goal, const Eigen::Vector3d& rot, double gripper) {
    Eigen::VectorXd a(7);
    a.head<3>() =
        (base.Inverse().ToIsometry() * goal - (base.Inverse() * robot.tcp_pose()).p) / 0.1;
    a.segment<3>(3) = rot;
    a[6] = gripper;
    ctrl->SetAction(a.cwiseMax(-1).cwiseMin(1), robot);
    world.StepControl();
  };
  const Eigen::Vector3d grasp(0.05, 0, kHalfWidth);
  for (int i = 0; i < 15; ++i) step(grasp + Eigen::Vector3d(0, 0, 0.06), {0, 0, 0}, 1);
  for (int i = 0; i < 20; ++i) step(grasp, {0, 0, 0}, 1);
  for (int i = 0; i < 10; ++i) step(grasp, {0, 0, 0}, -1);  // close
  const double z0 = world.ActorPose(peg).p.z();
  for (int i = 0; i < 25; ++i) step(grasp + Eigen::Vector3d(0, 0, 0.12), {0, 0, 0}, -1);
  GraspRun run;
  for (int link : {robot.left_finger_link(), robot.right_finger_link()}) {
    for (const ContactPoint& c : world.ContactsActorLink(peg, link))
      run.grip_force_n += c.normal_force;
  }
  const Eigen::Quaterniond rel0 = robot.tcp_pose().q.inverse() * world.ActorPose(peg).q;
  const Eigen::Quaterniond hand0 = robot.tcp_pose().q;
  for (int i = 0; i < kTurnSteps + 10; ++i) {
    const double rate = i < kTurnSteps ? 1.0 : 0.0;
    step(grasp + Eigen::Vector3d(0, 0, 0.12), {0, rate, 0}, -1);
    const Eigen::Quaterniond rel = robot.tcp_pose().q.inverse() * world.ActorPose(peg).q;
    run.max_slip_deg = std::max(run.max_slip_deg, rel.angularDistance(rel0) * 180 / M_PI);
  }
  run.hand_turn_deg = robot.tcp_pose().q.angularDistance(hand0) * 180 / M_PI;
  run.peg_lift_m = world.ActorPose(peg).p.z() - z0;
  return run;
}

// Measured (slip = largest change of the peg's angle in the grip): grasped at the middle
// 15.8 degrees without torsional friction, 0.3 with it; grasped 10 cm off the centre (where
// LiftPegUpright's expert holds it) 33 degrees without (it swings down), 0.02 with it.
TEST(GraspTest, GraspedPegTurnsWithTheHand) {
  for (double offset : {0.0, 0.10}) {
    const GraspRun run = GraspLiftTurn(0.1, offset);
    const std::string at = "grasped " + std::to_string(offset) + " m off the centre";
    RecordProperty("slip_deg_" + std::to_string(static_cast<int>(offset * 100)) + "cm",
                   std::to_string(run.max_slip_deg));
    EXPECT_GT(run.peg_lift_m, 0.10) << at << ": the peg left the grip";
    EXPECT_GT(run.hand_turn_deg, 25.0) << at;
    EXPECT_LT(run.max_slip_deg, 5.0) << at;
  }
}

// The torque bound itself (the combine rule in sim/world.cc): the patch's spin is bounded by
// r * mu * N, mu the average of the pads' 2.0 and the peg's 0.3 and N the grip's total normal
// force, PhysX's bound. Grasped 10 cm off its centre, the lifted peg's weight pulls with
// m g 0.1 = 0.59 N m, so it should hold from r* = m g 0.1 / (mu N) on (N measured here, ~45 N:
// r* ~ 0.011 m) and swing down below. Checked at 0.4 r* (swings) and 2 r* (holds). Bullet's
// default rule (s_a mu_b + mu_a s_b = 0.3 r, the pad's r weighted by the peg's friction only)
// would bound it at a quarter of that and let it swing at 2 r*.
// Measured: r 0.005 -> 34 degrees of slip, 0.01 -> 4, 0.02 -> 0.3, 0.03 -> 0.03.
TEST(GraspTest, TorqueBoundIsPatchRadiusTimesAverageFrictionTimesGripForce) {
  const GraspRun probe = GraspLiftTurn(0.02, 0.10);
  ASSERT_GT(probe.grip_force_n, 5.0);
  const double weight_torque = 0.6 * 9.81 * 0.10;  // peg mass 0.24 x 0.05 x 0.05 x 1000 kg/m^3
  const double mu = 0.5 * (2.0 + 0.3);
  const double r_star = weight_torque / (mu * probe.grip_force_n);
  RecordProperty("grip_force_n", std::to_string(probe.grip_force_n));
  RecordProperty("r_star_m", std::to_string(r_star));
  const GraspRun weak = GraspLiftTurn(0.4 * r_star, 0.10);
  const GraspRun strong = GraspLiftTurn(2.0 * r_star, 0.10);
  EXPECT_GT(weak.max_slip_deg, 15.0) << "r = " << 0.4 * r_star;
  EXPECT_LT(strong.max_slip_deg, 2.0) << "r = " << 2.0 * r_star;
}

// The same with the Franka Hand's finger colliders (configs/world/maniskill_grip.yaml).
TEST(GraspTest, GraspedPegTurnsWithTheHandOfFrankaFingers) {
  const std::string urdf = AssetPath("robots/panda/panda_franka_fingers.urdf");
  for (double offset : {0.0, 0.10}) {
    const GraspRun run = GraspLiftTurn(0.1, offset, urdf);
    EXPECT_GT(run.peg_lift_m, 0.10) << offset;
    EXPECT_LT(run.max_slip_deg, 5.0) << offset;
  }
}

// The default world's grip (the Franka fingers, a 0.02 m patch: about twice the r* above) holds
// both grasps as well; ManiSkill's 0.1 is not needed for it (docs/physics.md, "The grip").
TEST(GraspTest, TheDefaultWorldHoldsTheGraspedPeg) {
  const WorldConfig defaults;
  ASSERT_GT(defaults.finger_patch_radius, 0.0);
  for (double offset : {0.0, 0.10}) {
    const GraspRun run = GraspLiftTurn(defaults.finger_patch_radius, offset, defaults.robot_urdf);
    RecordProperty("slip_deg_default_" + std::to_string(static_cast<int>(offset * 100)) + "cm",
                   std::to_string(run.max_slip_deg));
    EXPECT_GT(run.peg_lift_m, 0.10) << offset;
    EXPECT_GT(run.hand_turn_deg, 25.0) << offset;
    EXPECT_LT(run.max_slip_deg, 5.0) << offset;
  }
}

// The Franka Hand's fingers: four boxes each, the rubber tip (the pad) at z 0.036-0.0545 m in
// the finger frame, 17.5 mm wide, its inner face on the finger's joint plane (y = 0), the right
// finger the mirror image of the left.
TEST(GraspTest, FrankaFingerPadsHaveThePublishedGeometry) {
  const RobotModel model = LoadRobotModel(AssetPath("robots/panda/panda_franka_fingers.urdf"));
  for (int link : {model.left_finger_link, model.right_finger_link}) {
    const auto& cols = model.links[link].collisions;
    ASSERT_EQ(cols.size(), 4u) << model.links[link].name;
    const CollisionGeom& pad = cols[3];
    ASSERT_EQ(pad.shape.type, ShapeType::kBox);
    const Eigen::Vector3d half = pad.shape.size, c = pad.local.p;
    EXPECT_NEAR(c.z() - half.z(), 0.036, 1e-6);
    EXPECT_NEAR(c.z() + half.z(), 0.0545, 1e-6);
    EXPECT_NEAR(2 * half.x(), 0.0175, 1e-9);
    const double inner = link == model.left_finger_link ? c.y() - half.y() : c.y() + half.y();
    EXPECT_NEAR(inner, 0.0, 1e-4);
    // No other collider reaches further in (towards the object) than the pad's face.
    for (const auto& g : cols) {
      const Eigen::Matrix3d r = g.local.q.toRotationMatrix();
      const double extent_y = r.row(1).cwiseAbs().dot(g.shape.size);  // half extent along y
      const double reach =
          link == model.left_finger_link ? g.local.p.y() - extent_y : -(g.local.p.y() + extent_y);
      EXPECT_GE(reach, -1e-4) << model.links[link].name;
    }
  }
}

// Without the pads' torsional friction the same grasps let the peg pivot in the grip.
TEST(GraspTest, WithoutTorsionalFrictionThePegPivots) {
  for (double offset : {0.0, 0.10}) {
    const GraspRun run = GraspLiftTurn(0.0, offset);
    RecordProperty("slip_deg_no_torsion_" + std::to_string(static_cast<int>(offset * 100)) + "cm",
                   std::to_string(run.max_slip_deg));
    EXPECT_GT(run.max_slip_deg, 10.0) << "grasped " << offset << " m off the centre";
  }
}

}  // namespace
}  // namespace mtp::sim
