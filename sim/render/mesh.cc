#include "sim/render/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <array>
#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "common/config.h"
#include "common/error.h"
#include "sim/mesh_file.h"

namespace mtp::sim {
namespace {

constexpr int kSegments = 32;  // around a circle: smooth enough at 512 px, cheap at 128 px
constexpr int kRings = 16;     // latitude bands of a sphere

using V3 = Eigen::Vector3f;

void AddVertex(MeshData* m, const V3& p, const V3& n, const V3& c = V3::Ones()) {
  m->positions.push_back(p);
  m->normals.push_back(n);
  m->colors.push_back(c);
}

void AddQuad(MeshData* m, uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
  m->indices.insert(m->indices.end(), {a, b, c, a, c, d});
}

MeshData Box(const V3& h) {
  MeshData m;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      V3 n = V3::Zero();
      n[axis] = static_cast<float>(sign);
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      const uint32_t base = static_cast<uint32_t>(m.positions.size());
      // Counter-clockwise seen from outside: reversed on the negative faces.
      const float pos[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      const float neg[4][2] = {{-1, -1}, {-1, 1}, {1, 1}, {1, -1}};
      for (const auto& c : sign > 0 ? pos : neg) {
        V3 p;
        p[axis] = sign * h[axis];
        p[a1] = c[0] * h[a1];
        p[a2] = c[1] * h[a2];
        AddVertex(&m, p, n);
      }
      AddQuad(&m, base, base + 1, base + 2, base + 3);
    }
  }
  return m;
}

// Sphere-like surface of revolution about z: a sphere of radius r whose two hemispheres are
// pulled apart by +/- half_length (half_length = 0 gives a sphere, > 0 a capsule).
MeshData Capsule(float r, float half_length) {
  MeshData m;
  const int rings = kRings + (half_length > 0 ? 1 : 0);
  for (int i = 0; i <= rings; ++i) {
    // Latitudes: the upper hemisphere, then (for a capsule) the same equator again shifted down.
    int j = i;
    float shift = half_length;
    if (half_length > 0 && i > kRings / 2) {
      j = i - 1;
      shift = -half_length;
    }
    const float theta = static_cast<float>(M_PI) * j / kRings;  // from +z
    const float z = std::cos(theta), s = std::sin(theta);
    for (int k = 0; k <= kSegments; ++k) {
      const float phi = 2.f * static_cast<float>(M_PI) * k / kSegments;
      const V3 n(s * std::cos(phi), s * std::sin(phi), z);
      AddVertex(&m, r * n + V3(0, 0, shift), n);
    }
  }
  const uint32_t row = kSegments + 1;
  for (int i = 0; i < rings; ++i)
    for (int k = 0; k < kSegments; ++k)
      AddQuad(&m, i * row + k, (i + 1) * row + k, (i + 1) * row + k + 1, i * row + k + 1);
  return m;
}

// Flat annulus r0 <= r <= r1 in the z = z0 plane with normal +z (or -z when down).
void AddAnnulus(MeshData* m, float r0, float r1, float z0, bool down, const V3& color) {
  const uint32_t base = static_cast<uint32_t>(m->positions.size());
  const V3 n(0, 0, down ? -1.f : 1.f);
  for (int k = 0; k <= kSegments; ++k) {
    const float phi = 2.f * static_cast<float>(M_PI) * k / kSegments;
    const float c = std::cos(phi), s = std::sin(phi);
    AddVertex(m, V3(r0 * c, r0 * s, z0), n, color);
    AddVertex(m, V3(r1 * c, r1 * s, z0), n, color);
  }
  for (int k = 0; k < kSegments; ++k) {
    const uint32_t a = base + 2 * k;
    if (down)
      AddQuad(m, a, a + 2, a + 3, a + 1);
    else
      AddQuad(m, a, a + 1, a + 3, a + 2);
  }
}

MeshData Cylinder(float r, float h) {
  MeshData m;
  for (int k = 0; k <= kSegments; ++k) {
    const float phi = 2.f * static_cast<float>(M_PI) * k / kSegments;
    const V3 n(std::cos(phi), std::sin(phi), 0);
    AddVertex(&m, V3(r * n.x(), r * n.y(), -h), n);
    AddVertex(&m, V3(r * n.x(), r * n.y(), h), n);
  }
  for (int k = 0; k < kSegments; ++k) AddQuad(&m, 2 * k, 2 * k + 2, 2 * k + 3, 2 * k + 1);
  AddAnnulus(&m, 0, r, h, false, V3::Ones());
  AddAnnulus(&m, 0, r, -h, true, V3::Ones());
  return m;
}

MeshData Target(float radius) {
  MeshData m;
  const V3 red(kTargetRed[0], kTargetRed[1], kTargetRed[2]);
  for (int ring = 0; ring < 5; ++ring) {
    const float r1 = radius * (5 - ring) / 5.f, r0 = radius * (4 - ring) / 5.f;
    AddAnnulus(&m, r0, r1, 0, false, ring % 2 == 0 ? red : V3::Ones());
  }
  return m;
}

MeshData Plane() {
  // "Infinite": 100 m across is far beyond any camera's view of the scene.
  constexpr float kHalf = 50.f;
  MeshData m;
  const V3 n(0, 0, 1);
  AddVertex(&m, V3(-kHalf, -kHalf, 0), n);
  AddVertex(&m, V3(kHalf, -kHalf, 0), n);
  AddVertex(&m, V3(kHalf, kHalf, 0), n);
  AddVertex(&m, V3(-kHalf, kHalf, 0), n);
  AddQuad(&m, 0, 1, 2, 3);
  return m;
}

V3 MaterialColor(const aiMaterial* mat) {
  aiColor4D c(1, 1, 1, 1);
  if (mat->Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS) return V3(c.r, c.g, c.b);
  if (mat->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) return V3(c.r, c.g, c.b);
  return V3::Ones();
}

void AddMesh(const aiScene& scene, const aiMesh& mesh, const aiMatrix4x4& t, MeshData* out) {
  if (!(mesh.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) return;
  aiMatrix3x3 nt(t);
  nt.Inverse().Transpose();
  const V3 mat = MaterialColor(scene.mMaterials[mesh.mMaterialIndex]);
  const uint32_t base = static_cast<uint32_t>(out->positions.size());
  for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
    const aiVector3D p = t * mesh.mVertices[v];
    aiVector3D n = mesh.HasNormals() ? nt * mesh.mNormals[v] : aiVector3D(0, 0, 1);
    n.Normalize();
    V3 c = mat;
    if (mesh.HasVertexColors(0)) {
      const aiColor4D& vc = mesh.mColors[0][v];
      c = c.cwiseProduct(V3(vc.r, vc.g, vc.b));
    }
    AddVertex(out, V3(p.x, p.y, p.z), V3(n.x, n.y, n.z), c);
  }
  for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
    const aiFace& face = mesh.mFaces[f];
    if (face.mNumIndices != 3) continue;  // points and lines left by Triangulate
    for (int k = 0; k < 3; ++k) out->indices.push_back(base + face.mIndices[k]);
  }
}

