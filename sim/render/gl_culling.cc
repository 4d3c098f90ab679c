// Frustum and occlusion culling of the GL renderer's clusters (sim/render/gl_culling.h).
#include "sim/render/gl_culling.h"

#include <algorithm>
#include <cmath>

#include "sim/render/camera.h"
#include "sim/render/gl_scene.h"

namespace mtp::sim::internal {
namespace {

// Triangles per culling cluster (consecutive in mesh order).
constexpr GLsizei kClusterTriangles = 32;
// Occlusion candidates with fewer triangles in view in all are drawn without a test (the test
// reads depth back, which waits for the rasteriser).
constexpr long kMinOcclusionTriangles = 256;

// The camera's view volume as six planes n . p + d >= 0 (inside) in the OpenCV camera frame.
class Frustum {
 public:
  enum Side { kOutside, kStraddles, kInside };
  explicit Frustum(const Camera& c) {
    const double ty = std::tan(0.5 * c.fovy), tx = ty * c.width / c.height;
    n_ = {Eigen::Vector3d(0, 0, 1),   Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(1, 0, tx),
          Eigen::Vector3d(-1, 0, tx), Eigen::Vector3d(0, 1, ty), Eigen::Vector3d(0, -1, ty)};
    d_ = {-c.znear, c.zfar, 0, 0, 0, 0};
  }
  // Where a box (centre c, half extents h in a frame that g2c maps to the camera frame) lies:
  // wholly outside one plane by more than a margin (nothing inside it can produce a fragment),
  // wholly inside every plane, or across.
  Side Classify(const Eigen::Isometry3d& g2c, const Eigen::Vector3d& c,
                const Eigen::Vector3d& h) const {
    const Eigen::Vector3d cc = g2c * c;
    Side side = kInside;
    for (int k = 0; k < 6; ++k) {
      const double extent =
          (g2c.linear().transpose() * n_[k]).cwiseAbs().dot(h) * 1.001 + 1e-4 * n_[k].norm();
      const double dist = n_[k].dot(cc) + d_[k];
      if (dist + extent < 0) return kOutside;
      if (dist - extent < 0) side = kStraddles;
    }
    return side;
  }

 private:
  std::array<Eigen::Vector3d, 6> n_;
  std::array<double, 6> d_;
};

}  // namespace

void AppendClusters(const MeshData& m, std::vector<Cluster>* clusters) {
  const GLsizei triangles = static_cast<GLsizei>(m.indices.size() / 3);
  std::vector<Eigen::Vector3f> corners;
  for (GLsizei t = 0; t < triangles; t += kClusterTriangles) {
    Cluster c;
    c.first = t;
    c.count = std::min(kClusterTriangles, triangles - t);
    corners.clear();
    for (size_t k = 3 * static_cast<size_t>(t); k < 3 * static_cast<size_t>(t + c.count); ++k)
      corners.push_back(m.positions[m.indices[k]]);
    BoundsOf(corners, &c.center, &c.half);
    clusters->push_back(c);
  }
}

Culling::Culling(const GpuScene& scene, const std::vector<Eigen::Isometry3d>& body_iso,
                 bool optimize)
    : scene_(scene), body_iso_(body_iso), optimize_(optimize) {}

void Culling::Plan(const Camera& camera) {
  const Frustum frustum(camera);
  const Intrinsics k = CameraIntrinsics(camera);
  view_ = {WorldToCamera(camera), k.fx,        k.fy,         k.cx,         k.cy,
           camera.znear,          camera.zfar, camera.width, camera.height};
  const std::vector<GpuGeom>& geoms = scene_.geoms;
  const std::vector<Cluster>& clusters = scene_.clusters;
  split_ = scene_.texture_ranges[0].first;
  cluster_in_view_.assign(clusters.size(), optimize_ ? 0 : 1);
  geom_in_view_.assign(geoms.size(), optimize_ ? 0 : 1);
  if (!optimize_) return;
  for (size_t i = 0; i < geoms.size(); ++i) {
    const GpuGeom& g = geoms[i];
    const Eigen::Isometry3d g2c = view_.w2c * body_iso_[g.body] * g.local_d;
    const Frustum::Side side = frustum.Classify(g2c, g.center, g.half);
    if (side == Frustum::kOutside) continue;
    const bool one = g.cluster_end - g.cluster_begin == 1;  // its bounds are the geom's
    for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) {
      const bool in =
          side == Frustum::kInside || one ||
          frustum.Classify(g2c, clusters[c].center, clusters[c].half) != Frustum::kOutside;
      cluster_in_view_[c] = in;
      geom_in_view_[i] = geom_in_view_[i] || in;
    }
  }
  PickOcclusionCandidates();
}

