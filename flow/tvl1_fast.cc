#include "flow/tvl1_fast.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

#include "common/config.h"
#include "common/error.h"

namespace mtp::flow {
namespace {

constexpr int kPad = 16;       // floats of padding left of column 0 (keeps rows 64-byte aligned)
constexpr int kGuardRows = 2;  // rows above row 0 and below row h-1
constexpr float kMinGrad = 1.1920929e-07f;  // FLT_EPSILON, OpenCV's "no gradient" threshold

int RoundUp(int v, int m) { return (v + m - 1) / m * m; }

// ---- Sorting-network median -------------------------------------------------------------
// Batcher's odd-even merge sort on 32 inputs with every comparator touching an index >= n
// dropped (valid: padding with +inf never moves, since comparators put the minimum at the
// lower index), then pruned to the comparators the middle output depends on. Built at compile
// time so the median kernel is straight-line min/max code over vector registers.
struct Comparator {
  int a, b;
};
template <int N>
struct MedianNetwork {
  Comparator c[256];
  int size;
};

template <int N>
constexpr MedianNetwork<N> MakeMedianNetwork() {
  Comparator all[256] = {};
  int n_all = 0;
  constexpr int kP2 = 32;
  for (int p = 1; p < kP2; p *= 2)
    for (int k = p; k >= 1; k /= 2)
      for (int j = k % p; j <= kP2 - 1 - k; j += 2 * k)
        for (int i = 0; i <= std::min(k - 1, kP2 - j - k - 1); ++i)
          if ((i + j) / (p * 2) == (i + j + k) / (p * 2) && i + j + k < N)
            all[n_all++] = {i + j, i + j + k};
  bool needed[32] = {};
  needed[N / 2] = true;
  bool keep[256] = {};
  for (int i = n_all - 1; i >= 0; --i) {
    if (needed[all[i].a] || needed[all[i].b]) {
      keep[i] = true;
      needed[all[i].a] = needed[all[i].b] = true;
    }
  }
  MedianNetwork<N> net{};
  net.size = 0;
  for (int i = 0; i < n_all; ++i)
    if (keep[i]) net.c[net.size++] = all[i];
  return net;
}

constexpr MedianNetwork<25> kMedian25 = MakeMedianNetwork<25>();
constexpr MedianNetwork<9> kMedian9 = MakeMedianNetwork<9>();

typedef float V8 __attribute__((vector_size(32)));

#define MTP_INLINE inline __attribute__((always_inline))
// Hot kernels get an AVX2/FMA clone picked at load time (portable binary, fast where possible).
// Not under ThreadSanitizer: the clones' ifunc resolver is instrumented and runs during
// relocation, before the tsan runtime exists, and crashes every binary at load.
#ifdef __SANITIZE_THREAD__
#define MTP_CLONES
#else
#define MTP_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#endif

MTP_INLINE V8 Load8(const float* p) {
  V8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
MTP_INLINE void Store8(float* p, V8 v) { std::memcpy(p, &v, sizeof v); }

template <int N>
MTP_INLINE void CompareSwap(V8* v, int a, int b) {
  const V8 x = v[a], y = v[b];
  v[a] = x < y ? x : y;
  v[b] = x < y ? y : x;
}

template <int N, const MedianNetwork<N>& kNet, std::size_t... K>
MTP_INLINE void ApplyNetwork(V8* v, std::index_sequence<K...>) {
  (CompareSwap<N>(v, kNet.c[K].a, kNet.c[K].b), ...);
}

// Median of a k x k window (k = 3 or 5) for 8 consecutive pixels: rows[] are the k source rows
// (already clamped), each readable from x - k/2 to x + 7 + k/2.
template <int K>
MTP_INLINE V8 Median8(const float* const* rows, int x) {
  constexpr int kN = K * K;
  V8 v[kN];
  for (int r = 0; r < K; ++r)
    for (int c = 0; c < K; ++c) v[r * K + c] = Load8(rows[r] + x + c - K / 2);
  if constexpr (K == 5) {
    ApplyNetwork<25, kMedian25>(v, std::make_index_sequence<kMedian25.size>());
  } else {
    ApplyNetwork<9, kMedian9>(v, std::make_index_sequence<kMedian9.size>());
  }
  return v[kN / 2];
}

// Median of plane rows with replicated borders; src must have K/2 replicated columns on both
// sides and 8 readable columns past w (the arena's padding).
template <int K>
MTP_INLINE void MedianPlane(const float* src, int w, int h, int stride, float* dst) {
  for (int y = 0; y < h; ++y) {
    const float* rows[K];
    for (int r = 0; r < K; ++r) {
      const int yy = std::clamp(y + r - K / 2, 0, h - 1);
      rows[r] = src + static_cast<std::ptrdiff_t>(yy) * stride;
    }
    float* out = dst + static_cast<std::ptrdiff_t>(y) * stride;
    for (int x = 0; x < w; x += 8) Store8(out + x, Median8<K>(rows, x));
  }
}

MTP_CLONES void MedianPlane5(const float* src, int w, int h, int stride, float* dst) {
  MedianPlane<5>(src, w, h, stride, dst);
}
MTP_CLONES void MedianPlane3(const float* src, int w, int h, int stride, float* dst) {
  MedianPlane<3>(src, w, h, stride, dst);
}

// Everything one dual/primal iteration reads and writes (planes share one stride).
struct IterateArgs {
  int w, h, stride;
  float lt, theta, taut;  // lambda * theta, theta, tau / theta
  float *u1, *u2;
  const float *ix, *iy, *inv_grad, *rho_c;
  float *p11, *p12, *p21, *p22;
};

// One dual/primal iteration in one sweep; the dual update of row y-1 runs right after the
// primal update of row y (it needs u at rows y-1 and y; the primal update of row y needs p at
// rows y-1 and y from the previous iteration, which is why the dual lags one row).
template <bool kError>
MTP_INLINE float IterateImpl(const IterateArgs& a) {
  const int w = a.w, h = a.h, s = a.stride;
  const float lt = a.lt, theta = a.theta, taut = a.taut;
  float* __restrict U1 = a.u1;
  float* __restrict U2 = a.u2;
  const float* __restrict IX = a.ix;
  const float* __restrict IY = a.iy;
  const float* __restrict IG = a.inv_grad;
  const float* __restrict RC = a.rho_c;
  float* __restrict P11 = a.p11;
  float* __restrict P12 = a.p12;
  float* __restrict P21 = a.p21;
  float* __restrict P22 = a.p22;
  float err = 0;
  for (int y = 0; y <= h; ++y) {
    if (y < h) {
      const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * s;
      float* __restrict u1 = U1 + o;
      float* __restrict u2 = U2 + o;
      const float* __restrict ix = IX + o;
      const float* __restrict iy = IY + o;
      const float* __restrict ig = IG + o;
      const float* __restrict rc = RC + o;
      const float* __restrict p11 = P11 + o;
      const float* __restrict p12 = P12 + o;
      const float* __restrict p12u = P12 + o - s;
      const float* __restrict p21 = P21 + o;
      const float* __restrict p22 = P22 + o;
      const float* __restrict p22u = P22 + o - s;
      float e = 0;
      // The row pointers never overlap (distinct planes): no run-time alias checks.
#pragma GCC ivdep
      for (int x = 0; x < w; ++x) {
        const float a1 = u1[x], a2 = u2[x];
        const float gx = ix[x], gy = iy[x];
        const float rho = rc[x] + gx * a1 + gy * a2;
        // Thresholding step TH: v = u + clamp(-rho / |grad|^2, -lt, lt) grad I1.
        const float fi = std::min(std::max(-rho * ig[x], -lt), lt);
        const float d1 = p11[x] - p11[x - 1] + p12[x] - p12u[x];
        const float d2 = p21[x] - p21[x - 1] + p22[x] - p22u[x];
        const float n1 = a1 + fi * gx + theta * d1;
        const float n2 = a2 + fi * gy + theta * d2;
        if (kError) e += (n1 - a1) * (n1 - a1) + (n2 - a2) * (n2 - a2);
        u1[x] = n1;
        u2[x] = n2;
      }
      u1[w] = u1[w - 1];
      u2[w] = u2[w - 1];
      err += e;
    } else {
      std::memcpy(U1 + static_cast<std::ptrdiff_t>(h) * s,
                  U1 + static_cast<std::ptrdiff_t>(h - 1) * s, sizeof(float) * (w + 1));
      std::memcpy(U2 + static_cast<std::ptrdiff_t>(h) * s,
                  U2 + static_cast<std::ptrdiff_t>(h - 1) * s, sizeof(float) * (w + 1));
    }
    if (y >= 1) {
      const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y - 1) * s;
      const float* __restrict u1 = U1 + o;
      const float* __restrict u2 = U2 + o;
      const float* __restrict u1n = U1 + o + s;
      const float* __restrict u2n = U2 + o + s;
      float* __restrict p11 = P11 + o;
      float* __restrict p12 = P12 + o;
      float* __restrict p21 = P21 + o;
      float* __restrict p22 = P22 + o;
      // The row pointers never overlap (distinct planes): no run-time alias checks.
#pragma GCC ivdep
      for (int x = 0; x < w; ++x) {
        const float u1x = u1[x + 1] - u1[x], u1y = u1n[x] - u1[x];
        const float u2x = u2[x + 1] - u2[x], u2y = u2n[x] - u2[x];
        const float g1 = 1.0f / (1.0f + taut * std::sqrt(u1x * u1x + u1y * u1y));
        const float g2 = 1.0f / (1.0f + taut * std::sqrt(u2x * u2x + u2y * u2y));
        p11[x] = (p11[x] + taut * u1x) * g1;
        p12[x] = (p12[x] + taut * u1y) * g1;
        p21[x] = (p21[x] + taut * u2x) * g2;
        p22[x] = (p22[x] + taut * u2y) * g2;
      }
    }
  }
  return err;
}

MTP_CLONES float IterateWithError(const IterateArgs& a) { return IterateImpl<true>(a); }
MTP_CLONES void IterateNoError(const IterateArgs& a) { IterateImpl<false>(a); }

// Everything the warping step reads and writes. `packed` holds (I1, I1x, I1y, 0) per pixel,
// row stride 4 * stride, with a replicated 1-px border (columns -1 and w, rows -1 and h): one
// 16-byte load fetches a tap of all three images, and the taps of a point inside the image
// need no clamping. `rows` is scratch for one image row (WarpScratchFloats(stride) floats).
struct WarpArgs {
  int w, h, stride;
  const float *i0, *packed, *u1, *u2;
  float *ix, *iy, *inv_grad, *rho_c;
  float* rows;
  // WarpCubicImage only: I1 with a replicated 1-px border, and planes for the warped I1 (with
  // columns -1 and w written) and the inside mask.
  const float* i1 = nullptr;
  float *warped = nullptr, *inside = nullptr;
};

// Scratch of the row passes: 8 weight rows, the tap offsets, the inside mask and the warped
// I1 of one row.
constexpr int kWarpScratchRows = 11;

typedef float V4 __attribute__((vector_size(16)));
typedef float V16 __attribute__((vector_size(64)));
typedef std::int32_t I8 __attribute__((vector_size(32)));
MTP_INLINE V4 Load4(const float* p) {
  V4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
MTP_INLINE V16 Load16(const float* p) {
  V16 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
MTP_INLINE I8 Splat8(std::int32_t v) { return I8{v, v, v, v, v, v, v, v}; }
MTP_INLINE V8 Splat8(float v) { return V8{v, v, v, v, v, v, v, v}; }

// Each row is warped in three passes so that the per-pixel arithmetic runs on 8 pixels at once
// and only the tap gathering stays per pixel: (1) positions, weights, tap offsets and the
// inside mask; (2) per pixel, the 16 (or 4) packed taps weighted into (I1, I1x, I1y); (3) the
// linearisation of the data term. A point outside the image is gathered at (0, 0) (valid
// memory) and masked to "no data term" in pass 3; the comparisons are written so that a NaN
// position counts as outside. Passes 1 and 3 run up to the row's padding (multiple of 8
// columns; columns >= w come out as "outside", so the work planes stay zero there).
template <bool kCubic>
MTP_INLINE void WarpImpl(const WarpArgs& a) {
  const int w = a.w, h = a.h, s = a.stride, s4 = 4 * a.stride;
  const int wv = RoundUp(w, 8);
  const float* __restrict P = a.packed;
  float* __restrict wx0 = a.rows;
  float* __restrict wx1 = wx0 + s;
  float* __restrict wx2 = wx1 + s;
  float* __restrict wx3 = wx2 + s;
  float* __restrict wy0 = wx3 + s;
  float* __restrict wy1 = wy0 + s;
  float* __restrict wy2 = wy1 + s;
  float* __restrict wy3 = wy2 + s;
  std::int32_t* __restrict off = reinterpret_cast<std::int32_t*>(wy3 + s);
  float* __restrict inside = wy3 + 2 * s;
  float* __restrict warped = wy3 + 3 * s;
  const V8 zero = Splat8(0.0f), one = Splat8(1.0f), xmax = Splat8(w - 1.0f);
  const V8 ymax = Splat8(h - 1.0f), min_grad = Splat8(kMinGrad);
  const I8 lane{0, 1, 2, 3, 4, 5, 6, 7}, last_x0 = Splat8(w - 2), last_y0 = Splat8(h - 2);
  for (int y = 0; y < h; ++y) {
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * s;
    const float* __restrict u1 = a.u1 + o;
    const float* __restrict u2 = a.u2 + o;
    const float* __restrict i0 = a.i0 + o;
    float* __restrict ix = a.ix + o;
    float* __restrict iy = a.iy + o;
    float* __restrict ig = a.inv_grad + o;
    float* __restrict rc = a.rho_c + o;
    for (int x = 0; x < wv; x += 8) {
      const I8 xi = lane + x;
      const V8 xw = __builtin_convertvector(xi, V8) + Load8(u1 + x);
      const V8 yw = static_cast<float>(y) + Load8(u2 + x);
      const I8 in = (xw >= zero) & (xw <= xmax) & (yw >= zero) & (yw <= ymax) & (xi < w);
      const V8 xc = in ? xw : zero, yc = in ? yw : zero;
      I8 x0 = __builtin_convertvector(xc, I8), y0 = __builtin_convertvector(yc, I8);
      x0 = x0 < last_x0 ? x0 : last_x0;
      y0 = y0 < last_y0 ? y0 : last_y0;
      const V8 fx = xc - __builtin_convertvector(x0, V8);
      const V8 fy = yc - __builtin_convertvector(y0, V8);
      Store8(inside + x, in ? one : zero);
      I8 tap;
      if constexpr (kCubic) {
        // Keys cubic convolution weights (a = -0.5, Catmull-Rom, as in the IPOL TV-L1).
        const V8 x2 = fx * fx, x3 = x2 * fx, y2 = fy * fy, y3 = y2 * fy;
        Store8(wx0 + x, -0.5f * x3 + x2 - 0.5f * fx);
        Store8(wx1 + x, 1.5f * x3 - 2.5f * x2 + 1.0f);
        Store8(wx2 + x, -1.5f * x3 + 2.0f * x2 + 0.5f * fx);
        Store8(wx3 + x, 0.5f * x3 - 0.5f * x2);
        Store8(wy0 + x, -0.5f * y3 + y2 - 0.5f * fy);
        Store8(wy1 + x, 1.5f * y3 - 2.5f * y2 + 1.0f);
        Store8(wy2 + x, -1.5f * y3 + 2.0f * y2 + 0.5f * fy);
        Store8(wy3 + x, 0.5f * y3 - 0.5f * y2);
        tap = (y0 - 1) * s4 + 4 * (x0 - 1);
      } else {
        Store8(wx0 + x, 1.0f - fx);
        Store8(wx1 + x, fx);
        Store8(wy0 + x, 1.0f - fy);
        Store8(wy1 + x, fy);
        tap = y0 * s4 + 4 * x0;
      }
      std::memcpy(off + x, &tap, sizeof tap);
    }
    for (int x = 0; x < wv; ++x) {
      const float* r0 = P + off[x];
      const float* r1 = r0 + s4;
      V4 t;
      if constexpr (kCubic) {
        // The 4 taps of a row are 16 consecutive floats: one 64-byte load per row, the 4 rows
        // weighted by wy, then by wx per tap, and the 4 taps summed (16 loads -> 4).
        const float* r2 = r1 + s4;
        const float* r3 = r2 + s4;
        const float b0 = wy0[x], b1 = wy1[x], b2 = wy2[x], b3 = wy3[x];
        const V8 lo = b0 * Load8(r0) + b1 * Load8(r1) + b2 * Load8(r2) + b3 * Load8(r3);
        const V8 hi =
            b0 * Load8(r0 + 8) + b1 * Load8(r1 + 8) + b2 * Load8(r2 + 8) + b3 * Load8(r3 + 8);
        const float a0 = wx0[x], a1 = wx1[x], a2 = wx2[x], a3 = wx3[x];
        const V8 h =
            lo * V8{a0, a0, a0, a0, a1, a1, a1, a1} + hi * V8{a2, a2, a2, a2, a3, a3, a3, a3};
        t = __builtin_shufflevector(h, h, 0, 1, 2, 3) + __builtin_shufflevector(h, h, 4, 5, 6, 7);
      } else {
        t = wy0[x] * (wx0[x] * Load4(r0) + wx1[x] * Load4(r0 + 4)) +
            wy1[x] * (wx0[x] * Load4(r1) + wx1[x] * Load4(r1 + 4));
      }
      warped[x] = t[0];
      ix[x] = t[1];
      iy[x] = t[2];
    }
    for (int x = 0; x < wv; x += 8) {
      const I8 in = Load8(inside + x) != zero;
      const V8 gx = in ? Load8(ix + x) : zero, gy = in ? Load8(iy + x) : zero;
      const V8 g = gx * gx + gy * gy;
      Store8(ix + x, gx);
      Store8(iy + x, gy);
      Store8(ig + x, g > min_grad ? 1.0f / g : zero);
      const V8 r = Load8(warped + x) - gx * Load8(u1 + x) - gy * Load8(u2 + x) - Load8(i0 + x);
      Store8(rc + x, in ? r : zero);
    }
  }
}

MTP_CLONES void WarpCubic(const WarpArgs& a) { WarpImpl<true>(a); }
MTP_CLONES void WarpLinear(const WarpArgs& a) { WarpImpl<false>(a); }

// Bicubic warping of I1 alone (one channel; `i1` has a replicated 1-px border), then the
// gradient of the warped image by centred differences (one-sided halves at the border, as
// Gradient) instead of warping I1x and I1y: 4 taps of 16 bytes per pixel instead of 16. Pass 1
// per row: positions (clamped into the image, so an outside point's warped value is a border
// value and does not corrupt its neighbours' differences; NaN counts as outside), Keys weights,
// tap offsets, inside mask; pass 2 per pixel: the 16-tap sum; after all rows, pass 3 per row:
// the differences and the linearisation, 8 pixels at a time.
MTP_CLONES void WarpCubicImage(const WarpArgs& a) {
  const int w = a.w, h = a.h, s = a.stride;
  const int wv = RoundUp(w, 8);
  const float* __restrict I1 = a.i1;
  float* __restrict wx = a.rows;  // 4 weights per pixel, interleaved
  float* __restrict wy0 = wx + 4 * s;
  float* __restrict wy1 = wy0 + s;
  float* __restrict wy2 = wy1 + s;
  float* __restrict wy3 = wy2 + s;
  std::int32_t* __restrict off = reinterpret_cast<std::int32_t*>(wy3 + s);
  const V8 zero = Splat8(0.0f), one = Splat8(1.0f), xmax = Splat8(w - 1.0f);
  const V8 ymax = Splat8(h - 1.0f), min_grad = Splat8(kMinGrad);
  const I8 lane{0, 1, 2, 3, 4, 5, 6, 7}, last_x0 = Splat8(w - 2), last_y0 = Splat8(h - 2);
  for (int y = 0; y < h; ++y) {
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * s;
    const float* __restrict u1 = a.u1 + o;
    const float* __restrict u2 = a.u2 + o;
    float* __restrict warped = a.warped + o;
    float* __restrict inside = a.inside + o;
    for (int x = 0; x < wv; x += 8) {
      const I8 xi = lane + x;
      const V8 xw = __builtin_convertvector(xi, V8) + Load8(u1 + x);
      const V8 yw = static_cast<float>(y) + Load8(u2 + x);
      const I8 in = (xw >= zero) & (xw <= xmax) & (yw >= zero) & (yw <= ymax) & (xi < w);
      V8 xc = xw > zero ? xw : zero, yc = yw > zero ? yw : zero;
      xc = xc < xmax ? xc : xmax;
      yc = yc < ymax ? yc : ymax;
      I8 x0 = __builtin_convertvector(xc, I8), y0 = __builtin_convertvector(yc, I8);
      x0 = x0 < last_x0 ? x0 : last_x0;
      y0 = y0 < last_y0 ? y0 : last_y0;
      const V8 fx = xc - __builtin_convertvector(x0, V8);
      const V8 fy = yc - __builtin_convertvector(y0, V8);
      Store8(inside + x, in ? one : zero);
      const V8 x2 = fx * fx, x3 = x2 * fx, y2 = fy * fy, y3 = y2 * fy;
      const V8 k0 = -0.5f * x3 + x2 - 0.5f * fx, k1 = 1.5f * x3 - 2.5f * x2 + 1.0f;
      const V8 k2 = -1.5f * x3 + 2.0f * x2 + 0.5f * fx, k3 = 0.5f * x3 - 0.5f * x2;
      {
        // 4 x 8 transpose: weights of pixel x + j at wx[4 (x + j) .. 4 (x + j) + 3].
        const V8 t0 = __builtin_shufflevector(k0, k1, 0, 8, 1, 9, 4, 12, 5, 13);
        const V8 t1 = __builtin_shufflevector(k0, k1, 2, 10, 3, 11, 6, 14, 7, 15);
        const V8 t2 = __builtin_shufflevector(k2, k3, 0, 8, 1, 9, 4, 12, 5, 13);
        const V8 t3 = __builtin_shufflevector(k2, k3, 2, 10, 3, 11, 6, 14, 7, 15);
        // t0 = (k0_0 k1_0 k0_1 k1_1 | k0_4 k1_4 k0_5 k1_5), t2 likewise for k2, k3.
        const V8 q0 = __builtin_shufflevector(t0, t2, 0, 1, 8, 9, 2, 3, 10, 11);    // px 0, 1
        const V8 q1 = __builtin_shufflevector(t1, t3, 0, 1, 8, 9, 2, 3, 10, 11);    // px 2, 3
        const V8 q2 = __builtin_shufflevector(t0, t2, 4, 5, 12, 13, 6, 7, 14, 15);  // px 4, 5
        const V8 q3 = __builtin_shufflevector(t1, t3, 4, 5, 12, 13, 6, 7, 14, 15);  // px 6, 7
        Store8(wx + 4 * x, q0);
        Store8(wx + 4 * x + 8, q1);
        Store8(wx + 4 * x + 16, q2);
        Store8(wx + 4 * x + 24, q3);
      }
      Store8(wy0 + x, -0.5f * y3 + y2 - 0.5f * fy);
      Store8(wy1 + x, 1.5f * y3 - 2.5f * y2 + 1.0f);
      Store8(wy2 + x, -1.5f * y3 + 2.0f * y2 + 0.5f * fy);
      Store8(wy3 + x, 0.5f * y3 - 0.5f * y2);
      const I8 tap = (y0 - 1) * s + (x0 - 1);
      std::memcpy(off + x, &tap, sizeof tap);
    }
    for (int x = 0; x < wv; ++x) {
      const float* r0 = I1 + off[x];
      const V4 acc = wy0[x] * Load4(r0) + wy1[x] * Load4(r0 + s) + wy2[x] * Load4(r0 + 2 * s) +
                     wy3[x] * Load4(r0 + 3 * s);
      const V4 p = acc * Load4(wx + 4 * x);
      warped[x] = (p[0] + p[1]) + (p[2] + p[3]);
    }
    warped[-1] = warped[0];
    warped[w] = warped[w - 1];
  }
  for (int y = 0; y < h; ++y) {
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * s;
    const float* __restrict c = a.warped + o;
    const float* __restrict up = a.warped + static_cast<std::ptrdiff_t>(std::max(y - 1, 0)) * s;
    const float* __restrict dn = a.warped + static_cast<std::ptrdiff_t>(std::min(y + 1, h - 1)) * s;
    const float* __restrict inside = a.inside + o;
    const float* __restrict u1 = a.u1 + o;
    const float* __restrict u2 = a.u2 + o;
    const float* __restrict i0 = a.i0 + o;
    float* __restrict ix = a.ix + o;
    float* __restrict iy = a.iy + o;
    float* __restrict ig = a.inv_grad + o;
    float* __restrict rc = a.rho_c + o;
    for (int x = 0; x < wv; x += 8) {
      const I8 in = Load8(inside + x) != zero;
      const V8 gx = in ? 0.5f * (Load8(c + x + 1) - Load8(c + x - 1)) : zero;
      const V8 gy = in ? 0.5f * (Load8(dn + x) - Load8(up + x)) : zero;
      const V8 g = gx * gx + gy * gy;
      Store8(ix + x, gx);
      Store8(iy + x, gy);
      Store8(ig + x, g > min_grad ? 1.0f / g : zero);
      const V8 r = Load8(c + x) - gx * Load8(u1 + x) - gy * Load8(u2 + x) - Load8(i0 + x);
      Store8(rc + x, in ? r : zero);
    }
  }
}

// The resampler's and the pyramid blur's loops (FastTvl1::Resample, FastTvl1::Downsample), as
// free functions so that they get the AVX2 / AVX-512 clones too.
MTP_CLONES void ResampleKernel(const float* src, int src_w, int s, const int* __restrict xi,
                               const float* __restrict xf, int dw, const int* yi, const float* yf,
                               int dh, float scale, float* __restrict row, float* dst) {
  for (int y = 0; y < dh; ++y) {
    const float* __restrict r0 = src + static_cast<std::ptrdiff_t>(yi[y]) * s;
    const float* __restrict r1 = r0 + s;
    const float fy = yf[y];
    for (int x = 0; x < src_w; ++x) row[x] = r0[x] + fy * (r1[x] - r0[x]);
    float* __restrict out = dst + static_cast<std::ptrdiff_t>(y) * s;
    for (int x = 0; x < dw; ++x) {
      const float a = row[xi[x]], b = row[xi[x] + 1];
      out[x] = scale * (a + xf[x] * (b - a));
    }
  }
}

// Separable blur with kernel k[0 .. 2 radius], replicated borders: src -> mid (horizontal, via
// the `padded` row) -> dst (vertical). Planes share stride s.
MTP_CLONES void BlurKernel(const float* src, int w, int h, int s, const float* k, int radius,
                           float* padded, float* mid, float* dst) {
  for (int y = 0; y < h; ++y) {
    const float* in = src + static_cast<std::ptrdiff_t>(y) * s;
    float* __restrict out = mid + static_cast<std::ptrdiff_t>(y) * s;
    for (int x = -radius; x < w + radius; ++x) padded[x + radius] = in[std::clamp(x, 0, w - 1)];
    for (int x = 0; x < w; ++x) out[x] = 0;
    for (int i = 0; i <= 2 * radius; ++i) {
      const float kv = k[i];
      const float* __restrict p = padded + i;
      for (int x = 0; x < w; ++x) out[x] += kv * p[x];
    }
  }
  for (int y = 0; y < h; ++y) {
    float* __restrict out = dst + static_cast<std::ptrdiff_t>(y) * s;
    for (int x = 0; x < w; ++x) out[x] = 0;
    for (int i = -radius; i <= radius; ++i) {
      const float* __restrict in =
          mid + static_cast<std::ptrdiff_t>(std::clamp(y + i, 0, h - 1)) * s;
      const float kv = k[i + radius];
      for (int x = 0; x < w; ++x) out[x] += kv * in[x];
    }
  }
}

// Interleaves (I1, I1x, I1y, 0) into `packed` (row stride 4 * s) with a replicated 1-px border.
void Pack(const float* i1, const float* i1x, const float* i1y, int w, int h, int s, float* packed) {
  const int s4 = 4 * s;
  for (int y = -1; y <= h; ++y) {
    const std::ptrdiff_t src = static_cast<std::ptrdiff_t>(std::clamp(y, 0, h - 1)) * s;
    float* out = packed + static_cast<std::ptrdiff_t>(y) * s4;
    for (int x = -1; x <= w; ++x) {
      const int xs = std::clamp(x, 0, w - 1);
      out[4 * x] = i1[src + xs];
      out[4 * x + 1] = i1x[src + xs];
      out[4 * x + 2] = i1y[src + xs];
      out[4 * x + 3] = 0.0f;
    }
  }
}

}  // namespace

void FastConfig::Validate(const std::string& where) const {
  const FastConfig& f = *this;
  const std::string w = where + ".";
  Require(f.tau > 0 && f.tau <= 0.25, w + "tau", "in (0, 0.25]", f.tau);
  Require(f.lambda > 0, w + "lambda", "> 0", f.lambda);
  Require(f.theta > 0, w + "theta", "> 0", f.theta);
  Require(f.scales >= 1 && f.scales <= 16, w + "scales", "in [1, 16]", f.scales);
  Require(f.scale_step > 0.1 && f.scale_step < 1, w + "scale_step", "in (0.1, 1)", f.scale_step);
  Require(f.min_size >= 8, w + "min_size", ">= 8", f.min_size);
  Require(f.warps >= 1, w + "warps", ">= 1", f.warps);
  Require(f.iterations >= 1, w + "iterations", ">= 1", f.iterations);
  Require(f.epsilon >= 0, w + "epsilon", ">= 0", f.epsilon);
  Require(f.check_every >= 1, w + "check_every", ">= 1", f.check_every);
  Require(f.median_filtering == 1 || f.median_filtering == 3 || f.median_filtering == 5,
          w + "median_filtering", "1, 3 or 5", f.median_filtering);
}

FastTvl1::Axis FastTvl1::MakeAxis(int n, int m) {
  Axis a;
  const float ratio = static_cast<float>(n) / m;
  for (int k = 0; k < m; ++k) {
    const float src = std::clamp((k + 0.5f) * ratio - 0.5f, 0.0f, n - 1.0f);
    const int i0 = std::min(static_cast<int>(src), n - 2);
    a.i0.push_back(i0);
    a.f.push_back(src - i0);
  }
  return a;
}

// Bilinear resampling of a plane by the precomputed axes, times `scale`: per target row, the
// vertical interpolation of the two source rows (a contiguous loop), then the horizontal one
// by table. The row buffer is the warping scratch (free outside Warp).
void FastTvl1::Resample(const float* src, int src_w, const Axis& ax, const Axis& ay, float scale,
                        float* dst) {
  ResampleKernel(src, src_w, stride_, ax.i0.data(), ax.f.data(), static_cast<int>(ax.i0.size()),
                 ay.i0.data(), ay.f.data(), static_cast<int>(ay.i0.size()), scale,
                 warp_rows_.data(), dst);
}

FastTvl1::FastTvl1(const FastConfig& config) : config_(config) { config.Validate("flow.fast"); }

void FastTvl1::Allocate(int width, int height) {
  if (width == width_ && height == height_) return;
  width_ = width;
  height_ = height;
  stride_ = RoundUp(width, 16) + 2 * kPad;
  // Level sizes: shrink by scale_step until the smaller side would drop below min_size.
  std::vector<std::pair<int, int>> sizes{{width, height}};
  for (int s = 1; s < config_.scales; ++s) {
    const double f = std::pow(config_.scale_step, s);
    const int w = static_cast<int>(std::lround(width * f));
    const int h = static_cast<int>(std::lround(height * f));
    if (std::min(w, h) < config_.min_size) break;
    sizes.emplace_back(w, h);
  }
  const int n_planes = 10 * static_cast<int>(sizes.size()) + 11;  // 6 + 4 (packed) per level
  const std::size_t plane_floats = static_cast<std::size_t>(stride_) * (height + 2 * kGuardRows);
  arena_.assign(plane_floats * n_planes + 16, 0.0f);
  // Align the first plane to 64 bytes; every plane size is a multiple of 16 floats.
  float* base = arena_.data();
  base += (16 - (reinterpret_cast<std::uintptr_t>(base) / sizeof(float)) % 16) % 16;
  int next = 0;
  auto plane = [&](int w, int h) {
    Plane p;
    p.data = base + plane_floats * next++ + kGuardRows * stride_ + kPad;
    p.w = w;
    p.h = h;
    return p;
  };
  levels_.assign(sizes.size(), Level{});
  for (std::size_t l = 0; l < sizes.size(); ++l) {
    Level& L = levels_[l];
    L.w = sizes[l].first;
    L.h = sizes[l].second;
    L.i0 = plane(L.w, L.h);
    L.i1 = plane(L.w, L.h);
    L.i1x = plane(L.w, L.h);
    L.i1y = plane(L.w, L.h);
    L.u1 = plane(L.w, L.h);
    L.u2 = plane(L.w, L.h);
    // Four consecutive plane slots hold the packed (I1, I1x, I1y, 0) image: same layout with
    // every offset times four.
    float* slot = base + plane_floats * next;
    next += 4;
    L.packed = slot + 4 * (kGuardRows * stride_ + kPad);
  }
  for (std::size_t l = 1; l < sizes.size(); ++l) {
    Level& fine = levels_[l - 1];
    Level& coarse = levels_[l];
    coarse.down_x = MakeAxis(fine.w, coarse.w);
    coarse.down_y = MakeAxis(fine.h, coarse.h);
    fine.up_x = MakeAxis(coarse.w, fine.w);
    fine.up_y = MakeAxis(coarse.h, fine.h);
  }
  for (Plane* p : {&ix_, &iy_, &inv_grad_, &rho_c_, &p11_, &p12_, &p21_, &p22_, &m1_, &m2_, &tmp_})
    *p = plane(width, height);
  warp_rows_.assign(static_cast<std::size_t>(kWarpScratchRows) * stride_, 0.0f);
}

// Separable Gaussian blur (sigma from the IPOL paper: 0.6 sqrt(1/step^2 - 1)) followed by
// bilinear resampling at pixel centres.
void FastTvl1::Downsample(const Plane& src, const Level& dst_level, Plane* dst) {
  const float ratio_x = static_cast<float>(src.w) / dst->w;
  const float ratio_y = static_cast<float>(src.h) / dst->h;
  const float step = 1.0f / std::max(ratio_x, ratio_y);
  const float sigma = 0.6f * std::sqrt(std::max(1.0f / (step * step) - 1.0f, 1e-4f));
  const int radius = std::clamp(static_cast<int>(std::ceil(3 * sigma)), 1, 15);
  float k[32];
  float sum = 0;
  for (int i = -radius; i <= radius; ++i)
    sum += k[i + radius] = std::exp(-0.5f * i * i / (sigma * sigma));
  for (int i = 0; i <= 2 * radius; ++i) k[i] /= sum;
  // Horizontal pass src -> m1_ (through a row copy with replicated ends in tmp_'s row 0, free
  // until the vertical pass, so the tap loop has no clamping), vertical pass m1_ -> tmp_.
  BlurKernel(src.data, src.w, src.h, stride_, k, radius, tmp_.data, m1_.data, tmp_.data);
  Resample(tmp_.data, src.w, dst_level.down_x, dst_level.down_y, 1.0f, dst->data);
}

// Centred differences, one-sided halves at the border (OpenCV's centeredGradient).
void FastTvl1::Gradient(const Plane& src, Plane* dx, Plane* dy) {
  const int w = src.w, h = src.h, s = stride_;
  for (int y = 0; y < h; ++y) {
    const float* c = src.data + y * s;
    const float* up = src.data + std::max(y - 1, 0) * s;
    const float* dn = src.data + std::min(y + 1, h - 1) * s;
    float* gx = dx->data + y * s;
    float* gy = dy->data + y * s;
    for (int x = 1; x < w - 1; ++x) gx[x] = 0.5f * (c[x + 1] - c[x - 1]);
    gx[0] = 0.5f * (c[1] - c[0]);
    gx[w - 1] = 0.5f * (c[w - 1] - c[w - 2]);
    for (int x = 0; x < w; ++x) gy[x] = 0.5f * (dn[x] - up[x]);
  }
}

void FastTvl1::BuildPyramid() {
  for (std::size_t l = 1; l < levels_.size(); ++l) {
    Downsample(levels_[l - 1].i0, levels_[l], &levels_[l].i0);
    Downsample(levels_[l - 1].i1, levels_[l], &levels_[l].i1);
  }
  for (Level& L : levels_) {
    if (config_.bicubic && !config_.warp_gradient) {
      // WarpCubicImage reads I1 alone, with a replicated 1-px border.
      const int s = stride_;
      for (int y = 0; y < L.h; ++y) {
        float* r = L.i1.data + y * s;
        r[-1] = r[0];
        r[L.w] = r[L.w - 1];
      }
      std::memcpy(L.i1.data - s - 1, L.i1.data - 1, sizeof(float) * (L.w + 2));
      std::memcpy(L.i1.data + L.h * s - 1, L.i1.data + (L.h - 1) * s - 1,
                  sizeof(float) * (L.w + 2));
    } else {
      Gradient(L.i1, &L.i1x, &L.i1y);
      Pack(L.i1.data, L.i1x.data, L.i1y.data, L.w, L.h, stride_, L.packed);
    }
  }
}

// Bilinear zoom of the coarse flow to the fine level, scaled by the size ratio.
void FastTvl1::Upsample(const Level& coarse, Level* fine) {
  Resample(coarse.u1.data, coarse.w, fine->up_x, fine->up_y, static_cast<float>(fine->w) / coarse.w,
           fine->u1.data);
  Resample(coarse.u2.data, coarse.w, fine->up_x, fine->up_y, static_cast<float>(fine->h) / coarse.h,
           fine->u2.data);
}

// Warps I1 and its gradient by the current flow and linearises the data term around it:
// rho(u) = rho_c + I1x u1 + I1y u2, with inv_grad = 1 / |grad I1|^2 (0 where there is no
// gradient or the warped point leaves the image).
void FastTvl1::Warp(const Level& L) {
  const WarpArgs a{L.w,       L.h,      stride_,  L.i0.data,      L.packed,    L.u1.data,
                   L.u2.data, ix_.data, iy_.data, inv_grad_.data, rho_c_.data, warp_rows_.data()};
  if (config_.bicubic && !config_.warp_gradient) {
    WarpArgs b = a;
    b.i1 = L.i1.data;
    b.warped = m1_.data;
    b.inside = m2_.data;
    WarpCubicImage(b);
  } else if (config_.bicubic) {
    WarpCubic(a);
  } else {
    WarpLinear(a);
  }
}

void FastTvl1::Median(Level* L) {
  const int w = L->w, h = L->h, s = stride_, k = config_.median_filtering;
  for (Plane* u : {&L->u1, &L->u2}) {
    // Replicated borders for the window.
    for (int y = 0; y < h; ++y) {
      float* r = u->data + y * s;
      r[-1] = r[-2] = r[0];
      r[w] = r[w + 1] = r[w - 1];
    }
    Plane* out = (u == &L->u1) ? &m1_ : &m2_;
    if (k == 5) {
      MedianPlane5(u->data, w, h, s, out->data);
    } else {
      MedianPlane3(u->data, w, h, s, out->data);
    }
    std::swap(u->data, out->data);
  }
}

void FastTvl1::ResetDual(const Level& L) {
  const int s = stride_;
  // Rows -1 .. h-1 and columns -1 .. stride-kPad-1: the guard row/column stay zero.
  for (Plane* p : {&p11_, &p12_, &p21_, &p22_})
    std::fill(p->data - s - 1, p->data + (L.h) * s, 0.0f);
}

// Warm start of the dual variables from the coarser level (bilinear, unscaled: p is a unit-free
// direction field with |p| <= 1). The boundary values OpenCV's scheme keeps at zero (p.1 in the
// last column, p.2 in the last row, the guard row and column) are reset to zero.
void FastTvl1::UpsampleDual(const Level& coarse, const Level& fine) {
  const int s = stride_;
  Plane* dual[4] = {&p11_, &p12_, &p21_, &p22_};
  Plane* temp[4] = {&ix_, &iy_, &inv_grad_, &rho_c_};  // free between levels
  for (int k = 0; k < 4; ++k)
    for (int y = 0; y < coarse.h; ++y)
      std::memcpy(temp[k]->data + y * s, dual[k]->data + y * s, sizeof(float) * coarse.w);
  ResetDual(fine);  // zero, guards included; the interior is rewritten below
  for (int k = 0; k < 4; ++k) {
    Resample(temp[k]->data, coarse.w, fine.up_x, fine.up_y, 1.0f, dual[k]->data);
    const bool first_component = (k % 2) == 0;  // p11, p21: x components
    if (first_component) {
      for (int y = 0; y < fine.h; ++y) dual[k]->data[y * s + fine.w - 1] = 0.0f;
    } else {
      std::fill(dual[k]->data + (fine.h - 1) * s, dual[k]->data + (fine.h - 1) * s + fine.w, 0.0f);
    }
  }
}

void FastTvl1::Compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat* flow) {
  Allocate(prev.cols, prev.rows);
  const int s = stride_;
  for (int k = 0; k < 2; ++k) {
    ToGray32(k == 0 ? prev : next, &gray_);
    Plane& dst = k == 0 ? levels_[0].i0 : levels_[0].i1;
    for (int y = 0; y < height_; ++y)
      std::memcpy(dst.data + y * s, gray_.ptr<float>(y), sizeof(float) * width_);
  }
  BuildPyramid();
  last_iterations_ = 0;
  last_full_res_iterations_ = 0;
  const int n = static_cast<int>(levels_.size());
  const double full = static_cast<double>(width_) * height_;
  const float lt = static_cast<float>(config_.lambda * config_.theta);
  const float theta = static_cast<float>(config_.theta);
  const float taut = static_cast<float>(config_.tau / config_.theta);
  for (int l = n - 1; l >= 0; --l) {
    Level& L = levels_[l];
    if (l == n - 1) {
      for (int y = 0; y < L.h; ++y) {
        std::fill(L.u1.data + y * s, L.u1.data + y * s + L.w, 0.0f);
        std::fill(L.u2.data + y * s, L.u2.data + y * s + L.w, 0.0f);
      }
    } else {
      Upsample(levels_[l + 1], &L);
    }
    if (l == n - 1 || !config_.upsample_dual) {
      ResetDual(L);
    } else {
      UpsampleDual(levels_[l + 1], L);
    }
    // Early stop when the mean squared update per pixel drops below epsilon^2 (OpenCV's test).
    const float stop = static_cast<float>(config_.epsilon * config_.epsilon * L.w * L.h);
    int iters = 0;
    for (int warp = 0; warp < config_.warps; ++warp) {
      Warp(L);
      if (config_.median_filtering > 1 && !(l == n - 1 && warp == 0)) Median(&L);
      // Guards for the first sweep's dual update (it reads u at column w and row h).
      for (Plane* u : {&L.u1, &L.u2}) {
        for (int y = 0; y < L.h; ++y) u->data[y * s + L.w] = u->data[y * s + L.w - 1];
        std::memcpy(u->data + L.h * s, u->data + (L.h - 1) * s, sizeof(float) * (L.w + 1));
      }
      const IterateArgs args{L.w,       L.h,       s,         lt,       theta,          taut,
                             L.u1.data, L.u2.data, ix_.data,  iy_.data, inv_grad_.data, rho_c_.data,
                             p11_.data, p12_.data, p21_.data, p22_.data};
      for (int it = 1; it <= config_.iterations; ++it) {
        ++iters;
        if (it % config_.check_every == 0) {
          if (IterateWithError(args) < stop) break;
        } else {
          IterateNoError(args);
        }
      }
    }
    last_iterations_ += iters;
    last_full_res_iterations_ += iters * (static_cast<double>(L.w) * L.h) / full;
  }
  flow->create(height_, width_, CV_32FC2);
  const Level& L0 = levels_[0];
  for (int y = 0; y < height_; ++y) {
    cv::Vec2f* out = flow->ptr<cv::Vec2f>(y);
    const float* a = L0.u1.data + y * s;
    const float* b = L0.u2.data + y * s;
    for (int x = 0; x < width_; ++x) out[x] = {a[x], b[x]};
  }
}

void FastTvl1::MedianFilter(const cv::Mat& src, int ksize, cv::Mat* dst) {
  MTP_CHECK(src.type() == CV_32FC1 && (ksize == 3 || ksize == 5));
  const int w = src.cols, h = src.rows, s = RoundUp(w, 8) + 16;
  std::vector<float> in(static_cast<std::size_t>(s) * h + 16, 0.0f), out(in.size(), 0.0f);
  for (int y = 0; y < h; ++y) {
    float* r = in.data() + 8 + y * s;
    std::memcpy(r, src.ptr<float>(y), sizeof(float) * w);
    r[-1] = r[-2] = r[0];
    r[w] = r[w + 1] = r[w - 1];
  }
  if (ksize == 5) {
    MedianPlane5(in.data() + 8, w, h, s, out.data() + 8);
  } else {
    MedianPlane3(in.data() + 8, w, h, s, out.data() + 8);
  }
  dst->create(h, w, CV_32FC1);
  for (int y = 0; y < h; ++y)
    std::memcpy(dst->ptr<float>(y), out.data() + 8 + y * s, sizeof(float) * w);
}

}  // namespace mtp::flow
