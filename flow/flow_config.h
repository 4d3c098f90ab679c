// Optical-flow estimator parameters (no OpenCV here, so configs that embed them, such as the
// policy config, compile without it). The estimators themselves are in flow/estimator.h.
// Each struct lists its fields once in Describe() (common/config_fields.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace YAML {
class Node;
}
namespace mtp {
class ConfigFields;
}

namespace mtp::flow {

// OpenCV DualTVL1OpticalFlow parameters; defaults are OpenCV's (the paper's reference).
struct Tvl1Config {
  double tau = 0.25;          // time step of the primal-dual scheme
  double lambda = 0.15;       // data-term weight (intensities in [0, 255])
  double theta = 0.3;         // coupling between u and v
  int scales = 5;             // pyramid levels
  int warps = 5;              // warpings per level
  double epsilon = 0.01;      // stopping threshold (RMS change of u per pixel, px)
  int inner_iterations = 30;  // iterations between median filterings
  int outer_iterations = 10;  // median filterings per warp
  double scale_step = 0.8;    // pyramid down-scaling factor (< 1)
  double gamma = 0.0;         // illumination-variation term weight
  int median_filtering = 5;   // median kernel size (1 = off, 3 or 5)
  int threads = 0;            // OpenCV worker threads (0 = OpenCV's default)
  void Describe(ConfigFields* f);
};

// OpenCV DISOpticalFlow parameters; defaults are OpenCV's PRESET_MEDIUM.
struct DisConfig {
  int finest_scale = 1;
  int patch_size = 12;
  int patch_stride = 4;
  int gradient_descent_iterations = 16;
  int variational_refinement_iterations = 5;
  double variational_refinement_alpha = 20.0;
  double variational_refinement_delta = 5.0;
  double variational_refinement_gamma = 10.0;
  bool use_mean_normalization = true;
  bool use_spatial_propagation = true;
  void Describe(ConfigFields* f);
};

// OpenCV calcOpticalFlowFarneback parameters (OpenCV's documented example values).
struct FarnebackConfig {
  double pyr_scale = 0.5;
  int levels = 3;
  int winsize = 15;
  int iterations = 3;
  int poly_n = 5;
  double poly_sigma = 1.2;
  bool gaussian_window = false;  // OPTFLOW_FARNEBACK_GAUSSIAN
  void Describe(ConfigFields* f);
};

// Our TV-L1 (flow/tvl1_fast.h). Same energy as Tvl1Config (tau, lambda, theta); the schedule
// is tuned for 64-256 px frames on rendered rollouts (see docs/flow.md for the measurements):
// at 128 px, 5 levels (128, 96, 72, 54, 41 px) x 3 warpings. Many cheap coarse levels with few
// warpings each and a frequent stopping test give a lower rollout EPE per full-resolution
// iteration than 3 levels x 4 warpings; the median filter did not change the rollout EPE
// (+-0.2 %) and costs ~8 % of the time, so it is off. The warping samples I1 alone (bicubic) and
// takes the gradient of the warped image (2026-12-17: lower rollout EPE on the suite and the
// held-out seeds, 128 px flow 0.68x the time of warping I1, I1x and I1y; docs/flow.md "Measured").
struct FastConfig {
  double tau = 0.25;
  double lambda = 0.15;
  double theta = 0.3;
  int scales = 5;            // pyramid levels at most (fewer if a side would drop below min_size)
  double scale_step = 0.75;  // pyramid down-scaling factor (< 1)
  int min_size = 32;         // smallest pyramid side, px (coarser levels alias on thin stripes)
  int warps = 3;             // warpings per level
  int iterations = 30;       // maximum dual/primal iterations per warping
  double epsilon = 0.0095;   // early stop: RMS change of u per iteration below this (px)
  int check_every = 5;       // how often (iterations) the stopping test runs
  int median_filtering = 1;  // median kernel after each warping (1 = off, 3 or 5)
  bool bicubic = true;       // bicubic (else bilinear) warping of the second image
  // Bicubic only: also warp I1's gradient (the former method; else the gradient is the centred
  // differences of the warped I1: 4 instead of 16 taps per pixel, lower rollout EPE).
  bool warp_gradient = false;
  bool upsample_dual = true;  // warm-start the dual variables from the coarser level (else 0)
  void Describe(ConfigFields* f);
  // Throws InputError naming `where`.key for an out-of-range value.
  void Validate(const std::string& where = "flow.fast") const;
};

// Which estimator and the parameters of each (only the chosen method's block is used).
struct FlowConfig {
  std::string method = "tvl1";  // tvl1 | dis | farneback | fast
  Tvl1Config tvl1;
  DisConfig dis;
  FarnebackConfig farneback;
  FastConfig fast;

  // The field table (common/config_fields.h): YAML read/write and unknown-key errors.
  void Describe(ConfigFields* f);
  // Throws InputError naming `where`.<block>.<key> for an unknown method or an out-of-range
  // parameter of the chosen method (the blocks of the other methods are not checked).
  void Validate(const std::string& where = "flow") const;
};

// Reads a FlowConfig from YAML: {method: fast, fast: {warps: 3, ...}, tvl1: {...}} over the
// defaults, through the field table. Unknown keys and out-of-range values throw InputError
// naming `where` and the key.
FlowConfig ReadFlowConfig(const YAML::Node& node, const std::string& where = "flow");
// The chosen method and all of its parameters as one canonical text, e.g.
// "fast:tau=0.25;lambda=0.15;...". Two configs give the same flow iff they have the same text.
std::string CanonicalFlowParams(const FlowConfig& config);
// 64-bit FNV-1a hash of CanonicalFlowParams (the flow-cache key).
std::uint64_t FlowParamsHash(const FlowConfig& config);
// Names of the registered methods, in registry order.
std::vector<std::string> FlowMethods();

}  // namespace mtp::flow
