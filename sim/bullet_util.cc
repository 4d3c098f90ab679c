#include "sim/bullet_util.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <cmath>

#include "common/error.h"
#include "common/config.h"

namespace mtp::sim::internal {
namespace {

std::string MeshFile(const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  return AssetPath(path);
}

// Loads all triangles of a mesh file, scaled; throws InputError if unreadable.
std::vector<Eigen::Vector3d> LoadTriangles(const Shape& shape, const std::string& where) {
  Assimp::Importer importer;
  const std::string file = MeshFile(shape.mesh_path);
  const aiScene* scene = importer.ReadFile(file, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  if (!scene || !scene->mRootNode)
    throw InputError(Msg(where, ": cannot read mesh '", file, "': ", importer.GetErrorString()));
  std::vector<Eigen::Vector3d> tris;
  // Node transforms are applied so that multi-part files keep their layout.
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack{{scene->mRootNode, aiMatrix4x4()}};
  while (!stack.empty()) {
    auto [node, parent] = stack.back();
    stack.pop_back();
    aiMatrix4x4 t = parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        const aiFace& face = mesh->mFaces[f];
        if (face.mNumIndices != 3) continue;
        for (int k = 0; k < 3; ++k) {
          aiVector3D v = t * mesh->mVertices[face.mIndices[k]];
          tris.emplace_back(v.x * shape.size.x(), v.y * shape.size.y(), v.z * shape.size.z());
        }
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) stack.push_back({node->mChildren[c], t});
  }
  if (tris.empty()) throw InputError(Msg(where, ": mesh '", file, "' has no triangles"));
  return tris;
}

void RequirePositive(const Eigen::Vector3d& v, int n, const std::string& where) {
  for (int i = 0; i < n; ++i)
    if (!(v[i] > 0) || !std::isfinite(v[i]))
      throw InputError(Msg(where, ": shape size[", i, "] must be > 0, got ", v[i]));
}

}  // namespace

std::unique_ptr<btCollisionShape> MakeShape(const Shape& shape, double margin, const std::string& where) {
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
      s = std::make_unique<btCylinderShapeZ>(btVector3(shape.size.x(), shape.size.x(), shape.size.y()));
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
    case ShapeType::kBox: return 8 * z.x() * z.y() * z.z();
    case ShapeType::kSphere: return 4.0 / 3.0 * M_PI * std::pow(z.x(), 3);
    case ShapeType::kCapsule:
      return M_PI * z.x() * z.x() * 2 * z.y() + 4.0 / 3.0 * M_PI * std::pow(z.x(), 3);
    case ShapeType::kCylinder: return M_PI * z.x() * z.x() * 2 * z.y();
    case ShapeType::kMesh: {
      auto tris = LoadTriangles(shape, where);
      double v = 0;
      for (size_t i = 0; i + 2 < tris.size(); i += 3) v += tris[i].dot(tris[i + 1].cross(tris[i + 2])) / 6.0;
      return std::abs(v);
    }
    case ShapeType::kPlane:
    case ShapeType::kTarget: return 0;
  }
  return 0;
}

ImplicitPdDrive::ImplicitPdDrive(btMultiBody* body, int link, double stiffness, double damping,
                                 double force_limit)
    : btMultiBodyConstraint(body, body, link, body->getLink(link).m_parent, 1, true,
                            MULTIBODY_CONSTRAINT_1DOF_JOINT_MOTOR),
      stiffness_(stiffness),
      damping_(damping),
      force_limit_(force_limit) {}

void ImplicitPdDrive::finalizeMultiDof() {
  allocateJacobiansMultiDof();
  jacobianA(0)[6 + m_bodyA->getLink(m_linkA).m_dofOffset] = 1;
  m_numDofsFinalized = m_jacSizeBoth;
}

int ImplicitPdDrive::getIslandIdA() const {
  if (btMultiBodyLinkCollider* col = m_bodyA->getBaseCollider()) return col->getIslandTag();
  for (int i = 0; i < m_bodyA->getNumLinks(); ++i)
    if (m_bodyA->getLink(i).m_collider) return m_bodyA->getLink(i).m_collider->getIslandTag();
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
  last_force_ = getAppliedImpulse(0) / h;  // of the previous solve (written back by the solver)
}

void CanonicalDispatcher::dispatchAllCollisionPairs(btOverlappingPairCache* pairs,
                                                    const btDispatcherInfo& info,
                                                    btDispatcher* dispatcher) {
  pairs->sortOverlappingPairs(this);
  btCollisionDispatcher::dispatchAllCollisionPairs(pairs, info, dispatcher);
}

}  // namespace mtp::sim::internal
