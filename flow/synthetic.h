// Synthetic frame pairs with exact, analytic ground-truth flow, for tests, the accuracy suite
// and the microbenchmarks. Images are drawn from a procedural texture (a continuous function of
// the plane, built from a caller-seeded generator) so that both frames are sampled exactly,
// with no interpolation error in the ground truth.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

namespace mtp::flow {

// A continuous grey texture on the plane: soft-edged discs and bars of random intensity over a
// smooth shading gradient plus two octaves of fine sinusoidal detail. Intensity in [0, 255].
class ProceduralTexture {
 public:
  // `scale` is the image side the texture is designed for (features scale with it).
  ProceduralTexture(std::mt19937_64& rng, double scale);
  double operator()(double x, double y) const;

 private:
  struct Blob {
    double cx, cy, rx, ry, c, s, value;
  };
  struct Wave {
    double kx, ky, phase, amp;
  };
  double base_, gx_, gy_;
  std::vector<Blob> blobs_;
  std::vector<Wave> waves_;
};

// How the second frame moves relative to the first.
struct MotionSpec {
  enum class Kind { kTranslation, kRotation, kZoom, kObject };
  Kind kind = Kind::kTranslation;
  double dx = 0, dy = 0;  // translation (kTranslation, kObject), px
  double angle = 0;       // rotation about the image centre, rad (kRotation)
  double zoom = 1;        // scale about the image centre (kZoom)
  std::string name;       // e.g. "translate(0.4,-0.3)"
};

struct FlowPair {
  std::string name;
  cv::Mat prev, next;  // CV_8UC3 RGB (grey replicated), or what the producer gives
  cv::Mat truth;       // CV_32FC2 ground-truth flow prev -> next, px
  cv::Mat valid;       // CV_8UC1, 255 where the truth is defined (point stays visible)
};

// Renders a pair of `size` x `size` frames of a fresh texture drawn from `seed` moved by `m`.
// kObject: a textured rectangle (a quarter of the image) moves by (dx, dy) over a static
// textured background; pixels it covers or uncovers are marked invalid where the truth is
// ambiguous (background points hidden in the second frame).
FlowPair MakeSyntheticPair(const MotionSpec& m, int size, std::uint64_t seed);

// The standard set used by tests and the accuracy suite: sub-pixel and multi-pixel
// translations, a rotation, a zoom and two moving objects.
std::vector<MotionSpec> StandardMotions();

}  // namespace mtp::flow
