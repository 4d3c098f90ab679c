// The task's observation as a policy takes it (shared by the evaluation runner and the
// profiler, so both feed the policy the same tensors).
#pragma once

#include <ATen/core/Tensor.h>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace mtp::eval {

// [H, W, 3] uint8 copy of a CV_8UC3 RGB frame.
at::Tensor ImageTensor(const cv::Mat& rgb);
// [S] float copy of the agent state.
at::Tensor StateTensor(const Eigen::VectorXd& state);

}  // namespace mtp::eval
