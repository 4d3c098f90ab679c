#include "bench/eval/video.h"

#include <opencv2/imgproc.hpp>

#include "common/error.h"

namespace mtp::eval {

cv::Mat SideBySideFrame(const cv::Mat& human_rgb, const cv::Mat& policy_rgb) {
  cv::Mat big;
  cv::resize(policy_rgb, big,
             cv::Size(human_rgb.rows * policy_rgb.cols / policy_rgb.rows, human_rgb.rows), 0, 0,
             cv::INTER_NEAREST);
  cv::Mat frame;
  cv::hconcat(human_rgb, big, frame);
  cv::cvtColor(frame, frame, cv::COLOR_RGB2BGR);
  return frame;
}

void Mp4Writer::Write(const cv::Mat& bgr) {
  if (!writer_.isOpened()) {
    writer_.open(path_, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, bgr.size());
    if (!writer_.isOpened())
      throw SystemError(
          Msg("cannot open '", path_, "' for writing an MP4 (OpenCV VideoWriter, mp4v)"));
  }
  writer_.write(bgr);
}

}  // namespace mtp::eval
