// The scene as the GL renderer draws it: every visible geom of a sim::SceneDescription meshed
// (sizes baked in) into one vertex and index buffer, the geoms grouped by texture with their
// culling clusters, and the face-culling switch that drawing them sets. Internal to sim/render.
#pragma once

#include <epoxy/gl.h>

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <utility>
#include <vector>

#include "sim/render/gl_culling.h"
#include "sim/render/gl_shaders.h"
#include "sim/scene.h"

namespace mtp::sim::internal {

struct GpuGeom {
  int body = 0;
  Eigen::Matrix4f local;                                      // geom frame in the body frame
  Eigen::Isometry3d local_d = Eigen::Isometry3d::Identity();  // the same, for culling
  Eigen::Vector3f color;
  int texture = 0;
  int seg = 0;
  bool cull = false;  // closed, consistently wound: back faces can be skipped
  GLsizei count = 0;
  size_t first = 0;           // index offset
  size_t reversed_first = 0;  // its triangles again in reverse order (untextured geoms only)
  size_t cluster_begin = 0, cluster_end = 0;  // its clusters in GpuScene::clusters
  // Axis-aligned bounds of the whole mesh in the geom frame.
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Zero();
};

struct GpuScene {
  // Grouped by texture (stable: scene order within a group), see GlRenderer::DrawGeoms.
  std::vector<GpuGeom> geoms;
  std::vector<Cluster> clusters;
  std::array<std::pair<size_t, size_t>, kNumTextures> texture_ranges{};  // geoms index ranges
};

// The vertex array of the scene: interleaved position, normal and colour (attributes 0, 1, 2)
// in one buffer, and an index buffer with every geom's triangles, then each untextured geom's
// triangles again in reverse order.
class SceneBuffers {
 public:
  void Create();
  void Delete();
  // Meshes the geoms of `scene` (skipping fully transparent ones), replaces the buffers' contents
  // with them and leaves the vertex array bound. Throws InputError for a negative segmentation
  // id, an unknown texture or a shape that cannot be meshed, before any GL call.
  GpuScene Upload(const SceneDescription& scene);
  void Bind() const { glBindVertexArray(vao_); }

 private:
  GLuint vao_ = 0, vbo_ = 0, ibo_ = 0;
};

// GL_CULL_FACE, switched only when it changes. Back-face culling halves the triangles llvmpipe
// sets up and bins; only for closed meshes (GpuGeom::cull).
class FaceCulling {
 public:
  void Set(bool on) {
    if (on == on_) return;
    if (on)
      glEnable(GL_CULL_FACE);
    else
      glDisable(GL_CULL_FACE);
    on_ = on;
  }

 private:
  bool on_ = false;
};

}  // namespace mtp::sim::internal
