#include "sim/deterministic_bullet.h"

#include <BulletCollision/CollisionDispatch/btBoxBoxDetector.h>
#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>

#include "common/error.h"
#include "sim/mesh_file.h"

namespace mtp::sim::internal {
namespace {

// Loads all triangles of a mesh file, scaled; throws InputError if missing or unreadable.
std::vector<Eigen::Vector3d> LoadTriangles(const Shape& shape, const std::string& where) {
  Assimp::Importer importer;
  const aiScene& scene =
      ReadMeshFile(importer, shape.mesh_path, aiProcess_JoinIdenticalVertices, where);
  std::vector<Eigen::Vector3d> tris;
  ForEachMesh(scene, [&](const aiMesh& mesh, const aiMatrix4x4& t) {
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k) {
        const aiVector3D v = t * mesh.mVertices[face.mIndices[k]];
        tris.emplace_back(v.x * shape.size.x(), v.y * shape.size.y(), v.z * shape.size.z());
      }
    }
  });
  return tris;
}

void RequirePositive(const Eigen::Vector3d& v, int n, const std::string& where) {
  for (int i = 0; i < n; ++i)
    if (!(v[i] > 0) || !std::isfinite(v[i]))
      throw InputError(Msg(where, ": shape size[", i, "] must be > 0, got ", v[i]));
}

}  // namespace

std::unique_ptr<btCollisionShape> MakeShape(const Shape& shape, double margin,
                                            const std::string& where) {
  std::unique_ptr<btCollisionShape> s;
  switch (shape.type) {
    case ShapeType::kBox:
      RequirePositive(shape.size, 3, where);
      s = std::make_unique<btBoxShape>(ToBt(shape.size));
      break;
    case ShapeType::kSphere:
      RequirePositive(shape.size, 1, where);
      s = std::make_unique<btSphereShape>(shape.size.x());
      return s;  // a sphere's margin is its radius
    case ShapeType::kCapsule:
      RequirePositive(shape.size, 2, where);
      s = std::make_unique<btCapsuleShapeZ>(shape.size.x(), 2 * shape.size.y());
      return s;
    case ShapeType::kCylinder:
      RequirePositive(shape.size, 2, where);
      s = std::make_unique<btCylinderShapeZ>(
          btVector3(shape.size.x(), shape.size.x(), shape.size.y()));
      break;
    case ShapeType::kMesh: {
      RequirePositive(shape.size, 3, where);
      auto tris = LoadTriangles(shape, where);
      auto hull = std::make_unique<btConvexHullShape>();
      for (const auto& v : tris) hull->addPoint(ToBt(v), false);
      hull->recalcLocalAabb();
      hull->optimizeConvexHull();
      s = std::move(hull);
      break;
    }
    case ShapeType::kPlane:
      s = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0);
      break;
    case ShapeType::kTarget:
      throw InputError(Msg(where, ": a target disc is visual only and has no collision shape"));
  }
  s->setMargin(margin);
  return s;
}

double ShapeVolume(const Shape& shape, const std::string& where) {
  const Eigen::Vector3d& z = shape.size;
  switch (shape.type) {
    case ShapeType::kBox:
      return 8 * z.x() * z.y() * z.z();
    case ShapeType::kSphere:
      return 4.0 / 3.0 * M_PI * std::pow(z.x(), 3);
    case ShapeType::kCapsule:
      return M_PI * z.x() * z.x() * 2 * z.y() + 4.0 / 3.0 * M_PI * std::pow(z.x(), 3);
    case ShapeType::kCylinder:
      return M_PI * z.x() * z.x() * 2 * z.y();
    case ShapeType::kMesh: {
      auto tris = LoadTriangles(shape, where);
      double v = 0;
      for (size_t i = 0; i + 2 < tris.size(); i += 3)
        v += tris[i].dot(tris[i + 1].cross(tris[i + 2])) / 6.0;
      return std::abs(v);
    }
    case ShapeType::kPlane:
    case ShapeType::kTarget:
      return 0;
  }
  return 0;
}

ImplicitPdDrive::ImplicitPdDrive(btMultiBody* body, int link, double stiffness, double damping,
                                 double force_limit)
    : btMultiBodyConstraint(body, body, link, body->getLink(link).m_parent, 1, true,
                            MULTIBODY_CONSTRAINT_1DOF_JOINT_MOTOR),
      stiffness_(stiffness),
      damping_(damping),
      force_limit_(force_limit) {
  finalizeMultiDof();  // allocates the row data (the warm-start impulse lives there)
}

