#include "sim/panda_robot.h"

#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "common/config_fields.h"
#include "common/error.h"
#include "sim/collision_groups.h"
#include "sim/kinematics.h"

namespace mtp::sim::internal {

PandaRobot::PandaRobot(const WorldConfig& cfg, btMultiBodyDynamicsWorld* world,
                       CanonicalDispatcher* dispatcher, RobotModel model)
    : world_(world), dispatcher_(dispatcher), model_(std::move(model)) {
  kin_ = std::make_unique<Kinematics>(model_);
  for (const auto& w : model_.warnings) spdlog::warn("robot URDF '{}': {}", model_.source, w);
  const std::vector<int> body_root = MergeFixedLinks();
  std::vector<double> mass;
  std::vector<Eigen::Vector3d> diag;
  ComputeBodyFrames(body_root, &mass, &diag);
  BuildMultiBody(cfg, body_root, mass, diag);
  AddColliders(cfg, static_cast<int>(body_root.size()));
  AddDrivesAndLimits(cfg);
  SetBasePose(DefaultBasePose());
}

std::vector<int> PandaRobot::MergeFixedLinks() {
  const int n = static_cast<int>(model_.links.size());
  link_body_.assign(n, -1);
  link_in_root_.assign(n, Eigen::Isometry3d::Identity());
  // Bodies: 0 = base (root link and what is fixed to it), then one per movable joint.
  std::vector<int> body_root{0};
  link_body_[0] = 0;
  for (int l = 1; l < n; ++l) {
    const auto& lk = model_.links[l];
    if (lk.joint != JointKind::kFixed) {
      link_body_[l] = static_cast<int>(body_root.size());
      body_root.push_back(l);
    } else {
      link_body_[l] = link_body_[lk.parent];
      link_in_root_[l] = link_in_root_[lk.parent] * lk.joint_origin;
    }
  }
  const int nb = static_cast<int>(body_root.size());
  MTP_CHECK(nb == 10, "expected 10 bodies, got ", nb);
  return body_root;
}

void PandaRobot::ComputeBodyFrames(const std::vector<int>& body_root, std::vector<double>* mass,
                                   std::vector<Eigen::Vector3d>* diag) {
  const int n = static_cast<int>(model_.links.size());
  const int nb = static_cast<int>(body_root.size());
  // Merged inertials in each body's root-link frame; body frame = principal frame at the COM.
  mass->assign(nb, 0.0);
  diag->resize(nb);
  com_frame_.assign(nb, Eigen::Isometry3d::Identity());
  for (int b = 0; b < nb; ++b) {
    double m = 0;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int l = 0; l < n; ++l)
      if (link_body_[l] == b && model_.links[l].mass > 0) {
        m += model_.links[l].mass;
        c += model_.links[l].mass * (link_in_root_[l] * model_.links[l].com);
      }
    Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
    if (m > 0) {
      c /= m;
      for (int l = 0; l < n; ++l) {
        const auto& lk = model_.links[l];
        if (link_body_[l] != b || lk.mass <= 0) continue;
        const Eigen::Matrix3d r = link_in_root_[l].linear();
        const Eigen::Vector3d d = link_in_root_[l] * lk.com - c;
        inertia += r * lk.inertia * r.transpose() +
                   lk.mass * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
      }
    } else {
      // A moving link without <inertial>: a small placeholder so the articulation is regular.
      m = 0.01;
      inertia = Eigen::Matrix3d::Identity() * 1e-5;
      if (b != 0)
        spdlog::warn("robot URDF '{}': body of link '{}' has no mass, using 0.01 kg", model_.source,
                     model_.links[body_root[b]].name);
    }
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    Eigen::Vector3d d = inertia.diagonal();
    const double off = inertia(0, 1) * inertia(0, 1) + inertia(0, 2) * inertia(0, 2) +
                       inertia(1, 2) * inertia(1, 2);
    if (off > 1e-24 * inertia.squaredNorm()) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(inertia);
      rot = es.eigenvectors();
      if (rot.determinant() < 0) rot.col(2) = -rot.col(2);
      d = es.eigenvalues();
    }
    (*mass)[b] = m;
    (*diag)[b] = d.cwiseMax(1e-9);
    com_frame_[b].linear() = rot;
    com_frame_[b].translation() = c;
  }
  for (int l = 0; l < n; ++l)
    link_offset_.push_back(com_frame_[link_body_[l]].inverse() * link_in_root_[l]);
}

