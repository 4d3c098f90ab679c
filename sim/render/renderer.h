// Offscreen rendering in MuJoCo's layers: a sim::SceneDescription (built once from the world)
// -> a GL 3.3 core renderer drawing it -> an EGL context on the device platform (NVIDIA if
// present, else Mesa's software device). Perturbations change only what the camera sees.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sim/scene.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::sim {

// Pinhole camera from look_at(eye, target) with world z up; vertical field of view fovy.
// The exact pixel conventions and helpers to project points are in sim/render/camera.h.
struct Camera {
  Eigen::Vector3d eye{0.3, 0.0, 0.6};
  Eigen::Vector3d target{-0.1, 0.0, 0.1};
  int width = 128;
  int height = 128;
  double fovy = 1.5707963267948966;  // rad
  double znear = 0.01;
  double zfar = 100.0;
  // Throws InputError naming the bad field if the camera is unusable (size <= 0, fovy outside
  // (0, pi), znear <= 0 or >= zfar, eye == target). Defined in sim/render/camera.cc.
  void Validate() const;
  void Describe(ConfigFields* f);  // its fields for YAML (common/config_fields.h)
};

struct DirectionalLight {
  Eigen::Vector3f direction{0, 0, -1};  // direction the light travels
  Eigen::Vector3f color{1, 1, 1};
};

// ManiSkill's default lights: ambient 0.3 and two white directional lights.
struct Lights {
  Eigen::Vector3f ambient{0.3f, 0.3f, 0.3f};
  std::vector<DirectionalLight> directional{{{1, 1, -1}, {1, 1, 1}}, {{0, 0, -1}, {1, 1, 1}}};
  bool shadows = false;
};

struct RenderRequest {
  bool rgb = true;
  bool depth = false;         // metric depth along the camera axis (not the ray length), CV_32FC1
  bool segmentation = false;  // SceneBody::segmentation_id per pixel, CV_32SC1 (0 = background)
};

// Buffers are reused between renders unless a caller still holds a (shallow) copy of them, in
// which case fresh ones are allocated: a kept frame is never overwritten. Outputs that were not
// requested are released (empty).
struct RenderOutput {
  cv::Mat rgb;           // CV_8UC3, RGB order, row 0 = top of the image
  cv::Mat depth;         // CV_32FC1, metres along the camera axis; 0 where nothing is drawn
  cv::Mat segmentation;  // CV_32SC1, SceneBody::segmentation_id; 0 where nothing is drawn
};

struct RendererConfig {
  // "auto" (NVIDIA if present, else Mesa software), "nvidia", "software", a device index,
  // "surfaceless" (Mesa's surfaceless platform, the fallback when the device platform lists no
  // device), or "none" (behave as if no EGL device existed). $MTP_EGL_DEVICE overrides it.
  std::string device = "auto";
  // > 0: the colour image is drawn multisampled and resolved; depth and ids stay single-sampled.
  int msaa_samples = 0;
  std::array<float, 3> background{0, 0, 0};  // colour where nothing is drawn
  int shadow_map_size = 1024;                // texels per side, per directional light
  double shadow_extent = 1.5;  // m: shadows are computed within this radius of the origin
  // true: skip what cannot change a pixel (geometry outside the view or provably hidden) and
  // reuse the textured geoms' layer while its inputs repeat (docs/render.md, "Exact speed-ups");
  // false: draw every geom in scene order every frame. The output is the same byte for byte.
  bool optimize = true;
};

class Renderer {
 public:
  // Creates the EGL context. Throws SystemError with a one-line reason if no EGL device exists.
  static std::unique_ptr<Renderer> Create(const RendererConfig& config = {});
  virtual ~Renderer() = default;
  // Uploads the scene's meshes (once per scene; bodies are fixed afterwards). Geoms with
  // colour alpha 0 are skipped; other alpha values are ignored (everything is opaque).
  // Lighting: colour = albedo * (ambient + sum_i max(0, n.l_i) c_i / pi) + a small Blinn-Phong
  // highlight, clipped to [0, 1]; albedo = VisualGeom colour * mesh material colour * texture
  // (textures "wood" and "ground" modulate the brightness of the base colour). The goal target
  // (ShapeType::kTarget) always shows its own red/white rings: its geom colour is ignored.
  virtual void SetScene(const SceneDescription& scene) = 0;
  // Draws one frame of the scene with body poses `poses` (same order as the scene's bodies).
  // Throws InputError for a pose count that does not match the scene or a bad camera.
  // A Renderer owns its GL context: use it from one thread at a time.
  virtual void Render(const ScenePoses& poses, const Camera& camera, const Lights& lights,
                      const RenderRequest& request, RenderOutput* out) = 0;
  // The EGL device and GL renderer in use, e.g. "EGL device 0 (Mesa software): llvmpipe ...".
  virtual std::string device_description() const = 0;
};

}  // namespace mtp::sim
