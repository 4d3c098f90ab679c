// Culling for the GL renderer's exact speed-ups (RendererConfig::optimize): the clusters that a
// geom's triangles are culled in and their bounds, and, per frame, which clusters the view
// frustum can show and which of them an occlusion test against the depth drawn so far proves
// hidden. Neither changes a pixel: what is skipped could not have produced a surviving fragment.
// Internal to sim/render.
#pragma once

#include <epoxy/gl.h>

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "sim/render/mesh.h"
#include "sim/render/renderer.h"

namespace mtp::sim::internal {

struct GpuScene;  // sim/render/gl_scene.h

// Consecutive triangles of a geom (at most kClusterTriangles, in mesh order) with their
// axis-aligned bounds in the geom frame: the unit of culling.
struct Cluster {
  GLsizei first = 0, count = 0;  // triangles, from the geom's first
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Zero();
};

// Centre and half extents of the axis-aligned bounds of `points` (zero when empty).
template <typename Points>
void BoundsOf(const Points& points, Eigen::Vector3d* center, Eigen::Vector3d* half) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p.template cast<double>());
    hi = hi.cwiseMax(p.template cast<double>());
  }
  if (!(lo.x() <= hi.x())) lo = hi = Eigen::Vector3d::Zero();
  *center = 0.5 * (lo + hi);
  *half = 0.5 * (hi - lo);
}

// Appends the clusters of mesh `m`'s triangles (kClusterTriangles each in mesh order, the last
// one the rest), with their bounds in the mesh frame, to `clusters`.
void AppendClusters(const MeshData& m, std::vector<Cluster>* clusters);

// Which clusters of a scene are drawn in a pass of this frame. Plan marks those in the view
// frustum and picks the occlusion candidates; each pass starts from that (BeginPass) and drops
// what TestOcclusion proves hidden. With optimize false every cluster is drawn and there are no
// candidates.
class Culling {
 public:
  // Culls `scene` with the body poses `body_iso` (both the caller's, read by every call below;
  // they must outlive this).
  Culling(const GpuScene& scene, const std::vector<Eigen::Isometry3d>& body_iso, bool optimize);

  // Which triangles can produce fragments this frame: marks the clusters whose bounds are not
  // wholly outside the view frustum of `camera` (and the geoms with any), by the geom's bounds
  // first and its clusters' where those straddle the frustum. Also picks the occlusion
  // candidates (split(), see GlRenderer::DrawGeoms).
  void Plan(const Camera& camera);
  // Starts a pass: every cluster and geom in view is to be drawn.
  void BeginPass();
  // Occlusion test of geoms [begin, end) against the depth buffer drawn so far (read back where
  // they project): the bounds of a whole geom when all of it is in view, else (and where that
  // box is not hidden) of its clusters one by one. A box is hidden when, at every pixel whose
  // centre's ray meets the box inflated by a margin, the stored depth is in front of where the
  // ray enters it (MakeProbe, Hidden). Each fragment of the triangles inside is then behind the
  // stored depth and fails the depth test, now and later (stored depths only decrease): their
  // clusters are no longer drawn in this pass. Boxes reaching the near plane are kept.
  void TestOcclusion(size_t begin, size_t end);

  // The occlusion candidates: geoms [scene.texture_ranges[0].first, split()).
  size_t split() const { return split_; }
  // Whether geom i (cluster c) is still to be drawn in this pass.
  bool geom_drawn(size_t i) const { return geom_drawn_[i]; }
  bool cluster_drawn(size_t c) const { return cluster_drawn_[c]; }

 private:
  // The camera of the frame being drawn.
  struct View {
    Eigen::Isometry3d w2c = Eigen::Isometry3d::Identity();
    double fx = 1, fy = 1, cx = 0, cy = 0, znear = 0.01, zfar = 100;
    int width = 0, height = 0;
  };
  // Pixels [x0, x1] x [y0, y1] (image columns and rows), inclusive.
  struct Rect {
    int x0, y0, x1, y1;
  };
  static constexpr size_t kAllClusters = std::numeric_limits<size_t>::max();
  // An occlusion test of a box around geom `geom`'s cluster `cluster` (or around all of the
  // geom): the pixels it can cover, the window depth of its nearest corner, and the inflated box
  // with the camera in the box's frame (see Hidden).
  struct Probe {
    size_t geom = 0, cluster = kAllClusters;
    Rect rect{0, 0, -1, -1};
    double depth = 0;
    std::array<float, 3> eye{}, half{};  // camera centre from the box centre; half extents
    std::array<float, 9> to_geom{};      // camera -> geom frame rotation, row-major
  };

  // The occlusion candidates of Plan: the longest prefix of the untextured geoms in view whose
  // centres come nearer the camera one after the other, if worth a test.
  void PickOcclusionCandidates();
  // Fills probes_ with the boxes of geoms [begin, end) to test; returns the union of their
  // rectangles.
  Rect CollectProbes(size_t begin, size_t end);
  // Reads the depth buffer in `read` into depth_ and camera_depth_, and the rays of its pixel
  // centres into ray_x_, ray_y_.
  void ReadDepth(const Rect& read);
  bool Hidden(const Probe& pr, const Rect& read) const;
  double WindowDepth(double z) const;
  bool MakeProbe(size_t i, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                 Probe* pr) const;

  const GpuScene& scene_;
  const std::vector<Eigen::Isometry3d>& body_iso_;
  const bool optimize_;
  View view_;
  // This frame: clusters and geoms in the view frustum, and those still to be drawn in a pass.
  std::vector<uint8_t> cluster_in_view_, geom_in_view_, cluster_drawn_, geom_drawn_;
  size_t split_ = 0;
  std::vector<Probe> probes_;
  std::vector<float> depth_;          // window depths read back for the occlusion test
  std::vector<float> camera_depth_;   // the same as camera depths
  std::vector<float> ray_x_, ray_y_;  // pixel centres' rays (camera frame, z = 1): x, y
};

}  // namespace mtp::sim::internal
