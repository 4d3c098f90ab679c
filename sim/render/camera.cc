#include "sim/render/camera.h"

#include <cmath>

#include "common/config_fields.h"
#include "common/error.h"

namespace mtp::sim {

void Camera::Describe(ConfigFields* f) {
  f->Add("eye", &eye);
  f->Add("target", &target);
  f->Add("width", &width);
  f->Add("height", &height);
  f->Add("fovy", &fovy);
  f->Add("znear", &znear);
  f->Add("zfar", &zfar);
}

void Camera::Validate() const {
  if (width <= 0 || height <= 0)
    throw InputError(Msg("camera size must be positive, got ", width, "x", height));
  if (!(fovy > 0 && fovy < M_PI))
    throw InputError(Msg("camera fovy must be in (0, pi) rad, got ", fovy));
  if (!(znear > 0 && zfar > znear))
    throw InputError(Msg("camera near/far must satisfy 0 < near < far, got ", znear, "/", zfar));
  if ((target - eye).norm() < 1e-12) throw InputError("camera eye and target coincide");
}

Intrinsics CameraIntrinsics(const Camera& c) {
  Intrinsics k;
  k.fy = 0.5 * c.height / std::tan(0.5 * c.fovy);
  k.fx = k.fy;
  k.cx = 0.5 * c.width;
  k.cy = 0.5 * c.height;
  return k;
}

Eigen::Isometry3d WorldToCamera(const Camera& c) {
  const Eigen::Vector3d f = (c.target - c.eye).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (f.cross(up).norm() < 1e-9) up = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d s = f.cross(up).normalized();  // right
  const Eigen::Vector3d u = s.cross(f);                // true up
  Eigen::Matrix3d r;
  r.row(0) = s.transpose();
  r.row(1) = -u.transpose();  // image y points down
  r.row(2) = f.transpose();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  t.translation() = -r * c.eye;
  return t;
}

Eigen::Vector3d ProjectToImage(const Camera& c, const Eigen::Vector3d& p_world) {
  const Intrinsics k = CameraIntrinsics(c);
  const Eigen::Vector3d pc = WorldToCamera(c) * p_world;
  return {k.cx + k.fx * pc.x() / pc.z(), k.cy + k.fy * pc.y() / pc.z(), pc.z()};
}

Eigen::Vector3d UnprojectFromImage(const Camera& c, double u, double v, double depth) {
  const Intrinsics k = CameraIntrinsics(c);
  const Eigen::Vector3d pc((u - k.cx) / k.fx * depth, (v - k.cy) / k.fy * depth, depth);
  return WorldToCamera(c).inverse() * pc;
}

Eigen::Matrix4f GlViewMatrix(const Camera& c) {
  // OpenCV camera axes (x right, y down, z forward) -> GL eye axes (x right, y up, z backward).
  Eigen::Matrix4d cv_to_gl = Eigen::Matrix4d::Identity();
  cv_to_gl(1, 1) = -1;
  cv_to_gl(2, 2) = -1;
  return (cv_to_gl * WorldToCamera(c).matrix()).cast<float>();
}

Eigen::Matrix4f GlProjectionMatrix(const Camera& c) {
  const double t = std::tan(0.5 * c.fovy);
  const double aspect = static_cast<double>(c.width) / c.height;
  const double n = c.znear, f = c.zfar;
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 1.0 / (aspect * t);
  // Negated: GL's window row 0 is the bottom, and we want the readback's row 0 to be the top.
  p(1, 1) = -1.0 / t;
  p(2, 2) = -(f + n) / (f - n);
  p(2, 3) = -2.0 * f * n / (f - n);
  p(3, 2) = -1.0;
  return p.cast<float>();
}

}  // namespace mtp::sim
