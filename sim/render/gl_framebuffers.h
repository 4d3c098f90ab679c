// The GL renderer's offscreen targets, kept per image size (a video alternates a 512 px and a
// 128 px camera; reallocating on every switch would cost more than the render): the main
// framebuffer with three colour attachments (RGBA8 colour, R32F camera-axis depth, R32I
// segmentation id) and a depth buffer, the same again for the static layer, and a multisampled
// colour + depth framebuffer. Internal to sim/render; every call needs the renderer's context
// current.
#pragma once

#include <epoxy/gl.h>

#include <deque>
#include <vector>

namespace mtp::sim::internal {

// One image size's framebuffers; renderbuffers in attachment order (colour, depth, ids, depth
// buffer; multisampled: colour, depth buffer).
struct Framebuffers {
  int w = 0, h = 0;
  GLuint fbo = 0, fbo_ms = 0, rb[4] = {}, rb_ms[2] = {};
  // The static layer (sim/render/gl_static_layer.h): the textured geoms alone, as of layer_key.
  GLuint layer_fbo = 0, layer_rb[4] = {};
  bool layer_valid = false;
  std::vector<float> layer_key;
};

class FramebufferCache {
 public:
  // msaa_samples > 0: each size also gets the multisampled framebuffer.
  explicit FramebufferCache(int msaa_samples) : msaa_samples_(msaa_samples) {}

  // The framebuffers of a w x h image, allocated on first use (the reference stays valid as
  // more sizes are added). Throws SystemError if a framebuffer is incomplete.
  Framebuffers& Get(int w, int h);
  // Marks every size's static layer as not drawn (a new scene).
  void InvalidateLayers();
  void Delete();

 private:
  int msaa_samples_;
  std::deque<Framebuffers> framebuffers_;  // (a deque: references stay valid as it grows)
};

}  // namespace mtp::sim::internal
