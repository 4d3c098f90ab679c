// The inputs, validity and copy of the GL renderer's static layer (sim/render/gl_static_layer.h).
#include "sim/render/gl_static_layer.h"

namespace mtp::sim::internal {

void StaticLayer::CheckSupport() {
  copy_image_ = epoxy_gl_version() >= 43 || epoxy_has_gl_extension("GL_ARB_copy_image");
}

bool StaticLayer::Usable(const GpuScene& scene) const {
  return copy_image_ && scene.texture_ranges[1].first < scene.texture_ranges[2].second;
}

bool StaticLayer::Stale(const RenderRequest& request, const FrameUniforms& f, const GpuScene& scene,
                        const std::vector<Eigen::Matrix4f>& body_mats, const Framebuffers& fb) {
  key_.clear();
  key_.insert(key_.end(), {request.rgb ? 1.f : 0.f, request.depth ? 1.f : 0.f,
                           request.segmentation ? 1.f : 0.f, static_cast<float>(f.num_lights)});
  const auto add = [&](const float* p, int n) { key_.insert(key_.end(), p, p + n); };
  add(f.view.data(), 16);
  add(f.proj.data(), 16);
  add(f.eye.data(), 3);
  add(f.ambient.data(), 3);
  for (int i = 0; i < f.num_lights; ++i) {
    add(f.dirs[i].data(), 3);
    add(f.colors[i].data(), 3);
  }
  for (size_t i = scene.texture_ranges[1].first; i < scene.texture_ranges[2].second; ++i) {
    const Eigen::Matrix4f model = body_mats[scene.geoms[i].body] * scene.geoms[i].local;
    add(model.data(), 16);
  }
  return !fb.layer_valid || key_ != fb.layer_key;
}

void StaticLayer::MarkDrawn(Framebuffers* fb) const {
  fb->layer_key = key_;
  fb->layer_valid = true;
}

void StaticLayer::CopyTo(const Framebuffers& fb, const GLenum* bufs) {
  for (int i = 0; i < 4; ++i)
    if (i == 3 || bufs[i] != GL_NONE)
      glCopyImageSubData(fb.layer_rb[i], GL_RENDERBUFFER, 0, 0, 0, 0, fb.rb[i], GL_RENDERBUFFER, 0,
                         0, 0, 0, fb.w, fb.h, 1);
}

}  // namespace mtp::sim::internal
