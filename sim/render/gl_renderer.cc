// The GL 3.3 core renderer behind sim::Renderer: one VBO/IBO holding every geom of the scene
// (sizes baked in at SetScene), one draw call per geom, one framebuffer with three colour
// attachments (RGBA8 colour, R32F camera-axis depth, R32I segmentation id) and a depth buffer.
#include <epoxy/gl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "common/config_fields.h"
#include "common/error.h"
#include "sim/render/camera.h"
#include "sim/render/egl_context.h"
#include "sim/render/mesh.h"
#include "sim/render/renderer.h"

namespace mtp::sim {
namespace {

constexpr int kMaxLights = 4;
constexpr int kNumTextures = 3;  // none, "wood", "ground"

const char* kVertexShader = R"(
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_color;
uniform mat4 u_model;
uniform mat3 u_normal_mat;
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
#if TEXTURE
out vec2 v_local;  // textures are functions of the geom-frame x, y
#endif
void main() {
  vec4 w = u_model * vec4(a_pos, 1.0);
  v_world = w.xyz;
  v_normal = u_normal_mat * a_normal;
  v_color = a_color;
#if TEXTURE
  v_local = a_pos.xy;
#endif
  gl_Position = u_proj * (u_view * w);
}
)";

// The fragment shader's variants are compiled from one source with TEXTURE (0 none, 1 wood,
// 2 ground), SHADOWS and NUM_LIGHTS defined: llvmpipe executes both sides of a branch under a mask,
// so a runtime switch would make every fragment pay for every texture and for the shadow lookups.
const char* kFragmentShader = R"(
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
#if TEXTURE
in vec2 v_local;
#endif
uniform vec3 u_color;
uniform int u_seg;
uniform vec3 u_eye;
uniform vec3 u_ambient;
#if NUM_LIGHTS > 0
uniform vec3 u_light_dir[NUM_LIGHTS];  // unit vectors towards the lights
uniform vec3 u_light_color[NUM_LIGHTS];
#endif
#if SHADOWS
uniform mat4 u_light_vp[4];
uniform sampler2DArrayShadow u_shadow_map;
#endif
layout(location = 0) out vec4 o_color;
layout(location = 1) out float o_depth;
layout(location = 2) out int o_seg;

vec3 Albedo() {
  vec3 base = u_color * v_color;
#if TEXTURE == 1
  // Wood: a brightness grain around the base colour, stripes along local x whose phase wanders
  // with two slow waves (only sines: llvmpipe evaluates every fragment in software, and this
  // covers most of the image).
  vec2 p = v_local;
  float g = p.y * 95.0 + 5.0 * sin(p.x * 2.3 + p.y * 4.1) + 1.7 * sin(p.x * 9.0 - p.y * 13.0);
  float t = 0.5 + 0.5 * sin(g);
  return base * (1.06 - 0.22 * t * t);
#elif TEXTURE == 2
  // Ground: 0.5 m tiles, a little darker every other one.
  vec2 c = floor(v_local * 2.0);
  return base * (1.0 - 0.12 * mod(c.x + c.y, 2.0));
#else
  return base;
#endif
}
#if SHADOWS
float ShadowVisibility(int i, vec3 n) {
  vec4 p = u_light_vp[i] * vec4(v_world + 0.003 * n, 1.0);
  vec3 q = p.xyz / p.w * 0.5 + 0.5;
  if (any(lessThan(q, vec3(0.0))) || any(greaterThan(q, vec3(1.0)))) return 1.0;
  vec2 texel = 1.0 / vec2(textureSize(u_shadow_map, 0).xy);
  float s = 0.0;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      s += texture(u_shadow_map, vec4(q.xy + vec2(dx, dy) * texel, float(i), q.z - 0.002));
  return s / 9.0;
}
#endif
void main() {
  vec3 n = normalize(v_normal);
  vec3 v = normalize(u_eye - v_world);
  if (dot(n, v) < 0.0) n = -n;  // two-sided: thin or inside-out meshes still light correctly
  vec3 a = Albedo();
  vec3 c = u_ambient * a;
#if NUM_LIGHTS > 0
  for (int i = 0; i < NUM_LIGHTS; ++i) {
    vec3 l = u_light_dir[i];
    float d = max(dot(n, l), 0.0);
#if TEXTURE == 0
    // Blinn-Phong highlight, exponent 32 by repeated squaring (pow is exp2(log2) in software).
    // The textured table and ground are matte (and cover most pixels: the highlight's cost
    // would be paid nearly everywhere).
    float s = max(dot(n, normalize(l + v)), 0.0);
    s *= s; s *= s; s *= s; s *= s; s *= s;
    float spec = d > 0.0 ? 0.15 * s : 0.0;
#else
    const float spec = 0.0;
#endif
#if SHADOWS
    float vis = ShadowVisibility(i, n);
#else
    float vis = 1.0;
#endif
    // Lambert diffuse BRDF albedo / pi (as SAPIEN's, whose light colours ManiSkill's are):
    // a white top face under the default lights reaches 0.3 + 1.58 / pi = 0.8, not saturation.
    c += vis * u_light_color[i] * (a * (d * 0.31830989) + spec);
  }
#endif
  o_color = vec4(clamp(c, 0.0, 1.0), 1.0);
  // gl_FragCoord.w = 1 / w_clip = 1 / (distance along the camera axis) for a perspective
  // projection: metric depth without an extra varying.
  o_depth = 1.0 / gl_FragCoord.w;
  o_seg = u_seg;
}
)";

