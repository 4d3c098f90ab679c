#include "flow/estimator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/video.hpp>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "flow/tvl1_fast.h"

namespace mtp::flow {
namespace {

// Appends "key=value;" with a round-trip exact number format.
void Put(std::string* s, const char* key, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s=%.17g;", key, v);
  *s += buf;
}

class Tvl1Estimator : public FlowEstimator {
 public:
  explicit Tvl1Estimator(const Tvl1Config& c) : threads_(c.threads) {
    impl_ = cv::optflow::DualTVL1OpticalFlow::create(
        c.tau, c.lambda, c.theta, c.scales, c.warps, c.epsilon, c.inner_iterations,
        c.outer_iterations, c.scale_step, c.gamma, c.median_filtering, false);
  }
  cv::Mat Compute(const cv::Mat& prev, const cv::Mat& next) override {
    CheckFlowInputs(prev, next);
    // The paper feeds OpenCV 8-bit grey frames (cv2.cvtColor RGB2GRAY); so do we.
    ToGray8(prev, &g0_);
    ToGray8(next, &g1_);
    const int saved = cv::getNumThreads();
    if (threads_ > 0) cv::setNumThreads(threads_);
    cv::Mat flow;
    impl_->calc(g0_, g1_, flow);
    if (threads_ > 0) cv::setNumThreads(saved);
    return flow;
  }
  std::string name() const override { return "tvl1"; }

 private:
  int threads_;
  cv::Ptr<cv::optflow::DualTVL1OpticalFlow> impl_;
  cv::Mat g0_, g1_;
};

class DisEstimator : public FlowEstimator {
 public:
  explicit DisEstimator(const DisConfig& c) {
    impl_ = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    impl_->setFinestScale(c.finest_scale);
    impl_->setPatchSize(c.patch_size);
    impl_->setPatchStride(c.patch_stride);
    impl_->setGradientDescentIterations(c.gradient_descent_iterations);
    impl_->setVariationalRefinementIterations(c.variational_refinement_iterations);
    impl_->setVariationalRefinementAlpha(static_cast<float>(c.variational_refinement_alpha));
    impl_->setVariationalRefinementDelta(static_cast<float>(c.variational_refinement_delta));
    impl_->setVariationalRefinementGamma(static_cast<float>(c.variational_refinement_gamma));
    impl_->setUseMeanNormalization(c.use_mean_normalization);
    impl_->setUseSpatialPropagation(c.use_spatial_propagation);
  }
  cv::Mat Compute(const cv::Mat& prev, const cv::Mat& next) override {
    CheckFlowInputs(prev, next);
    ToGray8(prev, &g0_);
    ToGray8(next, &g1_);
    cv::Mat flow;
    impl_->calc(g0_, g1_, flow);
    return flow;
  }
  std::string name() const override { return "dis"; }

 private:
  cv::Ptr<cv::DISOpticalFlow> impl_;
  cv::Mat g0_, g1_;
};

class FarnebackEstimator : public FlowEstimator {
 public:
  explicit FarnebackEstimator(const FarnebackConfig& c) : c_(c) {}
  cv::Mat Compute(const cv::Mat& prev, const cv::Mat& next) override {
    CheckFlowInputs(prev, next);
    ToGray8(prev, &g0_);
    ToGray8(next, &g1_);
    cv::Mat flow;
    cv::calcOpticalFlowFarneback(g0_, g1_, flow, c_.pyr_scale, c_.levels, c_.winsize, c_.iterations,
                                 c_.poly_n, c_.poly_sigma,
                                 c_.gaussian_window ? cv::OPTFLOW_FARNEBACK_GAUSSIAN : 0);
    return flow;
  }
  std::string name() const override { return "farneback"; }

 private:
  FarnebackConfig c_;
  cv::Mat g0_, g1_;
};

class FastEstimator : public FlowEstimator {
 public:
  explicit FastEstimator(const FastConfig& c) : impl_(c) {}
  cv::Mat Compute(const cv::Mat& prev, const cv::Mat& next) override {
    CheckFlowInputs(prev, next);
    cv::Mat flow;
    impl_.Compute(prev, next, &flow);
    return flow;
  }
  std::string name() const override { return "fast"; }

