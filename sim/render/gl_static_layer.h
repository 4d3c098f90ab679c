// The GL renderer's static layer (RendererConfig::optimize): the textured geoms (table, ground:
// the end of the draw order) drawn alone into an image size's layer framebuffer, drawn again
// only when its inputs change, and copied into the main framebuffer under the rest of each frame
// (GlRenderer::DrawGeoms). Internal to sim/render; every call needs the renderer's context
// current.
#pragma once

#include <epoxy/gl.h>

#include <Eigen/Core>
#include <vector>

#include "sim/render/gl_framebuffers.h"
#include "sim/render/gl_scene.h"
#include "sim/render/gl_shaders.h"
#include "sim/render/renderer.h"

namespace mtp::sim::internal {

class StaticLayer {
 public:
  // Looks up whether the context has glCopyImageSubData (GL 4.3 or ARB_copy_image).
  void CheckSupport();
  // Whether the layer can stand in for the textured geoms of `scene`: the copy is there and the
  // scene has textured geoms.
  bool Usable(const GpuScene& scene) const;
  // Whether fb's layer must be drawn again: its inputs as floats, compared bit for bit with
  // those it was drawn with. The inputs are the request, the per-frame uniforms and the textured
  // geoms' model matrices (with the fixed viewport size, clear values and geom uniforms,
  // everything its pixels depend on).
  bool Stale(const RenderRequest& request, const FrameUniforms& f, const GpuScene& scene,
             const std::vector<Eigen::Matrix4f>& body_mats, const Framebuffers& fb);
  // Records that fb's layer now holds the inputs of the last Stale call.
  void MarkDrawn(Framebuffers* fb) const;
  // Copies fb's layer into its main renderbuffers: the depth buffer and the colour attachments
  // of `bufs` (3 draw buffers, GL_NONE for those not drawn).
  static void CopyTo(const Framebuffers& fb, const GLenum* bufs);

 private:
  bool copy_image_ = false;
  std::vector<float> key_;  // the inputs of the last Stale call
};

}  // namespace mtp::sim::internal