const char* kShadowVertexShader = R"(
layout(location = 0) in vec3 a_pos;
uniform mat4 u_mvp;
void main() { gl_Position = u_mvp * vec4(a_pos, 1.0); }
)";
const char* kShadowFragmentShader = R"(
void main() {}
)";

GLuint Compile(GLenum type, const std::string& defines, const char* src) {
  GLuint s = glCreateShader(type);
  const std::string header = "#version 330 core\n" + defines;
  const char* parts[2] = {header.c_str(), src};
  glShaderSource(s, 2, parts, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof(log), nullptr, log);
    MTP_CHECK(false, "shader compile failed: ", log);
  }
  return s;
}

GLuint Link(const char* vs, const char* fs, const std::string& defines = "") {
  GLuint p = glCreateProgram();
  GLuint v = Compile(GL_VERTEX_SHADER, defines, vs), f = Compile(GL_FRAGMENT_SHADER, defines, fs);
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(p, sizeof(log), nullptr, log);
    MTP_CHECK(false, "shader link failed: ", log);
  }
  glDeleteShader(v);
  glDeleteShader(f);
  return p;
}

int TextureId(const std::string& name, const std::string& body) {
  if (name.empty()) return 0;
  if (name == "wood") return 1;
  if (name == "ground") return 2;
  throw InputError(Msg("body '", body, "' uses unknown texture '", name,
                       "' (known: ", JoinNames({"\"\"", "wood", "ground"}), ")"));
}

// (Re)allocates `m` unless it already is a continuous, unshared h x w `type` buffer: a frame the
// caller kept (a shallow cv::Mat copy) is never overwritten by the next render.
void PrepareMat(cv::Mat* m, int h, int w, int type) {
  if (!m->empty() && (!m->isContinuous() || (m->u && m->u->refcount > 1) || m->rows != h ||
                      m->cols != w || m->type() != type))
    m->release();
  m->create(h, w, type);
}

struct GpuGeom {
  int body = 0;
  Eigen::Matrix4f local;  // geom frame in the body frame
  Eigen::Vector3f color;
  int texture = 0;
  int seg = 0;
  bool cull = false;  // closed, consistently wound: back faces can be skipped
  GLsizei count = 0;
  size_t first = 0;  // index offset
};

