#include "sim/world.h"

#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <map>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "sim/bullet_util.h"
#include "sim/kinematics.h"
#include "sim/robot_model.h"

namespace mtp::sim {

using internal::FromBt;
using internal::ToBt;

namespace {

// Collision groups: who may collide with whom is decided in the broadphase.
constexpr int kGroupActor = 1;
constexpr int kGroupStatic = 2;
constexpr int kGroupGround = 4;
constexpr int kGroupRobot = 8;
constexpr int kGroupRobotBase = 16;

// Table and ground.
constexpr double kTableXMin = -0.7245, kTableXMax = 0.4845, kTableHalfY = 1.209;
constexpr double kTableThickness = 0.9196;

// PhysX combines friction by averaging (ManiSkill's default); Bullet multiplies by default.
btScalar AverageFriction(const btCollisionObject* a, const btCollisionObject* b) {
  return 0.5 * (a->getFriction() + b->getFriction());
}

}  // namespace

void WorldConfig::Describe(ConfigFields* f) {
  f->Add("sim_freq", &sim_freq);
  f->Add("control_substeps", &control_substeps);
  f->Add("internal_substeps", &internal_substeps);
  f->Add("solver_iterations", &solver_iterations);
  f->Add("contact_margin", &contact_margin);
  f->Add("gravity", &gravity);
  f->Add("default_friction", &default_friction);
  f->Add("default_restitution", &default_restitution);
  f->Add("robot_urdf", &robot_urdf);
  f->Add("drive_stiffness", &drive_stiffness);
  f->Add("drive_damping", &drive_damping);
  f->Add("drive_force_limit", &drive_force_limit);
  f->Add("finger_friction", &finger_friction);
  f->Add("robot_self_collision", &robot_self_collision);
}

void WorldConfig::Validate() const {
  Require(sim_freq > 0 && std::isfinite(sim_freq), "world.sim_freq", "> 0", sim_freq);
  Require(control_substeps >= 1, "world.control_substeps", ">= 1", control_substeps);
  Require(internal_substeps >= 1 && internal_substeps <= 100, "world.internal_substeps",
          "in [1, 100]", internal_substeps);
  Require(solver_iterations >= 1 && solver_iterations <= 10000, "world.solver_iterations",
          "in [1, 10000]", solver_iterations);
  Require(contact_margin > 0 && contact_margin <= 0.01, "world.contact_margin", "in (0, 0.01] m",
          contact_margin);
  Require(std::isfinite(gravity), "world.gravity", "finite", gravity);
  Require(default_friction >= 0, "world.default_friction", ">= 0", default_friction);
  Require(default_restitution >= 0 && default_restitution <= 1, "world.default_restitution",
          "in [0, 1]", default_restitution);
  Require(drive_stiffness >= 0, "world.drive_stiffness", ">= 0", drive_stiffness);
  Require(drive_damping >= 0, "world.drive_damping", ">= 0", drive_damping);
  Require(drive_stiffness + drive_damping > 0, "world.drive_damping", "> 0 when stiffness is 0",
          drive_damping);
  Require(drive_force_limit > 0, "world.drive_force_limit", "> 0", drive_force_limit);
  Require(finger_friction >= 0, "world.finger_friction", ">= 0", finger_friction);
}

// ------------------------------------------------------------------------------------------------
// The Panda as a btMultiBody. URDF links joined by fixed joints are merged into one Bullet body
// (as pybullet's URDF_MERGE_FIXED_LINKS): 1 fixed base + 9 moving bodies. Each Bullet body frame is
// its principal inertia frame; every URDF link keeps an offset into its body for poses.
class PandaRobot : public Robot {
 public:
  PandaRobot(const WorldConfig& cfg, btMultiBodyDynamicsWorld* world,
             internal::CanonicalDispatcher* dispatcher, RobotModel model)
      : world_(world), dispatcher_(dispatcher), model_(std::move(model)) {
    kin_ = std::make_unique<Kinematics>(model_);
    for (const auto& w : model_.warnings) spdlog::warn("robot URDF '{}': {}", model_.source, w);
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
    // Merged inertials in each body's root-link frame; body frame = principal frame at the COM.
    std::vector<double> mass(nb, 0);
    std::vector<Eigen::Vector3d> diag(nb);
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
          spdlog::warn("robot URDF '{}': body of link '{}' has no mass, using 0.01 kg",
                       model_.source, model_.links[body_root[b]].name);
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
      mass[b] = m;
      diag[b] = d.cwiseMax(1e-9);
      com_frame_[b].linear() = rot;
      com_frame_[b].translation() = c;
    }
    for (int l = 0; l < n; ++l)
      link_offset_.push_back(com_frame_[link_body_[l]].inverse() * link_in_root_[l]);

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

