#include "sim/controller.h"

#include <algorithm>
#include <cmath>

#include "common/config_fields.h"
#include "common/error.h"
#include "sim/kinematics.h"
#include "sim/robot.h"

namespace mtp::sim {
namespace {

constexpr double kJointDeltaScale = 0.1;       // rad per unit action
constexpr double kEePosScale = 0.1;            // m per unit action
constexpr double kEeRotScale = 0.1;            // rad per unit action
constexpr double kFingerTargetClosed = -0.01;  // m, finger target at action -1 (squeezes)
constexpr double kFingerTargetOpen = 0.04;     // m, finger target at action +1

// Throws InputError unless `a` has `dim` finite entries; returns it clipped to [-1, 1].
Eigen::VectorXd CheckAndClip(const Eigen::VectorXd& a, int dim, const std::string& mode) {
  if (a.size() != dim)
    throw InputError(
        Msg("action for control mode '", mode, "' must have ", dim, " values, got ", a.size()));
  for (int i = 0; i < dim; ++i)
    if (!std::isfinite(a[i]))
      throw InputError(Msg("action[", i, "] is ", a[i], " (must be finite)"));
  return a.cwiseMax(-1.0).cwiseMin(1.0);
}

double GripperTarget(double a) {
  return kFingerTargetClosed + (a + 1.0) * 0.5 * (kFingerTargetOpen - kFingerTargetClosed);
}

class ControllerBase : public Controller {
 public:
  ControllerBase(std::string name, int dim) : name_(std::move(name)), dim_(dim) {}
  const std::string& name() const override { return name_; }
  int action_dim() const override { return dim_; }
  void Reset(Robot&) override {}

 protected:
  // Sets arm targets (7) and the gripper target on both fingers.
  static void Apply(Robot& robot, const Eigen::Matrix<double, 7, 1>& arm, double gripper_action) {
    Eigen::VectorXd t(Robot::kDof);
    t.head<7>() = arm;
    t[7] = t[8] = GripperTarget(gripper_action);
    robot.SetDriveTargets(t);
  }
  std::string name_;
  int dim_;
};

// ManiSkill's pd_joint_delta_pos (use_target=False): targets = current qpos + 0.1 a, clipped to
// limits.
class JointDeltaPos : public ControllerBase {
 public:
  JointDeltaPos() : ControllerBase("pd_joint_delta_pos", 8) {}
  void SetAction(const Eigen::VectorXd& action, Robot& robot) override {
    Eigen::VectorXd a = CheckAndClip(action, dim_, name_);
    const Eigen::VectorXd q = robot.qpos(), lo = robot.lower_limits(), hi = robot.upper_limits();
    Eigen::Matrix<double, 7, 1> arm;
    for (int i = 0; i < 7; ++i) arm[i] = std::clamp(q[i] + kJointDeltaScale * a[i], lo[i], hi[i]);
    Apply(robot, arm, a[7]);
  }
};

// pd_joint_pos: absolute arm targets clipped to the joint limits; gripper in [-1, 1].
class JointPos : public ControllerBase {
 public:
  JointPos() : ControllerBase("pd_joint_pos", 8) {}
  void SetAction(const Eigen::VectorXd& action, Robot& robot) override {
    if (action.size() != dim_)
      throw InputError(Msg("action for control mode '", name_, "' must have ", dim_,
                           " values, got ", action.size()));
    for (int i = 0; i < dim_; ++i)
      if (!std::isfinite(action[i]))
        throw InputError(Msg("action[", i, "] is ", action[i], " (must be finite)"));
    const Eigen::VectorXd lo = robot.lower_limits(), hi = robot.upper_limits();
    Eigen::Matrix<double, 7, 1> arm;
    for (int i = 0; i < 7; ++i) arm[i] = std::clamp(action[i], lo[i], hi[i]);
    Apply(robot, arm, std::clamp(action[7], -1.0, 1.0));
  }
};

// pd_ee_delta_pos / pd_ee_delta_pose: the TCP target is the current TCP pose moved by 0.1 a (m)
// in the robot-base frame and (pose mode) rotated by the XYZ Euler delta 0.1 a (rad) about
// base-aligned axes at the TCP: R_target = Rx Ry Rz * R_current. Unlike ManiSkill we apply the
// rotation with its stated sign. IK from the current joints; on failure the previous targets stay
// (ManiSkill sets them to the current qpos; docs/physics.md).
class EeDelta : public ControllerBase {
 public:
  explicit EeDelta(bool rotation)
      : ControllerBase(rotation ? "pd_ee_delta_pose" : "pd_ee_delta_pos", rotation ? 7 : 4),
        rotation_(rotation) {}
  void SetAction(const Eigen::VectorXd& action, Robot& robot) override {
    Eigen::VectorXd a = CheckAndClip(action, dim_, name_);
    const Kinematics& kin = robot.kinematics();
    const Eigen::VectorXd q = robot.qpos();
    Pose target = kin.TcpPose(q);
    target.p += kEePosScale * a.head<3>();
    if (rotation_) {
      const Eigen::Matrix3d d = (Eigen::AngleAxisd(kEeRotScale * a[3], Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(kEeRotScale * a[4], Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(kEeRotScale * a[5], Eigen::Vector3d::UnitZ()))
                                    .toRotationMatrix();
      target.q = Eigen::Quaterniond(d * target.q.toRotationMatrix()).normalized();
    }
    Eigen::VectorXd solution;
    Eigen::Matrix<double, 7, 1> arm = robot.drive_targets().head<7>();
    if (kin.SolveIk(target, q, &solution)) arm = solution.head<7>();
    Apply(robot, arm, a[dim_ - 1]);
  }

 private:
  bool rotation_;
};

}  // namespace

std::vector<std::string> ControllerModes() {
  return {"pd_joint_delta_pos", "pd_joint_pos", "pd_ee_delta_pos", "pd_ee_delta_pose"};
}

std::unique_ptr<Controller> MakeController(const std::string& mode) {
  if (mode == "pd_joint_delta_pos") return std::make_unique<JointDeltaPos>();
  if (mode == "pd_joint_pos") return std::make_unique<JointPos>();
  if (mode == "pd_ee_delta_pos") return std::make_unique<EeDelta>(false);
  if (mode == "pd_ee_delta_pose") return std::make_unique<EeDelta>(true);
  throw InputError(UnknownName("control mode", mode, ControllerModes()));
}

}  // namespace mtp::sim
