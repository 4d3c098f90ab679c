// The GL 3.3 core renderer behind sim::Renderer: one VBO/IBO holding every geom of the scene
// (sizes baked in at SetScene, gl_scene.h), one draw call per geom, one framebuffer with three
// colour attachments (RGBA8 colour, R32F camera-axis depth, R32I segmentation id) and a depth
// buffer per image size (gl_framebuffers.h), shader variants per texture, shadows and light count
// (gl_shaders.h), and shadow maps of the directional lights (gl_shadows.h).
// Exact speed-ups (RendererConfig::optimize; none changes a byte of the output, see DrawGeoms):
// triangles outside the view frustum or provably hidden are skipped (gl_culling.h), and the
// textured geoms (table, ground) are kept as a layer that is copied in while its inputs repeat
// (gl_static_layer.h).
#include <epoxy/gl.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "sim/render/camera.h"
#include "sim/render/egl_context.h"
#include "sim/render/gl_culling.h"
#include "sim/render/gl_framebuffers.h"
#include "sim/render/gl_scene.h"
#include "sim/render/gl_shaders.h"
#include "sim/render/gl_shadows.h"
#include "sim/render/gl_static_layer.h"
#include "sim/render/renderer.h"

namespace mtp::sim {
namespace internal {
namespace {

// (Re)allocates `m` unless it already is a continuous, unshared h x w `type` buffer: a frame the
// caller kept (a shallow cv::Mat copy) is never overwritten by the next render.
void PrepareMat(cv::Mat* m, int h, int w, int type) {
  if (!m->empty() && (!m->isContinuous() || (m->u && m->u->refcount > 1) || m->rows != h ||
                      m->cols != w || m->type() != type))
    m->release();
  m->create(h, w, type);
}

class GlRenderer final : public Renderer {
 public:
  explicit GlRenderer(const RendererConfig& config) : config_(config), ctx_(config.device) {
    if (config.msaa_samples < 0 || config.msaa_samples > 16)
      throw InputError(Msg("renderer msaa_samples must be in [0, 16], got ", config.msaa_samples));
    if (config.shadow_map_size < 16 || config.shadow_map_size > 8192)
      throw InputError(
          Msg("renderer shadow_map_size must be in [16, 8192], got ", config.shadow_map_size));
    programs_.Create();
    buffers_.Create();
    shadows_.Create();
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glEnable(GL_DEPTH_TEST);
    layer_.CheckSupport();
    // The projection flips y, which turns counter-clockwise triangles clockwise on screen.
    glFrontFace(GL_CW);
    glCullFace(GL_BACK);
  }

  ~GlRenderer() override {
    try {
      ctx_.MakeCurrent();
    } catch (const SystemError&) {
      return;  // the context is gone: its objects went with it
    }
    programs_.Delete();
    buffers_.Delete();
    framebuffers_.Delete();
    shadows_.Delete();
  }

  void SetScene(const SceneDescription& scene) override {
    ctx_.MakeCurrent();
    scene_ = buffers_.Upload(scene);
    framebuffers_.InvalidateLayers();
    num_bodies_ = scene.bodies.size();
    has_scene_ = true;
  }

