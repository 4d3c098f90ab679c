// Controllers: end-effector deltas reach their targets, joint modes, gripper mapping.
#include "sim/controller.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "sim/kinematics.h"
#include "sim/world.h"

namespace mtp::sim {
namespace {

// A +5 cm command along each base axis (action 0.5 = 0.05 m). The controller part is exact: the
// joint targets it sets put the TCP (by FK) 5 cm away with the orientation held. The physical
// TCP then converges with the drives' dominant time constant c/k = 0.1 s, so holding the goal
// (re-sending the remaining delta each step, since ManiSkill's pd_ee_delta_pos is relative to
// the current TCP) gets within 3 mm after 6 control steps; 3 steps cannot be met by a
// stiffness-1000 / damping-100 drive (after 0.15 s about 22% of the move remains), see
// docs/physics.md.
TEST(Controller, EeDeltaPosMovesFiveCentimetresPerAxis) {
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      World world;
      Robot& robot = world.robot();
      robot.SetQpos(RestQpos());
      auto ctrl = MakeController("pd_ee_delta_pos");
      ctrl->Reset(robot);
      const Kinematics& kin = robot.kinematics();
      const Pose base = robot.base_pose();
      const Pose start = base.Inverse() * robot.tcp_pose();
      Eigen::Vector3d goal = start.p;
      goal[axis] += sign * 0.05;
      // The first command's joint targets realise the full 5 cm (IK accuracy).
      Eigen::VectorXd a = Eigen::VectorXd::Zero(4);
      a[axis] = sign * 0.5;
      a[3] = 1;
      ctrl->SetAction(a, robot);
      const Pose commanded = kin.TcpPose(robot.drive_targets());
      EXPECT_LT((commanded.p - goal).norm(), 1e-4) << "axis " << axis;
      EXPECT_LT(commanded.q.angularDistance(start.q), 1e-3) << "axis " << axis;
      world.StepControl();
      double err = ((base.Inverse() * robot.tcp_pose()).p - goal).norm();
      int steps = 1;
      for (; steps < 6 && err > 0.003; ++steps) {
        const Pose now = base.Inverse() * robot.tcp_pose();
        a.head<3>() = (goal - now.p) / 0.1;
        ctrl->SetAction(a, robot);
        world.StepControl();
        err = ((base.Inverse() * robot.tcp_pose()).p - goal).norm();
      }
      const Pose end = base.Inverse() * robot.tcp_pose();
      EXPECT_LT(err, 0.003) << "axis " << axis << " sign " << sign << " after " << steps
                            << " steps";
      EXPECT_LT(end.q.angularDistance(start.q), M_PI / 180) << "axis " << axis;
    }
  }
}

// A single +5 cm command (no follow-up) moves the TCP towards the target along the axis only.
TEST(Controller, EeDeltaPosSingleCommandMovesAlongTheAxis) {
  World world;
  Robot& robot = world.robot();
  robot.SetQpos(RestQpos());
  auto ctrl = MakeController("pd_ee_delta_pos");
  const Pose start = robot.tcp_pose();
  Eigen::VectorXd a(4);
  a << 0.5, 0, 0, 1;
  ctrl->SetAction(a, robot);
  world.StepControl();
  const Pose end = robot.tcp_pose();
  const Eigen::Vector3d d = end.p - start.p;
  EXPECT_GT(d.x(), 0.01);
  EXPECT_LT(d.x(), 0.06);
  EXPECT_LT(std::abs(d.y()), 0.003);
  EXPECT_LT(std::abs(d.z()), 0.003);
}

