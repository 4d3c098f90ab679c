#include "bench/eval/video.h"

#include <spdlog/spdlog.h>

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
    // H.264 (OpenCV's FFmpeg backend with libx264), which browsers and players decode; MPEG-4
    // Part 2 only where this OpenCV has no H.264 encoder.
    writer_.open(path_, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps_, bgr.size());
    if (!writer_.isOpened()) {
      spdlog::warn("no H.264 encoder in this OpenCV: '{}' is written as MPEG-4 Part 2 (mp4v)",
                   path_);
      writer_.open(path_, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, bgr.size());
    }
    if (!writer_.isOpened())
      throw SystemError(Msg("cannot open '", path_, "' for writing an MP4 (OpenCV VideoWriter)"));
  }
  writer_.write(bgr);
}

}  // namespace mtp::eval
