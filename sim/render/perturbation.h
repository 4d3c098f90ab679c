// Visual perturbations of the evaluation protocol: each
// condition name maps to changed lights, extra render-only bodies, and an image post-process.
// Physics is never involved: nothing here sees a World, and the extra bodies exist only in the
// renderer's scene description.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sim/render/renderer.h"
#include "sim/scene.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::sim {

struct PerturbationConfig {
  int num_distractors = 3;                  // K of "static_distractors"
  double keep_out = 0.12;                   // m, xy distance from every keep-out point
  double min_size = 0.02, max_size = 0.06;  // m, extent of each distractor dimension
  // Table top (z = 0) area distractors stand on: the tasks' table, less 5 cm at each edge.
  Eigen::Vector2d table_lo{-0.7245, -1.209}, table_hi{0.4845, 1.209};
  double image_margin =
      4;  // px: a distractor's centre and top are at least this far inside the image
  std::string distractor_mesh_dir =
      "distractors";              // under assets/: every *.obj there is a candidate
  int first_segmentation_id = 0;  // 0: one above the largest id in the scene

  // Throws InputError naming the bad field.
  void Validate() const;
  void Describe(ConfigFields* f);  // its fields for YAML (common/config_fields.h)
};

// What one condition changes for one episode.
struct VisualPerturbation {
  std::string condition;
  Lights lights;                        // the lights to render with
  std::vector<SceneBody> extra_bodies;  // render-only bodies (static distractors)
  ScenePoses extra_poses;               // their poses, same order
  double saturation = 1.0;              // post-process factor; 1 leaves the image as rendered

  // Appends the extra bodies / poses to a scene (before Renderer::SetScene) and to each frame's
  // poses (before Renderer::Render).
  void AddBodiesTo(SceneDescription* scene) const;
  void AddPosesTo(ScenePoses* poses) const;
  // Applies the image post-process to an RGB CV_8UC3 image in place.
  void PostProcess(cv::Mat* rgb) const;
};

// "clean", "red_light", "green_light", "blue_light", "saturation_jitter", "static_distractors".
const std::vector<std::string>& KnownConditions();

// The saturation factors of "saturation_jitter": 0.80, 0.85, ..., 1.25; episode i uses
// factor i mod 10.
double SaturationFactor(int episode);

// Builds the perturbation of `condition` for episode `episode` (>= 0). `seed` (the episode seed)
// drives distractor placement; `keep_out` are world points (task objects, goal; add the robot
// base if it may be in view) distractors keep cfg.keep_out (+ their own footprint radius) away
// from in xy; `camera` is the policy camera the distractors must be visible
// in; `base` are the unperturbed lights. Unknown condition -> InputError listing the known ones.
VisualPerturbation MakePerturbation(const std::string& condition, int episode, uint64_t seed,
                                    const SceneDescription& scene,
                                    const std::vector<Eigen::Vector3d>& keep_out,
                                    const Camera& camera, const Lights& base = {},
                                    const PerturbationConfig& cfg = {});

// out = gray + factor * (img - gray) per channel, gray = 0.299 R + 0.587 G + 0.114 B, rounded
// and clipped to [0, 255]. `rgb` is CV_8UC3 in RGB order.
void ApplySaturation(double factor, cv::Mat* rgb);

}  // namespace mtp::sim
