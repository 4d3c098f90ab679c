#include "tasks/lift_peg_upright/expert.h"

#include "tasks/expert_util.h"

namespace mtp::tasks {

void LiftPegUprightExpert::Reset(const sim::World& world, std::mt19937_64& rng) {
  phase_ = Phase::kAbove;
  phase_steps_ = 0;
  approach_height_ = Uniform(rng, 0.07, 0.09);
  lift_height_ = Uniform(rng, 0.165, 0.19);
  speed_ = Uniform(rng, 0.032, 0.04);
  grasp_offset_ = Uniform(rng, -0.01, 0.01);
}

Eigen::VectorXd LiftPegUprightExpert::Act(const sim::World& world) {
  const sim::Pose peg = world.ActorPose(task_.peg());
  const sim::Pose tcp = world.robot().tcp_pose();
  const Eigen::Vector3d grasp = peg.p + peg.q * Eigen::Vector3d(grasp_offset_, 0, 0);
  ++phase_steps_;
  auto next = [&](Phase p) {
    phase_ = p;
    phase_steps_ = 0;
  };
  // The peg end nearer the robot (-x) goes down, so that the hand ends pointing forward (+x)
  // rather than back at the robot. The end is chosen once, when the grasp closes.
  const Eigen::Vector3d axis = peg.q * Eigen::Vector3d::UnitX();
  if (phase_ == Phase::kClose) down_sign_ = axis.x() <= 0 ? 1.0 : -1.0;
  const Eigen::Vector3d down = down_sign_ * axis;
  // Rotation vector taking `down` onto world -z.
  const Eigen::Vector3d cross = down.cross(-Eigen::Vector3d::UnitZ());
  const double tilt = std::atan2(cross.norm(), down.dot(-Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d upright_rot =
      cross.norm() > 1e-9 ? Eigen::Vector3d(cross.normalized() * tilt) : Eigen::Vector3d::Zero();
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();
  Eigen::Vector3d rot = Eigen::Vector3d::Zero();
  double gripper = kGripperClosed;
  switch (phase_) {
    case Phase::kAbove: {
      const Eigen::Vector3d target(grasp.x(), grasp.y(), approach_height_);
      pos = MoveToward(world, target, speed_);
      gripper = kGripperOpen;
      if ((tcp.p - target).head<2>().norm() < 0.008) next(Phase::kDescend);
      break;
    }
    case Phase::kDescend: {
      const Eigen::Vector3d target(grasp.x(), grasp.y(), LiftPegUpright::kHalfWidth);
      pos = MoveToward(world, target, speed_);
      gripper = kGripperOpen;
      if (std::abs(tcp.p.z() - target.z()) < 0.005 && (tcp.p - target).head<2>().norm() < 0.008)
        next(Phase::kClose);
      break;
    }
    case Phase::kClose:
      if (phase_steps_ >= 3) next(Phase::kLiftRotate);
      break;
    case Phase::kLiftRotate: {
      const Eigen::Vector3d target(tcp.p.x(), tcp.p.y(), lift_height_);
      pos = MoveToward(world, target, speed_);
      // Rotate about world y only once the peg end clears the table.
      if (tcp.p.z() > 0.13) {
        rot = DeltaRotAction(world, upright_rot, 0.12);
        if (tilt < 0.03 && tcp.p.z() > lift_height_ - 0.02) next(Phase::kLower);
      }
      break;
    }
    case Phase::kLower: {
      // The grasp point sits at the peg centre; the peg stands when the centre is at 0.12.
      const double dz = (LiftPegUpright::kHalfLength + 0.002) - peg.p.z();
      pos = DeltaPosAction(world, Eigen::Vector3d(0, 0, dz), 0.025);
      rot = DeltaRotAction(world, upright_rot, 0.05);
      if (std::abs(dz) < 0.003) next(Phase::kRelease);
      break;
    }
    case Phase::kRelease:
      gripper = kGripperOpen;
      if (phase_steps_ > 3) pos = DeltaPosAction(world, tcp.q * Eigen::Vector3d(0, 0, -0.02), 0.02);
      break;
  }
  Eigen::VectorXd arm(6);
  arm << pos, rot;
  return MakeAction(arm, gripper);
}

}  // namespace mtp::tasks
