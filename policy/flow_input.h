// The optical-flow input path shared by training and inference: frames are
// resized to obs.image_size with the RGB path's area filter before the flow is computed, each
// flow becomes the network's 2 channels (dx, dy) clipped to +/- clip_px and divided by clip_px,
// and is cropped exactly like the RGB frame it ends at.
#pragma once

#include <ATen/core/Tensor.h>

#include <opencv2/core.hpp>

namespace mtp::policy {

// A uint8 CHW frame [3, H, W] (any strides) -> an owned CV_8UC3 HWC image.
cv::Mat ChwFrameToMat(const at::Tensor& frame);
// A flow (CV_32FC2, px) -> the network input [2, H, W] float (flow::FlowToNetworkInput).
at::Tensor FlowToTensor(const cv::Mat& flow, double clip_px);
// The renderer's flow [H, W, 2] float px at the camera's size -> CV_32FC2 at size x size:
// area-averaged like the frames, the x (y) values scaled by size / W (size / H). InputError for
// a wrong shape or non-finite values.
cv::Mat ResizeGroundTruthFlow(const at::Tensor& flow, int size);

}  // namespace mtp::policy
