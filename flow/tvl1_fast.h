// Our own TV-L1 optical flow for small images ("fast" in the registry).
//
// The energy and scheme are those of OpenCV's DualTVL1OpticalFlow (Zach, Pock and Bischof 2007,
// as written up by Sanchez, Meinhardt-Llopis and Facciolo, IPOL 2013): a coarse-to-fine image
// pyramid; at each level a few warpings of the second image (bicubic or bilinear; by default
// I1 alone, its gradient then taken from the warped image), each followed
// by an optional median filter of the flow and the thresholding step + dual/primal iterations.
// What differs is the engineering, not the mathematics:
//   - every buffer (pyramid, flow, dual variables, warped gradients) lives in one arena that is
//     allocated when the image size changes and reused afterwards: no allocation per call;
//   - one iteration (thresholding, divergence, primal update, forward gradient, dual update) is
//     ONE sweep over the image, the dual update lagging one row behind the primal one, so the
//     13 arrays it touches stay in L1/L2 and no intermediate (v, div p, grad u) is stored;
//   - the loops are contiguous, branch-free float loops the compiler vectorises (the warping
//     and resampling too: per-row passes over 8 pixels at a time, precomputed tables);
//   - a tuned schedule for 64-256 px (FastConfig): pyramid step 0.75 down to 32 px, 3
//     warpings of at most 30 iterations with an early stop on the RMS update tested every 5,
//     no median filter (a 3x3 / 5x5 sorting-network median on request), and the dual
//     variables warm-started from the coarser level;
//   - no threads (a 128 px flow is too small to amortise a thread pool's wake-up).
// Pixels whose warped position leaves the image contribute no data term (as OpenCV's zero
// border does); the TV term fills them in.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "flow/estimator.h"

namespace mtp::flow {

class FastTvl1 {
 public:
  explicit FastTvl1(const FastConfig& config);
  // Flow prev -> next into *flow (CV_32FC2, px). Inputs must already pass CheckFlowInputs.
  void Compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat* flow);
  // Dual/primal iterations the last Compute ran, summed over levels and warpings, and the
  // same weighted by the level's pixel count relative to full resolution (cost proxy).
  int last_iterations() const { return last_iterations_; }
  double last_full_res_iterations() const { return last_full_res_iterations_; }
  // 5x5 / 3x3 median of `src` (CV_32FC1) with replicated borders; exposed for tests.
  static void MedianFilter(const cv::Mat& src, int ksize, cv::Mat* dst);

 private:
  struct Plane {
    float* data = nullptr;  // pixel (0, 0); rows at data + y * stride, guard row/col around
    int w = 0, h = 0;
  };
  // Bilinear sampling positions along one axis from an n-pixel source to an m-pixel target
  // (pixel centres aligned): source pixel i0[k] and i0[k] + 1, weight f[k] on the second.
  struct Axis {
    std::vector<int> i0;
    std::vector<float> f;
  };
  struct Level {
    int w = 0, h = 0;
    Plane i0, i1, i1x, i1y, u1, u2;
    float* packed = nullptr;  // (I1, I1x, I1y, 0) per pixel, row stride 4 * stride
    Axis down_x, down_y;      // from the finer level (l - 1) to this one; empty at level 0
    Axis up_x, up_y;          // from the coarser level (l + 1) to this one; empty at the top
  };

  static Axis MakeAxis(int n, int m);
  void Allocate(int width, int height);
  void BuildPyramid();
  void Downsample(const Plane& src, const Level& dst_level, Plane* dst);
  void Resample(const float* src, int src_w, const Axis& ax, const Axis& ay, float scale,
                float* dst);
  void Gradient(const Plane& src, Plane* dx, Plane* dy);
  void Upsample(const Level& coarse, Level* fine);
  void Warp(const Level& level);
  void Median(Level* level);
  void ResetDual(const Level& level);
  void UpsampleDual(const Level& coarse, const Level& fine);

  FastConfig config_;
  int width_ = 0, height_ = 0, stride_ = 0;
  std::vector<float> arena_;
  std::vector<Level> levels_;
  // Full-resolution work planes reused by every level.
  Plane ix_, iy_, inv_grad_, rho_c_, p11_, p12_, p21_, p22_, m1_, m2_, tmp_;
  std::vector<float> warp_rows_;  // per-row scratch of the warping passes
  cv::Mat gray_;                  // float grey conversion buffer
  int last_iterations_ = 0;
  double last_full_res_iterations_ = 0;
};

}  // namespace mtp::flow
