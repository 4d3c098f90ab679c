// ManiSkill's controllers. An action is the arm part plus one gripper
// value, every entry clipped to [-1, 1] (pd_joint_pos: absolute targets, clipped to limits).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace mtp::sim {

class Robot;

class Controller {
 public:
  virtual ~Controller() = default;
  virtual const std::string& name() const = 0;
  virtual int action_dim() const = 0;
  // Called at episode start (after the robot is placed).
  virtual void Reset(Robot& robot) = 0;
  // Turns one action into drive targets on the robot. Throws InputError if the action has the
  // wrong length or a NaN/inf entry (message names the index and value).
  virtual void SetAction(const Eigen::VectorXd& action, Robot& robot) = 0;
};

// "pd_joint_delta_pos", "pd_joint_pos", "pd_ee_delta_pos", "pd_ee_delta_pose".
// Throws InputError listing the known modes for an unknown name.
std::unique_ptr<Controller> MakeController(const std::string& mode);
std::vector<std::string> ControllerModes();

}  // namespace mtp::sim
