// Small value types shared by physics, rendering and tasks. Units: metres, radians, seconds, kg.
// Quaternions are stored as Eigen::Quaterniond and serialised in ManiSkill's (w, x, y, z) order.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace mtp::sim {

struct Pose {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();

  Eigen::Isometry3d ToIsometry() const {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = q.normalized().toRotationMatrix();
    t.translation() = p;
    return t;
  }
  static Pose FromIsometry(const Eigen::Isometry3d& t) {
    return Pose{t.translation(), Eigen::Quaterniond(t.linear()).normalized()};
  }
  // (x, y, z, qw, qx, qy, qz), ManiSkill's pose layout.
  std::array<double, 7> ToArray() const {
    return {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z()};
  }
  Pose operator*(const Pose& o) const { return FromIsometry(ToIsometry() * o.ToIsometry()); }
  Pose Inverse() const { return FromIsometry(ToIsometry().inverse()); }
};

// Linear RGBA colour in [0, 1].
struct Color {
  float r = 1, g = 1, b = 1, a = 1;
};

enum class ShapeType {
  kBox,       // size = half extents (x, y, z)
  kSphere,    // size.x = radius
  kCapsule,   // size.x = radius, size.y = half length of the cylindrical part, axis = local z
  kCylinder,  // size.x = radius, size.y = half length, axis = local z
  kMesh,      // mesh_path (OBJ, glTF, STL; absolute or relative to assets/), scaled by size
  kPlane,     // infinite plane z = 0 in the local frame (rendered as a large quad)
  kTarget,    // visual only: flat disc of 5 concentric red/white rings, size.x = radius, normal +z
};

struct Shape {
  ShapeType type = ShapeType::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  std::string mesh_path;
};

// One visual piece of a body: a shape at a pose in the body frame, with a base colour.
// `texture` names a procedural texture the renderer knows ("" = none, "wood", "ground").
struct VisualGeom {
  Shape shape;
  Pose local;
  Color color;
  std::string texture;
};

}  // namespace mtp::sim