 private:
  FastTvl1 impl_;
};

const char* TypeName(int type) {
  switch (type) {
    case CV_8UC1:
      return "CV_8UC1";
    case CV_8UC3:
      return "CV_8UC3";
    case CV_32FC1:
      return "CV_32FC1";
    case CV_8UC4:
      return "CV_8UC4";
    case CV_32FC3:
      return "CV_32FC3";
    case CV_16UC1:
      return "CV_16UC1";
    default:
      return "an unsupported type";
  }
}

}  // namespace

void Tvl1Config::Describe(ConfigFields* f) {
  f->Add("tau", &tau);
  f->Add("lambda", &lambda);
  f->Add("theta", &theta);
  f->Add("scales", &scales);
  f->Add("warps", &warps);
  f->Add("epsilon", &epsilon);
  f->Add("inner_iterations", &inner_iterations);
  f->Add("outer_iterations", &outer_iterations);
  f->Add("scale_step", &scale_step);
  f->Add("gamma", &gamma);
  f->Add("median_filtering", &median_filtering);
  f->Add("threads", &threads);
}

void DisConfig::Describe(ConfigFields* f) {
  f->Add("finest_scale", &finest_scale);
  f->Add("patch_size", &patch_size);
  f->Add("patch_stride", &patch_stride);
  f->Add("gradient_descent_iterations", &gradient_descent_iterations);
  f->Add("variational_refinement_iterations", &variational_refinement_iterations);
  f->Add("variational_refinement_alpha", &variational_refinement_alpha);
  f->Add("variational_refinement_delta", &variational_refinement_delta);
  f->Add("variational_refinement_gamma", &variational_refinement_gamma);
  f->Add("use_mean_normalization", &use_mean_normalization);
  f->Add("use_spatial_propagation", &use_spatial_propagation);
}

void FarnebackConfig::Describe(ConfigFields* f) {
  f->Add("pyr_scale", &pyr_scale);
  f->Add("levels", &levels);
  f->Add("winsize", &winsize);
  f->Add("iterations", &iterations);
  f->Add("poly_n", &poly_n);
  f->Add("poly_sigma", &poly_sigma);
  f->Add("gaussian_window", &gaussian_window);
}

void FastConfig::Describe(ConfigFields* f) {
  f->Add("tau", &tau);
  f->Add("lambda", &lambda);
  f->Add("theta", &theta);
  f->Add("scales", &scales);
  f->Add("scale_step", &scale_step);
  f->Add("min_size", &min_size);
  f->Add("warps", &warps);
  f->Add("iterations", &iterations);
  f->Add("epsilon", &epsilon);
  f->Add("check_every", &check_every);
  f->Add("median_filtering", &median_filtering);
  f->Add("bicubic", &bicubic);
  f->Add("warp_gradient", &warp_gradient);
  f->Add("upsample_dual", &upsample_dual);
}

void FlowConfig::Describe(ConfigFields* f) {
  f->Add("method", &method);
  f->Section("tvl1", &tvl1);
  f->Section("dis", &dis);
  f->Section("farneback", &farneback);
  f->Section("fast", &fast);
}

FlowConfig ReadFlowConfig(const YAML::Node& node, const std::string& where) {
  FlowConfig c;
  ApplyYaml(node, &c, where);
  c.Validate(where);
  return c;
}

void FlowConfig::Validate(const std::string& where) const {
  const FlowConfig& c = *this;
  const std::string m = c.method;
  if (m == "tvl1") {
    const auto& t = c.tvl1;
    const std::string w = where + ".tvl1.";
    Require(t.tau > 0 && t.tau <= 0.25, w + "tau", "in (0, 0.25]", t.tau);
    Require(t.lambda > 0, w + "lambda", "> 0", t.lambda);
    Require(t.theta > 0, w + "theta", "> 0", t.theta);
    Require(t.scales >= 1, w + "scales", ">= 1", t.scales);
    Require(t.warps >= 1, w + "warps", ">= 1", t.warps);
    Require(t.epsilon > 0, w + "epsilon", "> 0", t.epsilon);
    Require(t.inner_iterations >= 1, w + "inner_iterations", ">= 1", t.inner_iterations);
    Require(t.outer_iterations >= 1, w + "outer_iterations", ">= 1", t.outer_iterations);
    Require(t.scale_step > 0 && t.scale_step < 1, w + "scale_step", "in (0, 1)", t.scale_step);
    Require(t.gamma >= 0, w + "gamma", ">= 0", t.gamma);
    Require(t.median_filtering == 1 || t.median_filtering == 3 || t.median_filtering == 5,
            w + "median_filtering", "1, 3 or 5", t.median_filtering);
    Require(t.threads >= 0, w + "threads", ">= 0", t.threads);
  } else if (m == "dis") {
    const auto& d = c.dis;
    const std::string w = where + ".dis.";
    Require(d.finest_scale >= 0, w + "finest_scale", ">= 0", d.finest_scale);
    Require(d.patch_size >= 2, w + "patch_size", ">= 2", d.patch_size);
    Require(d.patch_stride >= 1 && d.patch_stride <= d.patch_size, w + "patch_stride",
            "in [1, patch_size]", d.patch_stride);
    Require(d.gradient_descent_iterations >= 1, w + "gradient_descent_iterations", ">= 1",
            d.gradient_descent_iterations);
    Require(d.variational_refinement_iterations >= 0, w + "variational_refinement_iterations",
            ">= 0", d.variational_refinement_iterations);
    Require(d.variational_refinement_alpha >= 0, w + "variational_refinement_alpha", ">= 0",
            d.variational_refinement_alpha);
    Require(d.variational_refinement_delta >= 0, w + "variational_refinement_delta", ">= 0",
            d.variational_refinement_delta);
    Require(d.variational_refinement_gamma >= 0, w + "variational_refinement_gamma", ">= 0",
            d.variational_refinement_gamma);
  } else if (m == "farneback") {
    const auto& f = c.farneback;
    const std::string w = where + ".farneback.";
    Require(f.pyr_scale > 0 && f.pyr_scale < 1, w + "pyr_scale", "in (0, 1)", f.pyr_scale);
    Require(f.levels >= 1, w + "levels", ">= 1", f.levels);
    Require(f.winsize >= 3, w + "winsize", ">= 3", f.winsize);
    Require(f.iterations >= 1, w + "iterations", ">= 1", f.iterations);
    Require(f.poly_n == 5 || f.poly_n == 7, w + "poly_n", "5 or 7", f.poly_n);
    Require(f.poly_sigma > 0, w + "poly_sigma", "> 0", f.poly_sigma);
  } else if (m == "fast") {
    c.fast.Validate(where + ".fast");
  } else {
    throw InputError(Msg("config key '", where, ".method' must be one of ",
                         JoinNames(FlowMethods()), ", got '", m, "'"));
  }
}

std::string CanonicalFlowParams(const FlowConfig& c) {
  std::string s = c.method + ":";
  if (c.method == "tvl1") {
    const auto& t = c.tvl1;
    Put(&s, "tau", t.tau);
    Put(&s, "lambda", t.lambda);
    Put(&s, "theta", t.theta);
    Put(&s, "scales", t.scales);
    Put(&s, "warps", t.warps);
    Put(&s, "epsilon", t.epsilon);
    Put(&s, "inner_iterations", t.inner_iterations);
    Put(&s, "outer_iterations", t.outer_iterations);
    Put(&s, "scale_step", t.scale_step);
    Put(&s, "gamma", t.gamma);
    Put(&s, "median_filtering", t.median_filtering);
    // threads changes the speed, not the result: not part of the key.
  } else if (c.method == "dis") {
    const auto& d = c.dis;
    Put(&s, "finest_scale", d.finest_scale);
    Put(&s, "patch_size", d.patch_size);
    Put(&s, "patch_stride", d.patch_stride);
    Put(&s, "gradient_descent_iterations", d.gradient_descent_iterations);
    Put(&s, "variational_refinement_iterations", d.variational_refinement_iterations);
    Put(&s, "variational_refinement_alpha", d.variational_refinement_alpha);
    Put(&s, "variational_refinement_delta", d.variational_refinement_delta);
    Put(&s, "variational_refinement_gamma", d.variational_refinement_gamma);
    Put(&s, "use_mean_normalization", d.use_mean_normalization);
    Put(&s, "use_spatial_propagation", d.use_spatial_propagation);
  } else if (c.method == "farneback") {
    const auto& f = c.farneback;
    Put(&s, "pyr_scale", f.pyr_scale);
    Put(&s, "levels", f.levels);
    Put(&s, "winsize", f.winsize);
    Put(&s, "iterations", f.iterations);
    Put(&s, "poly_n", f.poly_n);
    Put(&s, "poly_sigma", f.poly_sigma);
    Put(&s, "gaussian_window", f.gaussian_window);
  } else if (c.method == "fast") {
    const auto& f = c.fast;
    Put(&s, "tau", f.tau);
    Put(&s, "lambda", f.lambda);
    Put(&s, "theta", f.theta);
    Put(&s, "scales", f.scales);
    Put(&s, "scale_step", f.scale_step);
    Put(&s, "min_size", f.min_size);
    Put(&s, "warps", f.warps);
    Put(&s, "iterations", f.iterations);
    Put(&s, "epsilon", f.epsilon);
    Put(&s, "check_every", f.check_every);
    Put(&s, "median_filtering", f.median_filtering);
    Put(&s, "bicubic", f.bicubic);
    Put(&s, "warp_gradient", f.warp_gradient);
    Put(&s, "upsample_dual", f.upsample_dual);
  }
  return s;
}

std::uint64_t FlowParamsHash(const FlowConfig& config) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : CanonicalFlowParams(config)) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  return h;
}

