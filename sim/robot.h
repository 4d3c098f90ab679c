// The Franka Panda as a btMultiBody built from its URDF (urdfdom), with PD position drives,
// no gravity on robot links, and KDL kinematics of the same URDF.
//
// CONTRACT (sim/ owner implements). Joint order: panda_joint1..7, finger joint 1, finger joint 2.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "sim/types.h"

namespace mtp::sim {

class Kinematics;  // sim/kinematics.h

class Robot {
 public:
  static constexpr int kDof = 9;      // 7 arm + 2 fingers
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
