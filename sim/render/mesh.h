// CPU triangle meshes for the renderer: primitives with their sizes baked in, the red/white goal
// target, and mesh files loaded with assimp (OBJ, glTF, STL). No GL needed, so perturbations
// (which need mesh bounds) and tests use it without a context.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "sim/types.h"

namespace mtp::sim {

// Interleaved triangle mesh; `color` is a per-vertex base colour (material or ring colour) that
// the renderer multiplies with VisualGeom::color.
struct MeshData {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;
  std::vector<Eigen::Vector3f> colors;
  std::vector<uint32_t> indices;  // triangles, counter-clockwise seen from outside where closed
  // True if back faces may be culled: a closed surface whose triangles are all wound
  // counter-clockwise seen from outside (primitives; mesh files that pass the check).
  bool cullable = false;

  // Appends `other` (indices are shifted).
  void Append(const MeshData& other);
  // Whether the triangles form closed surfaces with consistent winding (every edge used once in
  // each direction, positions compared exactly); if so, flips all triangles when the enclosed
  // volume is negative (wound inside out) and sets `cullable`.
  void CheckClosedAndOrient();
  // Axis-aligned bounds of the positions; both zero when empty.
  void Bounds(Eigen::Vector3f* lo, Eigen::Vector3f* hi) const;
};

// The 5-ring goal target's colours: red (194, 19, 22)/255 for rings 0, 2, 4 (outermost first),
// white for rings 1, 3.
inline constexpr float kTargetRed[3] = {194.f / 255, 19.f / 255, 22.f / 255};

// Builds the mesh of `shape` in its own frame (sizes baked in; see ShapeType for their meaning).
// Mesh files are loaded (and cached per path) with assimp and scaled by shape.size.
// Throws InputError for non-positive sizes and for a mesh file that is missing or unreadable.
MeshData BuildShapeMesh(const Shape& shape);

// Loads a mesh file (absolute, or relative to assets/) as one mesh in the file's frame, node
// transforms applied, material base colours in MeshData::colors. Cached by resolved path.
// A missing or unreadable file is an InputError naming it (sim/mesh_file.h).
const MeshData& LoadMeshFile(const std::string& path);

}  // namespace mtp::sim