  void Render(const ScenePoses& poses, const Camera& camera, const Lights& lights,
              const RenderRequest& request, RenderOutput* out) override {
    MTP_CHECK(out != nullptr);
    if (!has_scene_) throw InputError("Renderer::Render called before SetScene");
    if (poses.size() != num_bodies_)
      throw InputError(Msg("render poses: got ", poses.size(), " poses for a scene of ",
                           num_bodies_, " bodies"));
    camera.Validate();
    if (static_cast<int>(lights.directional.size()) > kMaxLights)
      throw InputError(Msg("lights: at most ", kMaxLights, " directional lights, got ",
                           lights.directional.size()));
    ctx_.MakeCurrent();
    fb_ = &framebuffers_.Get(camera.width, camera.height);

    body_mats_.resize(poses.size());
    body_iso_.resize(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) {
      body_iso_[i] = poses[i].ToIsometry();
      body_mats_[i] = body_iso_[i].matrix().cast<float>();
    }
    buffers_.Bind();

    std::array<Eigen::Matrix4f, kMaxLights> light_vp;
    const bool shadows = lights.shadows && !lights.directional.empty() && request.rgb;
    if (shadows)
      shadows_.Render(lights, programs_.shadow(), scene_, body_mats_, &face_culling_, &light_vp);

    const int nl = static_cast<int>(lights.directional.size());
    for (int i = 0; i < nl; ++i) {
      if (lights.directional[i].direction.norm() < 1e-9f)
        throw InputError(Msg("directional light ", i, " has a zero direction"));
      frame_.dirs[i] = -lights.directional[i].direction.normalized();  // towards the light
      frame_.colors[i] = lights.directional[i].color;
    }
    frame_.num_lights = nl;
    frame_.view = GlViewMatrix(camera);
    frame_.proj = GlProjectionMatrix(camera);
    frame_.eye = camera.eye.cast<float>();
    frame_.ambient = lights.ambient;
    frame_.light_vp = light_vp;
    frame_.shadows = shadows;
    culling_.Plan(camera);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D_ARRAY, shadows_.texture());
    glViewport(0, 0, camera.width, camera.height);

    DrawFrame(camera, request, shadows);
    ReadOutputs(camera, request, out);
    const GLenum err = glGetError();
    if (err != GL_NO_ERROR)
      throw SystemError(Msg("OpenGL error 0x", std::hex, err, " while rendering"));
  }

  std::string device_description() const override { return ctx_.description(); }

 private:
  enum class Pass { kAllInOrder, kAll, kStatic, kOverStatic };

  // Draws the requested images into the current size's framebuffer: the colour multisampled and
  // resolved (msaa), the rest (or everything) single-sampled, the textured geoms from the static
  // layer where it can stand in.
  void DrawFrame(const Camera& camera, const RenderRequest& request, bool shadows) {
    const float black[4] = {config_.background[0], config_.background[1], config_.background[2], 1};
    const float zero_f[4] = {0, 0, 0, 0};
    const GLint zero_i[4] = {0, 0, 0, 0};
    const bool want_aux = request.depth || request.segmentation;
    const bool msaa = config_.msaa_samples > 0 && request.rgb;
    Framebuffers& fb = *fb_;
    if (msaa) {
      // Colour pass with multisampling, resolved into the main FBO; ids and depth are not
      // averaged, so they come from a second, single-sampled pass.
      glBindFramebuffer(GL_FRAMEBUFFER, fb.fbo_ms);
      const GLenum bufs[1] = {GL_COLOR_ATTACHMENT0};
      glDrawBuffers(1, bufs);
      glClearBufferfv(GL_COLOR, 0, black);
      glClear(GL_DEPTH_BUFFER_BIT);
      DrawGeoms(Pass::kAllInOrder);
      glBindFramebuffer(GL_READ_FRAMEBUFFER, fb.fbo_ms);
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fb.fbo);
      glDrawBuffers(1, bufs);
      glBlitFramebuffer(0, 0, camera.width, camera.height, 0, 0, camera.width, camera.height,
                        GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
    if (msaa && !want_aux) return;
    const GLenum none = GL_NONE;
    const GLenum bufs[3] = {request.rgb && !msaa ? GLenum{GL_COLOR_ATTACHMENT0} : none,
                            request.depth ? GLenum{GL_COLOR_ATTACHMENT1} : none,
                            request.segmentation ? GLenum{GL_COLOR_ATTACHMENT2} : none};
    const auto clear = [&] {
      glDrawBuffers(3, bufs);
      if (bufs[0] != GL_NONE) glClearBufferfv(GL_COLOR, 0, black);
      if (bufs[1] != GL_NONE) glClearBufferfv(GL_COLOR, 1, zero_f);
      if (bufs[2] != GL_NONE) glClearBufferiv(GL_COLOR, 2, zero_i);
      glClear(GL_DEPTH_BUFFER_BIT);
    };
    if (config_.optimize && !msaa && !shadows && layer_.Usable(scene_)) {
      // The textured geoms (table, ground: the end of the draw order) come from the static
      // layer, drawn again only when its inputs change; the rest is drawn over it (DrawGeoms).
      if (layer_.Stale(request, frame_, scene_, body_mats_, fb)) {
        glBindFramebuffer(GL_FRAMEBUFFER, fb.layer_fbo);
        clear();
        DrawGeoms(Pass::kStatic);
        layer_.MarkDrawn(&fb);
      }
      StaticLayer::CopyTo(fb, bufs);
      glBindFramebuffer(GL_FRAMEBUFFER, fb.fbo);
      glDrawBuffers(3, bufs);
      DrawGeoms(Pass::kOverStatic);
    } else {
      glBindFramebuffer(GL_FRAMEBUFFER, fb.fbo);
      clear();
      DrawGeoms(Pass::kAll);
    }
  }

  // Reads the requested images back from the current size's framebuffer into `out` and releases
  // the others.
  void ReadOutputs(const Camera& camera, const RenderRequest& request, RenderOutput* out) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fb_->fbo);
    const int w = camera.width, h = camera.height;
    if (request.rgb) {
      PrepareMat(&out->rgb, h, w, CV_8UC3);
      glReadBuffer(GL_COLOR_ATTACHMENT0);
      glReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, out->rgb.data);
    } else {
      out->rgb.release();
    }
    if (request.depth) {
      PrepareMat(&out->depth, h, w, CV_32FC1);
      glReadBuffer(GL_COLOR_ATTACHMENT1);
      glReadPixels(0, 0, w, h, GL_RED, GL_FLOAT, out->depth.data);
    } else {
      out->depth.release();
    }
    if (request.segmentation) {
      PrepareMat(&out->segmentation, h, w, CV_32SC1);
      glReadBuffer(GL_COLOR_ATTACHMENT2);
      glReadPixels(0, 0, w, h, GL_RED_INTEGER, GL_INT, out->segmentation.data);
    } else {
      out->segmentation.release();
    }
  }

