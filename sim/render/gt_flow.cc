#include "sim/render/gt_flow.h"

#include <cmath>
#include <unordered_map>

#include "common/error.h"
#include "sim/render/camera.h"

namespace mtp::sim {
namespace {

void CheckBuffer(const cv::Mat& m, int type, const Camera& cam, const char* name) {
  if (m.type() != type || m.rows != cam.height || m.cols != cam.width)
    throw InputError(Msg("gt flow: ", name, " must be ", cam.width, "x", cam.height, " of type ",
                         type, ", got ", m.cols, "x", m.rows, " of type ", m.type()));
}

}  // namespace

GtFlow ComputeGtFlow(const SceneDescription& scene, const ScenePoses& poses0,
                     const ScenePoses& poses1, const Camera& cam, const cv::Mat& depth0,
                     const cv::Mat& seg0, const cv::Mat& depth1, const cv::Mat& seg1,
                     const GtFlowConfig& cfg) {
  cam.Validate();
  if (poses0.size() != scene.bodies.size() || poses1.size() != scene.bodies.size())
    throw InputError(Msg("gt flow: ", poses0.size(), " and ", poses1.size(),
                         " poses for a scene of ", scene.bodies.size(), " bodies"));
  CheckBuffer(depth0, CV_32FC1, cam, "depth0");
  CheckBuffer(depth1, CV_32FC1, cam, "depth1");
  CheckBuffer(seg0, CV_32SC1, cam, "seg0");
  CheckBuffer(seg1, CV_32SC1, cam, "seg1");

  // Per segmentation id: the body's motion, expressed in the camera frame, c1_T_c0 = C * T * C^-1.
  const Eigen::Isometry3d w2c = WorldToCamera(cam), c2w = w2c.inverse();
  std::unordered_map<int, Eigen::Isometry3d> motion;
  std::unordered_map<int, size_t> owner;
  for (size_t b = 0; b < scene.bodies.size(); ++b) {
    const int id = scene.bodies[b].segmentation_id;
    if (id == 0) continue;
    if (auto it = owner.find(id); it != owner.end())
      throw InputError(Msg("gt flow: bodies '", scene.bodies[it->second].name, "' and '",
                           scene.bodies[b].name, "' share segmentation id ", id));
    owner[id] = b;
    // A body that did not move gets exactly zero flow (no round-off from the composition).
    const bool still = poses0[b].p == poses1[b].p && poses0[b].q.coeffs() == poses1[b].q.coeffs();
    motion[id] = still ? Eigen::Isometry3d::Identity()
                       : w2c * poses1[b].ToIsometry() * poses0[b].ToIsometry().inverse() * c2w;
  }

  const Intrinsics k = CameraIntrinsics(cam);
  const int w = cam.width, h = cam.height;
  GtFlow out;
  out.flow = cv::Mat::zeros(h, w, CV_32FC2);
  out.valid = cv::Mat::zeros(h, w, CV_8U);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const int id = seg0.at<int>(r, c);
      const double z = depth0.at<float>(r, c);
      if (id == 0 || z <= 0) continue;
      auto it = motion.find(id);
      if (it == motion.end()) continue;  // an id the scene does not know: no motion to apply
      const double u0 = c + 0.5, v0 = r + 0.5;
      const Eigen::Vector3d p0((u0 - k.cx) / k.fx * z, (v0 - k.cy) / k.fy * z, z);
      const Eigen::Vector3d p1 = it->second * p0;
      if (p1.z() <= cam.znear) continue;  // moved behind the camera: no meaningful flow
      // Differences of the same expression: a point that did not move gets exactly zero flow.
      const double du = k.fx * (p1.x() / p1.z() - p0.x() / p0.z());
      const double dv = k.fy * (p1.y() / p1.z() - p0.y() / p0.z());
      const double u1 = u0 + du, v1 = v0 + dv;
      out.flow.at<cv::Vec2f>(r, c) = cv::Vec2f(static_cast<float>(du), static_cast<float>(dv));
      if (u1 < 0 || u1 >= w || v1 < 0 || v1 >= h) continue;  // left the image
      // Visible at t+1 if one of the (up to) four pixels whose centres surround (u1, v1) shows
      // the same body at a matching depth: sampling at pixel centres alone would reject points
      // that land within half a pixel of their own silhouette's edge.
      const int ca = static_cast<int>(std::floor(u1 - 0.5)),
                ra = static_cast<int>(std::floor(v1 - 0.5));
      double best = 1e30, lo = 1e30, hi = -1e30;
      for (int rr = ra; rr <= ra + 1; ++rr)
        for (int cc = ca; cc <= ca + 1; ++cc) {
          if (rr < 0 || rr >= h || cc < 0 || cc >= w || seg1.at<int>(rr, cc) != id) continue;
          const double d1 = depth1.at<float>(rr, cc);
          best = std::min(best, std::abs(p1.z() - d1));
          lo = std::min(lo, d1);
          hi = std::max(hi, d1);
        }
      if (best > 1e29) continue;  // another body (or nothing) is there: occluded
      // The depth spread across the four pixels allows for surfaces slanted within a pixel.
      const double tol = cfg.depth_tolerance_abs + cfg.depth_tolerance_rel * p1.z() + (hi - lo);
      if (best <= tol) out.valid.at<uint8_t>(r, c) = 255;  // else hidden behind its own body
    }
  }
  return out;
}

GtFlow RenderGtFlow(Renderer& renderer, const SceneDescription& scene, const ScenePoses& poses0,
                    const ScenePoses& poses1, const Camera& camera, const GtFlowConfig& config) {
  RenderRequest req;
  req.rgb = false;
  req.depth = true;
  req.segmentation = true;
  RenderOutput f0, f1;
  renderer.Render(poses0, camera, Lights{}, req, &f0);
  renderer.Render(poses1, camera, Lights{}, req, &f1);
  return ComputeGtFlow(scene, poses0, poses1, camera, f0.depth, f0.segmentation, f1.depth,
                       f1.segmentation, config);
}

}  // namespace mtp::sim
