// Dense optical-flow estimators behind one interface (spec: protocol.md "Optical-flow stage").
//
//   tvl1       OpenCV contrib cv::optflow::DualTVL1OpticalFlow, default parameters: the paper's
//              reference (Zach/Pock/Bischof TV-L1 as in Sanchez/Meinhardt/Facciolo, IPOL 2013).
//   dis        OpenCV DIS (Kroeger et al. 2016).
//   farneback  OpenCV Farneback (2003).
//   fast       our own TV-L1 (flow/tvl1_fast.h): the same energy and scheme, written for small
//              images (preallocated buffers, one fused sweep per iteration, early stopping).
//
// Every estimator takes two images of the same size and type (CV_8UC3 RGB, CV_8UC1 grey, or
// CV_32FC1 grey in [0, 255]) and returns the flow from the first to the second: a CV_32FC2
// image, (dx, dy) in pixels, such that prev(x, y) ~ next(x + dx, y + dy).
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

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
};

// Our TV-L1 (flow/tvl1_fast.h). Same energy as Tvl1Config (tau, lambda, theta); the schedule
// is tuned for 64-256 px frames on rendered rollouts (see docs/flow.md for the measurements).
struct FastConfig {
  double tau = 0.25;
  double lambda = 0.15;
  double theta = 0.3;
  int scales = 5;              // pyramid levels at most (fewer if a side would drop below min_size)
  double scale_step = 0.6;     // pyramid down-scaling factor (< 1)
  int min_size = 32;           // smallest pyramid side, px (coarser levels alias on thin stripes)
  int warps = 4;               // warpings per level
  int iterations = 30;         // maximum dual/primal iterations per warping
  double epsilon = 0.01;       // early stop: RMS change of u per iteration below this (px)
  int check_every = 10;        // how often (iterations) the stopping test runs
  int median_filtering = 3;    // median kernel after each warping (1 = off, 3 or 5)
  bool bicubic = true;         // bicubic (else bilinear) warping of the second image
  bool upsample_dual = true;   // warm-start the dual variables from the coarser level (else 0)
};

// Which estimator and the parameters of each (only the chosen method's block is used).
struct FlowConfig {
  std::string method = "tvl1";  // tvl1 | dis | farneback | fast
  Tvl1Config tvl1;
  DisConfig dis;
  FarnebackConfig farneback;
  FastConfig fast;
};

// Reads a FlowConfig from YAML: {method: fast, fast: {warps: 3, ...}, tvl1: {...}}. Unknown
// keys and out-of-range values throw InputError naming `where`.key.
FlowConfig ReadFlowConfig(const YAML::Node& node, const std::string& where = "flow");
// Throws InputError if any parameter of the chosen method is out of range.
void ValidateFlowConfig(const FlowConfig& config, const std::string& where = "flow");
// The chosen method and all of its parameters as one canonical text, e.g.
// "fast:tau=0.25;lambda=0.15;...". Two configs give the same flow iff they have the same text.
std::string CanonicalFlowParams(const FlowConfig& config);
// 64-bit FNV-1a hash of CanonicalFlowParams (the flow-cache key).
std::uint64_t FlowParamsHash(const FlowConfig& config);
// Names of the registered methods, in registry order.
std::vector<std::string> FlowMethods();

class FlowEstimator {
 public:
  virtual ~FlowEstimator() = default;
  // Flow from `prev` to `next` (CV_32FC2, px). Throws InputError if the images are empty or
  // differ in size or type, or the type is not CV_8UC3 / CV_8UC1 / CV_32FC1. Not thread-safe:
  // use one estimator per thread.
  virtual cv::Mat Compute(const cv::Mat& prev, const cv::Mat& next) = 0;
  virtual std::string name() const = 0;
};

// Builds the estimator for config.method; InputError for an unknown method or bad parameters.
std::unique_ptr<FlowEstimator> MakeFlowEstimator(const FlowConfig& config);
// The same with default parameters for `method`.
std::unique_ptr<FlowEstimator> MakeFlowEstimator(const std::string& method);

// Checks a pair of input images (see FlowEstimator::Compute); throws InputError otherwise.
void CheckFlowInputs(const cv::Mat& prev, const cv::Mat& next);
// Grey CV_8UC1 of an accepted input image (RGB weights 0.299/0.587/0.114, as cv::cvtColor).
void ToGray8(const cv::Mat& image, cv::Mat* gray);
// Grey CV_32FC1 in [0, 255] of an accepted input image (unrounded, same weights).
void ToGray32(const cv::Mat& image, cv::Mat* gray);

// Mean end-point error between two flows (CV_32FC2, same size) over the pixels where `valid`
// (CV_8UC1, nonzero = valid; empty = all) is set and at least `border` px from the image edge.
// Returns NaN if no pixel counts.
double MeanEndPointError(const cv::Mat& flow, const cv::Mat& truth, const cv::Mat& valid = {},
                         int border = 0);

}  // namespace mtp::flow
