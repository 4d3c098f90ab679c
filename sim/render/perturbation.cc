#include "sim/render/perturbation.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "sim/render/camera.h"
#include "sim/render/mesh.h"

namespace mtp::sim {
namespace {

// Uniform double in [0, 1) from the top 53 bits: the same on every standard library (unlike
// std::uniform_real_distribution, whose algorithm is implementation-defined).
double Uniform(std::mt19937_64& rng) { return (rng() >> 11) * 0x1.0p-53; }
double Uniform(std::mt19937_64& rng, double lo, double hi) { return lo + (hi - lo) * Uniform(rng); }

std::vector<std::string> DistractorMeshes(const PerturbationConfig& cfg) {
  std::vector<std::string> out;
  const std::filesystem::path dir = AssetPath(cfg.distractor_mesh_dir);
  if (!std::filesystem::is_directory(dir)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".obj")
      out.push_back(cfg.distractor_mesh_dir + "/" + e.path().filename().string());
  std::sort(out.begin(), out.end());  // directory order is not deterministic
  return out;
}

// An oriented box in the world: the bounds of a geom or a distractor, for the occlusion and
// overlap tests (boxes are conservative for every shape and cheap to test).
struct Obb {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // box centre and axes
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
};

// The world bounds of `box` (for the overlap test).
void WorldAabb(const Obb& box, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  const Eigen::Vector3d r = box.pose.linear().cwiseAbs() * box.half;
  *lo = box.pose.translation() - r;
  *hi = box.pose.translation() + r;
}

// Whether the segment a-b passes through `box` (slab test in the box frame).
bool SegmentHitsBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Obb& box) {
  const Eigen::Isometry3d inv = box.pose.inverse();
  const Eigen::Vector3d p = inv * a, d = inv * b - p;
  double t0 = 0, t1 = 1;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (std::abs(p[i]) > box.half[i]) return false;
      continue;
    }
    double ta = (-box.half[i] - p[i]) / d[i], tb = (box.half[i] - p[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

// Bounds of every geom of the scene at `poses` that stands above the table top: what can hide
// a distractor or overlap it (the robot at rest, the task objects, the goal). Planes (the
// ground) and bodies below z = 0 (table, legs) cannot.
std::vector<Obb> SceneBoxes(const SceneDescription& scene, const ScenePoses& poses) {
  MTP_CHECK(poses.size() == scene.bodies.size(), "static_distractors: ", poses.size(),
            " poses for ", scene.bodies.size(), " scene bodies");
  std::vector<Obb> out;
  for (size_t i = 0; i < scene.bodies.size(); ++i) {
    const Eigen::Isometry3d body = poses[i].ToIsometry();
    for (const VisualGeom& g : scene.bodies[i].geoms) {
      if (g.shape.type == ShapeType::kPlane) continue;
      Eigen::Vector3f lo, hi;
      BuildShapeMesh(g.shape).Bounds(&lo, &hi);
      Obb box;
      box.pose =
          body * g.local.ToIsometry() * Eigen::Translation3d((0.5 * (lo + hi)).cast<double>());
      box.half = (0.5 * (hi - lo)).cast<double>();
      Eigen::Vector3d wlo, whi;
      WorldAabb(box, &wlo, &whi);
      if (whi.z() > 1e-4) out.push_back(box);
    }
  }
  return out;
}

// Area of the convex hull of `pts` (Andrew's monotone chain; pts is reordered).
double HullArea(std::vector<Eigen::Vector2d>* pts) {
  std::vector<Eigen::Vector2d>& p = *pts;
  if (p.size() < 3) return 0;
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  double area = 0;
  for (size_t i = 0; i + 1 < k; ++i) area += h[i].x() * h[i + 1].y() - h[i + 1].x() * h[i].y();
  return 0.5 * std::abs(area);
}

struct Placed {
  Eigen::Vector2d xy;
  double radius;                        // xy bounding-circle radius
  Obb box;                              // world bounds
  std::vector<Eigen::Vector3d> probes;  // world points whose line of sight must stay free
};

// One distractor's shape in its body frame: the geom, the vertices drawn, their bounds.
struct Shaped {
  VisualGeom geom;
  std::vector<Eigen::Vector3d> vertices;  // body frame
  Eigen::Vector3d lo, hi;                 // body-frame bounds
  double radius = 0;                      // xy bounding-circle radius about the body origin
};

// Draws the shape and size of a distractor; the body origin is its footprint's centre at mid
// height, so it rests on z = 0 at z = half height.
Shaped DrawShape(std::mt19937_64& rng, const std::vector<std::string>& meshes,
                 const PerturbationConfig& cfg) {
  Shaped s;
  VisualGeom& g = s.geom;
  const int kinds = meshes.empty() ? 3 : 4;
  const int kind = static_cast<int>(rng() % kinds);
  auto size = [&] { return Uniform(rng, cfg.min_size, cfg.max_size); };
  switch (kind) {
    // One draw per statement: the order of a constructor's arguments is unspecified.
    case 0: {
      g.shape.type = ShapeType::kBox;
      const double x = size(), y = size(), z = size();
      g.shape.size = 0.5 * Eigen::Vector3d(x, y, z);
      break;
    }
    case 1: {
      g.shape.type = ShapeType::kCylinder;
      const double diameter = size(), height = size();
      g.shape.size = Eigen::Vector3d(0.5 * diameter, 0.5 * height, 0);
      break;
    }
    case 2:
      g.shape.type = ShapeType::kSphere;
      g.shape.size = Eigen::Vector3d(0.5 * size(), 0, 0);
      break;
    default: {
      g.shape.type = ShapeType::kMesh;
      g.shape.mesh_path = meshes[rng() % meshes.size()];
      Eigen::Vector3f mlo, mhi;
      LoadMeshFile(g.shape.mesh_path).Bounds(&mlo, &mhi);
      const double extent = (mhi - mlo).maxCoeff();
      MTP_CHECK(extent > 0, "empty distractor mesh ", g.shape.mesh_path);
      const double k = size() / extent;
      g.shape.size = Eigen::Vector3d::Constant(k);
      // Centre the mesh's bounds on the body origin.
      g.local.p = -0.5 * k * (mlo + mhi).cast<double>();
      break;
    }
  }
  g.color =
      Color{static_cast<float>(Uniform(rng, 0.05, 1)), static_cast<float>(Uniform(rng, 0.05, 1)),
            static_cast<float>(Uniform(rng, 0.05, 1)), 1.f};
  const Eigen::Isometry3d local = g.local.ToIsometry();
  s.lo = Eigen::Vector3d::Constant(1e9);
  s.hi = -s.lo;
  for (const Eigen::Vector3f& v : BuildShapeMesh(g.shape).positions) {
    const Eigen::Vector3d p = local * v.cast<double>();
    s.vertices.push_back(p);
    s.lo = s.lo.cwiseMin(p);
    s.hi = s.hi.cwiseMax(p);
    s.radius = std::max(s.radius, p.head<2>().norm());
  }
  return s;
}

// The table-top point seen at image coordinates (u, v), if the ray goes down to z = 0.
bool TablePointAt(const Camera& camera, double u, double v, Eigen::Vector2d* xy) {
  const Eigen::Vector3d p = UnprojectFromImage(camera, u, v, 1.0);
  const Eigen::Vector3d d = p - camera.eye;
  if (d.z() > -1e-9 || camera.eye.z() <= 0) return false;
  *xy = (camera.eye + d * (-camera.eye.z() / d.z())).head<2>();
  return true;
}

void AddDistractors(uint64_t seed, const SceneDescription& scene, const ScenePoses& poses,
                    const std::vector<Eigen::Vector3d>& keep_out, const Camera& camera,
                    const PerturbationConfig& cfg, VisualPerturbation* out) {
  std::mt19937_64 rng(seed);
  const std::vector<std::string> meshes = DistractorMeshes(cfg);
  const std::vector<Obb> scene_boxes = SceneBoxes(scene, poses);
  std::vector<Eigen::Vector3d> scene_lo(scene_boxes.size()), scene_hi(scene_boxes.size());
  for (size_t i = 0; i < scene_boxes.size(); ++i)
    WorldAabb(scene_boxes[i], &scene_lo[i], &scene_hi[i]);
  const Eigen::Vector2d lo = cfg.table_lo, hi = cfg.table_hi;
  constexpr double kEdge = 0.05;  // stay this far inside the table edge
  const double image_area = static_cast<double>(camera.width) * camera.height;
  int next_id = cfg.first_segmentation_id;
  if (next_id <= 0) {
    next_id = 1;
    for (const SceneBody& b : scene.bodies) next_id = std::max(next_id, b.segmentation_id + 1);
  }
  std::vector<Placed> placed;
  std::vector<Eigen::Vector2d> uv;
  for (int k = 0; k < cfg.num_distractors; ++k) {
    // Shape, size, colour and pose are drawn together and redrawn until every rule holds, so a
    // camera far from the table gets the larger of the sizes (the smaller ones cannot cover
    // min_image_share there).
    Shaped s;
    bool ok = false;
    Pose pose;
    Placed cand;
    for (int attempt = 0; attempt < cfg.max_tries && !ok; ++attempt) {
      s = DrawShape(rng, meshes, cfg);
      const double half_height = 0.5 * (s.hi.z() - s.lo.z());
      // A table point seen in the central part of the policy image: the visible workspace.
      const double u = camera.width * Uniform(rng, cfg.view_margin, 1 - cfg.view_margin);
      const double v = camera.height * Uniform(rng, cfg.view_margin, 1 - cfg.view_margin);
      const double yaw = Uniform(rng, 0, 2 * M_PI);
      Eigen::Vector2d xy;
      if (!TablePointAt(camera, u, v, &xy)) continue;
      const double edge = std::max(kEdge, s.radius);
      if (xy.x() < lo.x() + edge || xy.x() > hi.x() - edge || xy.y() < lo.y() + edge ||
          xy.y() > hi.y() - edge)
        continue;
      ok = true;
      for (const Eigen::Vector3d& p : keep_out)
        ok = ok && (xy - p.head<2>()).norm() >= cfg.keep_out + s.radius;
      for (const Placed& q : placed) ok = ok && (xy - q.xy).norm() >= s.radius + q.radius + 0.01;
      if (!ok) continue;
      pose.p = Eigen::Vector3d(xy.x(), xy.y(), half_height);
      pose.q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
      const Eigen::Isometry3d body = pose.ToIsometry();
      cand.xy = xy;
      cand.radius = s.radius;
      cand.box.pose = body * Eigen::Translation3d(0.5 * (s.lo + s.hi));
      cand.box.half = 0.5 * (s.hi - s.lo);
      // Wholly inside the image, and covering the configured share of it (the convex hull of
      // its projected vertices: exact for the convex shapes, an upper bound for the others).
      uv.clear();
      for (const Eigen::Vector3d& p : s.vertices) {
        const Eigen::Vector3d q = ProjectToImage(camera, body * p);
        ok = ok && q.z() > camera.znear && q.x() >= cfg.image_margin &&
             q.x() <= camera.width - cfg.image_margin && q.y() >= cfg.image_margin &&
             q.y() <= camera.height - cfg.image_margin;
        uv.push_back(q.head<2>());
      }
      if (!ok) continue;
      const double share = HullArea(&uv) / image_area;
      ok = share >= cfg.min_image_share && share <= cfg.max_image_share;
      if (!ok) continue;
      // Not overlapping anything standing on the table (the robot at rest, task objects).
      Eigen::Vector3d clo, chi;
      WorldAabb(cand.box, &clo, &chi);
      clo.z() = std::max(clo.z(), 1e-3);  // resting on the table top is not overlapping it
      for (size_t i = 0; i < scene_boxes.size() && ok; ++i)
        ok = (clo.array() > scene_hi[i].array()).any() || (chi.array() < scene_lo[i].array()).any();
      if (!ok) continue;
      // Seen: the lines of sight from its centre, top and four inner side points to the
      // camera pass no scene geom and no other distractor.
      const Eigen::Vector3d c = 0.5 * (s.lo + s.hi), h = 0.5 * (s.hi - s.lo);
      cand.probes.clear();
      for (const Eigen::Vector3d& d :
           {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0.8 * h.z()),
            Eigen::Vector3d(0.6 * h.x(), 0, 0), Eigen::Vector3d(-0.6 * h.x(), 0, 0),
            Eigen::Vector3d(0, 0.6 * h.y(), 0), Eigen::Vector3d(0, -0.6 * h.y(), 0)})
        cand.probes.push_back(body * (c + d));
      for (const Eigen::Vector3d& p : cand.probes) {
        for (const Obb& b : scene_boxes) ok = ok && !SegmentHitsBox(p, camera.eye, b);
        for (const Placed& q : placed) ok = ok && !SegmentHitsBox(p, camera.eye, q.box);
      }
      // Hiding nothing: the keep-out points (task objects, goal) and the distractors placed
      // before stay in sight.
      for (const Eigen::Vector3d& p : keep_out) ok = ok && !SegmentHitsBox(p, camera.eye, cand.box);
      for (const Placed& q : placed)
        for (const Eigen::Vector3d& p : q.probes)
          ok = ok && !SegmentHitsBox(p, camera.eye, cand.box);
    }
    if (!ok)
      throw InputError(Msg("static_distractors: no free spot in view for distractor ", k, " after ",
                           cfg.max_tries, " tries (keep_out ", cfg.keep_out, " m, ",
                           keep_out.size(), " keep-out points)"));
    placed.push_back(cand);
    SceneBody body;
    body.name = Msg("distractor/", k);
    body.segmentation_id = next_id++;
    body.geoms.push_back(s.geom);
    out->extra_bodies.push_back(body);
    out->extra_poses.push_back(pose);
  }
}

}  // namespace

void PerturbationConfig::Describe(ConfigFields* f) {
  f->Add("num_distractors", &num_distractors);
  f->Add("keep_out", &keep_out);
  f->Add("min_size", &min_size);
  f->Add("max_size", &max_size);
  f->Add("table_lo", &table_lo);
  f->Add("table_hi", &table_hi);
  f->Add("view_margin", &view_margin);
  f->Add("image_margin", &image_margin);
  f->Add("min_image_share", &min_image_share);
  f->Add("max_image_share", &max_image_share);
  f->Add("max_tries", &max_tries);
  f->Add("distractor_mesh_dir", &distractor_mesh_dir);
  f->Add("first_segmentation_id", &first_segmentation_id);
}

void PerturbationConfig::Validate() const {
  Require(num_distractors >= 0 && num_distractors <= 64, "perturbation.num_distractors",
          "in [0, 64]", num_distractors);
  Require(keep_out >= 0, "perturbation.keep_out", ">= 0", keep_out);
  Require(min_size > 0 && max_size >= min_size, "perturbation.min_size/max_size",
          "0 < min_size <= max_size", Msg(min_size, "/", max_size));
  Require((table_hi - table_lo).minCoeff() > 0.1, "perturbation.table_lo/table_hi",
          "a box wider than 0.1 m", Msg(table_lo.transpose(), " / ", table_hi.transpose()));
  Require(view_margin >= 0 && view_margin < 0.5, "perturbation.view_margin", "in [0, 0.5)",
          view_margin);
  Require(image_margin >= 0, "perturbation.image_margin", ">= 0", image_margin);
  Require(min_image_share >= 0 && max_image_share >= min_image_share && max_image_share <= 1,
          "perturbation.min_image_share/max_image_share", "0 <= min <= max <= 1",
          Msg(min_image_share, "/", max_image_share));
  Require(max_tries >= 1, "perturbation.max_tries", ">= 1", max_tries);
  Require(first_segmentation_id >= 0, "perturbation.first_segmentation_id", ">= 0",
          first_segmentation_id);
}

const std::vector<std::string>& KnownConditions() {
  static const std::vector<std::string> names = {
      "clean",      "red_light",         "green_light",
      "blue_light", "saturation_jitter", "static_distractors",
      "no_image"};
  return names;
}

double SaturationFactor(int episode) {
  if (episode < 0) throw InputError(Msg("episode index must be >= 0, got ", episode));
  return 0.80 + 0.05 * (episode % 10);
}

void VisualPerturbation::AddBodiesTo(SceneDescription* scene) const {
  scene->bodies.insert(scene->bodies.end(), extra_bodies.begin(), extra_bodies.end());
}

void VisualPerturbation::AddPosesTo(ScenePoses* poses) const {
  poses->insert(poses->end(), extra_poses.begin(), extra_poses.end());
}

void VisualPerturbation::PostProcess(cv::Mat* rgb) const {
  if (constant_image) {
    rgb->setTo(cv::Scalar::all(kConstantGrey));
    return;
  }
  if (saturation != 1.0) ApplySaturation(saturation, rgb);
}

void ApplySaturation(double factor, cv::Mat* rgb) {
  MTP_CHECK(rgb && rgb->type() == CV_8UC3, "ApplySaturation needs a CV_8UC3 image");
  const float f = static_cast<float>(factor);
  for (int r = 0; r < rgb->rows; ++r) {
    uint8_t* p = rgb->ptr<uint8_t>(r);
    for (int c = 0; c < rgb->cols; ++c, p += 3) {
      const float gray = 0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2];
      for (int k = 0; k < 3; ++k) {
        const float v = std::nearbyint(gray + f * (p[k] - gray));
        p[k] = static_cast<uint8_t>(std::clamp(v, 0.f, 255.f));
      }
    }
  }
}

