#include "flow/synthetic.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mtp::flow {
namespace {

double SmoothStep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

std::string Fmt(const char* f, double a, double b = 0) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

// Average of 3x3 samples inside pixel (x, y) (anti-aliasing: the texture has ~1 px edges).
template <typename F>
double PixelValue(const F& f, int x, int y) {
  double acc = 0;
  for (int j = -1; j <= 1; ++j)
    for (int i = -1; i <= 1; ++i) acc += f(x + i / 3.0, y + j / 3.0);
  return acc / 9.0;
}

cv::Mat ToRgb(const cv::Mat& grey) {
  cv::Mat rgb(grey.size(), CV_8UC3);
  for (int y = 0; y < grey.rows; ++y)
    for (int x = 0; x < grey.cols; ++x) {
      const double v = std::clamp(grey.at<double>(y, x), 0.0, 255.0);
      const auto b = static_cast<std::uint8_t>(std::lround(v));
      rgb.at<cv::Vec3b>(y, x) = {b, b, b};
    }
  return rgb;
}

}  // namespace

ProceduralTexture::ProceduralTexture(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(0, 1);
  base_ = 60 + 80 * u(rng);
  gx_ = (u(rng) - 0.5) * 60 / scale;
  gy_ = (u(rng) - 0.5) * 60 / scale;
  const int n_blobs = 60;
  for (int i = 0; i < n_blobs; ++i) {
    Blob b;
    b.cx = (u(rng) * 1.4 - 0.2) * scale;
    b.cy = (u(rng) * 1.4 - 0.2) * scale;
    b.rx = (0.02 + 0.12 * u(rng)) * scale;
    b.ry = (0.02 + 0.12 * u(rng)) * scale;
    const double a = u(rng) * M_PI;
    b.c = std::cos(a);
    b.s = std::sin(a);
    b.value = (u(rng) - 0.5) * 140;
    blobs_.push_back(b);
  }
  for (int i = 0; i < 4; ++i) {
    Wave w;
    const double period = (i < 2 ? 0.12 : 0.05) * scale;
    const double a = u(rng) * 2 * M_PI;
    w.kx = 2 * M_PI / period * std::cos(a);
    w.ky = 2 * M_PI / period * std::sin(a);
    w.phase = u(rng) * 2 * M_PI;
    w.amp = i < 2 ? 10 : 5;
    waves_.push_back(w);
  }
}

double ProceduralTexture::operator()(double x, double y) const {
  double v = base_ + gx_ * x + gy_ * y;
  for (const Blob& b : blobs_) {
    const double dx = x - b.cx, dy = y - b.cy;
    const double a = (b.c * dx + b.s * dy) / b.rx, c = (-b.s * dx + b.c * dy) / b.ry;
    const double r = std::sqrt(a * a + c * c);
    // ~1 px soft edge: the radius in px is about min(rx, ry) * r.
    const double edge = std::min(b.rx, b.ry);
    v += b.value * (1 - SmoothStep((r - 1) * edge + 0.5));
  }
  for (const Wave& w : waves_) v += w.amp * std::sin(w.kx * x + w.ky * y + w.phase);
  return std::clamp(v, 0.0, 255.0);
}