void ImplicitPdDrive::finalizeMultiDof() {
  allocateJacobiansMultiDof();
  jacobianA(0)[6 + m_bodyA->getLink(m_linkA).m_dofOffset] = 1;
  m_numDofsFinalized = m_jacSizeBoth;
}

int ImplicitPdDrive::getIslandIdA() const {
  // Links first: a fixed base's collider may be static (island -1).
  for (int i = 0; i < m_bodyA->getNumLinks(); ++i)
    if (m_bodyA->getLink(i).m_collider) return m_bodyA->getLink(i).m_collider->getIslandTag();
  if (btMultiBodyLinkCollider* col = m_bodyA->getBaseCollider()) return col->getIslandTag();
  return -1;
}

int ImplicitPdDrive::getIslandIdB() const { return getIslandIdA(); }

void ImplicitPdDrive::createConstraintRows(btMultiBodyConstraintArray& rows,
                                           btMultiBodyJacobianData& data,
                                           const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  const double h = info.m_timeStep;
  const double q = m_bodyA->getJointPos(m_linkA);
  const double v = m_bodyA->getJointVel(m_linkA);
  const double kh_c = stiffness_ * h + damping_;
  const double v_target = stiffness_ * (target_ - q) / kh_c;
  const double max_impulse = force_limit_ * h;
  const btVector3 zero(0, 0, 0);
  btMultiBodySolverConstraint& row = rows.expandNonInitializing();
  fillMultiBodyConstraint(row, data, jacobianA(0), jacobianB(0), zero, zero, zero, zero, 0, info,
                          -max_impulse, max_impulse, false, 1, false, v_target);
  // Turn the rigid velocity row into the soft (implicit spring-damper) row described above.
  const double d = 1.0 / row.m_jacDiagABInv;  // J M^-1 J^T
  const double s = 1.0 / (h * kh_c);
  row.m_jacDiagABInv = 1.0 / (d + s);
  row.m_rhs = (v_target - v) * row.m_jacDiagABInv;
  row.m_rhsPenetration = 0;
  row.m_cfm = s * row.m_jacDiagABInv;
  row.m_orgConstraint = this;
  row.m_orgDofIndex = 0;
  // Warm start from the previous step's impulse (part of WorldState). A soft row converges in
  // Gauss-Seidel at rate ~ s / (J M^-1 J^T + s), hundreds of iterations for a 15 g finger, so a
  // blocked finger would otherwise squeeze with a fraction of k (q* - q).
  const double warm = std::clamp(getAppliedImpulse(0), -max_impulse, max_impulse);
  last_force_ = warm / h;
  if (warm != 0) {
    row.m_appliedImpulse = warm;
    const int ndof = m_bodyA->getNumDofs() + 6;
    const double* unit = &data.m_deltaVelocitiesUnitImpulse[row.m_jacAindex];
    for (int i = 0; i < ndof; ++i)
      data.m_deltaVelocities[row.m_deltaVelAindex + i] += unit[i] * warm;
    m_bodyA->applyDeltaVeeMultiDof2(unit, warm);
  }
}

SpeculativeJointLimit::SpeculativeJointLimit(btMultiBody* body, int link, double lower,
                                             double upper, double erp)
    : btMultiBodyConstraint(body, body, link, link, 2, true, MULTIBODY_CONSTRAINT_LIMIT),
      lower_(lower),
      upper_(upper),
      erp_(erp) {}

void SpeculativeJointLimit::finalizeMultiDof() {
  allocateJacobiansMultiDof();
  const int offset = 6 + m_bodyA->getLink(m_linkA).m_dofOffset;
  jacobianA(0)[offset] = 1;   // lower: q - lower >= 0
  jacobianA(1)[offset] = -1;  // upper: upper - q >= 0
  m_numDofsFinalized = m_jacSizeBoth;
}

int SpeculativeJointLimit::getIslandIdA() const {
  if (m_bodyA->getLink(m_linkA).m_collider)
    return m_bodyA->getLink(m_linkA).m_collider->getIslandTag();
  for (int i = 0; i < m_bodyA->getNumLinks(); ++i)
    if (m_bodyA->getLink(i).m_collider) return m_bodyA->getLink(i).m_collider->getIslandTag();
  return -1;
}

int SpeculativeJointLimit::getIslandIdB() const { return getIslandIdA(); }