class GlRenderer final : public Renderer {
 public:
  explicit GlRenderer(const RendererConfig& config) : config_(config), ctx_(config.device) {
    if (config.msaa_samples < 0 || config.msaa_samples > 16)
      throw InputError(Msg("renderer msaa_samples must be in [0, 16], got ", config.msaa_samples));
    if (config.shadow_map_size < 16 || config.shadow_map_size > 8192)
      throw InputError(
          Msg("renderer shadow_map_size must be in [16, 8192], got ", config.shadow_map_size));
    shadow_program_ = Link(kShadowVertexShader, kShadowFragmentShader);
    shadow_mvp_loc_ = glGetUniformLocation(shadow_program_, "u_mvp");
    glGenVertexArrays(1, &vao_);
    glGenBuffers(1, &vbo_);
    glGenBuffers(1, &ibo_);
    glGenFramebuffers(1, &shadow_fbo_);
    glGenTextures(1, &shadow_tex_);
    AllocateShadowMap(1);  // a valid (tiny) texture is always bound to the shadow sampler
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glEnable(GL_DEPTH_TEST);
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
    for (const Program& p : programs_)
      if (p.id) glDeleteProgram(p.id);
    glDeleteProgram(shadow_program_);
    glDeleteVertexArrays(1, &vao_);
    glDeleteBuffers(1, &vbo_);
    glDeleteBuffers(1, &ibo_);
    for (Framebuffers& f : framebuffers_) {
      glDeleteFramebuffers(1, &f.fbo);
      glDeleteFramebuffers(1, &f.fbo_ms);
      glDeleteRenderbuffers(4, f.rb);
      glDeleteRenderbuffers(2, f.rb_ms);
    }
    glDeleteFramebuffers(1, &shadow_fbo_);
    glDeleteTextures(1, &shadow_tex_);
  }