void Culling::PickOcclusionCandidates() {
  // Candidates: the longest prefix of the untextured geoms in view whose centres come nearer
  // the camera one after the other (a robot's base links, drawn first, seen from above behind
  // its forearm and hand, which follow them). Worth a test only with enough triangles in view
  // and some geom in view after them.
  const auto [begin, end] = scene_.texture_ranges[0];
  double prev = std::numeric_limits<double>::infinity();
  size_t split = begin;
  long triangles = 0;
  for (; split < end; ++split) {
    if (!geom_in_view_[split]) continue;
    const GpuGeom& g = scene_.geoms[split];
    const double z = (view_.w2c * (body_iso_[g.body] * (g.local_d * g.center))).z();
    if (!(z < prev)) break;
    prev = z;
    for (size_t c = g.cluster_begin; c < g.cluster_end; ++c)
      if (cluster_in_view_[c]) triangles += scene_.clusters[c].count;
  }
  bool occluders = false;
  for (size_t i = split; i < end; ++i) occluders = occluders || geom_in_view_[i];
  if (occluders && triangles >= kMinOcclusionTriangles) split_ = split;
}

void Culling::BeginPass() {
  cluster_drawn_ = cluster_in_view_;
  geom_drawn_ = geom_in_view_;
}

void Culling::TestOcclusion(size_t begin, size_t end) {
  const Rect read = CollectProbes(begin, end);
  if (probes_.empty()) return;
  if (read.x0 <= read.x1 && read.y0 <= read.y1) ReadDepth(read);
  const std::vector<Cluster>& clusters = scene_.clusters;
  for (size_t k = 0, n = probes_.size(); k < n; ++k) {
    const Probe pr = probes_[k];  // (a copy: the loop below may append)
    const GpuGeom& g = scene_.geoms[pr.geom];
    if (Hidden(pr, read)) {
      if (pr.cluster != kAllClusters) {
        cluster_drawn_[pr.cluster] = 0;
      } else {
        for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) cluster_drawn_[c] = 0;
      }
    } else if (pr.cluster == kAllClusters) {
      Probe cp;
      cp.geom = pr.geom;
      for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) {
        if (!cluster_drawn_[c] || !MakeProbe(pr.geom, clusters[c].center, clusters[c].half, &cp))
          continue;
        cp.cluster = c;
        if (Hidden(cp, read)) cluster_drawn_[c] = 0;
      }
    }
  }
  for (size_t i = begin; i < end; ++i) {
    const GpuGeom& g = scene_.geoms[i];
    bool any = false;
    for (size_t c = g.cluster_begin; c < g.cluster_end && !any; ++c) any = cluster_drawn_[c];
    geom_drawn_[i] = any;
  }
}

Culling::Rect Culling::CollectProbes(size_t begin, size_t end) {
  probes_.clear();
  Rect read{view_.width, view_.height, -1, -1};  // union of the probes' rectangles
  const auto add = [&](const Probe& pr) {
    probes_.push_back(pr);
    read = {std::min(read.x0, pr.rect.x0), std::min(read.y0, pr.rect.y0),
            std::max(read.x1, pr.rect.x1), std::max(read.y1, pr.rect.y1)};
  };
  for (size_t i = begin; i < end; ++i) {
    if (!geom_drawn_[i]) continue;
    const GpuGeom& g = scene_.geoms[i];
    // One box for the whole geom when all of it is in view, else (it reaches out of the view,
    // where its box would hide nothing) or if that box is too near, one per cluster.
    bool whole = true;
    for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) whole = whole && cluster_drawn_[c];
    Probe pr;
    pr.geom = i;
    if (whole && MakeProbe(i, g.center, g.half, &pr)) {
      add(pr);
      continue;
    }
    for (size_t c = g.cluster_begin; c < g.cluster_end; ++c)
      if (cluster_drawn_[c] &&
          MakeProbe(i, scene_.clusters[c].center, scene_.clusters[c].half, &pr)) {
        pr.cluster = c;
        add(pr);
      }
  }
  return read;
}