  // Draws geom i's clusters still to be drawn in this pass (Culling); reversed: back to front,
  // from the reversed copy of its triangles.
  void DrawGeom(const Program& p, size_t i, bool reversed) {
    const GpuGeom& g = scene_.geoms[i];
    const Eigen::Matrix4f model = body_mats_[g.body] * g.local;
    const Eigen::Matrix3f nm = model.topLeftCorner<3, 3>();  // rigid: rotation = normal matrix
    glUniformMatrix4fv(p.u.model, 1, GL_FALSE, model.data());
    glUniformMatrix3fv(p.u.normal_mat, 1, GL_FALSE, nm.data());
    glUniform3fv(p.u.color, 1, g.color.data());
    glUniform1i(p.u.seg, g.seg);
    face_culling_.Set(g.cull);
    draw_counts_.clear();
    draw_offsets_.clear();
    const GLsizei triangles = g.count / 3;
    size_t run_end = 0;  // index after the last run (in the index buffer)
    const size_t n = g.cluster_end - g.cluster_begin;
    for (size_t k = 0; k < n; ++k) {
      const size_t c = g.cluster_begin + (reversed ? n - 1 - k : k);
      if (!culling_.cluster_drawn(c)) continue;
      const Cluster& cl = scene_.clusters[c];
      const size_t first =
          reversed ? g.reversed_first + 3 * static_cast<size_t>(triangles - cl.first - cl.count)
                   : g.first + 3 * static_cast<size_t>(cl.first);
      if (!draw_counts_.empty() && run_end == first) {
        draw_counts_.back() += 3 * cl.count;
      } else {
        draw_counts_.push_back(3 * cl.count);
        draw_offsets_.push_back(reinterpret_cast<const void*>(first * sizeof(uint32_t)));
      }
      run_end = first + 3 * static_cast<size_t>(cl.count);
    }
    if (draw_counts_.size() == 1)
      glDrawElements(GL_TRIANGLES, draw_counts_[0], GL_UNSIGNED_INT, draw_offsets_[0]);
    else if (!draw_counts_.empty())
      glMultiDrawElements(GL_TRIANGLES, draw_counts_.data(), GL_UNSIGNED_INT, draw_offsets_.data(),
                          static_cast<GLsizei>(draw_counts_.size()));
  }

