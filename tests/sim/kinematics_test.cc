// Rest pose, KDL vs Bullet agreement, IK.
#include "sim/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "common/config.h"
#include "sim/world.h"
#include "tests/temp_dir.h"

namespace mtp::sim {
namespace {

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
      ASSERT_LT((bullet.p - kdl.p).norm(), 1e-5)
          << "link " << robot.link_name(l) << " trial " << trial;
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

// Franka's official description differs from ours: no panda_hand_tcp link, meshes referenced as
// package://franka_description/meshes/..., links without <inertial>. The loader must accept it:
// same kinematics (TCP 0.1034 along the hand), meshes resolved (collision as convex hulls),
// missing meshes dropped with a warning.
TEST(Kinematics, LoadsOfficialStyleUrdfWithPackageMeshes) {
  namespace fs = std::filesystem;
  const test::TempDir tmp("kinematics_test");
  const fs::path root = tmp.path() / "official";
  fs::create_directories(root / "franka_description" / "robots");
  fs::create_directories(root / "franka_description" / "meshes" / "collision");
  {
    std::ofstream obj(root / "franka_description" / "meshes" / "collision" / "link7.obj");
    obj << "v -0.04 -0.04 0.02\nv 0.04 -0.04 0.02\nv 0.04 0.04 0.02\nv -0.04 0.04 0.02\n"
           "v -0.04 -0.04 0.1\nv 0.04 -0.04 0.1\nv 0.04 0.04 0.1\nv -0.04 0.04 0.1\n"
           "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n"
           "f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
  }
  std::ifstream in(AssetPath("robots/panda/panda.urdf"));
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  // Drop the TCP link and joint, the hand's inertial, and use a package:// mesh on link7.
  xml = std::regex_replace(
      xml, std::regex("<joint name=\"panda_hand_tcp_joint\"[\\s\\S]*?</joint>"), "");
  xml = std::regex_replace(xml, std::regex("<link name=\"panda_hand_tcp\"/>"), "");
  xml = std::regex_replace(
      xml, std::regex("(<link name=\"panda_link7\">[\\s\\S]*?)<collision>[\\s\\S]*?</collision>"),
      "$1<collision><geometry><mesh "
      "filename=\"package://franka_description/meshes/collision/link7.obj\"/></geometry></"
      "collision>"
      "<collision><geometry><mesh "
      "filename=\"package://franka_description/meshes/collision/missing.stl\"/></geometry></"
      "collision>");
  ASSERT_EQ(xml.find("panda_hand_tcp"), std::string::npos);
  ASSERT_NE(xml.find("package://"), std::string::npos);
  const fs::path urdf = root / "franka_description" / "robots" / "panda.urdf";
  std::ofstream(urdf) << xml;

  const RobotModel model = LoadRobotModel(urdf.string());
  EXPECT_EQ(model.tcp_link, model.hand_link);
  int missing = 0;  // the missing collision mesh (visual meshes of the copy may be absent too)
  for (const auto& w : model.warnings) missing += w.find("missing.stl") != std::string::npos;
  EXPECT_EQ(missing, 1);
  const int l7 = model.FindLink("panda_link7");
  ASSERT_EQ(model.links[l7].collisions.size(), 1u);
  EXPECT_EQ(model.links[l7].collisions[0].shape.type, ShapeType::kMesh);

  WorldConfig cfg;
  cfg.robot_urdf = urdf.string();
  World official(cfg);
  World ours;
  Eigen::VectorXd q(9);
  q << 0.3, 0.2, -0.1, -2.0, 0.1, 2.2, 0.5, 0.02, 0.02;
  official.robot().SetQpos(q);
  ours.robot().SetQpos(q);
  EXPECT_LT((official.robot().tcp_pose().p - ours.robot().tcp_pose().p).norm(), 1e-9);
  for (int i = 0; i < 20; ++i) official.StepControl();  // steps without trouble
  EXPECT_TRUE(official.robot().qpos().allFinite());
}

}  // namespace
}  // namespace mtp::sim
