#include "policy/flow_input.h"

#include <ATen/ATen.h>

#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "flow/ring_buffer.h"

namespace mtp::policy {

cv::Mat ChwFrameToMat(const at::Tensor& frame) {
  MTP_CHECK(frame.dim() == 3 && frame.size(0) == 3 && frame.scalar_type() == at::kByte,
            "frame of shape ", frame.sizes());
  auto hwc = frame.permute({1, 2, 0}).contiguous();
  cv::Mat view(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3,
               hwc.data_ptr<uint8_t>());
  return view.clone();
}

at::Tensor FlowToTensor(const cv::Mat& flow, double clip_px) {
  auto out = at::empty({2, flow.rows, flow.cols}, at::kFloat);
  flow::FlowToNetworkInput(flow, out.data_ptr<float>(), static_cast<float>(clip_px));
  return out;
}

cv::Mat ResizeGroundTruthFlow(const at::Tensor& flow, int size) {
  if (!flow.defined() || flow.dim() != 3 || flow.size(2) != 2 || flow.size(0) < 1 ||
      flow.size(1) < 1) {
    throw InputError(Msg("observation flow has shape ",
                         flow.defined() ? flow.sizes() : at::IntArrayRef{},
                         ", expected [H, W, 2] px (the renderer's ground-truth flow)"));
  }
  auto f = flow.to(at::kCPU, at::kFloat).contiguous();
  if (!at::isfinite(f).all().item<bool>()) {
    throw InputError("observation flow has non-finite (NaN or inf) values");
  }
  const int h = static_cast<int>(f.size(0)), w = static_cast<int>(f.size(1));
  cv::Mat src(h, w, CV_32FC2, f.data_ptr<float>());
  cv::Mat out;
  if (h == size && w == size) {
    out = src.clone();
  } else {
    cv::resize(src, out, cv::Size(size, size), 0, 0, cv::INTER_AREA);
  }
  const float sx = static_cast<float>(size) / w, sy = static_cast<float>(size) / h;
  for (int y = 0; y < size; ++y) {
    auto* p = out.ptr<cv::Vec2f>(y);
    for (int x = 0; x < size; ++x) p[x] = cv::Vec2f(p[x][0] * sx, p[x][1] * sy);
  }
  return out;
}

}  // namespace mtp::policy
