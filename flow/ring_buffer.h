// The run-time flow history: the last T flows between
// consecutive observations. Exactly one new flow is computed per control step, between the
// newest two frames; older flows are kept, never recomputed.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "flow/estimator.h"

namespace mtp::flow {

class FlowRingBuffer {
 public:
  // Holds the last `capacity` (T >= 1) flows computed by `estimator` (owned).
  FlowRingBuffer(std::unique_ptr<FlowEstimator> estimator, int capacity);

  // Starts an episode at `first_frame`: the history is T zero flows (the missing frames before
  // the episode repeat the first frame, and the flow between identical frames is zero; it is
  // stored, not computed). Throws InputError for an empty or unsupported image.
  void Reset(const cv::Mat& first_frame);
  // Adds the flow from the newest frame to `frame` (one estimator call) and drops the oldest.
  // Throws InputError before Reset, or if `frame` differs in size or type from the episode's.
  void Push(const cv::Mat& frame);

  int capacity() const { return capacity_; }
  // Flow i of the history, i = 0 the oldest .. capacity() - 1 the newest (CV_32FC2, px).
  const cv::Mat& flow(int i) const;
  // All flows, oldest first (shallow copies).
  std::vector<cv::Mat> Flows() const;
  // The history as network input: [T, 2, H, W] floats, oldest first (see FlowToNetworkInput).
  void ToNetworkInput(float* out, float clip_px = 20.0f) const;
  // Number of flows the estimator has computed since construction.
  std::int64_t computed() const { return computed_; }
  FlowEstimator& estimator() { return *estimator_; }

 private:
  std::unique_ptr<FlowEstimator> estimator_;
  int capacity_;
  std::vector<cv::Mat> slots_;  // circular; newest at head_
  int head_ = -1;               // -1 until Reset
  cv::Mat last_frame_;
  std::int64_t computed_ = 0;
};

// Writes one flow (CV_32FC2) as the network's 2 channels [2, H, W] (dx plane, then dy), each
// clipped to +/- clip_px and divided by clip_px (values in [-1, 1]).
void FlowToNetworkInput(const cv::Mat& flow, float* out, float clip_px = 20.0f);

}  // namespace mtp::flow