void Culling::ReadDepth(const Rect& read) {
  depth_.resize(static_cast<size_t>(read.x1 - read.x0 + 1) * (read.y1 - read.y0 + 1));
  camera_depth_.resize(depth_.size());
  // Image row r is framebuffer row r (the projection flips y).
  glReadPixels(read.x0, read.y0, read.x1 - read.x0 + 1, read.y1 - read.y0 + 1, GL_DEPTH_COMPONENT,
               GL_FLOAT, depth_.data());
  // The stored window depths as camera depths (z_ndc = 2 d - 1, see WindowDepth), and the
  // rays through the pixel centres (camera frame, z = 1).
  const double n = view_.znear, f = view_.zfar;
  for (size_t k = 0; k < depth_.size(); ++k)
    camera_depth_[k] = static_cast<float>(2 * f * n / ((f + n) - (2.0 * depth_[k] - 1) * (f - n)));
  ray_x_.resize(read.x1 - read.x0 + 1);
  ray_y_.resize(read.y1 - read.y0 + 1);
  for (int x = read.x0; x <= read.x1; ++x)
    ray_x_[x - read.x0] = static_cast<float>((x + 0.5 - view_.cx) / view_.fx);
  for (int y = read.y0; y <= read.y1; ++y)
    ray_y_[y - read.y0] = static_cast<float>((y + 0.5 - view_.cy) / view_.fy);
}

// Whether every pixel of the probe's rectangle (all inside `read`, the rectangle depth_ holds)
// is hidden: its stored depth is in front of the box's nearest corner, or the segment from the
// camera to the stored point on the ray through the pixel centre misses the inflated box
// (separating axes of a segment and an axis-aligned box, in the geom frame). Single precision
// is enough: a fragment's point lies inside the box at least the margin (millimetres) from its
// faces, so a segment reaching it overlaps the inflated box by far more than the rounding.
bool Culling::Hidden(const Probe& pr, const Rect& read) const {
  if (pr.rect.x0 > pr.rect.x1 || pr.rect.y0 > pr.rect.y1) return true;  // no pixel centre
  if (pr.rect.x0 < read.x0 || pr.rect.y0 < read.y0 || pr.rect.x1 > read.x1 || pr.rect.y1 > read.y1)
    return false;
  const int w = read.x1 - read.x0 + 1;
  float front = static_cast<float>(pr.depth);  // a float <= pr.depth
  if (front > pr.depth) front = std::nextafter(front, 0.f);
  const auto& a = pr.to_geom;
  const float ex = pr.eye[0], ey = pr.eye[1], ez = pr.eye[2];
  const float hx = pr.half[0], hy = pr.half[1], hz = pr.half[2];
  const int n = pr.rect.x1 - pr.rect.x0 + 1, dx = pr.rect.x0 - read.x0;
  const float* xs = ray_x_.data() + dx;
  for (int y = pr.rect.y0; y <= pr.rect.y1; ++y) {
    const size_t row = static_cast<size_t>(y - read.y0) * w + dx;  // the rectangle's row
    const float* depth = depth_.data() + row;
    const float* z = camera_depth_.data() + row;
    const float ry = ray_y_[y - read.y0];
    int behind = 0;  // stored depths not in front of the box's nearest corner
    for (int x = 0; x < n; ++x) behind += !(depth[x] < front);
    if (!behind) continue;
    // Ray direction (camera frame, z = 1) in the geom frame: g = a * (xs[x], ry, 1).
    const float g0 = a[1] * ry + a[2], g1 = a[4] * ry + a[5], g2 = a[7] * ry + a[8];
    int seen = 0;  // pixels where the box may be in front (an int: the loop vectorises)
    for (int x = 0; x < n; ++x) {
      const float s = 0.5f * z[x];  // half the segment to the stored point
      const float w0 = s * (a[0] * xs[x] + g0), w1 = s * (a[3] * xs[x] + g1),
                  w2 = s * (a[6] * xs[x] + g2);
      const float d0 = ex + w0, d1 = ey + w1, d2 = ez + w2;  // its midpoint from the box centre
      const float a0 = std::abs(w0), a1 = std::abs(w1), a2 = std::abs(w2);
      const int apart = (std::abs(d0) > hx + a0) | (std::abs(d1) > hy + a1) |
                        (std::abs(d2) > hz + a2) |
                        (std::abs(d1 * w2 - d2 * w1) > hy * a2 + hz * a1) |
                        (std::abs(d2 * w0 - d0 * w2) > hx * a2 + hz * a0) |
                        (std::abs(d0 * w1 - d1 * w0) > hx * a1 + hy * a0);
      seen += !((depth[x] < front) | apart);
    }
    if (seen) return false;
  }
  return true;
}

