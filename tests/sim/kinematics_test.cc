// Rest pose, KDL vs Bullet agreement, IK.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sim/kinematics.h"
#include "sim/world.h"

namespace mtp::sim {
namespace {

Eigen::VectorXd RestQpos() {
  Eigen::VectorXd q(9);
  q << 0, M_PI / 8, 0, -5 * M_PI / 8, 0, 3 * M_PI / 4, M_PI / 4, 0.04, 0.04;
  return q;
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

TEST(Kinematics, RestPoseTcpAtTablePointingDown) {
  World world;
  world.robot().SetQpos(RestQpos());
  const Pose tcp = world.robot().tcp_pose();
  EXPECT_NEAR(tcp.p.x(), 0.0, 0.005);
  EXPECT_NEAR(tcp.p.y(), 0.0, 0.005);
  EXPECT_NEAR(tcp.p.z(), 0.17, 0.005);
  const Eigen::Vector3d z = tcp.q.toRotationMatrix().col(2);
  const double angle = std::acos(std::clamp(z.dot(-Eigen::Vector3d::UnitZ()), -1.0, 1.0));
  EXPECT_LT(angle, M_PI / 180.0) << "hand z = " << z.transpose();
}

TEST(Kinematics, KdlMatchesBulletOnEveryLink) {
  World world;
  Robot& robot = world.robot();
  const Pose base = robot.base_pose();
  const Eigen::VectorXd lo = robot.lower_limits(), hi = robot.upper_limits();
  std::mt19937_64 rng(7);
  double worst_p = 0, worst_r = 0;
  for (int trial = 0; trial < 100; ++trial) {
    Eigen::VectorXd q(9);
    for (int i = 0; i < 9; ++i) q[i] = std::uniform_real_distribution<double>(lo[i], hi[i])(rng);
    robot.SetQpos(q);
    for (int l = 0; l < robot.num_links(); ++l) {
      const Pose bullet = robot.LinkPose(l);
      const Pose kdl = base * robot.kinematics().LinkPose(q, l);
      worst_p = std::max(worst_p, (bullet.p - kdl.p).norm());
      worst_r = std::max(worst_r, AngleBetween(bullet.q, kdl.q));
      ASSERT_LT((bullet.p - kdl.p).norm(), 1e-5) << "link " << robot.link_name(l) << " trial " << trial;
      ASSERT_LT(AngleBetween(bullet.q, kdl.q), 1e-5) << "link " << robot.link_name(l);
    }
    const Pose tcp_kdl = base * robot.kinematics().TcpPose(q);
    ASSERT_LT((robot.tcp_pose().p - tcp_kdl.p).norm(), 1e-5);
  }
  RecordProperty("worst_position_m", std::to_string(worst_p));
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  World world;
  const Kinematics& kin = world.robot().kinematics();
  Eigen::VectorXd q = RestQpos();
  const auto j = kin.TcpJacobian(q);
  const double eps = 1e-6;
  for (int i = 0; i < 7; ++i) {
    Eigen::VectorXd qp = q, qm = q;
    qp[i] += eps;
    qm[i] -= eps;
    const Eigen::Vector3d dp = (kin.TcpPose(qp).p - kin.TcpPose(qm).p) / (2 * eps);
    EXPECT_LT((dp - j.block<3, 1>(0, i)).norm(), 1e-6) << "joint " << i;
    const Eigen::AngleAxisd aa(kin.TcpPose(qp).q * kin.TcpPose(qm).q.inverse());
    const Eigen::Vector3d w = aa.axis() * aa.angle() / (2 * eps);
    EXPECT_LT((w - j.block<3, 1>(3, i)).norm(), 1e-5) << "joint " << i;
  }
}

TEST(Kinematics, IkReachesAPoseWithin100Iterations) {
  World world;
  const Kinematics& kin = world.robot().kinematics();
  const Eigen::VectorXd q0 = RestQpos();
  Pose target = kin.TcpPose(q0);
  target.p += Eigen::Vector3d(0.05, -0.04, 0.03);
  target.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ())) * target.q;
  Eigen::VectorXd q;
  int iterations = 0;
  ASSERT_TRUE(kin.SolveIk(target, q0, &q, {}, &iterations));
  EXPECT_LE(iterations, 100);
  const Pose got = kin.TcpPose(q);
  EXPECT_LT((got.p - target.p).norm(), 1e-5);
  EXPECT_LT(got.q.angularDistance(target.q), 1e-4);
  // Unreachable: 2 m away. Must report failure, not loop forever.
  target.p += Eigen::Vector3d(2, 0, 0);
  EXPECT_FALSE(kin.SolveIk(target, q0, &q));
}

}  // namespace
}  // namespace mtp::sim
