// The Franka Panda as a btMultiBody built from its URDF (urdfdom), with PD position drives,
// no gravity on robot links, and KDL kinematics of the same URDF.
// Joint order: panda_joint1..7, finger joint 1, finger joint 2.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "sim/types.h"

namespace mtp::sim {

class Kinematics;  // sim/kinematics.h

// The Panda rest pose, ManiSkill's: arm joints (rad) 0, pi/8, 0, -5pi/8, 0, 3pi/4, pi/4; both
// fingers open at 0.04 m. A new World starts in it; tasks add noise to it at every reset.
inline constexpr std::array<double, 9> kPandaRestQpos = {
    0.0, M_PI / 8, 0.0, -5 * M_PI / 8, 0.0, 3 * M_PI / 4, M_PI / 4, 0.04, 0.04};
// kPandaRestQpos as a vector (9 values).
inline Eigen::VectorXd RestQpos() {
  return Eigen::Map<const Eigen::VectorXd>(kPandaRestQpos.data(), kPandaRestQpos.size());
}
// The default base pose: (-0.615, 0, 0) m, identity rotation (every task but RollBall).
inline Pose DefaultBasePose() {
  return Pose{Eigen::Vector3d(-0.615, 0, 0), Eigen::Quaterniond::Identity()};
}

class Robot {
 public:
  static constexpr int kDof = 9;  // 7 arm + 2 fingers
  static constexpr int kArmDof = 7;

  virtual ~Robot() = default;

  // Sets the fixed base pose (RollBall moves the base at every episode).
  virtual void SetBasePose(const Pose& base) = 0;
  virtual Pose base_pose() const = 0;

  // Teleports joints: positions, zero velocity, drive targets = qpos.
  virtual void SetQpos(const Eigen::VectorXd& qpos) = 0;
  virtual Eigen::VectorXd qpos() const = 0;
  virtual Eigen::VectorXd qvel() const = 0;

  // PD drive targets (9 values), applied from the next physics step on.
  virtual void SetDriveTargets(const Eigen::VectorXd& targets) = 0;
  virtual Eigen::VectorXd drive_targets() const = 0;

  virtual Eigen::VectorXd lower_limits() const = 0;
  virtual Eigen::VectorXd upper_limits() const = 0;

  // World poses read from the simulation.
  virtual Pose tcp_pose() const = 0;
  virtual int num_links() const = 0;
  virtual const std::string& link_name(int link_index) const = 0;
  virtual int FindLink(const std::string& name) const = 0;  // set-up time; throws InputError
  virtual Pose LinkPose(int link_index) const = 0;
  virtual int left_finger_link() const = 0;
  virtual int right_finger_link() const = 0;

  // KDL model of the same URDF (base frame = robot base).
  virtual const Kinematics& kinematics() const = 0;
};

}  // namespace mtp::sim
