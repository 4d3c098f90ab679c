// Offscreen rendering in MuJoCo's layers: a sim::SceneDescription (built once from the world)
// -> a GL 3.3 core renderer drawing it -> an EGL context on the device platform (NVIDIA if
// present, else Mesa's software device). Perturbations change only what the camera sees.
//
// CONTRACT (sim/render owner implements and may refine; tasks/ and bench/ code against it).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sim/scene.h"

namespace mtp::sim {

// Pinhole camera from look_at(eye, target) with world z up; vertical field of view fovy.
struct Camera {
  Eigen::Vector3d eye{0.3, 0.0, 0.6};
  Eigen::Vector3d target{-0.1, 0.0, 0.1};
  int width = 128;
  int height = 128;
  double fovy = 1.5707963267948966;  // rad
  double znear = 0.01;
  double zfar = 100.0;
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
  bool depth = false;         // metric depth along the camera axis, CV_32FC1
  bool segmentation = false;  // SceneBody::segmentation_id per pixel, CV_32SC1 (0 = background)
};

struct RenderOutput {
  cv::Mat rgb;           // CV_8UC3, RGB order, row 0 = top of the image
  cv::Mat depth;
  cv::Mat segmentation;
};

struct RendererConfig {
  std::string device = "auto";  // "auto" (NVIDIA if present, else Mesa software), "software", or an index
  int msaa_samples = 0;
};

class Renderer {
 public:
  // Creates the EGL context. Throws SystemError with a one-line reason if no EGL device exists.
  static std::unique_ptr<Renderer> Create(const RendererConfig& config = {});
  virtual ~Renderer() = default;
  // Uploads the scene's meshes and textures (once per scene; bodies are fixed afterwards).
  virtual void SetScene(const SceneDescription& scene) = 0;
  // Draws one frame of the scene with body poses `poses` (same order as the scene's bodies).
  virtual void Render(const ScenePoses& poses, const Camera& camera, const Lights& lights,
                      const RenderRequest& request, RenderOutput* out) = 0;
  virtual std::string device_description() const = 0;
};

}  // namespace mtp::sim