std::vector<std::string> FlowMethods() { return {"tvl1", "dis", "farneback", "fast"}; }

std::unique_ptr<FlowEstimator> MakeFlowEstimator(const FlowConfig& config) {
  config.Validate();
  if (config.method == "tvl1") return std::make_unique<Tvl1Estimator>(config.tvl1);
  if (config.method == "dis") return std::make_unique<DisEstimator>(config.dis);
  if (config.method == "farneback") return std::make_unique<FarnebackEstimator>(config.farneback);
  return std::make_unique<FastEstimator>(config.fast);
}

std::unique_ptr<FlowEstimator> MakeFlowEstimator(const std::string& method) {
  FlowConfig c;
  c.method = method;
  return MakeFlowEstimator(c);
}

void CheckFlowInputs(const cv::Mat& prev, const cv::Mat& next) {
  if (prev.empty()) throw InputError("flow input 'prev' is an empty image");
  if (next.empty()) throw InputError("flow input 'next' is an empty image");
  for (const cv::Mat* m : {&prev, &next}) {
    const int t = m->type();
    if (t != CV_8UC3 && t != CV_8UC1 && t != CV_32FC1)
      throw InputError(Msg("flow input '", m == &prev ? "prev" : "next", "' has type ", TypeName(t),
                           "; expected CV_8UC3 (RGB), CV_8UC1 or CV_32FC1"));
    if (m->dims != 2) throw InputError("flow inputs must be 2-D images");
  }
  if (prev.size() != next.size())
    throw InputError(Msg("flow inputs differ in size: prev is ", prev.cols, "x", prev.rows,
                         ", next is ", next.cols, "x", next.rows));
  if (prev.type() != next.type())
    throw InputError(Msg("flow inputs differ in type: prev is ", TypeName(prev.type()),
                         ", next is ", TypeName(next.type())));
  if (prev.cols < 8 || prev.rows < 8)
    throw InputError(Msg("flow inputs must be at least 8x8 px, got ", prev.cols, "x", prev.rows));
}

