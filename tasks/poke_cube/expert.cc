#include "tasks/poke_cube/expert.h"

#include "tasks/expert_util.h"

namespace mtp::tasks {

void PokeCubeExpert::Reset(const sim::World& /*world*/, std::mt19937_64& rng) {
  phase_ = Phase::kAbove;
  phase_steps_ = 0;
  // Grasp behind the centre: the peg head then reaches the farthest goals (x up to 0.42) with
  // the TCP still inside the arm's reach at table height (x <~ 0.17).
  grasp_offset_ = Uniform(rng, -0.1, -0.08);
  approach_height_ = Uniform(rng, 0.05, 0.07);
  lift_ = Uniform(rng, 0.002, 0.005);
  speed_ = Uniform(rng, 0.08, 0.1);
  stop_dist_ = Uniform(rng, 0.0, 0.02);
}

Eigen::VectorXd PokeCubeExpert::Act(const sim::World& world) {
  const sim::Pose peg = world.ActorPose(task_.peg());
  const Eigen::Vector3d cube = world.ActorPose(task_.cube()).p;
  const Eigen::Vector3d goal = world.ActorPose(task_.goal()).p;
  const Eigen::Vector3d tcp = world.robot().tcp_pose().p;
  const Eigen::Vector3d head = task_.PegHead(world);
  const Eigen::Vector3d grasp = peg.p + peg.q * Eigen::Vector3d(grasp_offset_, 0, 0);
  const double z_carry = PokeCube::kPegHalfWidth + lift_;
  ++phase_steps_;
  auto next = [&](Phase p) {
    phase_ = p;
    phase_steps_ = 0;
  };
  Eigen::Vector3d arm = Eigen::Vector3d::Zero();
  double gripper = kGripperClosedAction;
  switch (phase_) {
    case Phase::kAbove: {
      const Eigen::Vector3d target(grasp.x(), grasp.y(), approach_height_);
      arm = MoveToward(world, target, speed_);
      gripper = kGripperOpenAction;
      if ((tcp - target).head<2>().norm() < 0.012) next(Phase::kDescend);
      break;
    }
    case Phase::kDescend: {
      const Eigen::Vector3d target(grasp.x(), grasp.y(), PokeCube::kPegHalfWidth);
      arm = MoveToward(world, target, speed_);
      gripper = kGripperOpenAction;
      if (std::abs(tcp.z() - target.z()) < 0.005 && (tcp - target).head<2>().norm() < 0.008)
        next(Phase::kClose);
      break;
    }
    case Phase::kClose:
      gripper = kGripperClosedAction;
      if (phase_steps_ >= 2) next(Phase::kLift);
      break;
    case Phase::kLift: {
      const Eigen::Vector3d target(tcp.x(), tcp.y(), z_carry);
      arm = MoveToward(world, target, 0.02);
      if (tcp.z() > z_carry - 0.004) next(Phase::kAlign);
      break;
    }
    case Phase::kAlign: {
      // Put the head 1.5 cm behind the cube's near face, on the cube's y.
      const Eigen::Vector3d head_target(cube.x() - PokeCube::kCubeHalf - 0.015, cube.y(), head.z());
      const Eigen::Vector3d delta = head_target - head;
      arm = DeltaPosAction(
          world, Eigen::Vector3d(1.5 * delta.x(), 1.5 * delta.y(), z_carry - tcp.z()), speed_);
      if (delta.head<2>().norm() < 0.008) next(Phase::kPoke);
      break;
    }
    case Phase::kPoke: {
      // Drive the head through the cube towards the goal line, steering on the cube's y.
      // The cube should stop stop_dist_ short of the goal centre (well inside its 5 cm).
      const double head_x_end = goal.x() - stop_dist_ - PokeCube::kCubeHalf;
      const Eigen::Vector3d delta(std::min(0.5 * speed_, 1.5 * (head_x_end - head.x())),
                                  1.5 * (cube.y() - head.y()), z_carry - tcp.z());
      arm = DeltaPosAction(world, delta, 0.5 * speed_);
      if (cube.x() >= goal.x() - stop_dist_ - 0.005 || head.x() >= head_x_end - 0.003)
        next(Phase::kHold);
      break;
    }
    case Phase::kHold:
      arm.setZero();
      break;
  }
  return MakeAction(arm, gripper);
}

}  // namespace mtp::tasks
