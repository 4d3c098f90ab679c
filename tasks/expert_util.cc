#include "tasks/expert_util.h"

#include <algorithm>

#include "sim/robot.h"

namespace mtp::tasks {

namespace {
// pd_ee_delta_pos / pd_ee_delta_pose scale an action value of 1 to 0.1 m or 0.1 rad.
constexpr double kPosScale = 0.1;
constexpr double kRotScale = 0.1;

Eigen::Vector3d Limit(const Eigen::Vector3d& v, double max_norm) {
  const double n = v.norm();
  return n > max_norm && n > 0 ? Eigen::Vector3d(v * (max_norm / n)) : v;
}
}  // namespace

Eigen::Vector3d DeltaPosAction(const sim::World& world, const Eigen::Vector3d& delta_world,
                               double max_step) {
  const Eigen::Quaterniond base_q = world.robot().base_pose().q.normalized();
  const Eigen::Vector3d d = base_q.inverse() * Limit(delta_world, max_step);
  return (d / kPosScale).cwiseMax(-1.0).cwiseMin(1.0);
}

Eigen::Vector3d MoveToward(const sim::World& world, const Eigen::Vector3d& target_world,
                           double max_step) {
  return DeltaPosAction(world, target_world - world.robot().tcp_pose().p, max_step);
}

Eigen::VectorXd MakeAction(const Eigen::VectorXd& arm, double gripper) {
  Eigen::VectorXd a(arm.size() + 1);
  a.head(arm.size()) = arm;
  a[arm.size()] = gripper;
  return a;
}

Eigen::Vector3d DeltaRotAction(const sim::World& world, const Eigen::Vector3d& rotvec_world,
                               double max_angle) {
  const Eigen::Quaterniond base_q = world.robot().base_pose().q.normalized();
  const Eigen::Vector3d r = base_q.inverse() * Limit(rotvec_world, max_angle);
  return (r / kRotScale).cwiseMax(-1.0).cwiseMin(1.0);
}

}  // namespace mtp::tasks
