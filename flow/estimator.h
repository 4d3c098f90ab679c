// Dense optical-flow estimators behind one interface.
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

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "flow/flow_config.h"

namespace mtp::flow {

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

// End-point error by band of true speed. Band b (0 <= b <= edges.size()) holds the pixels with
// edges[b-1] <= |truth| < edges[b] px (band 0 from 0, the last band unbounded; `edges` ascending
// and positive) where `valid` is set (as MeanEndPointError, no border). Sums add up over calls,
// so one SpeedBandError can pool many pairs.
struct SpeedBandError {
  std::vector<double> epe_sum;          // per band, px
  std::vector<long> pixels;             // per band
  double Mean(std::size_t band) const;  // epe_sum / pixels; NaN for an empty band
};
void AccumulateEndPointErrorBySpeed(const cv::Mat& flow, const cv::Mat& truth, const cv::Mat& valid,
                                    const std::vector<double>& edges, SpeedBandError* bands);

}  // namespace mtp::flow