    // Colliders: one compound per body.
    for (int b = 0; b < nb; ++b) {
      auto compound = std::make_unique<btCompoundShape>();
      bool finger = false;
      for (int l = 0; l < n; ++l) {
        if (link_body_[l] != b) continue;
        if (l == model_.left_finger_link || l == model_.right_finger_link) finger = true;
        for (const auto& cg : model_.links[l].collisions) {
          auto shape = internal::MakeShape(
              cg.shape, cfg.contact_margin,
              Msg("robot URDF '", model_.source, "' link '", model_.links[l].name, "'"));
          compound->addChildShape(ToBt(link_offset_[l] * cg.local.ToIsometry()), shape.get());
          child_shapes_.push_back(std::move(shape));
        }
      }
      if (compound->getNumChildShapes() == 0) continue;
      auto col = std::make_unique<btMultiBodyLinkCollider>(mb_.get(), b - 1);
      col->setCollisionShape(compound.get());
      col->setFriction(finger ? cfg.finger_friction : cfg.default_friction);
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

    // Drives and limits.
    for (int d = 0; d < kDof; ++d) {
      const int link = dof_mb_link_[d];
      const auto& lk = model_.links[model_.dof_links[d]];
      auto drive = std::make_unique<internal::ImplicitPdDrive>(
          mb_.get(), link, cfg.drive_stiffness, cfg.drive_damping, cfg.drive_force_limit);
      world_->addMultiBodyConstraint(drive.get());
      drives_[d] = std::move(drive);
      if (lk.lower > -1e8) {
        auto limit =
            std::make_unique<internal::SpeculativeJointLimit>(mb_.get(), link, lk.lower, lk.upper);
        limit->setMaxAppliedImpulse(1e4);
        world_->addMultiBodyConstraint(limit.get());
        limits_.push_back(std::move(limit));
      }
      lower_[d] = lk.lower;
      upper_[d] = lk.upper;
    }
    SetBasePose(DefaultBasePose());
  }

  ~PandaRobot() override {
    for (auto& d : drives_) world_->removeMultiBodyConstraint(d.get());
    for (auto& l : limits_) world_->removeMultiBodyConstraint(l.get());
    for (auto& c : colliders_) world_->removeCollisionObject(c.get());
    world_->removeMultiBody(mb_.get());
  }

  void SetBasePose(const Pose& base) override {
    base_ = Pose{base.p, base.q.normalized()};
    mb_->setBaseWorldTransform(ToBt(base_.ToIsometry() * com_frame_[0]));
    mb_->setBaseVel(btVector3(0, 0, 0));
    mb_->setBaseOmega(btVector3(0, 0, 0));
    UpdateKinematics();
    dispatcher_->RequestClear();  // a teleport invalidates persistent contacts
  }
  Pose base_pose() const override { return base_; }

