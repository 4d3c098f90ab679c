// Pinhole camera maths shared by the GL renderer, ground-truth flow and tests (no GL needed).
//
// Conventions: look_at(eye, target) with world z up. The camera frame is OpenCV's: x right,
// y down, z forward (along target - eye). Pixel (col, row) covers [col, col+1) x [row, row+1) in
// continuous image coordinates, so its centre is (col + 0.5, row + 0.5); row 0 is the top.
// fy = (H / 2) / tan(fovy / 2), fx = fy (square pixels), cx = W / 2, cy = H / 2. The GL
// projection used by the renderer is built from the same numbers, so projecting a point with
// ProjectToImage() lands exactly where the renderer draws it.
#pragma once

#include <Eigen/Geometry>

#include "sim/render/renderer.h"

namespace mtp::sim {

struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// Intrinsics (pixels) of `camera`.
Intrinsics CameraIntrinsics(const Camera& camera);

// Rigid transform world -> camera frame (OpenCV axes). When the view direction is parallel to
// world z, world +x is used as the "up" hint instead (any choice is a convention there).
Eigen::Isometry3d WorldToCamera(const Camera& camera);

// Projects world point `p` to continuous image coordinates (u, v) and its depth along the
// camera axis (metres). Depth <= 0 means the point is behind the camera (u, v meaningless).
Eigen::Vector3d ProjectToImage(const Camera& camera, const Eigen::Vector3d& p_world);

// The world point at continuous image coordinates (u, v) with camera-axis depth `depth` (m).
Eigen::Vector3d UnprojectFromImage(const Camera& camera, double u, double v, double depth);

// OpenGL matrices (column-major float, as glUniformMatrix4fv wants them): the view matrix
// (world -> GL eye space, looking down -z) and the projection, flipped vertically so that the
// framebuffer's first row is the image's top row (no CPU flip after readback).
Eigen::Matrix4f GlViewMatrix(const Camera& camera);
Eigen::Matrix4f GlProjectionMatrix(const Camera& camera);

}  // namespace mtp::sim