// GL window depth of camera depth z: (z_ndc + 1) / 2, z_ndc = (f + n - 2 f n / z) / (f - n).
double Culling::WindowDepth(double z) const {
  const double n = view_.znear, f = view_.zfar;
  return 0.5 * ((f + n - 2 * f * n / z) / (f - n)) + 0.5;
}

// The pixels a box (centre, half extents in geom i's frame) can cover and the window depth in
// front of all of it: the box inflated by 5 mm + 2% of its largest half extent + 0.5% of its
// distance (far more than the rounding of vertex transforms, snapping and depth
// interpolation), projected; the rectangle is one pixel wider on each side than the pixel
// centres inside the corners' projections, clipped to the image. False if a corner is not
// beyond the near plane.
bool Culling::MakeProbe(size_t i, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                        Probe* pr) const {
  const GpuGeom& g = scene_.geoms[i];
  const Eigen::Isometry3d g2c = view_.w2c * body_iso_[g.body] * g.local_d;
  const Eigen::Vector3d c = g2c * center;
  const Eigen::Matrix3d& r = g2c.linear();
  const double margin =
      0.005 + 0.02 * half.maxCoeff() + 0.005 * (c.z() + r.row(2).cwiseAbs().dot(half));
  const Eigen::Vector3d h = half + Eigen::Vector3d::Constant(margin);
  const Eigen::Matrix3d axes = r * h.asDiagonal();  // columns: the inflated box's half axes
  double umin = std::numeric_limits<double>::infinity(), umax = -umin, vmin = umin, vmax = -umin,
         zmin = umin;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p = c + (k & 1 ? 1 : -1) * axes.col(0) + (k & 2 ? 1 : -1) * axes.col(1) +
                              (k & 4 ? 1 : -1) * axes.col(2);
    if (!(p.z() > 1.01 * view_.znear + 1e-4)) return false;
    const double u = view_.cx + view_.fx * p.x() / p.z(), v = view_.cy + view_.fy * p.y() / p.z();
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
    zmin = std::min(zmin, p.z());
  }
  // Pixel x has its centre at x + 0.5, so centres in [umin, umax] have x - umin >= -0.5 and
  // x - umax <= -0.5; one more pixel on each side.
  pr->rect = {std::max(0, static_cast<int>(std::floor(umin - 0.5)) - 1),
              std::max(0, static_cast<int>(std::floor(vmin - 0.5)) - 1),
              std::min(view_.width - 1, static_cast<int>(std::floor(umax - 0.5)) + 1),
              std::min(view_.height - 1, static_cast<int>(std::floor(vmax - 0.5)) + 1)};
  pr->depth = WindowDepth(zmin);
  // The camera centre relative to the box centre, and the camera axes, in the geom frame.
  const Eigen::Vector3d eye = -r.transpose() * g2c.translation() - center;
  for (int k = 0; k < 3; ++k) {
    pr->eye[k] = static_cast<float>(eye[k]);
    pr->half[k] = static_cast<float>(h[k]);
    for (int j = 0; j < 3; ++j) pr->to_geom[3 * k + j] = static_cast<float>(r(j, k));
  }
  return true;
}

}  // namespace mtp::sim::internal
