// Meshes: primitive winding (back-face culling relies on it), the closed-surface check, assimp
// loading of the project's OBJ assets with their material colours. No GL context needed.
#include <gtest/gtest.h>

#include "common/error.h"
#include "sim/render/example_scene.h"
#include "sim/render/mesh.h"

namespace mtp::sim {
namespace {

// Every non-degenerate triangle is wound counter-clockwise seen from the side its vertex
// normals point to (outside).
void ExpectOutwardWinding(const MeshData& m, const std::string& what) {
  int checked = 0;
  for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    const Eigen::Vector3f n = (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
    if (n.norm() < 1e-9f) continue;
    EXPECT_GT(n.dot(m.normals[a] + m.normals[b] + m.normals[c]), 0) << what << " triangle " << t / 3;
    ++checked;
  }
  EXPECT_GT(checked, 0) << what;
}

TEST(Mesh, PrimitivesAreWoundOutwardAndCullable) {
  Shape box{ShapeType::kBox, Eigen::Vector3d(0.1, 0.2, 0.3), ""};
  Shape sphere{ShapeType::kSphere, Eigen::Vector3d(0.05, 0, 0), ""};
  Shape capsule{ShapeType::kCapsule, Eigen::Vector3d(0.05, 0.1, 0), ""};
  Shape cylinder{ShapeType::kCylinder, Eigen::Vector3d(0.05, 0.1, 0), ""};
  for (const Shape& s : {box, sphere, capsule, cylinder}) {
    const MeshData m = BuildShapeMesh(s);
    ExpectOutwardWinding(m, "shape " + std::to_string(static_cast<int>(s.type)));
    EXPECT_TRUE(m.cullable);
  }
  Eigen::Vector3f lo, hi;
  BuildShapeMesh(box).Bounds(&lo, &hi);
  EXPECT_TRUE(hi.isApprox(Eigen::Vector3f(0.1f, 0.2f, 0.3f)));
  // The box passes the closed-surface check on its own; turned inside out it is re-oriented.
  MeshData inside_out = BuildShapeMesh(box);
  for (size_t t = 0; t < inside_out.indices.size(); t += 3)
    std::swap(inside_out.indices[t + 1], inside_out.indices[t + 2]);
  inside_out.CheckClosedAndOrient();
  EXPECT_TRUE(inside_out.cullable);
  ExpectOutwardWinding(inside_out, "re-oriented box");
  // Target and plane are one-sided sheets: never culled.
  EXPECT_FALSE(BuildShapeMesh({ShapeType::kTarget, Eigen::Vector3d(0.1, 0, 0), ""}).cullable);
  EXPECT_FALSE(BuildShapeMesh({ShapeType::kPlane, Eigen::Vector3d::Ones(), ""}).cullable);
  EXPECT_THROW(BuildShapeMesh({ShapeType::kBox, Eigen::Vector3d(0.1, 0, 0.1), ""}), InputError);
}

TEST(Mesh, TargetHasFiveAlternatingRings) {
  const MeshData m = BuildShapeMesh({ShapeType::kTarget, Eigen::Vector3d(0.1, 0, 0), ""});
  // Each triangle lies in one ring; ring k (outermost 0) spans radii [0.1 - 0.02 (k + 1),
  // 0.1 - 0.02 k] and is red for even k, white for odd k.
  int red = 0, white = 0;
  for (size_t t = 0; t < m.indices.size(); t += 3) {
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    for (int k = 0; k < 3; ++k) centre += m.positions[m.indices[t + k]] / 3.f;
    const int ring = static_cast<int>((0.1f - centre.head<2>().norm()) / 0.02f);
    const Eigen::Vector3f& c = m.colors[m.indices[t]];
    EXPECT_NEAR(centre.z(), 0.f, 1e-7f);
    if (ring % 2 == 0) {
      EXPECT_NEAR(c.x(), 194.f / 255, 1e-6f) << "ring " << ring;
      EXPECT_NEAR(c.y(), 19.f / 255, 1e-6f) << "ring " << ring;
      ++red;
    } else {
      EXPECT_EQ(c, Eigen::Vector3f::Ones()) << "ring " << ring;
      ++white;
    }
  }
  EXPECT_GT(red, 0);
  EXPECT_GT(white, 0);
}

TEST(Mesh, ProjectMeshesLoadWithMaterialsAndAreClosed) {
  for (const char* link : PandaLinkNames()) {
    const MeshData& m = LoadMeshFile(std::string("robots/panda/meshes/") + link + ".obj");
    EXPECT_GT(m.indices.size(), 36u) << link;
    EXPECT_TRUE(m.cullable) << link << " should be made of closed parts";
    bool dark = false, light = false;
    for (const auto& c : m.colors) {
      dark |= c.maxCoeff() < 0.3f;
      light |= c.minCoeff() > 0.5f;
    }
    EXPECT_TRUE(light) << link;  // white links or grey hand
    if (std::string(link) == "panda_link1") {
      EXPECT_TRUE(dark) << "joint caps are dark";
    }
  }
  // The mug is open at the top: it must not be culled (its inside would vanish).
  EXPECT_FALSE(LoadMeshFile("distractors/mug.obj").cullable);
  EXPECT_THROW(LoadMeshFile("distractors/no_such_mesh.obj"), SystemError);
}

}  // namespace
}  // namespace mtp::sim
