#include "tasks/lift_peg_upright/expert.h"

#include "tasks/expert_util.h"

namespace mtp::tasks {

namespace {
// Largest pivot x (m) the expert tilts about; beyond it the peg is dragged back first (the arm
// stalls standing the peg up above x ~ 0.12, the TCP at x ~ 0.17, z ~ 0.21, the edge of the
// Panda's reach pointing down). The far end slides +x by several cm while the peg turns and
// the TCP's circle follows it, so the tilt starts with that end at x <= 0 (from x = 0.02,
// 2-5% of the pegs end up out of reach; from 0.03, 7-9%).
constexpr double kMaxPivotX = 0.0;
}  // namespace

void LiftPegUprightExpert::Reset(const sim::World& world, std::mt19937_64& rng) {
  rigid_ = world.config().finger_patch_radius > 0;
  if (rigid_) {
    turn_.Reset(rng);
    return;
  }
  phase_ = Phase::kAbove;
  phase_steps_ = 0;
  approach_height_ = Uniform(rng, 0.045, 0.06);
  speed_ = Uniform(rng, 0.09, 0.1);
  grasp_offset_ = Uniform(rng, 0.08, 0.095);
  tilt_rate_ = Uniform(rng, 0.5, 0.6);
  overshoot_ = Uniform(rng, 0.22, 0.35);
}

Eigen::VectorXd LiftPegUprightExpert::Act(const sim::World& world) {
  if (rigid_) return turn_.Act(world);
  const sim::Pose peg = world.ActorPose(task_.peg());
  const sim::Pose tcp = world.robot().tcp_pose();
  // The peg's -x end is grasped and lifted; its +x end is the pivot. (Lifting the +x end about
  // the -x end keeps the TCP nearer the robot but the grip then turns the whole peg off the
  // table instead of pivoting it.) `axis` points from the peg centre towards the pivot end.
  const Eigen::Vector3d axis = peg.q * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d grasp = peg.p - grasp_offset_ * axis;
  ++phase_steps_;
  auto next = [&](Phase p) {
    phase_ = p;
    phase_steps_ = 0;
  };
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();
  Eigen::Vector3d hand_rot = Eigen::Vector3d::Zero();
  double gripper = kGripperClosedAction;
  switch (phase_) {
    case Phase::kAbove: {
      const Eigen::Vector3d target(grasp.x(), grasp.y(), approach_height_);
      pos = MoveToward(world, target, speed_);
      gripper = kGripperOpenAction;
      if ((tcp.p - target).head<2>().norm() < 0.012) next(Phase::kDescend);
      break;
    }
    case Phase::kDescend: {
      const Eigen::Vector3d target(grasp.x(), grasp.y(), LiftPegUpright::kHalfWidth);
      pos = MoveToward(world, target, speed_);
      gripper = kGripperOpenAction;
      if (std::abs(tcp.p.z() - target.z()) < 0.004 && (tcp.p - target).head<2>().norm() < 0.008)
        next(Phase::kClose);
      break;
    }
    case Phase::kClose:
      if (phase_steps_ >= 2) {
        // The arm cannot finish the tilt above a pivot beyond x ~ 0.115: drag the lying peg
        // back towards the robot first when it lies further out.
        drag_to_x_ = std::min(peg.p.x(), kMaxPivotX - LiftPegUpright::kHalfLength);
        next(Phase::kDrag);
      }
      break;
    case Phase::kDrag: {
      const double dx = drag_to_x_ - peg.p.x();
      pos = DeltaPosAction(world, Eigen::Vector3d(1.5 * dx, 0, 0.03 - tcp.p.z()), speed_);
      if (dx > -0.006) {
        tilt_dir_ = -axis.head<2>().normalized();
        pivot_ = (peg.p + LiftPegUpright::kHalfLength * axis).head<2>();
        next(Phase::kTilt);
      }
      break;
    }
    case Phase::kTilt: {
      const Eigen::Vector3d u = -axis;  // far end -> grasped end
      const Eigen::Vector2d& d = tilt_dir_;
      // Elevation of the grasped end above the far end, signed past vertical (beyond it the
      // grasped end lies on the far side, against d).
      const double elevation = std::atan2(u.z(), u.head<2>().dot(d));
      // Aim past vertical: the grip holds some torque, so the peg lags behind the TCP's circle.
      const double next_elev = std::min(elevation + tilt_rate_, M_PI / 2 + overshoot_);
      // The circle's centre is the far end's edge on the table as it is now, not where it was
      // at the grasp: the far end slides away (+x) a few cm while the peg turns, and a circle
      // about the old spot then stops short of vertical (the peg stalls at ~84 degrees).
      // Followed along the tilt direction only: sideways the TCP keeps the grasp's line.
      const Eigen::Vector3d end = peg.p + LiftPegUpright::kHalfLength * axis;
      const Eigen::Vector2d edge =
          end.head<2>() + LiftPegUpright::kHalfWidth * std::sin(elevation) * d;
      const Eigen::Vector2d centre = pivot_ + (edge - pivot_).dot(d) * d;
      // The grasp point sits on the peg's axis, half a width above the edge's line.
      const double along = LiftPegUpright::kHalfLength + grasp_offset_;
      const double r = std::hypot(along, LiftPegUpright::kHalfWidth);
      const double phi = next_elev + std::atan2(LiftPegUpright::kHalfWidth, along);
      Eigen::Vector3d target(centre.x() + r * std::cos(phi) * d.x(),
                             centre.y() + r * std::cos(phi) * d.y(), r * std::sin(phi));
      // Keep the pivot end on the table: if the grip turned the whole peg off the table, push
      // the TCP down by the peg's lowest point's height.
      const Eigen::Matrix3d rm = peg.q.toRotationMatrix();
      const double lowest = peg.p.z() - std::abs(rm(2, 0)) * LiftPegUpright::kHalfLength -
                            (std::abs(rm(2, 1)) + std::abs(rm(2, 2))) * LiftPegUpright::kHalfWidth;
      target.z() -= 1.5 * std::max(0.0, lowest - 0.001);
      pos = MoveToward(world, target, 0.1);
      if (std::abs(elevation - M_PI / 2) < 0.04 &&
          std::abs(peg.p.z() - LiftPegUpright::kHalfLength) < 0.004)
        next(Phase::kRelease);
      break;
    }
    case Phase::kRelease:
      gripper = kGripperOpenAction;
      if (phase_steps_ > 2) pos = DeltaPosAction(world, Eigen::Vector3d(0, 0, 0.03), 0.03);
      break;
  }
  // Otherwise keep the hand pointing straight down (the controller holds whatever it has).
  {
    const Eigen::Vector3d hz = tcp.q * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d c = hz.cross(-Eigen::Vector3d::UnitZ());
    const double tilt = std::atan2(c.norm(), hz.dot(-Eigen::Vector3d::UnitZ()));
    if (c.norm() > 1e-9) hand_rot = DeltaRotAction(world, c.normalized() * tilt, 0.1);
  }
  Eigen::VectorXd arm(6);
  arm << pos, hand_rot;
  return MakeAction(arm, gripper);
}

}  // namespace mtp::tasks
