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

struct Placed {
  Eigen::Vector2d xy;
  double radius;  // xy bounding-circle radius
};

void AddDistractors(uint64_t seed, const SceneDescription& scene,
                    const std::vector<Eigen::Vector3d>& keep_out, const Camera& camera,
                    const PerturbationConfig& cfg, VisualPerturbation* out) {
  std::mt19937_64 rng(seed);
  const std::vector<std::string> meshes = DistractorMeshes(cfg);
  const Eigen::Vector2d lo = cfg.table_lo, hi = cfg.table_hi;
  constexpr double kEdge = 0.05;  // stay this far inside the table edge
  int next_id = cfg.first_segmentation_id;
  if (next_id <= 0) {
    next_id = 1;
    for (const SceneBody& b : scene.bodies) next_id = std::max(next_id, b.segmentation_id + 1);
  }
  std::vector<Placed> placed;
  const int kinds = meshes.empty() ? 3 : 4;
  for (int k = 0; k < cfg.num_distractors; ++k) {
    // Shape and size first (they fix the height and footprint), then a pose by rejection.
    VisualGeom g;
    const int kind = static_cast<int>(rng() % kinds);
    auto size = [&] { return Uniform(rng, cfg.min_size, cfg.max_size); };
    double half_height = 0, radius = 0;
    switch (kind) {
      case 0: {
        g.shape.type = ShapeType::kBox;
        g.shape.size = 0.5 * Eigen::Vector3d(size(), size(), size());
        half_height = g.shape.size.z();
        radius = g.shape.size.head<2>().norm();
        break;
      }
      case 1: {
        g.shape.type = ShapeType::kCylinder;
        g.shape.size = Eigen::Vector3d(0.5 * size(), 0.5 * size(), 0);
        half_height = g.shape.size.y();
        radius = g.shape.size.x();
        break;
      }
      case 2: {
        g.shape.type = ShapeType::kSphere;
        g.shape.size = Eigen::Vector3d(0.5 * size(), 0, 0);
        half_height = radius = g.shape.size.x();
        break;
      }
      default: {
        g.shape.type = ShapeType::kMesh;
        g.shape.mesh_path = meshes[rng() % meshes.size()];
        Eigen::Vector3f mlo, mhi;
        LoadMeshFile(g.shape.mesh_path).Bounds(&mlo, &mhi);
        const double extent = (mhi - mlo).maxCoeff();
        MTP_CHECK(extent > 0, "empty distractor mesh ", g.shape.mesh_path);
        const double s = size() / extent;
        g.shape.size = Eigen::Vector3d::Constant(s);
        // Centre the mesh on the body origin in xy and put its bottom at z = -half_height.
        half_height = 0.5 * s * (mhi.z() - mlo.z());
        g.local.p = Eigen::Vector3d(-0.5 * s * (mlo.x() + mhi.x()), -0.5 * s * (mlo.y() + mhi.y()),
                                    -s * mlo.z() - half_height);
        radius = 0.5 * s * Eigen::Vector2d(mhi.x() - mlo.x(), mhi.y() - mlo.y()).norm();
        break;
      }
    }
    g.color =
        Color{static_cast<float>(Uniform(rng, 0.05, 1)), static_cast<float>(Uniform(rng, 0.05, 1)),
              static_cast<float>(Uniform(rng, 0.05, 1)), 1.f};
    bool ok = false;
    Pose pose;
    for (int attempt = 0; attempt < 2000 && !ok; ++attempt) {
      const Eigen::Vector2d xy(Uniform(rng, lo.x() + kEdge, hi.x() - kEdge),
                               Uniform(rng, lo.y() + kEdge, hi.y() - kEdge));
      const double yaw = Uniform(rng, 0, 2 * M_PI);
      ok = true;
      for (const Eigen::Vector3d& p : keep_out)
        ok = ok && (xy - p.head<2>()).norm() >= cfg.keep_out + radius;
      for (const Placed& q : placed) ok = ok && (xy - q.xy).norm() >= radius + q.radius + 0.01;
      // In view: the footprint centre and the top centre project inside the image.
      for (double z : {0.0, 2 * half_height}) {
        const Eigen::Vector3d uv = ProjectToImage(camera, Eigen::Vector3d(xy.x(), xy.y(), z));
        ok = ok && uv.z() > camera.znear && uv.x() >= cfg.image_margin &&
             uv.x() <= camera.width - cfg.image_margin && uv.y() >= cfg.image_margin &&
             uv.y() <= camera.height - cfg.image_margin;
      }
      pose.p = Eigen::Vector3d(xy.x(), xy.y(), half_height);
      pose.q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
      if (ok) placed.push_back({xy, radius});
    }
    if (!ok)
      throw InputError(Msg("static_distractors: no free spot in view for distractor ", k,
                           " after 2000 tries (keep_out ", cfg.keep_out, " m, ", keep_out.size(),
                           " keep-out points)"));
    SceneBody body;
    body.name = Msg("distractor/", k);
    body.segmentation_id = next_id++;
    body.geoms.push_back(g);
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
  f->Add("image_margin", &image_margin);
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
  Require(image_margin >= 0, "perturbation.image_margin", ">= 0", image_margin);
  Require(first_segmentation_id >= 0, "perturbation.first_segmentation_id", ">= 0",
          first_segmentation_id);
}

const std::vector<std::string>& KnownConditions() {
  static const std::vector<std::string> names = {
      "clean", "red_light", "green_light", "blue_light", "saturation_jitter", "static_distractors"};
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
                                    const SceneDescription& scene,
                                    const std::vector<Eigen::Vector3d>& keep_out,
                                    const Camera& camera, const Lights& base,
                                    const PerturbationConfig& cfg) {
  const auto& known = KnownConditions();
  if (std::find(known.begin(), known.end(), condition) == known.end())
    throw InputError(Msg("unknown condition '", condition, "' (known: ", JoinNames(known), ")"));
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
  if (condition == "static_distractors") {
    camera.Validate();
    AddDistractors(seed, scene, keep_out, camera, cfg, &p);
  }
  return p;
}

}  // namespace mtp::sim
