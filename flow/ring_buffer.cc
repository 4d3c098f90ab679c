#include "flow/ring_buffer.h"

#include <algorithm>

#include "common/error.h"

namespace mtp::flow {

FlowRingBuffer::FlowRingBuffer(std::unique_ptr<FlowEstimator> estimator, int capacity)
    : estimator_(std::move(estimator)), capacity_(capacity) {
  if (!estimator_) throw InputError("FlowRingBuffer needs an estimator");
  if (capacity < 1) throw InputError(Msg("flow history length must be >= 1, got ", capacity));
  slots_.resize(capacity);
}

void FlowRingBuffer::Reset(const cv::Mat& first_frame) {
  CheckFlowInputs(first_frame, first_frame);
  first_frame.copyTo(last_frame_);
  for (cv::Mat& s : slots_) {
    s.create(first_frame.size(), CV_32FC2);
    s.setTo(cv::Scalar::all(0));
  }
  head_ = capacity_ - 1;
}

void FlowRingBuffer::Push(const cv::Mat& frame) {
  if (head_ < 0) throw InputError("FlowRingBuffer::Push before Reset (no episode started)");
  CheckFlowInputs(last_frame_, frame);
  head_ = (head_ + 1) % capacity_;
  slots_[head_] = estimator_->Compute(last_frame_, frame);
  ++computed_;
  frame.copyTo(last_frame_);
}

const cv::Mat& FlowRingBuffer::flow(int i) const {
  if (head_ < 0) throw InputError("FlowRingBuffer read before Reset");
  if (i < 0 || i >= capacity_)
    throw InputError(Msg("flow history index ", i, " out of range [0, ", capacity_, ")"));
  return slots_[(head_ + 1 + i) % capacity_];
}

std::vector<cv::Mat> FlowRingBuffer::Flows() const {
  std::vector<cv::Mat> out;
  for (int i = 0; i < capacity_; ++i) out.push_back(flow(i));
  return out;
}

void FlowRingBuffer::ToNetworkInput(float* out, float clip_px) const {
  for (int i = 0; i < capacity_; ++i) {
    const cv::Mat& f = flow(i);
    FlowToNetworkInput(f, out + static_cast<std::size_t>(i) * 2 * f.total(), clip_px);
  }
}

void FlowToNetworkInput(const cv::Mat& flow, float* out, float clip_px) {
  if (flow.type() != CV_32FC2) throw InputError("FlowToNetworkInput: flow must be CV_32FC2");
  if (!(clip_px > 0)) throw InputError(Msg("flow clip must be > 0 px, got ", clip_px));
  const int w = flow.cols, h = flow.rows;
  const float inv = 1.0f / clip_px;
  float* dx = out;
  float* dy = out + static_cast<std::size_t>(w) * h;
  for (int y = 0; y < h; ++y) {
    const float* f = flow.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      dx[y * w + x] = std::clamp(f[2 * x], -clip_px, clip_px) * inv;
      dy[y * w + x] = std::clamp(f[2 * x + 1], -clip_px, clip_px) * inv;
    }
  }
}

}  // namespace mtp::flow
