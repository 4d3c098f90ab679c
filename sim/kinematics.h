// Forward kinematics, TCP Jacobian and inverse kinematics of the Panda with orocos KDL, built with
// kdl_parser from the same URDF text the Bullet articulation is built from. All poses are in the
// robot base frame (panda_link0); joint vectors are in sim/robot.h order (7 arm + 2 fingers).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "sim/robot_model.h"
#include "sim/types.h"

namespace mtp::sim {

struct IkOptions {
  int max_iterations = 100;          // spec: at most 100
  double position_tolerance = 1e-5;  // m
  double rotation_tolerance = 1e-4;  // rad
  double damping = 1e-3;             // damped least squares lambda
  double max_step = 0.3;             // rad, largest joint change per iteration
};

class Kinematics {
 public:
  // Throws InputError (naming model.source) if kdl_parser rejects the URDF.
  explicit Kinematics(const RobotModel& model);
  ~Kinematics();
  Kinematics(const Kinematics&) = delete;
  Kinematics& operator=(const Kinematics&) = delete;

  int num_links() const;
  // Pose of link `link_index` (RobotModel order) for joint positions q (9 values).
  Pose LinkPose(const Eigen::VectorXd& q, int link_index) const;
  // TCP pose for arm joints q (the first 7 entries are used).
  Pose TcpPose(const Eigen::VectorXd& q) const;
  // 6x7 geometric Jacobian of the TCP (rows: linear velocity, angular velocity; base frame).
  Eigen::Matrix<double, 6, 7> TcpJacobian(const Eigen::VectorXd& q) const;
  // Damped least-squares IK from q_init (7 arm values) towards `target` (TCP pose in the base
  // frame), clamped to the joint limits. Returns true if it converged within the tolerances;
  // *q_out holds the last iterate either way. *iterations (optional) receives the count.
  bool SolveIk(const Pose& target, const Eigen::VectorXd& q_init, Eigen::VectorXd* q_out,
               const IkOptions& options = {}, int* iterations = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Eigen::Matrix<double, 7, 1> lower_, upper_;
};

}  // namespace mtp::sim