MeshData LoadWithAssimp(const std::string& resolved) {
  Assimp::Importer importer;
  // Files without normals get smooth ones, but not across edges sharper than 60 degrees
  // (boxes stay boxes).
  importer.SetPropertyFloat(AI_CONFIG_PP_GSN_MAX_SMOOTHING_ANGLE, 60.f);
  const aiScene& scene = ReadMeshFile(
      importer, resolved,
      aiProcess_GenSmoothNormals | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType, "");
  MeshData m;
  ForEachMesh(scene,
              [&](const aiMesh& mesh, const aiMatrix4x4& t) { AddMesh(scene, mesh, t, &m); });
  m.CheckClosedAndOrient();
  return m;
}

MeshData Cullable(MeshData m) {
  m.cullable = true;
  return m;
}

}  // namespace

void MeshData::Append(const MeshData& o) {
  const uint32_t base = static_cast<uint32_t>(positions.size());
  positions.insert(positions.end(), o.positions.begin(), o.positions.end());
  normals.insert(normals.end(), o.normals.begin(), o.normals.end());
  colors.insert(colors.end(), o.colors.begin(), o.colors.end());
  for (uint32_t i : o.indices) indices.push_back(base + i);
}

void MeshData::CheckClosedAndOrient() {
  cullable = false;
  if (indices.empty()) return;
  auto key = [&](uint32_t i) {
    const Eigen::Vector3f& p = positions[i];
    // + 0.0f turns -0 into +0 so that both compare equal.
    return std::array<float, 3>{p.x() + 0.0f, p.y() + 0.0f, p.z() + 0.0f};
  };
  std::map<std::pair<std::array<float, 3>, std::array<float, 3>>, int> edges;
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const std::array<float, 3> k[3] = {key(indices[t]), key(indices[t + 1]), key(indices[t + 2])};
    if (k[0] == k[1] || k[1] == k[2] || k[2] == k[0]) continue;  // degenerate (e.g. at a pole)
    for (int e = 0; e < 3; ++e)
      if (++edges[{k[e], k[(e + 1) % 3]}] > 1) return;  // same directed edge twice: inconsistent
  }
  for (const auto& [e, n] : edges)
    if (edges.find({e.second, e.first}) == edges.end()) return;  // open boundary
  double volume = 0;  // divergence theorem: sum of signed tetrahedra against the origin
  for (size_t t = 0; t + 2 < indices.size(); t += 3)
    volume += positions[indices[t]].cast<double>().dot(
        positions[indices[t + 1]].cast<double>().cross(positions[indices[t + 2]].cast<double>()));
  if (volume < 0)
    for (size_t t = 0; t + 2 < indices.size(); t += 3) std::swap(indices[t + 1], indices[t + 2]);
  cullable = true;
}