  void SetScene(const SceneDescription& scene) override {
    ctx_.MakeCurrent();
    MeshData all;
    std::vector<GpuGeom> geoms;
    for (size_t b = 0; b < scene.bodies.size(); ++b) {
      const SceneBody& body = scene.bodies[b];
      if (body.segmentation_id < 0)
        throw InputError(
            Msg("body '", body.name, "' has a negative segmentation id ", body.segmentation_id));
      for (const VisualGeom& g : body.geoms) {
        if (g.color.a <= 0) continue;  // fully transparent: nothing to draw
        GpuGeom gg;
        gg.body = static_cast<int>(b);
        gg.local = g.local.ToIsometry().matrix().cast<float>();
        // The target's ring colours are its identity: a geom colour would tint the
        // white rings, so it is ignored there.
        gg.color = g.shape.type == ShapeType::kTarget
                       ? Eigen::Vector3f::Ones()
                       : Eigen::Vector3f(g.color.r, g.color.g, g.color.b);
        gg.texture = TextureId(g.texture, body.name);
        gg.seg = body.segmentation_id;
        MeshData m;
        try {
          m = BuildShapeMesh(g.shape);
        } catch (const InputError& e) {
          throw InputError(Msg("body '", body.name, "': ", e.what()));
        }
        gg.cull = m.cullable;
        gg.first = all.indices.size();
        gg.count = static_cast<GLsizei>(m.indices.size());
        all.Append(m);
        geoms.push_back(gg);
      }
    }
    // Interleaved pos, normal, colour (9 floats per vertex).
    std::vector<float> v;
    v.reserve(all.positions.size() * 9);
    for (size_t i = 0; i < all.positions.size(); ++i)
      for (const Eigen::Vector3f* a : {&all.positions[i], &all.normals[i], &all.colors[i]})
        v.insert(v.end(), {a->x(), a->y(), a->z()});
    glBindVertexArray(vao_);
    glBindBuffer(GL_ARRAY_BUFFER, vbo_);
    glBufferData(GL_ARRAY_BUFFER, v.size() * sizeof(float), v.data(), GL_STATIC_DRAW);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, all.indices.size() * sizeof(uint32_t), all.indices.data(),
                 GL_STATIC_DRAW);
    for (int a = 0; a < 3; ++a) {
      glEnableVertexAttribArray(a);
      glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, 9 * sizeof(float),
                            reinterpret_cast<void*>(a * 3 * sizeof(float)));
    }
    // Group by texture (stable: scene order within a group), see DrawGeoms().
    std::stable_sort(geoms.begin(), geoms.end(),
                     [](const GpuGeom& a, const GpuGeom& b) { return a.texture < b.texture; });
    for (int t = 0; t < kNumTextures; ++t) {
      auto lo = std::lower_bound(geoms.begin(), geoms.end(), t,
                                 [](const GpuGeom& g, int v) { return g.texture < v; });
      auto hi = std::upper_bound(geoms.begin(), geoms.end(), t,
                                 [](int v, const GpuGeom& g) { return v < g.texture; });
      texture_ranges_[t] = {static_cast<size_t>(lo - geoms.begin()),
                            static_cast<size_t>(hi - geoms.begin())};
    }
    geoms_ = std::move(geoms);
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
    EnsureFramebuffers(camera.width, camera.height);

    body_mats_.resize(poses.size());
    for (size_t i = 0; i < poses.size(); ++i)
      body_mats_[i] = poses[i].ToIsometry().matrix().cast<float>();
    glBindVertexArray(vao_);

    std::array<Eigen::Matrix4f, kMaxLights> light_vp;
    const bool shadows = lights.shadows && !lights.directional.empty() && request.rgb;
    if (shadows) RenderShadowMaps(lights, &light_vp);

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
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D_ARRAY, shadow_tex_);
    glViewport(0, 0, camera.width, camera.height);

    const float black[4] = {config_.background[0], config_.background[1], config_.background[2], 1};
    const float zero_f[4] = {0, 0, 0, 0};
    const GLint zero_i[4] = {0, 0, 0, 0};
    const bool want_aux = request.depth || request.segmentation;
    const bool msaa = config_.msaa_samples > 0 && request.rgb;
    if (msaa) {
      // Colour pass with multisampling, resolved into the main FBO; ids and depth are not
      // averaged, so they come from a second, single-sampled pass.
      glBindFramebuffer(GL_FRAMEBUFFER, fbo_ms_);
      const GLenum bufs[1] = {GL_COLOR_ATTACHMENT0};
      glDrawBuffers(1, bufs);
      glClearBufferfv(GL_COLOR, 0, black);
      glClear(GL_DEPTH_BUFFER_BIT);
      DrawGeoms();
      glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_ms_);
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo_);
      glDrawBuffers(1, bufs);
      glBlitFramebuffer(0, 0, camera.width, camera.height, 0, 0, camera.width, camera.height,
                        GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
    if (!msaa || want_aux) {
      glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
      const GLenum none = GL_NONE;
      const GLenum bufs[3] = {request.rgb && !msaa ? GLenum{GL_COLOR_ATTACHMENT0} : none,
                              request.depth ? GLenum{GL_COLOR_ATTACHMENT1} : none,
                              request.segmentation ? GLenum{GL_COLOR_ATTACHMENT2} : none};
      glDrawBuffers(3, bufs);
      if (bufs[0] != GL_NONE) glClearBufferfv(GL_COLOR, 0, black);
      if (bufs[1] != GL_NONE) glClearBufferfv(GL_COLOR, 1, zero_f);
      if (bufs[2] != GL_NONE) glClearBufferiv(GL_COLOR, 2, zero_i);
      glClear(GL_DEPTH_BUFFER_BIT);
      DrawGeoms();
    }

    glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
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
    const GLenum err = glGetError();
    if (err != GL_NO_ERROR)
      throw SystemError(Msg("OpenGL error 0x", std::hex, err, " while rendering"));
  }

  std::string device_description() const override { return ctx_.description(); }

 private:
  struct Uniforms {
    GLint model, normal_mat, view, proj, color, seg, eye, ambient, light_dir, light_color, light_vp,
        shadow_map;
  };
  struct Program {
    GLuint id = 0;
    Uniforms u{};
  };
  // Per-frame values every program gets.
  struct FrameUniforms {
    Eigen::Matrix4f view, proj;
    Eigen::Vector3f eye, ambient;
    int num_lights = 0;
    std::array<Eigen::Vector3f, kMaxLights> dirs, colors;
    std::array<Eigen::Matrix4f, kMaxLights> light_vp;
    bool shadows = false;
  };

  // Back-face culling halves the triangles llvmpipe sets up and bins; only for closed meshes.
  void SetCulling(bool on) {
    if (on == culling_) return;
    if (on)
      glEnable(GL_CULL_FACE);
    else
      glDisable(GL_CULL_FACE);
    culling_ = on;
  }

  // The program for a texture / shadow variant, compiled on first use.
  Program& GetProgram(int texture, bool shadows, int num_lights) {
    Program& p = programs_[(texture * 2 + (shadows ? 1 : 0)) * (kMaxLights + 1) + num_lights];
    if (p.id) return p;
    p.id = Link(kVertexShader, kFragmentShader,
                Msg("#define TEXTURE ", texture, "\n#define SHADOWS ", shadows ? 1 : 0,
                    "\n#define NUM_LIGHTS ", num_lights, "\n"));
    auto loc = [&](const char* n) { return glGetUniformLocation(p.id, n); };
    p.u = {loc("u_model"),     loc("u_normal_mat"),  loc("u_view"),     loc("u_proj"),
           loc("u_color"),     loc("u_seg"),         loc("u_eye"),      loc("u_ambient"),
           loc("u_light_dir"), loc("u_light_color"), loc("u_light_vp"), loc("u_shadow_map")};
    return p;
  }

  // Draws every geom, grouped by program (untextured, wood, ground: near objects first, so the
  // early depth test spares most of the table and ground fragments they cover).
  void DrawGeoms() {
    const FrameUniforms& f = frame_;
    for (int texture = 0; texture < kNumTextures; ++texture) {
      const auto [begin, end] = texture_ranges_[texture];
      if (begin == end) continue;
      Program& p = GetProgram(texture, f.shadows, f.num_lights);
      glUseProgram(p.id);
      glUniformMatrix4fv(p.u.view, 1, GL_FALSE, f.view.data());
      glUniformMatrix4fv(p.u.proj, 1, GL_FALSE, f.proj.data());
      glUniform3fv(p.u.eye, 1, f.eye.data());
      glUniform3fv(p.u.ambient, 1, f.ambient.data());
      if (f.num_lights > 0) {
        glUniform3fv(p.u.light_dir, f.num_lights, f.dirs[0].data());
        glUniform3fv(p.u.light_color, f.num_lights, f.colors[0].data());
      }
      if (f.shadows) {
        glUniformMatrix4fv(p.u.light_vp, f.num_lights, GL_FALSE, f.light_vp[0].data());
        glUniform1i(p.u.shadow_map, 0);
      }
      for (size_t i = begin; i < end; ++i) {
        const GpuGeom& g = geoms_[i];
        const Eigen::Matrix4f model = body_mats_[g.body] * g.local;
        const Eigen::Matrix3f nm = model.topLeftCorner<3, 3>();  // rigid: rotation = normal matrix
        glUniformMatrix4fv(p.u.model, 1, GL_FALSE, model.data());
        glUniformMatrix3fv(p.u.normal_mat, 1, GL_FALSE, nm.data());
        glUniform3fv(p.u.color, 1, g.color.data());
        glUniform1i(p.u.seg, g.seg);
        SetCulling(g.cull);
        glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT,
                       reinterpret_cast<void*>(g.first * sizeof(uint32_t)));
      }
    }
  }

  void AllocateShadowMap(int size) {
    glBindTexture(GL_TEXTURE_2D_ARRAY, shadow_tex_);
    glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_DEPTH_COMPONENT32F, size, size, kMaxLights, 0,
                 GL_DEPTH_COMPONENT, GL_FLOAT, nullptr);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
    shadow_size_ = size;
  }

  // One orthographic depth map per directional light, covering a sphere of radius
  // config_.shadow_extent around the world origin (the table centre).
  void RenderShadowMaps(const Lights& lights, std::array<Eigen::Matrix4f, kMaxLights>* vp) {
    if (shadow_size_ != config_.shadow_map_size) AllocateShadowMap(config_.shadow_map_size);
    const float r = static_cast<float>(config_.shadow_extent);
    glUseProgram(shadow_program_);
    SetCulling(false);  // the light's view is not y-flipped: keep every face
    glBindFramebuffer(GL_FRAMEBUFFER, shadow_fbo_);
    glDrawBuffer(GL_NONE);
    glViewport(0, 0, shadow_size_, shadow_size_);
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
      glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, shadow_tex_, 0,
                                static_cast<GLint>(i));
      glClear(GL_DEPTH_BUFFER_BIT);
      for (const GpuGeom& g : geoms_) {
        const Eigen::Matrix4f mvp = (*vp)[i] * body_mats_[g.body] * g.local;
        glUniformMatrix4fv(shadow_mvp_loc_, 1, GL_FALSE, mvp.data());
        glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT,
                       reinterpret_cast<void*>(g.first * sizeof(uint32_t)));
      }
    }
  }

  // Framebuffers are kept per image size (a video alternates a 512 px and a 128 px camera;
  // reallocating on every switch would cost more than the render).
  void EnsureFramebuffers(int w, int h) {
    for (const Framebuffers& f : framebuffers_)
      if (f.w == w && f.h == h) {
        fbo_ = f.fbo;
        fbo_ms_ = f.fbo_ms;
        return;
      }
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
    glBindFramebuffer(GL_FRAMEBUFFER, f.fbo);
    for (int i = 0; i < 4; ++i) {
      glBindRenderbuffer(GL_RENDERBUFFER, f.rb[i]);
      glRenderbufferStorage(GL_RENDERBUFFER, formats[i], w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, attach[i], GL_RENDERBUFFER, f.rb[i]);
    }
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw SystemError(Msg("offscreen framebuffer ", w, "x", h, " is incomplete"));
    if (config_.msaa_samples > 0) {
      glBindFramebuffer(GL_FRAMEBUFFER, f.fbo_ms);
      const GLenum ms_formats[2] = {GL_RGBA8, GL_DEPTH_COMPONENT32F};
      const GLenum ms_attach[2] = {GL_COLOR_ATTACHMENT0, GL_DEPTH_ATTACHMENT};
      for (int i = 0; i < 2; ++i) {
        glBindRenderbuffer(GL_RENDERBUFFER, f.rb_ms[i]);
        glRenderbufferStorageMultisample(GL_RENDERBUFFER, config_.msaa_samples, ms_formats[i], w,
                                         h);
        glFramebufferRenderbuffer(GL_FRAMEBUFFER, ms_attach[i], GL_RENDERBUFFER, f.rb_ms[i]);
      }
      if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw SystemError(Msg("multisampled framebuffer ", w, "x", h, "x", config_.msaa_samples,
                              " is incomplete"));
    }
    framebuffers_.push_back(f);
    fbo_ = f.fbo;
    fbo_ms_ = f.fbo_ms;
  }

  struct Framebuffers {
    int w = 0, h = 0;
    GLuint fbo = 0, fbo_ms = 0, rb[4] = {}, rb_ms[2] = {};
  };

  RendererConfig config_;
  EglContext ctx_;
  std::array<Program, 2 * kNumTextures*(kMaxLights + 1)> programs_{};
  FrameUniforms frame_;
  std::array<std::pair<size_t, size_t>, kNumTextures> texture_ranges_{};  // geoms_ index ranges
  GLuint shadow_program_ = 0, vao_ = 0, vbo_ = 0, ibo_ = 0;
  std::vector<Framebuffers> framebuffers_;
  GLuint fbo_ = 0, fbo_ms_ = 0;  // the current size's
  GLuint shadow_fbo_ = 0, shadow_tex_ = 0;
  GLint shadow_mvp_loc_ = -1;
  int shadow_size_ = 0;
  std::vector<GpuGeom> geoms_;
  std::vector<Eigen::Matrix4f> body_mats_;
  size_t num_bodies_ = 0;
  bool has_scene_ = false;
  bool culling_ = false;
};

}  // namespace

std::unique_ptr<Renderer> Renderer::Create(const RendererConfig& config) {
  return std::make_unique<GlRenderer>(config);
}

}  // namespace mtp::sim
