// Ground-truth optical flow between two consecutive frames of the same camera: for each pixel of
// frame t, the surface point seen there (from frame t's depth and segmentation id -> body) is moved
// rigidly with its body, pose_{t+1} * pose_t^-1, and projected into frame t+1. Flow is in pixels,
// (dx, dy) = (u_{t+1} - u_t, v_{t+1} - v_t), with u_t = col + 0.5, v_t = row + 0.5 (pixel centres;
// see sim/render/camera.h).
#pragma once

#include <opencv2/core.hpp>

#include "sim/render/renderer.h"
#include "sim/scene.h"

namespace mtp::sim {

struct GtFlowConfig {
  // A moved point (u1, v1, z1) is visible at t+1 when one of the four pixels whose centres
  // surround (u1, v1) shows the same body at a depth within abs + rel * z1 + (the depth spread
  // over those of the four that show the body: surfaces slanted within a pixel) of z1.
  double depth_tolerance_abs = 0.002;  // m
  double depth_tolerance_rel = 0.005;
};

struct GtFlow {
  cv::Mat flow;   // CV_32FC2 (dx, dy) px; defined wherever frame t shows a surface (0 elsewhere)
  cv::Mat valid;  // CV_8U: 255 where the point stays in the image and is visible at t+1, else 0
};

// From rendered buffers: depth0 / seg0 of frame t (CV_32FC1 / CV_32SC1 as Renderer gives them),
// depth1 / seg1 of frame t+1, both frames' body poses. Background pixels (id 0) are invalid.
// Throws InputError if buffers do not match the camera size or two bodies share a non-zero id.
GtFlow ComputeGtFlow(const SceneDescription& scene, const ScenePoses& poses0,
                     const ScenePoses& poses1, const Camera& camera, const cv::Mat& depth0,
                     const cv::Mat& seg0, const cv::Mat& depth1, const cv::Mat& seg1,
                     const GtFlowConfig& config = {});

// Renders depth and segmentation of both frames with `renderer` (which must hold `scene`) and
// computes the flow.
GtFlow RenderGtFlow(Renderer& renderer, const SceneDescription& scene, const ScenePoses& poses0,
                    const ScenePoses& poses1, const Camera& camera,
                    const GtFlowConfig& config = {});

}  // namespace mtp::sim