  void SetQpos(const Eigen::VectorXd& q) override {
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
  // Exact restore of positions, velocities and targets (WorldState).
  void SetJointState(const double* q, const double* v, const double* targets,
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
  Eigen::VectorXd qpos() const override {
    Eigen::VectorXd q(kDof);
    for (int d = 0; d < kDof; ++d) q[d] = mb_->getJointPos(dof_mb_link_[d]);
    return q;
  }
  Eigen::VectorXd qvel() const override {
    Eigen::VectorXd v(kDof);
    for (int d = 0; d < kDof; ++d) v[d] = mb_->getJointVel(dof_mb_link_[d]);
    return v;
  }
  void SetDriveTargets(const Eigen::VectorXd& t) override {
    CheckVector(t, "drive targets");
    for (int d = 0; d < kDof; ++d) drives_[d]->SetTarget(t[d]);
  }
  Eigen::VectorXd drive_targets() const override {
    Eigen::VectorXd t(kDof);
    for (int d = 0; d < kDof; ++d) t[d] = drives_[d]->target();
    return t;
  }
  Eigen::VectorXd drive_impulses() const {
    Eigen::VectorXd t(kDof);
    for (int d = 0; d < kDof; ++d) t[d] = drives_[d]->warm_impulse();
    return t;
  }
  Eigen::VectorXd lower_limits() const override { return lower_; }
  Eigen::VectorXd upper_limits() const override { return upper_; }

  Pose tcp_pose() const override {
    return Pose::FromIsometry(LinkIso(model_.tcp_link) * model_.tcp_offset);
  }
  int num_links() const override { return static_cast<int>(model_.links.size()); }
  const std::string& link_name(int i) const override { return model_.links.at(i).name; }
  int FindLink(const std::string& name) const override {
    std::string n = name.rfind("panda/", 0) == 0 ? name.substr(6) : name;
    int i = model_.FindLink(n);
    if (i >= 0) return i;
    std::vector<std::string> known;
    for (const auto& l : model_.links) known.push_back(l.name);
    throw InputError(Msg("robot has no link '", name, "' (links: ", JoinNames(known), ")"));
  }
  Pose LinkPose(int i) const override { return Pose::FromIsometry(LinkIso(i)); }
  int left_finger_link() const override { return model_.left_finger_link; }
  int right_finger_link() const override { return model_.right_finger_link; }
  const Kinematics& kinematics() const override { return *kin_; }

  // --- used by World ---
  const RobotModel& model() const { return model_; }
  const btCollisionObject* link_collider(int link) const {
    return body_collider_[link_body_.at(link)];
  }
  bool IsRobotCollider(const btCollisionObject* o) const {
    for (auto* c : body_collider_)
      if (c == o) return true;
    return false;
  }
  // Refreshes the cached link transforms and collider poses from the joint state.
  void UpdateKinematics() {
    mb_->forwardKinematics(scratch_q_, scratch_v_);
    mb_->updateCollisionObjectWorldTransforms(scratch_q_, scratch_v_);
  }
  // Projects joints that the iterative solver let cross a limit (a light finger flung by the
  // flailing arm) back onto it, removing the velocity into the limit. Deterministic, and a no-op
  // in normal operation.
  void ProjectJointLimits() {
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

 private:
  Eigen::Isometry3d LinkIso(int l) const {
    const int b = link_body_.at(l);
    const btTransform t =
        b == 0 ? mb_->getBaseWorldTransform() : mb_->getLink(b - 1).m_cachedWorldTransform;
    return FromBt(t) * link_offset_[l];
  }
  void CheckVector(const Eigen::VectorXd& v, const char* what) const {
    if (v.size() != kDof)
      throw InputError(Msg("robot ", what, " must have 9 values, got ", v.size()));
    for (int i = 0; i < kDof; ++i)
      if (!std::isfinite(v[i])) throw InputError(Msg("robot ", what, "[", i, "] is ", v[i]));
  }

  btMultiBodyDynamicsWorld* world_;
  internal::CanonicalDispatcher* dispatcher_;
  RobotModel model_;
  std::unique_ptr<Kinematics> kin_;
  std::unique_ptr<btMultiBody> mb_;
  std::vector<int> link_body_;                   // URDF link -> body (0 = base)
  std::vector<Eigen::Isometry3d> link_in_root_;  // URDF link in its body's root link frame
  std::vector<Eigen::Isometry3d> com_frame_;     // body frame in its root link frame
  std::vector<Eigen::Isometry3d> link_offset_;   // URDF link in its body frame
  std::array<int, kDof> dof_mb_link_{};
  std::array<std::unique_ptr<internal::ImplicitPdDrive>, kDof> drives_;
  std::vector<std::unique_ptr<internal::SpeculativeJointLimit>> limits_;
  std::vector<std::unique_ptr<btCollisionShape>> child_shapes_;
  std::vector<std::unique_ptr<btCompoundShape>> compounds_;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders_;
  std::array<btCollisionObject*, 10> body_collider_{};
  Eigen::VectorXd lower_ = Eigen::VectorXd::Zero(kDof), upper_ = Eigen::VectorXd::Zero(kDof);
  Pose base_;
  btAlignedObjectArray<btQuaternion> scratch_q_;
  btAlignedObjectArray<btVector3> scratch_v_;
};

// ------------------------------------------------------------------------------------------------

struct ActorRecord {
  ActorSpec spec;
  double mass = 0;
  std::unique_ptr<btCollisionShape> shape;
  std::unique_ptr<btRigidBody> body;  // null for visual-only actors
  // Orientation as the canonical quaternion: after every step the body's basis is rebuilt from
  // it, so a saved (wxyz) state restores the exact same basis.
  btQuaternion q{0, 0, 0, 1};
  Pose pose;  // visual-only actors
};

struct World::Impl {
  WorldConfig cfg;
  btDefaultCollisionConfiguration collision_config;
  internal::CompleteBoxBoxAlgorithm::CreateFunc box_box_cf;
  std::unique_ptr<internal::CanonicalDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<internal::CanonicalSolver> solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btCollisionShape> table_shape, ground_shape;
  std::unique_ptr<btRigidBody> table, ground;
  std::unique_ptr<PandaRobot> robot;
  std::vector<ActorRecord> actors;
  double time = 0;
  double substep = 0.01;
  mutable SceneDescription scene;
  mutable bool scene_dirty = true;

  void BuildScene() const;
  void SetBodyPose(ActorRecord& a, const btVector3& p, const btQuaternion& q) {
    btQuaternion qn = q.normalized();
    a.q = qn;
    btTransform t(qn, p);
    a.body->setCenterOfMassTransform(t);
    a.body->setInterpolationWorldTransform(t);
  }
};

World::World(const WorldConfig& config) : impl_(std::make_unique<Impl>()) {
  config.Validate();
  Impl& w = *impl_;
  w.cfg = config;
  gCalculateCombinedFrictionCallback = &AverageFriction;
  w.dispatcher = std::make_unique<internal::CanonicalDispatcher>(&w.collision_config);
  w.dispatcher->registerCollisionCreateFunc(BOX_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE,
                                            &w.box_box_cf);
  w.dispatcher->SetFreshEveryStep(true);
  w.broadphase = std::make_unique<btDbvtBroadphase>();
  w.solver = std::make_unique<internal::CanonicalSolver>();
  w.world = std::make_unique<btMultiBodyDynamicsWorld>(w.dispatcher.get(), w.broadphase.get(),
                                                       w.solver.get(), &w.collision_config);
  // World gravity stays zero so the robot links feel none (ManiSkill disables it on the robot);
  // each actor gets its own gravity instead.
  w.world->setGravity(btVector3(0, 0, 0));
  btContactSolverInfo& si = w.world->getSolverInfo();
  si.m_numIterations = config.solver_iterations;
  si.m_solverMode = SOLVER_SIMD | SOLVER_USE_2_FRICTION_DIRECTIONS | SOLVER_USE_WARMSTARTING;
  si.m_splitImpulse = true;
  // Batch all islands into one solver call (CanonicalSolver orders it).
  si.m_minimumSolverBatchSize = 1 << 30;
  // Stop iterating once the impulse updates are negligible (sum of squared impulse changes,
  // (N s)^2); deterministic, and most steps converge long before solver_iterations.
  si.m_leastSquaresResidualThreshold = 1e-14;
  w.substep = 1.0 / (config.sim_freq * config.internal_substeps);

  // Table: static box with its top face at z = 0.
  const btVector3 half(0.5 * (kTableXMax - kTableXMin), kTableHalfY, 0.5 * kTableThickness);
  w.table_shape = std::make_unique<btBoxShape>(half);
  w.table_shape->setMargin(config.contact_margin);
  {
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, w.table_shape.get());
    ci.m_startWorldTransform.setOrigin(
        btVector3(0.5 * (kTableXMax + kTableXMin), 0, -0.5 * kTableThickness));
    ci.m_friction = config.default_friction;
    ci.m_restitution = config.default_restitution;
    w.table = std::make_unique<btRigidBody>(ci);
    w.world->addRigidBody(w.table.get(), kGroupStatic, kGroupActor | kGroupRobot);
  }
  w.ground_shape = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0);
  {
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, w.ground_shape.get());
    ci.m_startWorldTransform.setOrigin(btVector3(0, 0, -kTableThickness));
    ci.m_friction = config.default_friction;
    ci.m_restitution = config.default_restitution;
    w.ground = std::make_unique<btRigidBody>(ci);
    w.world->addRigidBody(w.ground.get(), kGroupGround, kGroupActor);
  }
  const std::string urdf =
      config.robot_urdf.empty() ? AssetPath("robots/panda/panda.urdf") : config.robot_urdf;
  w.robot =
      std::make_unique<PandaRobot>(config, w.world.get(), w.dispatcher.get(), LoadRobotModel(urdf));
  w.robot->SetQpos(RestQpos());
  w.solver->SetConstraintOrder(w.world.get());
}

World::~World() {
  Impl& w = *impl_;
  for (auto& a : w.actors)
    if (a.body) w.world->removeRigidBody(a.body.get());
  w.robot.reset();
  w.world->removeRigidBody(w.table.get());
  w.world->removeRigidBody(w.ground.get());
  w.world.reset();
}

const WorldConfig& World::config() const { return impl_->cfg; }

ActorId World::AddActor(const ActorSpec& spec) {
  Impl& w = *impl_;
  const std::string where = Msg("actor '", spec.name, "'");
  if (spec.name.empty()) throw InputError("actor name must not be empty");
  for (const auto& a : w.actors)
    if (a.spec.name == spec.name) throw InputError(Msg(where, ": duplicate actor name"));
  if (!(spec.friction >= 0))
    throw InputError(Msg(where, ": friction must be >= 0, got ", spec.friction));
  if (!(spec.restitution >= 0 && spec.restitution <= 1))
    throw InputError(Msg(where, ": restitution must be in [0, 1], got ", spec.restitution));
  if (!spec.pose.p.allFinite() || !spec.pose.q.coeffs().allFinite() || spec.pose.q.norm() < 1e-9)
    throw InputError(Msg(where, ": pose is not finite"));
  ActorRecord rec;
  rec.spec = spec;
  rec.pose = Pose{spec.pose.p, spec.pose.q.normalized()};
  rec.q = ToBt(rec.pose.q);
  if (spec.type != BodyType::kVisualOnly) {
    rec.shape = internal::MakeShape(spec.shape, w.cfg.contact_margin, where);
    double mass = 0;
    btVector3 inertia(0, 0, 0);
    if (spec.type == BodyType::kDynamic) {
      if (!(spec.density > 0))
        throw InputError(Msg(where, ": density must be > 0, got ", spec.density));
      mass = spec.density * internal::ShapeVolume(spec.shape, where);
      if (!(mass > 0)) throw InputError(Msg(where, ": has zero volume"));
      rec.shape->calculateLocalInertia(mass, inertia);
    }
    btRigidBody::btRigidBodyConstructionInfo ci(mass, nullptr, rec.shape.get(), inertia);
    ci.m_startWorldTransform = btTransform(rec.q, ToBt(rec.pose.p));
    ci.m_friction = spec.friction;
    ci.m_restitution = spec.restitution;
    rec.body = std::make_unique<btRigidBody>(ci);
    rec.mass = mass;
    int group = kGroupActor,
        mask = kGroupActor | kGroupStatic | kGroupGround | kGroupRobot | kGroupRobotBase;
    if (spec.type == BodyType::kKinematic) {
      rec.body->setCollisionFlags(rec.body->getCollisionFlags() |
                                  btCollisionObject::CF_KINEMATIC_OBJECT);
    } else if (spec.type == BodyType::kStatic) {
      group = kGroupStatic;
      mask = kGroupActor | kGroupRobot;
    }
    rec.body->setActivationState(DISABLE_DEACTIVATION);
    w.world->addRigidBody(rec.body.get(), group, mask);
    // After addRigidBody (which copies the world's zero gravity into the body).
    if (spec.type == BodyType::kDynamic) rec.body->setGravity(btVector3(0, 0, w.cfg.gravity));
  }
  w.actors.push_back(std::move(rec));
  w.scene_dirty = true;
  return static_cast<ActorId>(w.actors.size() - 1);
}

ActorId World::FindActor(const std::string& name) const {
  std::vector<std::string> known;
  for (size_t i = 0; i < impl_->actors.size(); ++i) {
    if (impl_->actors[i].spec.name == name) return static_cast<ActorId>(i);
    known.push_back(impl_->actors[i].spec.name);
  }
  throw InputError(
      Msg("no actor named '", name, "' (actors: ", known.empty() ? "none" : JoinNames(known), ")"));
}

int World::num_actors() const { return static_cast<int>(impl_->actors.size()); }
const std::string& World::actor_name(ActorId id) const { return impl_->actors.at(id).spec.name; }
double World::actor_mass(ActorId id) const { return impl_->actors.at(id).mass; }

Pose World::ActorPose(ActorId id) const {
  const ActorRecord& a = impl_->actors.at(id);
  if (!a.body) return a.pose;
  return Pose{FromBt(a.body->getWorldTransform().getOrigin()), FromBt(a.q)};
}

Eigen::Vector3d World::ActorLinearVelocity(ActorId id) const {
  const ActorRecord& a = impl_->actors.at(id);
  return a.body ? FromBt(a.body->getLinearVelocity()) : Eigen::Vector3d::Zero();
}

Eigen::Vector3d World::ActorAngularVelocity(ActorId id) const {
  const ActorRecord& a = impl_->actors.at(id);
  return a.body ? FromBt(a.body->getAngularVelocity()) : Eigen::Vector3d::Zero();
}

void World::SetActorPose(ActorId id, const Pose& pose) {
  ActorRecord& a = impl_->actors.at(id);
  if (!pose.p.allFinite() || !pose.q.coeffs().allFinite() || pose.q.norm() < 1e-9)
    throw InputError(Msg("actor '", a.spec.name, "': pose is not finite"));
  a.pose = Pose{pose.p, pose.q.normalized()};
  if (!a.body) return;
  impl_->SetBodyPose(a, ToBt(pose.p), ToBt(pose.q));
  if (a.spec.type == BodyType::kDynamic) {
    a.body->setLinearVelocity(btVector3(0, 0, 0));
    a.body->setAngularVelocity(btVector3(0, 0, 0));
  }
  a.body->activate(true);
  impl_->dispatcher->RequestClear();
}

void World::SetActorVelocity(ActorId id, const Eigen::Vector3d& linear,
                             const Eigen::Vector3d& angular) {
  ActorRecord& a = impl_->actors.at(id);
  if (!linear.allFinite() || !angular.allFinite())
    throw InputError(Msg("actor '", a.spec.name, "': velocity is not finite"));
  if (!a.body) return;
  a.body->setLinearVelocity(ToBt(linear));
  a.body->setAngularVelocity(ToBt(angular));
  a.body->activate(true);
  impl_->dispatcher->RequestClear();
}

Robot& World::robot() { return *impl_->robot; }
const Robot& World::robot() const { return *impl_->robot; }

void World::StepPhysics() {
  Impl& w = *impl_;
  for (int i = 0; i < w.cfg.internal_substeps; ++i) {
    if (i > 0) w.robot->ProjectJointLimits();
    w.world->stepSimulation(w.substep, 0, w.substep);
    for (auto& a : w.actors) {
      if (!a.body || a.spec.type != BodyType::kDynamic) continue;
      const btTransform& t = a.body->getWorldTransform();
      w.SetBodyPose(a, t.getOrigin(), t.getRotation());
    }
  }
  w.robot->ProjectJointLimits();
  w.robot->UpdateKinematics();
  w.time += 1.0 / w.cfg.sim_freq;
}

void World::StepControl() {
  for (int i = 0; i < impl_->cfg.control_substeps; ++i) StepPhysics();
}

double World::time() const { return impl_->time; }

WorldState World::GetState() const {
  const Impl& w = *impl_;
  WorldState s;
  s.actors.resize(w.actors.size());
  for (size_t i = 0; i < w.actors.size(); ++i) {
    const ActorRecord& a = w.actors[i];
    auto& v = s.actors[i];
    Pose p = ActorPose(static_cast<ActorId>(i));
    Eigen::Vector3d lin = ActorLinearVelocity(static_cast<ActorId>(i));
    Eigen::Vector3d ang = ActorAngularVelocity(static_cast<ActorId>(i));
    const btQuaternion q = a.body ? a.q : ToBt(a.pose.q);
    v = {p.p.x(), p.p.y(), p.p.z(), q.w(),   q.x(),   q.y(),  q.z(),
         lin.x(), lin.y(), lin.z(), ang.x(), ang.y(), ang.z()};
  }
  const Pose base = w.robot->base_pose();
  auto base_arr = base.ToArray();
  for (int i = 0; i < 7; ++i) s.robot[i] = base_arr[i];
  for (int i = 7; i < 13; ++i) s.robot[i] = 0;  // fixed base
  Eigen::VectorXd q = w.robot->qpos(), v = w.robot->qvel(), t = w.robot->drive_targets();
  Eigen::VectorXd imp = w.robot->drive_impulses();
  for (int i = 0; i < 9; ++i) {
    s.robot[13 + i] = q[i];
    s.robot[22 + i] = v[i];
    s.drive_targets[i] = t[i];
    s.drive_impulses[i] = imp[i];
  }
  return s;
}

void World::SetState(const WorldState& s) {
  Impl& w = *impl_;
  if (s.actors.size() != w.actors.size())
    throw InputError(
        Msg("world state has ", s.actors.size(), " actors, the world has ", w.actors.size()));
  for (size_t i = 0; i < s.actors.size(); ++i)
    for (int k = 0; k < 13; ++k)
      if (!std::isfinite(s.actors[i][k]))
        throw InputError(Msg("world state actor '", w.actors[i].spec.name, "' value ", k, " is ",
                             s.actors[i][k]));
  for (int k = 0; k < 31; ++k)
    if (!std::isfinite(s.robot[k]))
      throw InputError(Msg("world state robot value ", k, " is ", s.robot[k]));
  for (int k = 0; k < 9; ++k)
    if (!std::isfinite(s.drive_targets[k]) || !std::isfinite(s.drive_impulses[k]))
      throw InputError(Msg("world state drive target/impulse ", k, " is not finite"));
  for (size_t i = 0; i < s.actors.size(); ++i) {
    ActorRecord& a = w.actors[i];
    const auto& v = s.actors[i];
    const btQuaternion q(v[4], v[5], v[6], v[3]);
    a.pose = Pose{Eigen::Vector3d(v[0], v[1], v[2]), FromBt(q).normalized()};
    if (!a.body) continue;
    a.body->setLinearVelocity(btVector3(v[7], v[8], v[9]));
    a.body->setAngularVelocity(btVector3(v[10], v[11], v[12]));
    w.SetBodyPose(a, btVector3(v[0], v[1], v[2]), q);
    a.body->clearForces();
    if (a.spec.type == BodyType::kDynamic) a.body->setGravity(btVector3(0, 0, w.cfg.gravity));
  }
  const Pose base{Eigen::Vector3d(s.robot[0], s.robot[1], s.robot[2]),
                  Eigen::Quaterniond(s.robot[3], s.robot[4], s.robot[5], s.robot[6])};
  w.robot->SetBasePose(base);
  w.robot->SetJointState(&s.robot[13], &s.robot[22], s.drive_targets.data(),
                         s.drive_impulses.data());
  // Contact caches (persistent points, warm-start impulses) are dropped, so the restored world
  // steps exactly like a freshly built world in this state.
  w.dispatcher->ClearNow(w.world->getBroadphase()->getOverlappingPairCache());
  w.time = 0;
}

std::vector<ContactPoint> World::ContactsActorLink(ActorId actor, int link_index) const {
  const Impl& w = *impl_;
  std::vector<ContactPoint> out;
  const btRigidBody* a = w.actors.at(actor).body.get();
  if (!a) return out;
  if (link_index < 0 || link_index >= w.robot->num_links())
    throw InputError(Msg("robot link index ", link_index, " out of range"));
  const btCollisionObject* l = w.robot->link_collider(link_index);
  if (!l) return out;
  for (int m = 0; m < w.dispatcher->getNumManifolds(); ++m) {
    const btPersistentManifold* pm = w.dispatcher->getManifoldByIndexInternal(m);
    const bool ab = pm->getBody0() == a && pm->getBody1() == l;
    const bool ba = pm->getBody0() == l && pm->getBody1() == a;
    if (!ab && !ba) continue;
    for (int c = 0; c < pm->getNumContacts(); ++c) {
      const btManifoldPoint& pt = pm->getContactPoint(c);
      if (pt.getDistance() > 1e-3) continue;  // speculative points that did not touch
      ContactPoint cp;
      // We report b = the robot link: the normal points from the link towards the actor.
      cp.position_world = FromBt(ba ? pt.getPositionWorldOnA() : pt.getPositionWorldOnB());
      Eigen::Vector3d n = FromBt(pt.m_normalWorldOnB);  // from body1 towards body0
      cp.normal_on_b = ab ? n : Eigen::Vector3d(-n);
      cp.normal_force = pt.getAppliedImpulse() / w.substep;
      out.push_back(cp);
    }
  }
  return out;
}

bool World::ActorTouchesRobot(ActorId actor) const {
  const Impl& w = *impl_;
  const btRigidBody* a = w.actors.at(actor).body.get();
  if (!a) return false;
  for (int m = 0; m < w.dispatcher->getNumManifolds(); ++m) {
    const btPersistentManifold* pm = w.dispatcher->getManifoldByIndexInternal(m);
    const btCollisionObject* other = nullptr;
    if (pm->getBody0() == a)
      other = pm->getBody1();
    else if (pm->getBody1() == a)
      other = pm->getBody0();
    if (!other || !w.robot->IsRobotCollider(other)) continue;
    for (int c = 0; c < pm->getNumContacts(); ++c)
      if (pm->getContactPoint(c).getDistance() <= 1e-3) return true;
  }
  return false;
}

void World::Impl::BuildScene() const {
  scene.bodies.clear();
  int seg = 1;
  {
    SceneBody b;
    b.name = "table";
    b.segmentation_id = seg++;
    VisualGeom g;
    g.shape.type = ShapeType::kBox;
    g.shape.size =
        Eigen::Vector3d(0.5 * (kTableXMax - kTableXMin), kTableHalfY, 0.5 * kTableThickness);
    g.color = Color{0.82, 0.66, 0.47, 1};
    g.texture = "wood";
    b.geoms.push_back(g);
    scene.bodies.push_back(b);
  }
  {
    SceneBody b;
    b.name = "ground";
    b.segmentation_id = seg++;
    VisualGeom g;
    g.shape.type = ShapeType::kPlane;
    g.color = Color{0.5, 0.5, 0.5, 1};
    g.texture = "ground";
    b.geoms.push_back(g);
    scene.bodies.push_back(b);
  }
  const RobotModel& m = robot->model();
  for (const auto& l : m.links) {
    if (l.visuals.empty()) continue;
    SceneBody b;
    b.name = "panda/" + l.name;
    b.segmentation_id = seg++;
    b.geoms = l.visuals;
    scene.bodies.push_back(b);
  }
  for (const auto& a : actors) {
    SceneBody b;
    b.name = a.spec.name;
    b.segmentation_id = seg++;
    if (!a.spec.visuals.empty()) {
      b.geoms = a.spec.visuals;
    } else {
      VisualGeom g;
      g.shape = a.spec.shape;
      g.color = a.spec.color;
      b.geoms.push_back(g);
    }
    scene.bodies.push_back(b);
  }
  scene_dirty = false;
}

const SceneDescription& World::scene() const {
  if (impl_->scene_dirty) impl_->BuildScene();
  return impl_->scene;
}

void World::ScenePosesInto(ScenePoses* poses) const {
  const Impl& w = *impl_;
  if (w.scene_dirty) w.BuildScene();
  poses->clear();
  poses->reserve(w.scene.bodies.size());
  poses->push_back(Pose{Eigen::Vector3d(0.5 * (kTableXMax + kTableXMin), 0, -0.5 * kTableThickness),
                        Eigen::Quaterniond::Identity()});
  poses->push_back(Pose{Eigen::Vector3d(0, 0, -kTableThickness), Eigen::Quaterniond::Identity()});
  const RobotModel& m = w.robot->model();
  for (size_t l = 0; l < m.links.size(); ++l)
    if (!m.links[l].visuals.empty()) poses->push_back(w.robot->LinkPose(static_cast<int>(l)));
  for (size_t i = 0; i < w.actors.size(); ++i) poses->push_back(ActorPose(static_cast<ActorId>(i)));
}

}  // namespace mtp::sim
