// The GL renderer's shadow maps: a depth texture array with one orthographic depth map per
// directional light (kMaxLights layers), the framebuffer that renders into it, and the pass that
// draws the scene's geoms into it. Internal to sim/render; every call needs the renderer's
// context current.
#pragma once

#include <epoxy/gl.h>

#include <Eigen/Core>
#include <array>
#include <vector>

#include "sim/render/gl_scene.h"
#include "sim/render/gl_shaders.h"
#include "sim/render/renderer.h"

namespace mtp::sim::internal {

class ShadowMaps {
 public:
  // Maps of map_size x map_size texels covering a sphere of radius `extent` (m) around the world
  // origin (the table centre).
  ShadowMaps(int map_size, double extent) : map_size_(map_size), extent_(extent) {}

  // Creates the framebuffer and the texture, with 1 x 1 maps: a valid (tiny) texture is always
  // there to bind to the shadow sampler.
  void Create();
  void Delete();
  // Draws the depth map of each of `lights` (at most kMaxLights) from every geom of `scene`
  // posed by `body_mats`, with the shadow program, face culling off (the light's view is not
  // y-flipped: every face is kept); the maps get their full size on first use. Writes each
  // light's view-projection to `vp`. Leaves the shadow framebuffer bound.
  void Render(const Lights& lights, const ShadowProgram& program, const GpuScene& scene,
              const std::vector<Eigen::Matrix4f>& body_mats, FaceCulling* culling,
              std::array<Eigen::Matrix4f, kMaxLights>* vp);
  GLuint texture() const { return tex_; }

 private:
  void Allocate(int size);

  int map_size_;
  double extent_;
  GLuint fbo_ = 0, tex_ = 0;
  int size_ = 0;  // of the allocated maps
};

}  // namespace mtp::sim::internal
