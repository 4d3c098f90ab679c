// The determinism core of sim/: what makes a Bullet step a function of the bodies and contact
// points only, so that save/restore is exact and a run is bit-reproducible. The implicit PD joint
// drive, speculative joint limits, complete single-frame box-box contacts, and the canonical
// dispatcher and solver order; plus the Eigen <-> Bullet conversions and collision shapes from
// Shape that they and World use. Internal to sim/, not part of the public contract.
#pragma once

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <btBulletDynamicsCommon.h>

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "sim/types.h"

class btMultiBodyDynamicsWorld;

namespace mtp::sim::internal {

inline btVector3 ToBt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }
inline Eigen::Vector3d FromBt(const btVector3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }
inline btQuaternion ToBt(const Eigen::Quaterniond& q) {
  return btQuaternion(q.x(), q.y(), q.z(), q.w());
}
inline Eigen::Quaterniond FromBt(const btQuaternion& q) {
  return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
}
inline btTransform ToBt(const Eigen::Isometry3d& t) {
  btMatrix3x3 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m[i][j] = t.linear()(i, j);
  return btTransform(m, ToBt(Eigen::Vector3d(t.translation())));
}
inline Eigen::Isometry3d FromBt(const btTransform& t) {
  Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.linear()(i, j) = t.getBasis()[i][j];
  r.translation() = FromBt(t.getOrigin());
  return r;
}

// Collision shape for a Shape (box, sphere, capsule, cylinder, mesh as convex hull); `margin` is
// Bullet's collision margin (kept inside boxes/cylinders, added outside hulls). Throws InputError
// naming `where` for non-positive sizes or an unreadable mesh.
std::unique_ptr<btCollisionShape> MakeShape(const Shape& shape, double margin,
                                            const std::string& where);
// Volume of a Shape in m^3 (mesh: enclosed volume of the triangle mesh, scaled).
double ShapeVolume(const Shape& shape, const std::string& where);

// PhysX-style implicit PD drive on one 1-dof joint of a btMultiBody, solved inside the constraint
// solver together with contacts and limits. With h the step, the drive force at the END of the
// step is f = k (q* - q_{n+1}) - c v_{n+1} with q_{n+1} = q_n + h v_{n+1}, i.e. a soft velocity
// constraint v = k (q* - q_n) / (k h + c) with compliance 1 / (h (k h + c)), impulse clamped to
// +/- force_limit * h. Unconditionally stable for any link inertia, and a blocked joint still
// pushes with k (q* - q) like ManiSkill's drives (a pre-computed explicit torque would not).
class ImplicitPdDrive : public btMultiBodyConstraint {
 public:
  ImplicitPdDrive(btMultiBody* body, int link, double stiffness, double damping,
                  double force_limit);
  void SetTarget(double q) { target_ = q; }
  double target() const { return target_; }
  // Drive force (N m or N) of the last solve.
  double last_force() const { return last_force_; }
  // The impulse of the last solve, used to warm-start the next one (N s; state for exact restore).
  double warm_impulse() const { return const_cast<ImplicitPdDrive*>(this)->getAppliedImpulse(0); }
  void set_warm_impulse(double impulse) { internalSetAppliedImpulse(0, impulse); }

  void finalizeMultiDof() override;
  int getIslandIdA() const override;
  int getIslandIdB() const override;
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;
  void debugDraw(btIDebugDraw*) override {}

 private:
  double stiffness_, damping_, force_limit_;
  double target_ = 0;
  double last_force_ = 0;
};

// Joint limits of one 1-dof joint as two always-present unilateral rows (lower, upper). Unlike
// btMultiBodyJointLimitConstraint, which only adds a row once the limit is already crossed, the
// rows are speculative: the joint may approach the limit by at most the remaining gap in one
// step, so a fast joint (a light finger flung by the arm) cannot overshoot. A crossed limit is
// pushed back at erp * gap / h.
class SpeculativeJointLimit : public btMultiBodyConstraint {
 public:
  SpeculativeJointLimit(btMultiBody* body, int link, double lower, double upper, double erp = 0.2);
  void finalizeMultiDof() override;
  int getIslandIdA() const override;
  int getIslandIdB() const override;
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;
  void debugDraw(btIDebugDraw*) override {}