void PandaRobot::BuildMultiBody(const WorldConfig& cfg, const std::vector<int>& body_root,
                                const std::vector<double>& mass,
                                const std::vector<Eigen::Vector3d>& diag) {
  const int nb = static_cast<int>(body_root.size());
  mb_ = std::make_unique<btMultiBody>(nb - 1, mass[0], ToBt(diag[0]), /*fixedBase=*/true,
                                      /*canSleep=*/false);
  for (int b = 1; b < nb; ++b) {
    const int l = body_root[b];
    const auto& lk = model_.links[l];
    const int pl = lk.parent;
    const int pb = link_body_[pl];
    const Eigen::Isometry3d joint_in_parent = link_in_root_[pl] * lk.joint_origin;
    const Eigen::Isometry3d in_a = com_frame_[pb].inverse() * joint_in_parent;
    const Eigen::Isometry3d in_b = com_frame_[b].inverse();
    const Eigen::Quaterniond rot_parent_to_this(in_b.linear() * in_a.linear().transpose());
    const Eigen::Vector3d axis = in_b.linear() * lk.axis;
    const Eigen::Vector3d parent_com_to_pivot = in_a.translation();
    const Eigen::Vector3d pivot_to_com = -in_b.translation();
    if (lk.joint == JointKind::kRevolute) {
      mb_->setupRevolute(b - 1, mass[b], ToBt(diag[b]), pb - 1, ToBt(rot_parent_to_this),
                         ToBt(axis), ToBt(parent_com_to_pivot), ToBt(pivot_to_com), true);
    } else {
      mb_->setupPrismatic(b - 1, mass[b], ToBt(diag[b]), pb - 1, ToBt(rot_parent_to_this),
                          ToBt(axis), ToBt(parent_com_to_pivot), ToBt(pivot_to_com), true);
    }
  }
  mb_->finalizeMultiDof();
  mb_->setLinearDamping(0);
  mb_->setAngularDamping(0);
  mb_->setHasSelfCollision(cfg.robot_self_collision);
  world_->addMultiBody(mb_.get());

  // Map our dof order onto Bullet link indices.
  for (int d = 0; d < kDof; ++d) dof_mb_link_[d] = link_body_[model_.dof_links[d]] - 1;
}

void PandaRobot::AddColliders(const WorldConfig& cfg, int num_bodies) {
  const int n = static_cast<int>(model_.links.size());
  for (int b = 0; b < num_bodies; ++b) {
    auto compound = std::make_unique<btCompoundShape>();
    bool finger = false;
    for (int l = 0; l < n; ++l) {
      if (link_body_[l] != b) continue;
      if (l == model_.left_finger_link || l == model_.right_finger_link) finger = true;
      for (const auto& cg : model_.links[l].collisions) {
        auto shape =
            MakeShape(cg.shape, cfg.contact_margin,
                      Msg("robot URDF '", model_.source, "' link '", model_.links[l].name, "'"));
        compound->addChildShape(ToBt(link_offset_[l] * cg.local.ToIsometry()), shape.get());
        child_shapes_.push_back(std::move(shape));
      }
    }
    if (compound->getNumChildShapes() == 0) continue;
    auto col = std::make_unique<btMultiBodyLinkCollider>(mb_.get(), b - 1);
    col->setCollisionShape(compound.get());
    col->setFriction(finger ? cfg.finger_friction : cfg.default_friction);
    // The finger pads' torsional patch radius (see TorsionalFriction in world.cc).
    col->setSpinningFriction(finger ? cfg.finger_patch_radius : 0.0);
    col->setRestitution(cfg.default_restitution);
    col->setActivationState(DISABLE_DEACTIVATION);
    int group = b == 0 ? kGroupRobotBase : kGroupRobot;
    int mask = b == 0 ? kGroupActor : (kGroupActor | kGroupStatic);
    if (cfg.robot_self_collision) mask |= kGroupRobot | (b == 0 ? 0 : kGroupRobotBase);
    if (b == 0) {
      mb_->setBaseCollider(col.get());
    } else {
      mb_->getLink(b - 1).m_collider = col.get();
    }
    world_->addCollisionObject(col.get(), group, mask);
    body_collider_[b] = col.get();
    compounds_.push_back(std::move(compound));
    colliders_.push_back(std::move(col));
  }
}

void PandaRobot::AddDrivesAndLimits(const WorldConfig& cfg) {
  for (int d = 0; d < kDof; ++d) {
    const int link = dof_mb_link_[d];
    const auto& lk = model_.links[model_.dof_links[d]];
    auto drive = std::make_unique<ImplicitPdDrive>(mb_.get(), link, cfg.drive_stiffness,
                                                   cfg.drive_damping, cfg.drive_force_limit);
    world_->addMultiBodyConstraint(drive.get());
    drives_[d] = std::move(drive);
    if (lk.lower > -1e8) {
      auto limit = std::make_unique<SpeculativeJointLimit>(mb_.get(), link, lk.lower, lk.upper);
      limit->setMaxAppliedImpulse(1e4);
      world_->addMultiBodyConstraint(limit.get());
      limits_.push_back(std::move(limit));
    }
    lower_[d] = lk.lower;
    upper_[d] = lk.upper;
  }
}

PandaRobot::~PandaRobot() {
  for (auto& d : drives_) world_->removeMultiBodyConstraint(d.get());
  for (auto& l : limits_) world_->removeMultiBodyConstraint(l.get());
  for (auto& c : colliders_) world_->removeCollisionObject(c.get());
  world_->removeMultiBody(mb_.get());
}

