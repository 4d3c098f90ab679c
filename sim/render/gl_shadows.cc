// Allocating and drawing the GL renderer's shadow maps (sim/render/gl_shadows.h).
#include "sim/render/gl_shadows.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>

namespace mtp::sim::internal {

void ShadowMaps::Create() {
  glGenFramebuffers(1, &fbo_);
  glGenTextures(1, &tex_);
  Allocate(1);
}

void ShadowMaps::Delete() {
  glDeleteFramebuffers(1, &fbo_);
  glDeleteTextures(1, &tex_);
}

void ShadowMaps::Allocate(int size) {
  glBindTexture(GL_TEXTURE_2D_ARRAY, tex_);
  glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_DEPTH_COMPONENT32F, size, size, kMaxLights, 0,
               GL_DEPTH_COMPONENT, GL_FLOAT, nullptr);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
  size_ = size;
}

void ShadowMaps::Render(const Lights& lights, const ShadowProgram& program, const GpuScene& scene,
                        const std::vector<Eigen::Matrix4f>& body_mats, FaceCulling* culling,
                        std::array<Eigen::Matrix4f, kMaxLights>* vp) {
  if (size_ != map_size_) Allocate(map_size_);
  const float r = static_cast<float>(extent_);
  glUseProgram(program.id);
  culling->Set(false);  // the light's view is not y-flipped: keep every face
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glDrawBuffer(GL_NONE);
  glViewport(0, 0, size_, size_);
  for (size_t i = 0; i < lights.directional.size(); ++i) {
    const Eigen::Vector3f d = lights.directional[i].direction.normalized();
    Eigen::Vector3f up =
        std::abs(d.z()) > 0.99f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitZ();
    const Eigen::Vector3f s = d.cross(up).normalized(), u = s.cross(d);
    const Eigen::Vector3f eye = -2.f * r * d;
    Eigen::Matrix4f view = Eigen::Matrix4f::Identity();
    view.block<1, 3>(0, 0) = s.transpose();
    view.block<1, 3>(1, 0) = u.transpose();
    view.block<1, 3>(2, 0) = -d.transpose();
    view.block<3, 1>(0, 3) = -view.topLeftCorner<3, 3>() * eye;
    Eigen::Matrix4f ortho = Eigen::Matrix4f::Identity();  // x, y in [-r, r], depth in [0, 4r]
    ortho(0, 0) = 1.f / r;
    ortho(1, 1) = 1.f / r;
    ortho(2, 2) = -2.f / (4.f * r);
    ortho(2, 3) = -1.f;
    (*vp)[i] = ortho * view;
    glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, tex_, 0, static_cast<GLint>(i));
    glClear(GL_DEPTH_BUFFER_BIT);
    for (const GpuGeom& g : scene.geoms) {
      const Eigen::Matrix4f mvp = (*vp)[i] * body_mats[g.body] * g.local;
      glUniformMatrix4fv(program.mvp, 1, GL_FALSE, mvp.data());
      glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT,
                     reinterpret_cast<void*>(g.first * sizeof(uint32_t)));
    }
  }
}

}  // namespace mtp::sim::internal
