// Meshes: primitive winding (back-face culling relies on it), the closed-surface check, assimp
// loading of the project's OBJ assets with their material colours. No GL context needed.
#include "sim/render/mesh.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "common/error.h"
#include "tests/sim/render/example_scene.h"
#include "tests/temp_dir.h"

namespace mtp::sim {
namespace {

// Every non-degenerate triangle is wound counter-clockwise seen from the side its vertex
// normals point to (outside).
void ExpectOutwardWinding(const MeshData& m, const std::string& what) {
  int checked = 0;
  for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    const Eigen::Vector3f n =
        (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
    if (n.norm() < 1e-9f) continue;
    EXPECT_GT(n.dot(m.normals[a] + m.normals[b] + m.normals[c]), 0)
        << what << " triangle " << t / 3;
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
  for (const std::string& link : PandaLinkNames()) {
    const MeshData& m = LoadMeshFile("robots/panda/meshes/" + link + ".obj");
    EXPECT_GT(m.indices.size(), 36u) << link;
    EXPECT_TRUE(m.cullable) << link << " should be made of closed parts";
    bool dark = false, light = false;
    for (const auto& c : m.colors) {
      dark |= c.maxCoeff() < 0.3f;
      light |= c.minCoeff() > 0.5f;
    }
    EXPECT_TRUE(light) << link;  // white links or grey hand
    if (link == "panda_link1") {
      EXPECT_TRUE(dark) << "joint caps are dark";
    }
  }
  // The mug is open at the top: it must not be culled (its inside would vanish).
  EXPECT_FALSE(LoadMeshFile("distractors/mug.obj").cullable);
  // A missing mesh file is bad input (a scene or config named it), as for collision shapes.
  EXPECT_THROW(LoadMeshFile("distractors/no_such_mesh.obj"), InputError);
}

// Base64 of little-endian floats (for a glTF data URI).
std::string Base64(const std::vector<float>& v) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* b = reinterpret_cast<const unsigned char*>(v.data());
  const size_t n = v.size() * sizeof(float);
  std::string out;
  for (size_t i = 0; i < n; i += 3) {
    const unsigned x =
        (b[i] << 16) | ((i + 1 < n ? b[i + 1] : 0) << 8) | (i + 2 < n ? b[i + 2] : 0);
    out += k[(x >> 18) & 63];
    out += k[(x >> 12) & 63];
    out += i + 1 < n ? k[(x >> 6) & 63] : '=';
    out += i + 2 < n ? k[x & 63] : '=';
  }
  return out;
}

TEST(Mesh, LoadsStlAndGltfWithBaseColour) {
  const test::TempDir tmp("mesh_test");
  const std::filesystem::path& dir = tmp.path();
  {  // ASCII STL tetrahedron, scaled by the shape size when built
    std::ofstream f(dir / "tet.stl");
    f << "solid t\n";
    const float p[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    for (const auto& t : faces) {
      f << "facet normal 0 0 0\nouter loop\n";
      for (int k : t) f << "vertex " << p[k][0] << " " << p[k][1] << " " << p[k][2] << "\n";
      f << "endloop\nendfacet\n";
    }
    f << "endsolid t\n";
  }
  Shape stl{ShapeType::kMesh, Eigen::Vector3d(0.1, 0.2, 0.3), (dir / "tet.stl").string()};
  const MeshData m = BuildShapeMesh(stl);
  EXPECT_EQ(m.indices.size(), 12u);
  Eigen::Vector3f lo, hi;
  m.Bounds(&lo, &hi);
  EXPECT_TRUE(hi.isApprox(Eigen::Vector3f(0.1f, 0.2f, 0.3f), 1e-5f)) << hi.transpose();
  EXPECT_TRUE(LoadMeshFile(stl.mesh_path).cullable);  // closed, consistently wound

  {  // glTF 2.0: one triangle with a red base colour, buffer embedded as a data URI
    const std::vector<float> pos = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::ofstream f(dir / "tri.gltf");
    f << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
      << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"material":0}]}],)"
      << R"("materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0.9,0.1,0.2,1]}}],)"
      << R"("buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,)"
      << Base64(pos) << R"("}],"bufferViews":[{"buffer":0,"byteLength":36}],)"
      << R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
      << R"("min":[0,0,0],"max":[1,1,0]}]})";
  }
  const MeshData& g = LoadMeshFile((dir / "tri.gltf").string());
  ASSERT_EQ(g.indices.size(), 3u);
  EXPECT_NEAR(g.colors[0].x(), 0.9f, 1e-5f);
  EXPECT_NEAR(g.colors[0].y(), 0.1f, 1e-5f);
  EXPECT_NEAR(g.colors[0].z(), 0.2f, 1e-5f);
  EXPECT_FALSE(g.cullable);  // a single open triangle
}

}  // namespace
}  // namespace mtp::sim