 private:
  double lower_, upper_, erp_;
};

// Box-box contacts that are complete in a single frame. Bullet's box-box detector reports only
// penetrating corners; with persistent manifolds the missing corners are remembered from earlier
// frames, but that history would break exact save/restore. This algorithm runs the same detector
// on both boxes inflated by `kInflation` and shifts the results back, so corners within
// 2 * kInflation of touching are reported too (as speculative points): a resting cube gets its 4
// corners every step with no history. Registered for BOX-BOX by World.
class CompleteBoxBoxAlgorithm : public btCollisionAlgorithm {
 public:
  static constexpr double kInflation = 2e-4;  // m
  CompleteBoxBoxAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                          const btCollisionObjectWrapper* a, const btCollisionObjectWrapper* b);
  ~CompleteBoxBoxAlgorithm() override;
  void processCollision(const btCollisionObjectWrapper* a, const btCollisionObjectWrapper* b,
                        const btDispatcherInfo& info, btManifoldResult* result) override;
  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1;
  }
  void getAllContactManifolds(btManifoldArray& out) override {
    if (manifold_) out.push_back(manifold_);
  }
  struct CreateFunc : public btCollisionAlgorithmCreateFunc {
    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper* a,
                                                   const btCollisionObjectWrapper* b) override;
  };

 private:
  btPersistentManifold* manifold_ = nullptr;
};

// A dispatcher that makes the contact solve independent of the broadphase's history: after the
// narrow phase it sorts the contact manifolds into a canonical order (by the two objects' world
// indices, then by content), so the solver sees the same rows in the same order whenever the
// bodies and the persistent contact points are the same. RequestClear() drops every manifold
// (and collision algorithm) before the next narrow phase: World does that on SetState and on
// teleports, so a restored world steps exactly like a freshly built world in that state.
class CanonicalDispatcher : public btCollisionDispatcher {
 public:
  using btCollisionDispatcher::btCollisionDispatcher;
  void RequestClear() { clear_ = true; }
  // If set, every step starts from empty manifolds: contacts are a function of the current
  // poses only, so any saved state restores bit-exactly (World's default).
  void SetFreshEveryStep(bool on) { fresh_every_step_ = on; }
  // Drops all manifolds now (used by SetState so contact queries see no stale points).
  void ClearNow(btOverlappingPairCache* pairs);
  void dispatchAllCollisionPairs(btOverlappingPairCache* pairs, const btDispatcherInfo& info,
                                 btDispatcher* dispatcher) override;

 private:
  bool clear_ = false;
  bool fresh_every_step_ = false;
};

// The multibody solver with a canonical row order. Bullet hands the solver the bodies, manifolds
// and constraints grouped by simulation island, and island ids and membership depend on the
// broadphase's pair history; sorting everything here (with all islands batched into one call)
// makes the solve a function of the bodies and contact points only. (Bullet's non-split-island
// path is not usable: btMultiBodyDynamicsWorld passes the typed-constraint count as the
// multibody-constraint count there and silently drops every joint drive and limit.)
class CanonicalSolver : public btMultiBodyConstraintSolver {
 public:
  // Records the current multibody-constraint order of `world` as the canonical one.
  void SetConstraintOrder(btMultiBodyDynamicsWorld* world);
  void solveMultiBodyGroup(btCollisionObject** bodies, int num_bodies,
                           btPersistentManifold** manifolds, int num_manifolds,
                           btTypedConstraint** constraints, int num_constraints,
                           btMultiBodyConstraint** mb_constraints, int num_mb_constraints,
                           const btContactSolverInfo& info, btIDebugDraw* debug,
                           btDispatcher* dispatcher) override;

 private:
  std::unordered_map<const btMultiBodyConstraint*, int> order_;
  std::vector<btCollisionObject*> bodies_;
  std::vector<btPersistentManifold*> manifolds_;
  std::vector<btMultiBodyConstraint*> mb_constraints_;
};

}  // namespace mtp::sim::internal
