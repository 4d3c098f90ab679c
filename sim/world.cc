#include "sim/world.h"

#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "sim/collision_groups.h"
#include "sim/deterministic_bullet.h"
#include "sim/panda_robot.h"
#include "sim/robot_model.h"
#include "sim/scene_description.h"

namespace mtp::sim {

using internal::FromBt;
using internal::kGroupActor;
using internal::kGroupGround;
using internal::kGroupRobot;
using internal::kGroupRobotBase;
using internal::kGroupStatic;
using internal::PandaRobot;
using internal::ToBt;

namespace {

// PhysX combines friction by averaging (ManiSkill's default); Bullet multiplies by default.
btScalar AverageFriction(const btCollisionObject* a, const btCollisionObject* b) {
  return 0.5 * (a->getFriction() + b->getFriction());
}

// Torsional ("spinning") friction of a contact point, as PhysX's torsional patch: a collider's
// spinning friction holds its patch radius r (m; only the finger pads have one), and the
// combined coefficient is r times the combined friction, so Bullet's bound on the spinning
// impulse of a point, coefficient * normal impulse, is mu N r; summed over the manifold's points
// (Bullet adds a spinning row to each of its up to 4 points) mu r times the total normal force,
// PhysX's torque bound for one patch. (Bullet's default, s_a mu_b + mu_a s_b, would weight the
// radius by the other body's friction only.)
btScalar TorsionalFriction(const btCollisionObject* a, const btCollisionObject* b) {
  const btScalar r = std::max(a->getSpinningFriction(), b->getSpinningFriction());
  return r * AverageFriction(a, b);
}

}  // namespace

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
  gCalculateCombinedSpinningFrictionCallback = &TorsionalFriction;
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
  w.table_shape = std::make_unique<btBoxShape>(ToBt(TableHalfExtents()));
  w.table_shape->setMargin(config.contact_margin);
  {
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, w.table_shape.get());
    ci.m_startWorldTransform.setOrigin(ToBt(TableCenter()));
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
  // A relative path is taken from the working folder if it is there, else from the repository
  // root (ProjectRoot(); the shipped world YAMLs name assets/... that way).
  std::string urdf = config.robot_urdf;
  if (urdf.empty()) {
    urdf = AssetPath("robots/panda/panda.urdf");
  } else if (std::filesystem::path(urdf).is_relative() && !std::filesystem::exists(urdf) &&
             std::filesystem::exists(ProjectRoot() + "/" + urdf)) {
    urdf = ProjectRoot() + "/" + urdf;
  }
  w.robot =
      std::make_unique<PandaRobot>(w.cfg, w.world.get(), w.dispatcher.get(), LoadRobotModel(urdf));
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
  std::vector<const ActorSpec*> specs;
  for (const auto& a : actors) specs.push_back(&a.spec);
  internal::DescribeScene(robot->model(), specs, &scene);
  scene_dirty = false;
}

const SceneDescription& World::scene() const {
  if (impl_->scene_dirty) impl_->BuildScene();
  return impl_->scene;
}

void World::ScenePosesInto(ScenePoses* poses) const {
  internal::DescribeScenePoses(*this, impl_->robot->model(), poses);
}

}  // namespace mtp::sim