VisualPerturbation MakePerturbation(const std::string& condition, int episode, uint64_t seed,
                                    const SceneDescription& scene, const ScenePoses& poses,
                                    const std::vector<Eigen::Vector3d>& keep_out,
                                    const Camera& camera, const Lights& base,
                                    const PerturbationConfig& cfg) {
  const auto& known = KnownConditions();
  if (std::find(known.begin(), known.end(), condition) == known.end())
    throw InputError(UnknownName("condition", condition, known));
  if (episode < 0) throw InputError(Msg("episode index must be >= 0, got ", episode));
  cfg.Validate();
  VisualPerturbation p;
  p.condition = condition;
  p.lights = base;
  auto tint = [&](const Eigen::Vector3f& c) {
    for (DirectionalLight& d : p.lights.directional) d.color = c;
  };
  if (condition == "red_light") tint({1, 0, 0});
  if (condition == "green_light") tint({0, 1, 0});
  if (condition == "blue_light") tint({0, 0, 1});
  if (condition == "saturation_jitter") p.saturation = SaturationFactor(episode);
  if (condition == "no_image") p.constant_image = true;
  if (condition == "static_distractors") {
    camera.Validate();
    AddDistractors(seed, scene, poses, keep_out, camera, cfg, &p);
  }
  return p;
}

}  // namespace mtp::sim
