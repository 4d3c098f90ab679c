// MP4 writing shared by `mtpbench video` (expert episodes) and the evaluation runner (policy
// rollouts): one frame per control step, the human camera beside the policy camera.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>

namespace mtp::eval {

// Human view | policy view (upscaled with nearest-neighbour to the human view's height so its
// pixels stay visible), both RGB in; BGR out, as cv::VideoWriter expects.
cv::Mat SideBySideFrame(const cv::Mat& human_rgb, const cv::Mat& policy_rgb);

// An MP4 file (H.264; MPEG-4 Part 2 where OpenCV has no H.264 encoder) opened on its first frame.
class Mp4Writer {
 public:
  Mp4Writer(std::string path, double fps) : path_(std::move(path)), fps_(fps) {}
  // Appends a BGR frame; the first one fixes the size. SystemError if the file cannot be opened.
  void Write(const cv::Mat& bgr);
  // Closes the file (also done by the destructor).
  void Close() { writer_.release(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  double fps_;
  cv::VideoWriter writer_;
};

}  // namespace mtp::eval
