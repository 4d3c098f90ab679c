// The Panda as a btMultiBody built from a RobotModel (URDF), with implicit PD drives and
// speculative joint limits (sim/deterministic_bullet.h). Internal to sim/: World owns one and hands
// it out as a Robot.
#pragma once

#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "sim/deterministic_bullet.h"
#include "sim/robot.h"
#include "sim/robot_model.h"
#include "sim/world.h"

class btMultiBodyDynamicsWorld;

namespace mtp::sim::internal {

// URDF links joined by fixed joints are merged into one Bullet body (as pybullet's
// URDF_MERGE_FIXED_LINKS): 1 fixed base + 9 moving bodies. Each Bullet body frame is its principal
// inertia frame; every URDF link keeps an offset into its body for poses.
class PandaRobot : public Robot {
 public:
  // Builds the multibody, its colliders, drives and limits in `world` (which must outlive it) and
  // puts the base at DefaultBasePose(). `dispatcher` is told to drop contacts on teleports.
  PandaRobot(const WorldConfig& cfg, btMultiBodyDynamicsWorld* world,
             CanonicalDispatcher* dispatcher, RobotModel model);
  ~PandaRobot() override;
  PandaRobot(const PandaRobot&) = delete;
  PandaRobot& operator=(const PandaRobot&) = delete;

  void SetBasePose(const Pose& base) override;
  Pose base_pose() const override { return base_; }

  void SetQpos(const Eigen::VectorXd& q) override;
  // Exact restore of positions, velocities, targets and drive warm-start impulses (WorldState),
  // 9 values each.
  void SetJointState(const double* q, const double* v, const double* targets,
                     const double* impulses);
  Eigen::VectorXd qpos() const override;
  Eigen::VectorXd qvel() const override;
  void SetDriveTargets(const Eigen::VectorXd& t) override;
  Eigen::VectorXd drive_targets() const override;
  // The drives' last impulses (N s), 9 values.
  Eigen::VectorXd drive_impulses() const;
  Eigen::VectorXd lower_limits() const override { return lower_; }
  Eigen::VectorXd upper_limits() const override { return upper_; }

  Pose tcp_pose() const override;
  int num_links() const override { return static_cast<int>(model_.links.size()); }
  const std::string& link_name(int i) const override { return model_.links.at(i).name; }
  int FindLink(const std::string& name) const override;
  Pose LinkPose(int i) const override;
  int left_finger_link() const override { return model_.left_finger_link; }
  int right_finger_link() const override { return model_.right_finger_link; }
  const Kinematics& kinematics() const override { return *kin_; }

  // --- used by World ---
  const RobotModel& model() const { return model_; }
  // Collider of the Bullet body that holds URDF link `link` (null if that body has no collision
  // geometry).
  const btCollisionObject* link_collider(int link) const {
    return body_collider_[link_body_.at(link)];
  }
  bool IsRobotCollider(const btCollisionObject* o) const;
  // Refreshes the cached link transforms and collider poses from the joint state.
  void UpdateKinematics();
  // Projects joints that the iterative solver let cross a limit (a light finger flung by the
  // flailing arm) back onto it, removing the velocity into the limit. Deterministic, and a no-op
  // in normal operation.
  void ProjectJointLimits();

 private:
  // Assigns each URDF link its body (link_body_, link_in_root_); returns each body's root link.
  std::vector<int> MergeFixedLinks();
  // Each body's merged mass and principal inertia diagonal, its frame (com_frame_) and the link
  // offsets into it (link_offset_).
  void ComputeBodyFrames(const std::vector<int>& body_root, std::vector<double>* mass,
                         std::vector<Eigen::Vector3d>* diag);
  // Creates the multibody (mb_) with its joints, adds it to the world and maps the dofs onto its
  // links (dof_mb_link_).
  void BuildMultiBody(const WorldConfig& cfg, const std::vector<int>& body_root,
                      const std::vector<double>& mass, const std::vector<Eigen::Vector3d>& diag);
  // A collider for each of the `num_bodies` bodies that has collision geometry: one compound
  // of its links' shapes.
  void AddColliders(const WorldConfig& cfg, int num_bodies);
  // A drive per dof and a limit per limited dof (lower_, upper_).
  void AddDrivesAndLimits(const WorldConfig& cfg);

  Eigen::Isometry3d LinkIso(int l) const;
  void CheckVector(const Eigen::VectorXd& v, const char* what) const;

  btMultiBodyDynamicsWorld* world_;
  CanonicalDispatcher* dispatcher_;
  RobotModel model_;
  std::unique_ptr<Kinematics> kin_;
  std::unique_ptr<btMultiBody> mb_;
  std::vector<int> link_body_;                   // URDF link -> body (0 = base)
  std::vector<Eigen::Isometry3d> link_in_root_;  // URDF link in its body's root link frame
  std::vector<Eigen::Isometry3d> com_frame_;     // body frame in its root link frame
  std::vector<Eigen::Isometry3d> link_offset_;   // URDF link in its body frame
  std::array<int, kDof> dof_mb_link_{};
  std::array<std::unique_ptr<ImplicitPdDrive>, kDof> drives_;
  std::vector<std::unique_ptr<SpeculativeJointLimit>> limits_;
  std::vector<std::unique_ptr<btCollisionShape>> child_shapes_;
  std::vector<std::unique_ptr<btCompoundShape>> compounds_;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders_;
  std::array<btCollisionObject*, 10> body_collider_{};
  Eigen::VectorXd lower_ = Eigen::VectorXd::Zero(kDof), upper_ = Eigen::VectorXd::Zero(kDof);
  Pose base_;
  btAlignedObjectArray<btQuaternion> scratch_q_;
  btAlignedObjectArray<btVector3> scratch_v_;
};

}  // namespace mtp::sim::internal
