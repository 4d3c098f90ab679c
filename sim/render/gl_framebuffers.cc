// Allocating the GL renderer's per-size framebuffers (sim/render/gl_framebuffers.h).
#include "sim/render/gl_framebuffers.h"

#include <utility>

#include "common/error.h"

namespace mtp::sim::internal {

Framebuffers& FramebufferCache::Get(int w, int h) {
  for (Framebuffers& f : framebuffers_)
    if (f.w == w && f.h == h) return f;
  Framebuffers f;
  f.w = w;
  f.h = h;
  glGenFramebuffers(1, &f.fbo);
  glGenFramebuffers(1, &f.fbo_ms);
  glGenRenderbuffers(4, f.rb);
  glGenRenderbuffers(2, f.rb_ms);
  const GLenum formats[4] = {GL_RGBA8, GL_R32F, GL_R32I, GL_DEPTH_COMPONENT32F};
  const GLenum attach[4] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                            GL_DEPTH_ATTACHMENT};
  glGenFramebuffers(1, &f.layer_fbo);
  glGenRenderbuffers(4, f.layer_rb);
  for (const auto& [fbo, rb] : {std::pair{f.fbo, f.rb}, std::pair{f.layer_fbo, f.layer_rb}}) {
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    for (int i = 0; i < 4; ++i) {
      glBindRenderbuffer(GL_RENDERBUFFER, rb[i]);
      glRenderbufferStorage(GL_RENDERBUFFER, formats[i], w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, attach[i], GL_RENDERBUFFER, rb[i]);
    }
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw SystemError(Msg("offscreen framebuffer ", w, "x", h, " is incomplete"));
  }
  if (msaa_samples_ > 0) {
    glBindFramebuffer(GL_FRAMEBUFFER, f.fbo_ms);
    const GLenum ms_formats[2] = {GL_RGBA8, GL_DEPTH_COMPONENT32F};
    const GLenum ms_attach[2] = {GL_COLOR_ATTACHMENT0, GL_DEPTH_ATTACHMENT};
    for (int i = 0; i < 2; ++i) {
      glBindRenderbuffer(GL_RENDERBUFFER, f.rb_ms[i]);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, msaa_samples_, ms_formats[i], w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, ms_attach[i], GL_RENDERBUFFER, f.rb_ms[i]);
    }
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw SystemError(
          Msg("multisampled framebuffer ", w, "x", h, "x", msaa_samples_, " is incomplete"));
  }
  framebuffers_.push_back(f);
  return framebuffers_.back();
}

void FramebufferCache::InvalidateLayers() {
  for (Framebuffers& f : framebuffers_) f.layer_valid = false;
}

void FramebufferCache::Delete() {
  for (Framebuffers& f : framebuffers_) {
    glDeleteFramebuffers(1, &f.fbo);
    glDeleteFramebuffers(1, &f.fbo_ms);
    glDeleteFramebuffers(1, &f.layer_fbo);
    glDeleteRenderbuffers(4, f.rb);
    glDeleteRenderbuffers(2, f.rb_ms);
    glDeleteRenderbuffers(4, f.layer_rb);
  }
}

}  // namespace mtp::sim::internal
