#include "bench/eval/observation.h"

#include <ATen/ATen.h>

#include "common/error.h"

namespace mtp::eval {

at::Tensor ImageTensor(const cv::Mat& rgb) {
  MTP_CHECK(rgb.type() == CV_8UC3 && !rgb.empty(), "policy camera frame must be CV_8UC3");
  cv::Mat c = rgb.isContinuous() ? rgb : rgb.clone();
  return at::from_blob(c.data, {c.rows, c.cols, 3}, at::kByte).clone();
}

at::Tensor StateTensor(const Eigen::VectorXd& s) {
  auto t = at::empty({s.size()}, at::kFloat);
  float* p = t.data_ptr<float>();
  for (int i = 0; i < s.size(); ++i) p[i] = static_cast<float>(s[i]);
  return t;
}

}  // namespace mtp::eval