void ToGray8(const cv::Mat& image, cv::Mat* gray) {
  switch (image.type()) {
    case CV_8UC3:
      cv::cvtColor(image, *gray, cv::COLOR_RGB2GRAY);
      break;
    case CV_8UC1:
      image.copyTo(*gray);
      break;
    case CV_32FC1:
      image.convertTo(*gray, CV_8U);
      break;
    default:
      MTP_CHECK(false, "ToGray8: unchecked type ", image.type());
  }
}

void ToGray32(const cv::Mat& image, cv::Mat* gray) {
  gray->create(image.size(), CV_32FC1);
  const int w = image.cols;
  for (int y = 0; y < image.rows; ++y) {
    float* out = gray->ptr<float>(y);
    switch (image.type()) {
      case CV_8UC3: {
        const std::uint8_t* in = image.ptr<std::uint8_t>(y);
        for (int x = 0; x < w; ++x)
          out[x] = 0.299f * in[3 * x] + 0.587f * in[3 * x + 1] + 0.114f * in[3 * x + 2];
        break;
      }
      case CV_8UC1: {
        const std::uint8_t* in = image.ptr<std::uint8_t>(y);
        for (int x = 0; x < w; ++x) out[x] = in[x];
        break;
      }
      case CV_32FC1: {
        const float* in = image.ptr<float>(y);
        for (int x = 0; x < w; ++x) out[x] = in[x];
        break;
      }
      default:
        MTP_CHECK(false, "ToGray32: unchecked type ", image.type());
    }
  }
}