TEST(Controller, EeDeltaPoseRotatesWithTheStatedSign) {
  World world;
  Robot& robot = world.robot();
  robot.SetQpos(RestQpos());
  auto ctrl = MakeController("pd_ee_delta_pose");
  ASSERT_EQ(ctrl->action_dim(), 7);
  const Pose start = robot.tcp_pose();
  Eigen::VectorXd a = Eigen::VectorXd::Zero(7);
  a[5] = 0.5;  // +0.05 rad about base z
  a[6] = 1;
  for (int i = 0; i < 6; ++i) {
    ctrl->SetAction(a, robot);
    world.StepControl();
  }
  const Pose end = robot.tcp_pose();
  // Rotation from start to end, expressed in the base(-aligned) frame.
  const Eigen::AngleAxisd rel(end.q * start.q.inverse());
  const Eigen::Vector3d w = rel.axis() * rel.angle();
  EXPECT_GT(w.z(), 0.1) << w.transpose();  // positive, not ManiSkill's flipped sign
  EXPECT_LT(std::abs(w.x()) + std::abs(w.y()), 0.02) << w.transpose();
  EXPECT_LT((end.p - start.p).norm(), 0.01);
}

TEST(Controller, JointDeltaPosAddsTenthOfARadian) {
  World world;
  Robot& robot = world.robot();
  robot.SetQpos(RestQpos());
  auto ctrl = MakeController("pd_joint_delta_pos");
  Eigen::VectorXd a = Eigen::VectorXd::Zero(8);
  a[0] = 1;
  a[3] = -0.5;
  a[7] = 5;  // clipped to 1
  ctrl->SetAction(a, robot);
  const Eigen::VectorXd t = robot.drive_targets();
  EXPECT_NEAR(t[0], 0.1, 1e-12);
  EXPECT_NEAR(t[3], -5 * M_PI / 8 - 0.05, 1e-12);
  EXPECT_NEAR(t[7], 0.04, 1e-12);
  EXPECT_NEAR(t[8], 0.04, 1e-12);
  for (int i = 0; i < 10; ++i) world.StepControl();
  EXPECT_NEAR(robot.qpos()[0], 0.1, 2e-3);
}

TEST(Controller, JointPosClipsToLimitsAndGripperMaps) {
  World world;
  Robot& robot = world.robot();
  auto ctrl = MakeController("pd_joint_pos");
  Eigen::VectorXd a(8);
  a << 10, 0.3, 0, -1, 0, 1.5, 0.7, -1;
  ctrl->SetAction(a, robot);
  const Eigen::VectorXd t = robot.drive_targets();
  EXPECT_DOUBLE_EQ(t[0], robot.upper_limits()[0]);
  EXPECT_DOUBLE_EQ(t[1], 0.3);
  EXPECT_NEAR(t[7], -0.01, 1e-12);  // closed and squeezing
  a[7] = 0;
  ctrl->SetAction(a, robot);
  EXPECT_NEAR(robot.drive_targets()[7], 0.015, 1e-12);
  // Closing fingers stop at the joint limit 0 (they squeeze towards -0.01).
  a[7] = -1;
  ctrl->SetAction(a, robot);
  for (int i = 0; i < 20; ++i) world.StepControl();
  EXPECT_NEAR(robot.qpos()[7], 0.0, 1e-3);
  EXPECT_NEAR(robot.qpos()[8], 0.0, 1e-3);
  EXPECT_NEAR(robot.qpos()[1], 0.3, 2e-3);
}

TEST(Controller, RejectsBadActions) {
  World world;
  for (const auto& mode : ControllerModes()) {
    auto ctrl = MakeController(mode);
    EXPECT_EQ(ctrl->name(), mode);
    Eigen::VectorXd a = Eigen::VectorXd::Zero(ctrl->action_dim());
    a[0] = std::numeric_limits<double>::quiet_NaN();
    try {
      ctrl->SetAction(a, world.robot());
      FAIL() << mode << " accepted NaN";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("action[0]"), std::string::npos) << e.what();
    }
    a[0] = -std::numeric_limits<double>::infinity();
    EXPECT_THROW(ctrl->SetAction(a, world.robot()), InputError) << mode;
    EXPECT_THROW(ctrl->SetAction(Eigen::VectorXd::Zero(ctrl->action_dim() + 1), world.robot()),
                 InputError)
        << mode;
  }
}

}  // namespace
}  // namespace mtp::sim