  // Draws the geoms in view, grouped by program (untextured, wood, ground: near objects first,
  // so the early depth test spares most of the table and ground fragments they cover):
  //   kAllInOrder: all of them in order (the multisampled pass);
  //   kAll: all of them, the occlusion candidates late (see below);
  //   kStatic: the textured groups only (the static layer, onto cleared buffers);
  //   kOverStatic: the untextured group only, over a copy of the static layer.
  //
  // Without changing a pixel. With depth test LESS, a pixel ends up with the first-drawn of its
  // fragments of least depth (no blending: the winning fragment's values are the output). Any
  // order keeps that outcome if each geom drawn next either follows, in the original order,
  // everything drawn so far and is drawn with LESS, or precedes all of it and is drawn with
  // LEQUAL (a tie goes to the later-drawn fragment) with its triangles in reverse order. So:
  //   kAll draws the untextured candidates [begin, split) (Culling::split) after the rest of
  //   their group, back to front, with LEQUAL, and only the clusters that TestOcclusion cannot
  //   prove hidden (a dropped cluster has no fragment that passes); the textured groups follow;
  //   kOverStatic draws the whole untextured group, which precedes the textured geoms of the
  //   static layer, back to front with LEQUAL (the candidates tested as in kAll).
  // Every fragment keeps its values: same triangle, same vertices, same uniforms.
  void DrawGeoms(Pass pass) {
    culling_.BeginPass();
    const FrameUniforms& f = frame_;
    for (int texture = 0; texture < kNumTextures; ++texture) {
      const auto [begin, end] = scene_.texture_ranges[texture];
      if (begin == end || (pass == Pass::kStatic && texture == 0) ||
          (pass == Pass::kOverStatic && texture != 0))
        continue;
      const Program& p = programs_.Get(texture, f.shadows, f.num_lights);
      UseProgram(p, f);
      const size_t split = texture == 0 && pass != Pass::kAllInOrder ? culling_.split() : begin;
      if (pass == Pass::kOverStatic) {
        glDepthFunc(GL_LEQUAL);
        for (size_t i = end; i-- > split;)
          if (culling_.geom_drawn(i)) DrawGeom(p, i, true);
      } else {
        for (size_t i = split; i < end; ++i)
          if (culling_.geom_drawn(i)) DrawGeom(p, i, false);
        if (split > begin) glDepthFunc(GL_LEQUAL);
      }
      if (split > begin) {
        culling_.TestOcclusion(begin, split);
        for (size_t i = split; i-- > begin;)
          if (culling_.geom_drawn(i)) DrawGeom(p, i, true);
      }
      glDepthFunc(GL_LESS);
    }
  }

  RendererConfig config_;
  EglContext ctx_;
  ProgramCache programs_;
  SceneBuffers buffers_;
  GpuScene scene_;
  size_t num_bodies_ = 0;
  bool has_scene_ = false;
  // This frame's body poses.
  std::vector<Eigen::Matrix4f> body_mats_;
  std::vector<Eigen::Isometry3d> body_iso_;
  Culling culling_{scene_, body_iso_, config_.optimize};
  ShadowMaps shadows_{config_.shadow_map_size, config_.shadow_extent};
  FramebufferCache framebuffers_{config_.msaa_samples};
  Framebuffers* fb_ = nullptr;  // the current size's
  StaticLayer layer_;
  FaceCulling face_culling_;
  FrameUniforms frame_;
  std::vector<GLsizei> draw_counts_;
  std::vector<const void*> draw_offsets_;
};

}  // namespace
}  // namespace internal

std::unique_ptr<Renderer> Renderer::Create(const RendererConfig& config) {
  return std::make_unique<internal::GlRenderer>(config);
}

}  // namespace mtp::sim