FlowPair MakeSyntheticPair(const MotionSpec& m, int size, std::uint64_t seed) {
  if (size < 16) throw InputError(Msg("synthetic flow pair size must be >= 16, got ", size));
  std::mt19937_64 rng(seed);
  const ProceduralTexture tex(rng, size);
  const ProceduralTexture obj_tex(rng, size);
  const double c = (size - 1) / 2.0;
  cv::Mat g0(size, size, CV_64F), g1(size, size, CV_64F);
  FlowPair p;
  p.name = m.name;
  p.truth.create(size, size, CV_32FC2);
  p.valid.create(size, size, CV_8UC1);
  // Forward map A (frame-0 point -> frame-1 point) and its inverse.
  auto forward = [&](double x, double y, double* fx, double* fy) {
    switch (m.kind) {
      case MotionSpec::Kind::kRotation: {
        const double ca = std::cos(m.angle), sa = std::sin(m.angle);
        *fx = c + ca * (x - c) - sa * (y - c);
        *fy = c + sa * (x - c) + ca * (y - c);
        break;
      }
      case MotionSpec::Kind::kZoom:
        *fx = c + m.zoom * (x - c);
        *fy = c + m.zoom * (y - c);
        break;
      default:
        *fx = x + m.dx;
        *fy = y + m.dy;
    }
  };
  auto inverse = [&](double x, double y, double* ix, double* iy) {
    switch (m.kind) {
      case MotionSpec::Kind::kRotation: {
        const double ca = std::cos(-m.angle), sa = std::sin(-m.angle);
        *ix = c + ca * (x - c) - sa * (y - c);
        *iy = c + sa * (x - c) + ca * (y - c);
        break;
      }
      case MotionSpec::Kind::kZoom:
        *ix = c + (x - c) / m.zoom;
        *iy = c + (y - c) / m.zoom;
        break;
      default:
        *ix = x - m.dx;
        *iy = y - m.dy;
    }
  };
  if (m.kind == MotionSpec::Kind::kObject) {
    // Object: the axis-aligned square [lo, hi)^2 in frame 0, moved by (dx, dy) in frame 1.
    const double lo = 0.3 * size, hi = 0.65 * size;
    auto in_obj = [&](double x, double y) { return x >= lo && x < hi && y >= lo && y < hi; };
    auto frame0 = [&](double x, double y) { return in_obj(x, y) ? obj_tex(x, y) : tex(x, y); };
    auto frame1 = [&](double x, double y) {
      const double ox = x - m.dx, oy = y - m.dy;
      return in_obj(ox, oy) ? obj_tex(ox, oy) : tex(x, y);
    };
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        g0.at<double>(y, x) = PixelValue(frame0, x, y);
        g1.at<double>(y, x) = PixelValue(frame1, x, y);
        const bool on = in_obj(x, y);
        p.truth.at<cv::Vec2f>(y, x) = on ? cv::Vec2f(m.dx, m.dy) : cv::Vec2f(0, 0);
        // A background point is hidden in frame 1 if the moved object covers it; pixels that
        // straddle the object's outline mix two motions: both are invalid.
        const bool hidden = !on && in_obj(x - m.dx, y - m.dy);
        bool edge = false;
        for (int j = -1; j <= 1 && !edge; ++j)
          for (int i = -1; i <= 1; ++i)
            if (in_obj(x + i * 0.5, y + j * 0.5) != on) edge = true;
        const double tx = x + (on ? m.dx : 0), ty = y + (on ? m.dy : 0);
        const bool inside = tx >= 0 && tx <= size - 1 && ty >= 0 && ty <= size - 1;
        p.valid.at<std::uint8_t>(y, x) = (!hidden && !edge && inside) ? 255 : 0;
      }
  } else {
    auto frame1 = [&](double x, double y) {
      double ix, iy;
      inverse(x, y, &ix, &iy);
      return tex(ix, iy);
    };
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        g0.at<double>(y, x) = PixelValue(tex, x, y);
        g1.at<double>(y, x) = PixelValue(frame1, x, y);
        double fx, fy;
        forward(x, y, &fx, &fy);
        p.truth.at<cv::Vec2f>(y, x) = cv::Vec2f(fx - x, fy - y);
        const bool inside = fx >= 0 && fx <= size - 1 && fy >= 0 && fy <= size - 1;
        p.valid.at<std::uint8_t>(y, x) = inside ? 255 : 0;
      }
  }
  p.prev = ToRgb(g0);
  p.next = ToRgb(g1);
  return p;
}

std::vector<MotionSpec> StandardMotions() {
  using K = MotionSpec::Kind;
  std::vector<MotionSpec> v;
  auto tr = [&](double dx, double dy) {
    v.push_back({K::kTranslation, dx, dy, 0, 1, Fmt("translate(%.2f,%.2f)", dx, dy)});
  };
  tr(0.4, -0.3);
  tr(1.75, 0.5);
  tr(-3.6, 2.2);
  v.push_back({K::kRotation, 0, 0, 3.0 * M_PI / 180, 1, Fmt("rotate(%.1f deg)", 3.0)});
  v.push_back({K::kZoom, 0, 0, 0, 1.04, Fmt("zoom(%.2f)", 1.04)});
  v.push_back({K::kObject, 2.5, -1.5, 0, 1, Fmt("object(%.1f,%.1f)", 2.5, -1.5)});
  v.push_back({K::kObject, -4.0, 3.0, 0, 1, Fmt("object(%.1f,%.1f)", -4.0, 3.0)});
  return v;
}

}  // namespace mtp::flow