void SpeculativeJointLimit::createConstraintRows(btMultiBodyConstraintArray& rows,
                                                 btMultiBodyJacobianData& data,
                                                 const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  const double h = info.m_timeStep;
  const double q = m_bodyA->getJointPos(m_linkA);
  const btVector3 zero(0, 0, 0);
  const double qd = m_bodyA->getJointVel(m_linkA);
  for (int r = 0; r < 2; ++r) {
    const double gap = r == 0 ? q - lower_ : upper_ - q;
    // A row is only needed if the limit could be reached this step (with a wide safety factor
    // for the velocity change the step itself produces); far from the limit it would only cost.
    const double approach = r == 0 ? -qd : qd;
    if (gap > 0.02 + 4 * std::max(approach, 0.0) * h) continue;
    // Allowed velocity towards the limit along this row's direction (negative = approaching).
    const double v_min = gap >= 0 ? -gap / h : -erp_ * gap / h;
    btMultiBodySolverConstraint& row = rows.expandNonInitializing();
    fillMultiBodyConstraint(row, data, jacobianA(r), jacobianB(r), zero, zero, zero, zero, 0, info,
                            0, m_maxAppliedImpulse, false, 1, false, v_min);
    // Only push when the row would be violated: rhs from the current row velocity.
    const double v = r == 0 ? qd : -qd;
    row.m_rhs = (v_min - v) * row.m_jacDiagABInv;
    row.m_rhsPenetration = 0;
    row.m_cfm = 0;
    row.m_orgConstraint = this;
    row.m_orgDofIndex = r;
  }
}

namespace {

// Forwards detector results with the inflation undone: points moved back onto B's surface and
// depths increased by both inflations.
struct DeflatedResult : public btDiscreteCollisionDetectorInterface::Result {
  btDiscreteCollisionDetectorInterface::Result* out;
  double inflation;
  void setShapeIdentifiersA(int part, int index) override {
    out->setShapeIdentifiersA(part, index);
  }
  void setShapeIdentifiersB(int part, int index) override {
    out->setShapeIdentifiersB(part, index);
  }
  void addContactPoint(const btVector3& normal_on_b, const btVector3& point_on_b,
                       btScalar depth) override {
    out->addContactPoint(normal_on_b, point_on_b - normal_on_b * inflation, depth + 2 * inflation);
  }
};

}  // namespace

CompleteBoxBoxAlgorithm::CompleteBoxBoxAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                                                 const btCollisionObjectWrapper* a,
                                                 const btCollisionObjectWrapper* b)
    : btCollisionAlgorithm(ci) {
  if (m_dispatcher->needsCollision(a->getCollisionObject(), b->getCollisionObject()))
    manifold_ = m_dispatcher->getNewManifold(a->getCollisionObject(), b->getCollisionObject());
}

CompleteBoxBoxAlgorithm::~CompleteBoxBoxAlgorithm() {
  if (manifold_) m_dispatcher->releaseManifold(manifold_);
}

void CompleteBoxBoxAlgorithm::processCollision(const btCollisionObjectWrapper* a,
                                               const btCollisionObjectWrapper* b,
                                               const btDispatcherInfo& info,
                                               btManifoldResult* result) {
  if (!manifold_) return;
  const auto* box_a = static_cast<const btBoxShape*>(a->getCollisionShape());
  const auto* box_b = static_cast<const btBoxShape*>(b->getCollisionShape());
  const btVector3 grow(kInflation, kInflation, kInflation);
  btBoxShape inflated_a(box_a->getHalfExtentsWithMargin() + grow);
  btBoxShape inflated_b(box_b->getHalfExtentsWithMargin() + grow);
  result->setPersistentManifold(manifold_);
  btDiscreteCollisionDetectorInterface::ClosestPointInput input;
  input.m_maximumDistanceSquared = BT_LARGE_FLOAT;
  input.m_transformA = a->getWorldTransform();
  input.m_transformB = b->getWorldTransform();
  btBoxBoxDetector detector(&inflated_a, &inflated_b);
  DeflatedResult deflated;
  deflated.out = result;
  deflated.inflation = kInflation;
  detector.getClosestPoints(input, deflated, info.m_debugDraw);
  result->refreshContactPoints();
}

btCollisionAlgorithm* CompleteBoxBoxAlgorithm::CreateFunc::CreateCollisionAlgorithm(
    btCollisionAlgorithmConstructionInfo& ci, const btCollisionObjectWrapper* a,
    const btCollisionObjectWrapper* b) {
  void* mem = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(CompleteBoxBoxAlgorithm));
  return new (mem) CompleteBoxBoxAlgorithm(ci, a, b);
}