void PandaRobot::SetBasePose(const Pose& base) {
  base_ = Pose{base.p, base.q.normalized()};
  mb_->setBaseWorldTransform(ToBt(base_.ToIsometry() * com_frame_[0]));
  mb_->setBaseVel(btVector3(0, 0, 0));
  mb_->setBaseOmega(btVector3(0, 0, 0));
  UpdateKinematics();
  dispatcher_->RequestClear();  // a teleport invalidates persistent contacts
}

void PandaRobot::SetQpos(const Eigen::VectorXd& q) {
  CheckVector(q, "qpos");
  for (int d = 0; d < kDof; ++d) {
    mb_->setJointPos(dof_mb_link_[d], q[d]);
    mb_->setJointVel(dof_mb_link_[d], 0);
    drives_[d]->SetTarget(q[d]);
    drives_[d]->set_warm_impulse(0);  // a teleport starts the drives cold, like a fresh world
  }
  UpdateKinematics();
  dispatcher_->RequestClear();
}

void PandaRobot::SetJointState(const double* q, const double* v, const double* targets,
                               const double* impulses) {
  for (int d = 0; d < kDof; ++d) {
    mb_->setJointPos(dof_mb_link_[d], q[d]);
    mb_->setJointVel(dof_mb_link_[d], v[d]);
    drives_[d]->SetTarget(targets[d]);
    drives_[d]->set_warm_impulse(impulses[d]);
  }
  mb_->clearForcesAndTorques();
  UpdateKinematics();
}

Eigen::VectorXd PandaRobot::qpos() const {
  Eigen::VectorXd q(kDof);
  for (int d = 0; d < kDof; ++d) q[d] = mb_->getJointPos(dof_mb_link_[d]);
  return q;
}

Eigen::VectorXd PandaRobot::qvel() const {
  Eigen::VectorXd v(kDof);
  for (int d = 0; d < kDof; ++d) v[d] = mb_->getJointVel(dof_mb_link_[d]);
  return v;
}

void PandaRobot::SetDriveTargets(const Eigen::VectorXd& t) {
  CheckVector(t, "drive targets");
  for (int d = 0; d < kDof; ++d) drives_[d]->SetTarget(t[d]);
}

Eigen::VectorXd PandaRobot::drive_targets() const {
  Eigen::VectorXd t(kDof);
  for (int d = 0; d < kDof; ++d) t[d] = drives_[d]->target();
  return t;
}

Eigen::VectorXd PandaRobot::drive_impulses() const {
  Eigen::VectorXd t(kDof);
  for (int d = 0; d < kDof; ++d) t[d] = drives_[d]->warm_impulse();
  return t;
}

Pose PandaRobot::tcp_pose() const {
  return Pose::FromIsometry(LinkIso(model_.tcp_link) * model_.tcp_offset);
}

int PandaRobot::FindLink(const std::string& name) const {
  std::string n = name.rfind("panda/", 0) == 0 ? name.substr(6) : name;
  int i = model_.FindLink(n);
  if (i >= 0) return i;
  std::vector<std::string> known;
  for (const auto& l : model_.links) known.push_back(l.name);
  throw InputError(Msg("robot has no link '", name, "' (links: ", JoinNames(known), ")"));
}

Pose PandaRobot::LinkPose(int i) const { return Pose::FromIsometry(LinkIso(i)); }

bool PandaRobot::IsRobotCollider(const btCollisionObject* o) const {
  for (auto* c : body_collider_)
    if (c == o) return true;
  return false;
}

void PandaRobot::UpdateKinematics() {
  mb_->forwardKinematics(scratch_q_, scratch_v_);
  mb_->updateCollisionObjectWorldTransforms(scratch_q_, scratch_v_);
}

void PandaRobot::ProjectJointLimits() {
  for (int d = 0; d < kDof; ++d) {
    const int l = dof_mb_link_[d];
    const double q = mb_->getJointPos(l), v = mb_->getJointVel(l);
    if (q < lower_[d]) {
      mb_->setJointPos(l, lower_[d]);
      if (v < 0) mb_->setJointVel(l, 0);
    } else if (q > upper_[d]) {
      mb_->setJointPos(l, upper_[d]);
      if (v > 0) mb_->setJointVel(l, 0);
    }
  }
}

Eigen::Isometry3d PandaRobot::LinkIso(int l) const {
  const int b = link_body_.at(l);
  const btTransform t =
      b == 0 ? mb_->getBaseWorldTransform() : mb_->getLink(b - 1).m_cachedWorldTransform;
  return FromBt(t) * link_offset_[l];
}

void PandaRobot::CheckVector(const Eigen::VectorXd& v, const char* what) const {
  if (v.size() != kDof)
    throw InputError(Msg("robot ", what, " must have 9 values, got ", v.size()));
  for (int i = 0; i < kDof; ++i)
    if (!std::isfinite(v[i])) throw InputError(Msg("robot ", what, "[", i, "] is ", v[i]));
}

}  // namespace mtp::sim::internal