namespace {
// The inputs of an end-point error: two CV_32FC2 flows of one size, an empty or matching mask.
void CheckEndPointErrorInputs(const char* who, const cv::Mat& flow, const cv::Mat& truth,
                              const cv::Mat& valid) {
  if (flow.type() != CV_32FC2 || truth.type() != CV_32FC2 || flow.size() != truth.size())
    throw InputError(Msg(who, ": flows must be CV_32FC2 of the same size"));
  if (!valid.empty() && (valid.type() != CV_8UC1 || valid.size() != flow.size()))
    throw InputError(Msg(who, ": valid mask must be CV_8UC1 of the flow's size"));
}
}  // namespace

double MeanEndPointError(const cv::Mat& flow, const cv::Mat& truth, const cv::Mat& valid,
                         int border) {
  CheckEndPointErrorInputs("MeanEndPointError", flow, truth, valid);
  double sum = 0;
  long n = 0;
  for (int y = border; y < flow.rows - border; ++y) {
    const cv::Vec2f* f = flow.ptr<cv::Vec2f>(y);
    const cv::Vec2f* t = truth.ptr<cv::Vec2f>(y);
    const std::uint8_t* v = valid.empty() ? nullptr : valid.ptr<std::uint8_t>(y);
    for (int x = border; x < flow.cols - border; ++x) {
      if (v && !v[x]) continue;
      const double dx = f[x][0] - t[x][0], dy = f[x][1] - t[x][1];
      sum += std::sqrt(dx * dx + dy * dy);
      ++n;
    }
  }
  return n ? sum / n : std::nan("");
}

double SpeedBandError::Mean(std::size_t band) const {
  return band < pixels.size() && pixels[band] > 0 ? epe_sum[band] / pixels[band] : std::nan("");
}

void AccumulateEndPointErrorBySpeed(const cv::Mat& flow, const cv::Mat& truth, const cv::Mat& valid,
                                    const std::vector<double>& edges, SpeedBandError* bands) {
  CheckEndPointErrorInputs("AccumulateEndPointErrorBySpeed", flow, truth, valid);
  for (std::size_t i = 0; i < edges.size(); ++i)
    if (!(edges[i] > 0) || (i > 0 && !(edges[i] > edges[i - 1])))
      throw InputError(
          "AccumulateEndPointErrorBySpeed: speed edges must be positive and ascending");
  const std::size_t n_bands = edges.size() + 1;
  if (bands->pixels.empty()) {
    bands->epe_sum.assign(n_bands, 0.0);
    bands->pixels.assign(n_bands, 0);
  }
  if (bands->pixels.size() != n_bands || bands->epe_sum.size() != n_bands)
    throw InputError(Msg("AccumulateEndPointErrorBySpeed: the bands hold ", bands->pixels.size(),
                         " speed bands, the edges make ", n_bands));
  for (int y = 0; y < flow.rows; ++y) {
    const cv::Vec2f* f = flow.ptr<cv::Vec2f>(y);
    const cv::Vec2f* t = truth.ptr<cv::Vec2f>(y);
    const std::uint8_t* v = valid.empty() ? nullptr : valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < flow.cols; ++x) {
      if (v && !v[x]) continue;
      const double speed = std::hypot(t[x][0], t[x][1]);
      const std::size_t b = std::upper_bound(edges.begin(), edges.end(), speed) - edges.begin();
      bands->epe_sum[b] += std::hypot(f[x][0] - t[x][0], f[x][1] - t[x][1]);
      ++bands->pixels[b];
    }
  }
}

}  // namespace mtp::flow