void MeshData::Bounds(Eigen::Vector3f* lo, Eigen::Vector3f* hi) const {
  *lo = V3::Zero();
  *hi = V3::Zero();
  if (positions.empty()) return;
  *lo = *hi = positions[0];
  for (const V3& p : positions) {
    *lo = lo->cwiseMin(p);
    *hi = hi->cwiseMax(p);
  }
}

const MeshData& LoadMeshFile(const std::string& path) {
  static std::mutex mu;
  static std::map<std::string, std::unique_ptr<MeshData>> cache;
  const std::string resolved = ResolveMeshPath(path);
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(resolved);
  if (it == cache.end())
    it = cache.emplace(resolved, std::make_unique<MeshData>(LoadWithAssimp(resolved))).first;
  return *it->second;
}

MeshData BuildShapeMesh(const Shape& shape) {
  const Eigen::Vector3f s = shape.size.cast<float>();
  auto require_positive = [&](int n) {
    for (int i = 0; i < n; ++i)
      if (!(s[i] > 0))
        throw InputError(Msg("shape size component ", i, " must be > 0, got ", s[i]));
  };
  switch (shape.type) {
    case ShapeType::kBox:
      require_positive(3);
      return Cullable(Box(s));
    case ShapeType::kSphere:
      require_positive(1);
      return Cullable(Capsule(s.x(), 0));
    case ShapeType::kCapsule:
      require_positive(2);
      return Cullable(Capsule(s.x(), s.y()));
    case ShapeType::kCylinder:
      require_positive(2);
      return Cullable(Cylinder(s.x(), s.y()));
    case ShapeType::kPlane:
      return Plane();
    case ShapeType::kTarget:
      require_positive(1);
      return Target(s.x());
    case ShapeType::kMesh: {
      for (int i = 0; i < 3; ++i)
        if (s[i] == 0 || !std::isfinite(s[i]))
          throw InputError(Msg("mesh scale component ", i, " must be non-zero, got ", s[i]));
      if (shape.mesh_path.empty()) throw InputError("mesh shape has an empty mesh_path");
      MeshData m = LoadMeshFile(shape.mesh_path);
      // A mirroring scale turns the winding inside out.
      if (s.x() * s.y() * s.z() < 0)
        for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
          std::swap(m.indices[t + 1], m.indices[t + 2]);
      for (auto& p : m.positions) p = p.cwiseProduct(s);
      // Normals transform with the inverse scale (non-uniform scaling keeps them perpendicular).
      for (auto& n : m.normals) n = n.cwiseQuotient(s).normalized();
      return m;
    }
  }
  MTP_CHECK(false, "unknown shape type");
  return {};
}

}  // namespace mtp::sim
