// `mtpbench flow`: optical flow between two images -> Middlebury .flo (+ colour-wheel PNG).
//   mtpbench flow --method fast a.png b.png --out f.flo --viz f.png
#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/cli/commands.h"
#include "common/config.h"
#include "common/error.h"
#include "flow/estimator.h"
#include "flow/flo_io.h"

namespace mtp::cli {
namespace {

// Reads an image file as RGB; InputError if the file cannot be opened or is not an image OpenCV
// can decode.
cv::Mat ReadRgb(const std::string& path, const char* what) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(Msg("cannot read ", what, " '", path, "': ", std::strerror(errno)));
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw InputError(Msg(what, " '", path, "' is not a readable image"));
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace

void AddFlowCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("flow", "Optical flow between two images (Middlebury .flo)");
  struct Args {
    std::string method = "fast", config, a, b, out, viz;
    float viz_max = 0;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--method", args->method, "tvl1, dis, farneback or fast")
      ->check(CLI::IsMember(flow::FlowMethods()));
  cmd->add_option("--config", args->config,
                  "YAML file with a flow block ({method: ..., fast: {...}}); --method overrides");
  cmd->add_option("first", args->a, "first image (frame t)")->required();
  cmd->add_option("second", args->b, "second image (frame t+1)")->required();
  cmd->add_option("--out", args->out, "output .flo file")->required();
  cmd->add_option("--viz", args->viz, "also write the colour-wheel picture to this PNG");
  cmd->add_option("--viz-max", args->viz_max, "flow length (px) of full saturation (0 = max)");
  cmd->callback([cmd, args] {
    flow::FlowConfig config;
    if (!args->config.empty()) {
      YAML::Node root = LoadYamlFile(args->config);
      config = flow::ReadFlowConfig(root["flow"] ? root["flow"] : root, "flow");
    }
    if (!args->config.empty() && cmd->count("--method") == 0) {
      // keep the file's method
    } else {
      config.method = args->method;
    }
    const cv::Mat a = ReadRgb(args->a, "first image");
    const cv::Mat b = ReadRgb(args->b, "second image");
    auto est = flow::MakeFlowEstimator(config);
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat f = est->Compute(a, b);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    flow::WriteFlo(args->out, f);
    if (!args->viz.empty()) flow::WriteFlowPng(args->viz, f, args->viz_max);
    double sum = 0, mx = 0;
    for (int y = 0; y < f.rows; ++y)
      for (int x = 0; x < f.cols; ++x) {
        const cv::Vec2f v = f.at<cv::Vec2f>(y, x);
        const double r = std::hypot(v[0], v[1]);
        sum += r;
        mx = std::max(mx, r);
      }
    std::printf("%s: %dx%d in %.2f ms, mean |flow| %.3f px, max %.3f px -> %s\n",
                config.method.c_str(), f.cols, f.rows, ms, sum / f.total(), mx, args->out.c_str());
  });
}

}  // namespace mtp::cli
