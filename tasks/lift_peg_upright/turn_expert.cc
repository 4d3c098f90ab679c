#include "tasks/lift_peg_upright/turn_expert.h"

#include <algorithm>
#include <cmath>

#include "tasks/expert_util.h"

namespace mtp::tasks {

namespace {
constexpr double kMaxGraspX = 0.125;  // m; a hand pointing down reaches no further at the table
constexpr double kYaw = M_PI / 4;     // rad the hand yaws while it tips (see the header)
constexpr double kOvershoot = 0.1;    // rad the hand aims past vertical (the peg lags ~0.04)
constexpr double kClearance = 0.002;  // m, the peg's lowest point above the table while turning
constexpr double kRelease = 1.52;     // rad, the peg's elevation at which the fingers open
}  // namespace

void LiftPegTurnExpert::Reset(std::mt19937_64& rng) {
  phase_ = Phase::kReach;
  grasp_offset_ = Uniform(rng, 0.085, 0.095);
  lean_ = Uniform(rng, 0.15, 0.18);
  forward_x_ = Uniform(rng, 0.19, 0.22);
}

Eigen::VectorXd LiftPegTurnExpert::Act(const sim::World& world) {
  const sim::Pose peg = world.ActorPose(task_.peg());
  const sim::Pose tcp = world.robot().tcp_pose();
  const Eigen::Vector3d axis = peg.q * Eigen::Vector3d::UnitX();  // towards the grasped end
  const double elevation = std::asin(std::clamp(axis.z(), -1.0, 1.0));
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();
  Eigen::Quaterniond want_q = tcp.q;
  double gripper = kGripperClosedAction;
  switch (phase_) {
    case Phase::kReach: {
      const Eigen::Vector2d d = axis.head<2>().normalized();
      const double offset = std::clamp(kMaxGraspX - peg.p.x(), 0.03, grasp_offset_);
      const Eigen::Vector3d grasp(peg.p.x() + offset * d.x(), peg.p.y() + offset * d.y(),
                                  LiftPegUpright::kHalfWidth + 0.004);
      const double off = (tcp.p - grasp).head<2>().norm();
      // Above the peg's top until over the grasp point; twice the remaining distance is
      // commanded, as the controller achieves about 40% of a step.
      const Eigen::Vector3d target = grasp + Eigen::Vector3d(0, 0, std::min(0.06, 2.0 * off));
      pos = DeltaPosAction(world, 2.0 * (target - tcp.p), 0.17);
      const Eigen::Vector3d want_z(-std::sin(lean_) * d.x(), -std::sin(lean_) * d.y(),
                                   -std::cos(lean_));
      want_q = Eigen::Quaterniond::FromTwoVectors(tcp.q * Eigen::Vector3d::UnitZ(), want_z) * tcp.q;
      gripper = kGripperOpenAction;
      if (off < 0.006 && std::abs(tcp.p.z() - grasp.z()) < 0.005) {
        // The fingers close during the first turning step.
        dir_ = d;
        grasp_q_ = tcp.q;
        x0_ = tcp.p.head<2>().dot(dir_);
        phase_ = Phase::kTurn;
      }
      break;
    }
    case Phase::kTurn: {
      // The hand's turn since the grasp as a yaw psi about world z after a tip e about the
      // horizontal axis across dir_: R_hand = Rz(psi) R_across(-e) R_grasp.
      const Eigen::Vector3d d0(dir_.x(), dir_.y(), 0);
      const Eigen::Vector3d across(-dir_.y(), dir_.x(), 0);
      const Eigen::Vector3d v = (tcp.q * grasp_q_.inverse()) * d0;
      const double e_hand = std::asin(std::clamp(v.z(), -1.0, 1.0));
      const double psi = std::atan2(v.dot(across), v.dot(d0));
      // This step's rotation is (de sin psi, -de cos psi, dpsi) in world axes (to first order),
      // each component at most 0.1 rad.
      const double dpsi = std::clamp(kYaw - psi, -0.1, 0.1);
      const double de = 0.1 / std::max(std::abs(std::sin(psi)), std::abs(std::cos(psi)));
      const double e_to = std::min(e_hand + de, M_PI / 2 + kOvershoot);
      want_q = Eigen::AngleAxisd(psi + dpsi, Eigen::Vector3d::UnitZ()) *
               Eigen::AngleAxisd(-e_to, across) * grasp_q_;
      // Keep the peg's lowest point kClearance above the table, counting the rise of the
      // hanging end that this step's tip (~40% achieved) brings about the TCP.
      const Eigen::Matrix3d rm = peg.q.toRotationMatrix();
      const double lowest = peg.p.z() - std::abs(rm(2, 0)) * LiftPegUpright::kHalfLength -
                            (std::abs(rm(2, 1)) + std::abs(rm(2, 2))) * LiftPegUpright::kHalfWidth;
      const double along = (tcp.p - peg.p).dot(axis) + LiftPegUpright::kHalfLength;
      const double e_next = std::min(elevation + 0.4 * (e_to - e_hand), M_PI / 2);
      const double rise = along * (std::sin(e_next) - std::sin(elevation)) +
                          LiftPegUpright::kHalfWidth * (std::cos(e_next) - std::cos(elevation));
      const double dz = kClearance - lowest + rise;
      // Out along dir_ as the hand turns: pointing down, the wrist above a TCP beyond x ~ 0.17
      // is at the edge of the arm's reach and the IK fails.
      const double x_to = x0_ + (forward_x_ - x0_) * std::clamp(e_hand / 0.9, 0.0, 1.0);
      const double dx = std::clamp(x_to - tcp.p.head<2>().dot(dir_), -0.04, 0.04);
      pos = DeltaPosAction(world, Eigen::Vector3d(dx * dir_.x(), dx * dir_.y(), 2.5 * dz), 0.17);
      if (elevation >= kRelease && lowest < 0.004) phase_ = Phase::kRelease;
      break;
    }
    case Phase::kRelease:
      gripper = kGripperOpenAction;
      break;
  }
  // Per-component limits (0.1 rad each) are applied by the action clip.
  const Eigen::AngleAxisd err(want_q * tcp.q.inverse());
  Eigen::VectorXd arm(6);
  arm << pos, DeltaRotAction(world, err.axis() * err.angle(), 0.2);
  return MakeAction(arm, gripper);
}

}  // namespace mtp::tasks
