#include "flow/flo_io.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "common/error.h"

namespace mtp::flow {
namespace {

constexpr float kFloMagic = 202021.25f;

// The Middlebury colour wheel: 55 hues in six ramps (RY 15, YG 6, GC 4, CB 11, BM 13, MR 6).
std::vector<cv::Vec3f> ColorWheel() {
  const int ry = 15, yg = 6, gc = 4, cb = 11, bm = 13, mr = 6;
  std::vector<cv::Vec3f> w;
  for (int i = 0; i < ry; ++i) w.push_back({255, 255.0f * i / ry, 0});
  for (int i = 0; i < yg; ++i) w.push_back({255 - 255.0f * i / yg, 255, 0});
  for (int i = 0; i < gc; ++i) w.push_back({0, 255, 255.0f * i / gc});
  for (int i = 0; i < cb; ++i) w.push_back({0, 255 - 255.0f * i / cb, 255});
  for (int i = 0; i < bm; ++i) w.push_back({255.0f * i / bm, 0, 255});
  for (int i = 0; i < mr; ++i) w.push_back({255, 0, 255 - 255.0f * i / mr});
  return w;
}

}  // namespace

void WriteFlo(const std::string& path, const cv::Mat& flow) {
  if (flow.empty() || flow.type() != CV_32FC2)
    throw InputError(Msg("flow written to '", path, "' must be a non-empty CV_32FC2 image"));
  std::ofstream out(path, std::ios::binary);
  if (!out) throw SystemError(Msg("cannot write '", path, "': ", std::strerror(errno)));
  const std::int32_t w = flow.cols, h = flow.rows;
  out.write(reinterpret_cast<const char*>(&kFloMagic), 4);
  out.write(reinterpret_cast<const char*>(&w), 4);
  out.write(reinterpret_cast<const char*>(&h), 4);
  for (int y = 0; y < h; ++y) out.write(reinterpret_cast<const char*>(flow.ptr<float>(y)), 8 * w);
  if (!out) throw SystemError(Msg("writing '", path, "' failed: ", std::strerror(errno)));
}

cv::Mat ReadFlo(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(Msg("cannot read '", path, "': ", std::strerror(errno)));
  float magic = 0;
  std::int32_t w = 0, h = 0;
  in.read(reinterpret_cast<char*>(&magic), 4);
  in.read(reinterpret_cast<char*>(&w), 4);
  in.read(reinterpret_cast<char*>(&h), 4);
  if (!in) throw InputError(Msg("'", path, "' is not a .flo file: shorter than its header"));
  if (magic != kFloMagic)
    throw InputError(
        Msg("'", path, "' is not a .flo file: bad magic ", magic, " (want 202021.25)"));
  if (w <= 0 || h <= 0 || w > 1 << 15 || h > 1 << 15)
    throw InputError(Msg("'", path, "' has a bad flow size ", w, "x", h));
  cv::Mat flow(h, w, CV_32FC2);
  for (int y = 0; y < h; ++y) in.read(reinterpret_cast<char*>(flow.ptr<float>(y)), 8 * w);
  if (!in)
    throw InputError(Msg("'", path, "' is truncated: expected ", w, "x", h, " flow vectors"));
  in.peek();
  if (!in.eof())
    throw InputError(Msg("'", path, "' has trailing bytes after its ", w, "x", h, " flow"));
  return flow;
}

cv::Mat FlowToColor(const cv::Mat& flow, float max_px) {
  if (flow.empty() || flow.type() != CV_32FC2)
    throw InputError("FlowToColor: flow must be a non-empty CV_32FC2 image");
  static const std::vector<cv::Vec3f> wheel = ColorWheel();
  const int n = static_cast<int>(wheel.size());
  if (max_px <= 0) {
    for (int y = 0; y < flow.rows; ++y)
      for (int x = 0; x < flow.cols; ++x) {
        const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
        const float r = std::hypot(f[0], f[1]);
        if (std::isfinite(r)) max_px = std::max(max_px, r);
      }
    if (max_px <= 0) max_px = 1;
  }
  cv::Mat rgb(flow.size(), CV_8UC3);
  for (int y = 0; y < flow.rows; ++y)
    for (int x = 0; x < flow.cols; ++x) {
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      const float u = f[0] / max_px, v = f[1] / max_px;
      if (!std::isfinite(u) || !std::isfinite(v)) {
        rgb.at<cv::Vec3b>(y, x) = {0, 0, 0};
        continue;
      }
      const float rad = std::sqrt(u * u + v * v);
      const float a = std::atan2(-v, -u) / static_cast<float>(M_PI);
      const float fk = (a + 1) / 2 * (n - 1);
      const int k0 = static_cast<int>(std::floor(fk));
      const int k1 = (k0 + 1) % n;
      const float t = fk - k0;
      cv::Vec3b out;
      for (int c = 0; c < 3; ++c) {
        float col = ((1 - t) * wheel[k0][c] + t * wheel[k1][c]) / 255.0f;
        // Saturation grows with length; beyond max_px the colour darkens.
        col = rad <= 1 ? 1 - rad * (1 - col) : col * 0.75f;
        out[c] = static_cast<std::uint8_t>(std::lround(255 * col));
      }
      rgb.at<cv::Vec3b>(y, x) = out;
    }
  return rgb;
}

void WriteFlowPng(const std::string& path, const cv::Mat& flow, float max_px) {
  cv::Mat bgr;
  cv::cvtColor(FlowToColor(flow, max_px), bgr, cv::COLOR_RGB2BGR);
  bool ok = false;
  try {
    ok = cv::imwrite(path, bgr);
  } catch (const cv::Exception& e) {
    throw SystemError(Msg("cannot write '", path, "': ", e.what()));
  }
  if (!ok) throw SystemError(Msg("cannot write '", path, "'"));
}

}  // namespace mtp::flow