namespace {

// Strict order on manifolds: object indices, then point count and point coordinates.
bool ManifoldLess(const btPersistentManifold* a, const btPersistentManifold* b) {
  const int a0 = a->getBody0()->getWorldArrayIndex(), a1 = a->getBody1()->getWorldArrayIndex();
  const int b0 = b->getBody0()->getWorldArrayIndex(), b1 = b->getBody1()->getWorldArrayIndex();
  if (a0 != b0) return a0 < b0;
  if (a1 != b1) return a1 < b1;
  if (a->getNumContacts() != b->getNumContacts()) return a->getNumContacts() < b->getNumContacts();
  for (int i = 0; i < a->getNumContacts(); ++i) {
    const btManifoldPoint& pa = a->getContactPoint(i);
    const btManifoldPoint& pb = b->getContactPoint(i);
    for (int k = 0; k < 3; ++k) {
      if (pa.m_localPointA[k] != pb.m_localPointA[k])
        return pa.m_localPointA[k] < pb.m_localPointA[k];
      if (pa.m_localPointB[k] != pb.m_localPointB[k])
        return pa.m_localPointB[k] < pb.m_localPointB[k];
    }
  }
  return false;  // identical content: either order gives the same solver arithmetic
}

}  // namespace

void CanonicalDispatcher::ClearNow(btOverlappingPairCache* pairs) {
  // Removing and re-adding every pair releases its collision algorithm and manifolds.
  pairs->sortOverlappingPairs(this);
  clear_ = false;
}

void CanonicalDispatcher::dispatchAllCollisionPairs(btOverlappingPairCache* pairs,
                                                    const btDispatcherInfo& info,
                                                    btDispatcher* dispatcher) {
  if (clear_ || fresh_every_step_) ClearNow(pairs);
  btCollisionDispatcher::dispatchAllCollisionPairs(pairs, info, dispatcher);
  std::vector<btPersistentManifold*> sorted(m_manifoldsPtr.size());
  for (int i = 0; i < m_manifoldsPtr.size(); ++i) sorted[i] = m_manifoldsPtr[i];
  std::sort(sorted.begin(), sorted.end(), ManifoldLess);
  for (int i = 0; i < m_manifoldsPtr.size(); ++i) {
    m_manifoldsPtr[i] = sorted[i];
    sorted[i]->m_index1a = i;  // the dispatcher's back index, used when a manifold is released
  }
}

void CanonicalSolver::SetConstraintOrder(btMultiBodyDynamicsWorld* world) {
  order_.clear();
  for (int i = 0; i < world->getNumMultiBodyConstraints(); ++i)
    order_[world->getMultiBodyConstraint(i)] = i;
}

void CanonicalSolver::solveMultiBodyGroup(btCollisionObject** bodies, int num_bodies,
                                          btPersistentManifold** manifolds, int num_manifolds,
                                          btTypedConstraint** constraints, int num_constraints,
                                          btMultiBodyConstraint** mb_constraints,
                                          int num_mb_constraints, const btContactSolverInfo& info,
                                          btIDebugDraw* debug, btDispatcher* dispatcher) {
  bodies_.assign(bodies, bodies + num_bodies);
  std::sort(bodies_.begin(), bodies_.end(),
            [](const btCollisionObject* a, const btCollisionObject* b) {
              return a->getWorldArrayIndex() < b->getWorldArrayIndex();
            });
  manifolds_.assign(manifolds, manifolds + num_manifolds);
  std::sort(manifolds_.begin(), manifolds_.end(), ManifoldLess);
  mb_constraints_.assign(mb_constraints, mb_constraints + num_mb_constraints);
  std::sort(mb_constraints_.begin(), mb_constraints_.end(),
            [this](const btMultiBodyConstraint* a, const btMultiBodyConstraint* b) {
              auto ia = order_.find(a), ib = order_.find(b);
              MTP_CHECK(ia != order_.end() && ib != order_.end(),
                        "multibody constraint without order");
              return ia->second < ib->second;
            });
  MTP_CHECK(num_constraints == 0, "typed constraints are not used by mtp::sim::World");
  btMultiBodyConstraintSolver::solveMultiBodyGroup(
      bodies_.data(), num_bodies, manifolds_.data(), num_manifolds, constraints, num_constraints,
      mb_constraints_.data(), num_mb_constraints, info, debug, dispatcher);
}

}  // namespace mtp::sim::internal
