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
#include "sim/table.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::sim {

struct PerturbationConfig {
  int num_distractors = 3;                  // K of "static_distractors"
  double keep_out = 0.12;                   // m, xy distance from every keep-out point
  double min_size = 0.06, max_size = 0.12;  // m, extent of each distractor dimension
  // Table top (z = 0) area distractors stand on (they keep 5 cm inside its edge): the tasks'
  // table by default.
  Eigen::Vector2d table_lo{kTableXMin, -kTableHalfY}, table_hi{kTableXMax, kTableHalfY};
  // Candidate positions are the table points seen in the policy image less this share of its
  // width and height at each edge (the visible workspace).
  double view_margin = 0.1;
  double image_margin = 2;  // px: every vertex of a distractor projects this far inside
  // Each distractor's projection (convex hull of its vertices) covers this share of the image.
  double min_image_share = 0.008, max_image_share = 0.05;
  int max_tries = 2000;  // rejection-sampling tries per distractor before InputError
  // Under assets/: every *.obj there is a candidate distractor mesh.
  std::string distractor_mesh_dir = "distractors";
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
  // "no_image", the vision check's control: every frame becomes one flat grey (kConstantGrey), so
  // a policy sees no image and its optical flow is zero while the world runs as usual.
  bool constant_image = false;

  // Appends the extra bodies / poses to a scene (before Renderer::SetScene) and to each frame's
  // poses (before Renderer::Render).
  void AddBodiesTo(SceneDescription* scene) const;
  void AddPosesTo(ScenePoses* poses) const;
  // Applies the image post-process to an RGB CV_8UC3 image in place.
  void PostProcess(cv::Mat* rgb) const;
};

// "clean", "red_light", "green_light", "blue_light", "saturation_jitter", "static_distractors",
// "no_image" (the vision check: a constant image instead of the rendered one).
const std::vector<std::string>& KnownConditions();

// The grey level of every pixel under "no_image".
inline constexpr int kConstantGrey = 128;

// The saturation factors of "saturation_jitter": 0.80, 0.85, ..., 1.25; episode i uses
// factor i mod 10.
double SaturationFactor(int episode);

// Builds the perturbation of `condition` for episode `episode` (>= 0). `seed` (the episode seed)
// drives distractor placement. `scene` at `poses` (one per body: the episode's first frame, the
// robot at rest) is what distractors must neither overlap nor be hidden behind; `keep_out` are
// world points (task objects, goal, robot base) distractors keep cfg.keep_out (+ their own
// footprint radius) away from in xy and never hide from the camera; `camera` is the policy
// camera the distractors must be plainly visible in; `base` are the unperturbed lights.
// Unknown condition -> InputError listing the known ones; no placement found -> InputError.
VisualPerturbation MakePerturbation(const std::string& condition, int episode, uint64_t seed,
                                    const SceneDescription& scene, const ScenePoses& poses,
                                    const std::vector<Eigen::Vector3d>& keep_out,
                                    const Camera& camera, const Lights& base = {},
                                    const PerturbationConfig& cfg = {});

// out = gray + factor * (img - gray) per channel, gray = 0.299 R + 0.587 G + 0.114 B, rounded
// and clipped to [0, 255]. `rgb` is CV_8UC3 in RGB order.
void ApplySaturation(double factor, cv::Mat* rgb);

}  // namespace mtp::sim
