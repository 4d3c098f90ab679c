#include "tasks/push_cube/expert.h"

#include "tasks/expert_util.h"

namespace mtp::tasks {

void PushCubeExpert::Reset(const sim::World& /*world*/, std::mt19937_64& rng) {
  phase_ = Phase::kAbove;
  approach_height_ = Uniform(rng, 0.05, 0.08);
  standoff_ = Uniform(rng, 0.035, 0.05);
  speed_ = Uniform(rng, 0.06, 0.08);
  overshoot_ = Uniform(rng, -0.03, 0.01);
}

Eigen::VectorXd PushCubeExpert::Act(const sim::World& world) {
  const Eigen::Vector3d cube = world.ActorPose(task_.cube()).p;
  const Eigen::Vector3d goal = world.ActorPose(task_.goal()).p;
  const Eigen::Vector3d tcp = world.robot().tcp_pose().p;
  const double h = PushCube::kHalfSize;
  const Eigen::Vector3d behind(cube.x() - h - standoff_, cube.y(), h);
  Eigen::Vector3d target = tcp;
  double speed = speed_;
  switch (phase_) {
    case Phase::kAbove:
      target = Eigen::Vector3d(behind.x(), behind.y(), approach_height_);
      if ((tcp - target).head<2>().norm() < 0.01) phase_ = Phase::kDescend;
      break;
    case Phase::kDescend:
      target = behind;
      if (std::abs(tcp.z() - behind.z()) < 0.006 && (tcp - behind).head<2>().norm() < 0.01)
        phase_ = Phase::kPush;
      break;
    case Phase::kPush: {
      // Drive the TCP so that the cube centre ends at the goal (+ overshoot); steer on cube y.
      const double x_end = goal.x() + overshoot_ - h - 0.005;
      target = Eigen::Vector3d(std::min(tcp.x() + speed, x_end), cube.y(), h);
      speed = 0.7 * speed_;
      if ((cube.head<2>() - goal.head<2>()).norm() < 0.02 || tcp.x() >= x_end - 0.003)
        phase_ = Phase::kRetreat;
      break;
    }
    case Phase::kRetreat:
      target = Eigen::Vector3d(tcp.x() - 0.02, tcp.y(), h + 0.03);
      speed = 0.01;
      break;
  }
  return MakeAction(MoveToward(world, target, speed), kGripperClosedAction);
}

}  // namespace mtp::tasks
