// Internal helpers of sim/: Eigen <-> Bullet conversions, collision shapes from Shape, and the
// implicit PD joint drive. Not part of the public contract.
#pragma once

#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "sim/types.h"

namespace mtp::sim::internal {

inline btVector3 ToBt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }
inline Eigen::Vector3d FromBt(const btVector3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }
inline btQuaternion ToBt(const Eigen::Quaterniond& q) { return btQuaternion(q.x(), q.y(), q.z(), q.w()); }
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
std::unique_ptr<btCollisionShape> MakeShape(const Shape& shape, double margin, const std::string& where);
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
  ImplicitPdDrive(btMultiBody* body, int link, double stiffness, double damping, double force_limit);
  void SetTarget(double q) { target_ = q; }
  double target() const { return target_; }
  // Drive force (N m or N) of the last solve.
  double last_force() const { return last_force_; }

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

// A dispatcher that makes every physics step a function of the current state only: before the
// narrow phase it sorts the broadphase pairs by proxy id, which also releases all contact
// manifolds, so contacts are regenerated in a canonical order with no warm-start history. This
// is what makes SetState + the same actions replay bit-identically.
class CanonicalDispatcher : public btCollisionDispatcher {
 public:
  using btCollisionDispatcher::btCollisionDispatcher;
  void dispatchAllCollisionPairs(btOverlappingPairCache* pairs, const btDispatcherInfo& info,
                                 btDispatcher* dispatcher) override;
};

}  // namespace mtp::sim::internal
