// The GL 3.3 core renderer behind sim::Renderer: one VBO/IBO holding every geom of the scene
// (sizes baked in at SetScene), one draw call per geom, one framebuffer with three colour
// attachments (RGBA8 colour, R32F camera-axis depth, R32I segmentation id) and a depth buffer.
// Exact speed-ups (RendererConfig::optimize; none changes a byte of the output, see DrawGeoms):
// triangles outside the view frustum or provably hidden are skipped, and the textured geoms
// (table, ground) are kept as a layer that is copied in while its inputs repeat.
#include <epoxy/gl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>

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
// Triangles per culling cluster (consecutive in mesh order).
constexpr GLsizei kClusterTriangles = 32;
// Occlusion candidates with fewer triangles in view in all are drawn without a test (the test
// reads depth back, which waits for the rasteriser).
constexpr long kMinOcclusionTriangles = 256;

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
  throw InputError(
      UnknownName("texture", name, {"\"\"", "wood", "ground"}, Msg("body '", body, "'")));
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
  Eigen::Matrix4f local;                                      // geom frame in the body frame
  Eigen::Isometry3d local_d = Eigen::Isometry3d::Identity();  // the same, for culling
  Eigen::Vector3f color;
  int texture = 0;
  int seg = 0;
  bool cull = false;  // closed, consistently wound: back faces can be skipped
  GLsizei count = 0;
  size_t first = 0;           // index offset
  size_t reversed_first = 0;  // its triangles again in reverse order (untextured geoms only)
  size_t cluster_begin = 0, cluster_end = 0;  // its clusters in GlRenderer::clusters_
  // Axis-aligned bounds of the whole mesh in the geom frame.
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Zero();
};

// Consecutive triangles of a geom (at most kClusterTriangles, in mesh order) with their
// axis-aligned bounds in the geom frame: the unit of culling.
struct Cluster {
  GLsizei first = 0, count = 0;  // triangles, from the geom's first
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Zero();
};

// Centre and half extents of the axis-aligned bounds of `points` (zero when empty).
template <typename Points>
void BoundsOf(const Points& points, Eigen::Vector3d* center, Eigen::Vector3d* half) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p.template cast<double>());
    hi = hi.cwiseMax(p.template cast<double>());
  }
  if (!(lo.x() <= hi.x())) lo = hi = Eigen::Vector3d::Zero();
  *center = 0.5 * (lo + hi);
  *half = 0.5 * (hi - lo);
}

// The camera's view volume as six planes n . p + d >= 0 (inside) in the OpenCV camera frame.
class Frustum {
 public:
  enum Side { kOutside, kStraddles, kInside };
  explicit Frustum(const Camera& c) {
    const double ty = std::tan(0.5 * c.fovy), tx = ty * c.width / c.height;
    n_ = {Eigen::Vector3d(0, 0, 1),   Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(1, 0, tx),
          Eigen::Vector3d(-1, 0, tx), Eigen::Vector3d(0, 1, ty), Eigen::Vector3d(0, -1, ty)};
    d_ = {-c.znear, c.zfar, 0, 0, 0, 0};
  }
  // Where a box (centre c, half extents h in a frame that g2c maps to the camera frame) lies:
  // wholly outside one plane by more than a margin (nothing inside it can produce a fragment),
  // wholly inside every plane, or across.
  Side Classify(const Eigen::Isometry3d& g2c, const Eigen::Vector3d& c,
                const Eigen::Vector3d& h) const {
    const Eigen::Vector3d cc = g2c * c;
    Side side = kInside;
    for (int k = 0; k < 6; ++k) {
      const double extent =
          (g2c.linear().transpose() * n_[k]).cwiseAbs().dot(h) * 1.001 + 1e-4 * n_[k].norm();
      const double dist = n_[k].dot(cc) + d_[k];
      if (dist + extent < 0) return kOutside;
      if (dist - extent < 0) side = kStraddles;
    }
    return side;
  }

 private:
  std::array<Eigen::Vector3d, 6> n_;
  std::array<double, 6> d_;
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
    copy_image_ = epoxy_gl_version() >= 43 || epoxy_has_gl_extension("GL_ARB_copy_image");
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
      glDeleteFramebuffers(1, &f.layer_fbo);
      glDeleteRenderbuffers(4, f.rb);
      glDeleteRenderbuffers(2, f.rb_ms);
      glDeleteRenderbuffers(4, f.layer_rb);
    }
    glDeleteFramebuffers(1, &shadow_fbo_);
    glDeleteTextures(1, &shadow_tex_);
  }

  void SetScene(const SceneDescription& scene) override {
    ctx_.MakeCurrent();
    MeshData all;
    std::vector<GpuGeom> geoms;
    std::vector<Cluster> clusters;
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
        gg.local_d = g.local.ToIsometry();
        BoundsOf(m.positions, &gg.center, &gg.half);
        gg.cluster_begin = clusters.size();
        const GLsizei triangles = static_cast<GLsizei>(m.indices.size() / 3);
        std::vector<Eigen::Vector3f> corners;
        for (GLsizei t = 0; t < triangles; t += kClusterTriangles) {
          Cluster c;
          c.first = t;
          c.count = std::min(kClusterTriangles, triangles - t);
          corners.clear();
          for (size_t k = 3 * static_cast<size_t>(t); k < 3 * static_cast<size_t>(t + c.count); ++k)
            corners.push_back(m.positions[m.indices[k]]);
          BoundsOf(corners, &c.center, &c.half);
          clusters.push_back(c);
        }
        gg.cluster_end = clusters.size();
        gg.first = all.indices.size();
        gg.count = static_cast<GLsizei>(m.indices.size());
        all.Append(m);
        geoms.push_back(gg);
      }
    }
    // Untextured geoms may be drawn after the geoms that follow them (DrawGeoms): their triangles
    // again, in reverse order.
    std::vector<uint32_t> reversed;
    for (GpuGeom& g : geoms) {
      if (g.texture != 0) continue;
      g.reversed_first = all.indices.size() + reversed.size();
      for (size_t t = g.first + g.count; t > g.first; t -= 3)
        reversed.insert(reversed.end(), all.indices.begin() + (t - 3), all.indices.begin() + t);
    }
    all.indices.insert(all.indices.end(), reversed.begin(), reversed.end());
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
    clusters_ = std::move(clusters);
    for (Framebuffers& f : framebuffers_) f.layer_valid = false;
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
    body_iso_.resize(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) {
      body_iso_[i] = poses[i].ToIsometry();
      body_mats_[i] = body_iso_[i].matrix().cast<float>();
    }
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
    PlanFrame(camera);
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
      DrawGeoms(Pass::kAllInOrder);
      glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_ms_);
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo_);
      glDrawBuffers(1, bufs);
      glBlitFramebuffer(0, 0, camera.width, camera.height, 0, 0, camera.width, camera.height,
                        GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
    if (!msaa || want_aux) {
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
      Framebuffers& fb = *fb_;
      if (config_.optimize && copy_image_ && !msaa && !shadows &&
          texture_ranges_[1].first < texture_ranges_[2].second) {
        // The textured geoms (table, ground: the end of the draw order) come from the static
        // layer, drawn again only when its inputs change; the rest is drawn over it (DrawGeoms).
        StaticLayerKey(request, &layer_key_);
        if (!fb.layer_valid || layer_key_ != fb.layer_key) {
          glBindFramebuffer(GL_FRAMEBUFFER, fb.layer_fbo);
          clear();
          DrawGeoms(Pass::kStatic);
          fb.layer_key = layer_key_;
          fb.layer_valid = true;
        }
        for (int i = 0; i < 4; ++i)
          if (i == 3 || bufs[i] != GL_NONE)
            glCopyImageSubData(fb.layer_rb[i], GL_RENDERBUFFER, 0, 0, 0, 0, fb.rb[i],
                               GL_RENDERBUFFER, 0, 0, 0, 0, fb.w, fb.h, 1);
        glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
        glDrawBuffers(3, bufs);
        DrawGeoms(Pass::kOverStatic);
      } else {
        glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
        clear();
        DrawGeoms(Pass::kAll);
      }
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
  enum class Pass { kAllInOrder, kAll, kStatic, kOverStatic };
  // Per-frame values every program gets.
  struct FrameUniforms {
    Eigen::Matrix4f view, proj;
    Eigen::Vector3f eye, ambient;
    int num_lights = 0;
    std::array<Eigen::Vector3f, kMaxLights> dirs, colors;
    std::array<Eigen::Matrix4f, kMaxLights> light_vp;
    bool shadows = false;
  };
  // The camera of the frame being drawn, for culling.
  struct View {
    Eigen::Isometry3d w2c = Eigen::Isometry3d::Identity();
    double fx = 1, fy = 1, cx = 0, cy = 0, znear = 0.01, zfar = 100;
    int width = 0, height = 0;
  };
  // Pixels [x0, x1] x [y0, y1] (image columns and rows), inclusive.
  struct Rect {
    int x0, y0, x1, y1;
  };
  static constexpr size_t kAllClusters = std::numeric_limits<size_t>::max();
  // An occlusion test of a box around geom `geom`'s cluster `cluster` (or around all of the
  // geom): the pixels it can cover, the window depth of its nearest corner, and the inflated box
  // with the camera in the box's frame (see Hidden).
  struct Probe {
    size_t geom = 0, cluster = kAllClusters;
    Rect rect{0, 0, -1, -1};
    double depth = 0;
    std::array<float, 3> eye{}, half{};  // camera centre from the box centre; half extents
    std::array<float, 9> to_geom{};      // camera -> geom frame rotation, row-major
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

  // Which triangles can produce fragments this frame: cluster_in_view_ marks the clusters whose
  // bounds are not wholly outside the view frustum (geom_in_view_: a geom with any), by the
  // geom's bounds first and its clusters' where those straddle the frustum. Also picks the
  // occlusion candidates (split_, see DrawGeoms). Neither changes a pixel: triangles outside the
  // frustum draw nothing.
  void PlanFrame(const Camera& camera) {
    const Frustum frustum(camera);
    const Intrinsics k = CameraIntrinsics(camera);
    view_ = {WorldToCamera(camera), k.fx,        k.fy,         k.cx,         k.cy,
             camera.znear,          camera.zfar, camera.width, camera.height};
    const auto [begin, end] = texture_ranges_[0];
    split_ = begin;
    cluster_in_view_.assign(clusters_.size(), config_.optimize ? 0 : 1);
    geom_in_view_.assign(geoms_.size(), config_.optimize ? 0 : 1);
    if (!config_.optimize) return;
    for (size_t i = 0; i < geoms_.size(); ++i) {
      const GpuGeom& g = geoms_[i];
      const Eigen::Isometry3d g2c = view_.w2c * body_iso_[g.body] * g.local_d;
      const Frustum::Side side = frustum.Classify(g2c, g.center, g.half);
      if (side == Frustum::kOutside) continue;
      const bool one = g.cluster_end - g.cluster_begin == 1;  // its bounds are the geom's
      for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) {
        const bool in =
            side == Frustum::kInside || one ||
            frustum.Classify(g2c, clusters_[c].center, clusters_[c].half) != Frustum::kOutside;
        cluster_in_view_[c] = in;
        geom_in_view_[i] = geom_in_view_[i] || in;
      }
    }
    // Candidates: the longest prefix of the untextured geoms in view whose centres come nearer
    // the camera one after the other (a robot's base links, drawn first, seen from above behind
    // its forearm and hand, which follow them). Worth a test only with enough triangles in view
    // and some geom in view after them.
    double prev = std::numeric_limits<double>::infinity();
    size_t split = begin;
    long triangles = 0;
    for (; split < end; ++split) {
      if (!geom_in_view_[split]) continue;
      const GpuGeom& g = geoms_[split];
      const double z = (view_.w2c * (body_iso_[g.body] * (g.local_d * g.center))).z();
      if (!(z < prev)) break;
      prev = z;
      for (size_t c = g.cluster_begin; c < g.cluster_end; ++c)
        if (cluster_in_view_[c]) triangles += clusters_[c].count;
    }
    bool occluders = false;
    for (size_t i = split; i < end; ++i) occluders = occluders || geom_in_view_[i];
    if (occluders && triangles >= kMinOcclusionTriangles) split_ = split;
  }

  // Draws geom i's clusters marked in cluster_drawn_; reversed: back to front, from the reversed
  // copy of its triangles.
  void DrawGeom(const Program& p, size_t i, bool reversed) {
    const GpuGeom& g = geoms_[i];
    const Eigen::Matrix4f model = body_mats_[g.body] * g.local;
    const Eigen::Matrix3f nm = model.topLeftCorner<3, 3>();  // rigid: rotation = normal matrix
    glUniformMatrix4fv(p.u.model, 1, GL_FALSE, model.data());
    glUniformMatrix3fv(p.u.normal_mat, 1, GL_FALSE, nm.data());
    glUniform3fv(p.u.color, 1, g.color.data());
    glUniform1i(p.u.seg, g.seg);
    SetCulling(g.cull);
    draw_counts_.clear();
    draw_offsets_.clear();
    const GLsizei triangles = g.count / 3;
    size_t run_end = 0;  // index after the last run (in the index buffer)
    const size_t n = g.cluster_end - g.cluster_begin;
    for (size_t k = 0; k < n; ++k) {
      const size_t c = g.cluster_begin + (reversed ? n - 1 - k : k);
      if (!cluster_drawn_[c]) continue;
      const Cluster& cl = clusters_[c];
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

  // Occlusion test of geoms [begin, end) against the depth buffer drawn so far (read back where
  // they project): the bounds of a whole geom when all of it is in view, else (and where that
  // box is not hidden) of its clusters one by one. A box is hidden when, at every pixel whose
  // centre's ray meets the box inflated by a margin, the stored depth is in front of where the
  // ray enters it (MakeProbe, Hidden). Each fragment of the triangles inside is then behind the
  // stored depth and fails the depth test, now and later (stored depths only decrease): their
  // clusters are dropped from cluster_drawn_. Boxes reaching the near plane are kept.
  void TestOcclusion(size_t begin, size_t end) {
    probes_.clear();
    Rect read{view_.width, view_.height, -1, -1};  // union of the probes' rectangles
    const auto add = [&](const Probe& pr) {
      probes_.push_back(pr);
      read = {std::min(read.x0, pr.rect.x0), std::min(read.y0, pr.rect.y0),
              std::max(read.x1, pr.rect.x1), std::max(read.y1, pr.rect.y1)};
    };
    for (size_t i = begin; i < end; ++i) {
      if (!geom_drawn_[i]) continue;
      const GpuGeom& g = geoms_[i];
      // One box for the whole geom when all of it is in view, else (it reaches out of the view,
      // where its box would hide nothing) or if that box is too near, one per cluster.
      bool whole = true;
      for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) whole = whole && cluster_drawn_[c];
      Probe pr;
      pr.geom = i;
      if (whole && MakeProbe(i, g.center, g.half, &pr)) {
        add(pr);
        continue;
      }
      for (size_t c = g.cluster_begin; c < g.cluster_end; ++c)
        if (cluster_drawn_[c] && MakeProbe(i, clusters_[c].center, clusters_[c].half, &pr)) {
          pr.cluster = c;
          add(pr);
        }
    }
    if (probes_.empty()) return;
    if (read.x0 <= read.x1 && read.y0 <= read.y1) {
      depth_.resize(static_cast<size_t>(read.x1 - read.x0 + 1) * (read.y1 - read.y0 + 1));
      camera_depth_.resize(depth_.size());
      // Image row r is framebuffer row r (the projection flips y).
      glReadPixels(read.x0, read.y0, read.x1 - read.x0 + 1, read.y1 - read.y0 + 1,
                   GL_DEPTH_COMPONENT, GL_FLOAT, depth_.data());
      // The stored window depths as camera depths (z_ndc = 2 d - 1, see WindowDepth), and the
      // rays through the pixel centres (camera frame, z = 1).
      const double n = view_.znear, f = view_.zfar;
      for (size_t k = 0; k < depth_.size(); ++k)
        camera_depth_[k] =
            static_cast<float>(2 * f * n / ((f + n) - (2.0 * depth_[k] - 1) * (f - n)));
      ray_x_.resize(read.x1 - read.x0 + 1);
      ray_y_.resize(read.y1 - read.y0 + 1);
      for (int x = read.x0; x <= read.x1; ++x)
        ray_x_[x - read.x0] = static_cast<float>((x + 0.5 - view_.cx) / view_.fx);
      for (int y = read.y0; y <= read.y1; ++y)
        ray_y_[y - read.y0] = static_cast<float>((y + 0.5 - view_.cy) / view_.fy);
    }
    for (size_t k = 0, n = probes_.size(); k < n; ++k) {
      const Probe pr = probes_[k];  // (a copy: the loop below may append)
      const GpuGeom& g = geoms_[pr.geom];
      if (Hidden(pr, read)) {
        if (pr.cluster != kAllClusters) {
          cluster_drawn_[pr.cluster] = 0;
        } else {
          for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) cluster_drawn_[c] = 0;
        }
      } else if (pr.cluster == kAllClusters) {
        Probe cp;
        cp.geom = pr.geom;
        for (size_t c = g.cluster_begin; c < g.cluster_end; ++c) {
          if (!cluster_drawn_[c] ||
              !MakeProbe(pr.geom, clusters_[c].center, clusters_[c].half, &cp))
            continue;
          cp.cluster = c;
          if (Hidden(cp, read)) cluster_drawn_[c] = 0;
        }
      }
    }
    for (size_t i = begin; i < end; ++i) {
      const GpuGeom& g = geoms_[i];
      bool any = false;
      for (size_t c = g.cluster_begin; c < g.cluster_end && !any; ++c) any = cluster_drawn_[c];
      geom_drawn_[i] = any;
    }
  }

  // Whether every pixel of the probe's rectangle (all inside `read`, the rectangle depth_ holds)
  // is hidden: its stored depth is in front of the box's nearest corner, or the segment from the
  // camera to the stored point on the ray through the pixel centre misses the inflated box
  // (separating axes of a segment and an axis-aligned box, in the geom frame). Single precision
  // is enough: a fragment's point lies inside the box at least the margin (millimetres) from its
  // faces, so a segment reaching it overlaps the inflated box by far more than the rounding.
  bool Hidden(const Probe& pr, const Rect& read) const {
    if (pr.rect.x0 > pr.rect.x1 || pr.rect.y0 > pr.rect.y1) return true;  // no pixel centre
    if (pr.rect.x0 < read.x0 || pr.rect.y0 < read.y0 || pr.rect.x1 > read.x1 ||
        pr.rect.y1 > read.y1)
      return false;
    const int w = read.x1 - read.x0 + 1;
    float front = static_cast<float>(pr.depth);  // a float <= pr.depth
    if (front > pr.depth) front = std::nextafter(front, 0.f);
    const auto& a = pr.to_geom;
    const float ex = pr.eye[0], ey = pr.eye[1], ez = pr.eye[2];
    const float hx = pr.half[0], hy = pr.half[1], hz = pr.half[2];
    const int n = pr.rect.x1 - pr.rect.x0 + 1, dx = pr.rect.x0 - read.x0;
    const float* xs = ray_x_.data() + dx;
    for (int y = pr.rect.y0; y <= pr.rect.y1; ++y) {
      const size_t row = static_cast<size_t>(y - read.y0) * w + dx;  // the rectangle's row
      const float* depth = depth_.data() + row;
      const float* z = camera_depth_.data() + row;
      const float ry = ray_y_[y - read.y0];
      int behind = 0;  // stored depths not in front of the box's nearest corner
      for (int x = 0; x < n; ++x) behind += !(depth[x] < front);
      if (!behind) continue;
      // Ray direction (camera frame, z = 1) in the geom frame: g = a * (xs[x], ry, 1).
      const float g0 = a[1] * ry + a[2], g1 = a[4] * ry + a[5], g2 = a[7] * ry + a[8];
      int seen = 0;  // pixels where the box may be in front (an int: the loop vectorises)
      for (int x = 0; x < n; ++x) {
        const float s = 0.5f * z[x];  // half the segment to the stored point
        const float w0 = s * (a[0] * xs[x] + g0), w1 = s * (a[3] * xs[x] + g1),
                    w2 = s * (a[6] * xs[x] + g2);
        const float d0 = ex + w0, d1 = ey + w1, d2 = ez + w2;  // its midpoint from the box centre
        const float a0 = std::abs(w0), a1 = std::abs(w1), a2 = std::abs(w2);
        const int apart = (std::abs(d0) > hx + a0) | (std::abs(d1) > hy + a1) |
                          (std::abs(d2) > hz + a2) |
                          (std::abs(d1 * w2 - d2 * w1) > hy * a2 + hz * a1) |
                          (std::abs(d2 * w0 - d0 * w2) > hx * a2 + hz * a0) |
                          (std::abs(d0 * w1 - d1 * w0) > hx * a1 + hy * a0);
        seen += !((depth[x] < front) | apart);
      }
      if (seen) return false;
    }
    return true;
  }

  // GL window depth of camera depth z: (z_ndc + 1) / 2, z_ndc = (f + n - 2 f n / z) / (f - n).
  double WindowDepth(double z) const {
    const double n = view_.znear, f = view_.zfar;
    return 0.5 * ((f + n - 2 * f * n / z) / (f - n)) + 0.5;
  }

  // The pixels a box (centre, half extents in geom i's frame) can cover and the window depth in
  // front of all of it: the box inflated by 5 mm + 2% of its largest half extent + 0.5% of its
  // distance (far more than the rounding of vertex transforms, snapping and depth
  // interpolation), projected; the rectangle is one pixel wider on each side than the pixel
  // centres inside the corners' projections, clipped to the image. False if a corner is not
  // beyond the near plane.
  bool MakeProbe(size_t i, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                 Probe* pr) const {
    const GpuGeom& g = geoms_[i];
    const Eigen::Isometry3d g2c = view_.w2c * body_iso_[g.body] * g.local_d;
    const Eigen::Vector3d c = g2c * center;
    const Eigen::Matrix3d& r = g2c.linear();
    const double margin =
        0.005 + 0.02 * half.maxCoeff() + 0.005 * (c.z() + r.row(2).cwiseAbs().dot(half));
    const Eigen::Vector3d h = half + Eigen::Vector3d::Constant(margin);
    const Eigen::Matrix3d axes = r * h.asDiagonal();  // columns: the inflated box's half axes
    double umin = std::numeric_limits<double>::infinity(), umax = -umin, vmin = umin, vmax = -umin,
           zmin = umin;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d p = c + (k & 1 ? 1 : -1) * axes.col(0) +
                                (k & 2 ? 1 : -1) * axes.col(1) + (k & 4 ? 1 : -1) * axes.col(2);
      if (!(p.z() > 1.01 * view_.znear + 1e-4)) return false;
      const double u = view_.cx + view_.fx * p.x() / p.z(), v = view_.cy + view_.fy * p.y() / p.z();
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
      zmin = std::min(zmin, p.z());
    }
    // Pixel x has its centre at x + 0.5, so centres in [umin, umax] have x - umin >= -0.5 and
    // x - umax <= -0.5; one more pixel on each side.
    pr->rect = {std::max(0, static_cast<int>(std::floor(umin - 0.5)) - 1),
                std::max(0, static_cast<int>(std::floor(vmin - 0.5)) - 1),
                std::min(view_.width - 1, static_cast<int>(std::floor(umax - 0.5)) + 1),
                std::min(view_.height - 1, static_cast<int>(std::floor(vmax - 0.5)) + 1)};
    pr->depth = WindowDepth(zmin);
    // The camera centre relative to the box centre, and the camera axes, in the geom frame.
    const Eigen::Vector3d eye = -r.transpose() * g2c.translation() - center;
    for (int k = 0; k < 3; ++k) {
      pr->eye[k] = static_cast<float>(eye[k]);
      pr->half[k] = static_cast<float>(h[k]);
      for (int j = 0; j < 3; ++j) pr->to_geom[3 * k + j] = static_cast<float>(r(j, k));
    }
    return true;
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
  //   kAll draws the untextured candidates [begin, split_) (see PlanFrame) after the rest of
  //   their group, back to front, with LEQUAL, and only the clusters that TestOcclusion cannot
  //   prove hidden (a dropped cluster has no fragment that passes); the textured groups follow;
  //   kOverStatic draws the whole untextured group, which precedes the textured geoms of the
  //   static layer, back to front with LEQUAL (the candidates tested as in kAll).
  // Every fragment keeps its values: same triangle, same vertices, same uniforms.
  void DrawGeoms(Pass pass) {
    cluster_drawn_ = cluster_in_view_;
    geom_drawn_ = geom_in_view_;
    const FrameUniforms& f = frame_;
    for (int texture = 0; texture < kNumTextures; ++texture) {
      const auto [begin, end] = texture_ranges_[texture];
      if (begin == end || (pass == Pass::kStatic && texture == 0) ||
          (pass == Pass::kOverStatic && texture != 0))
        continue;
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
      const size_t split = texture == 0 && pass != Pass::kAllInOrder ? split_ : begin;
      if (pass == Pass::kOverStatic) {
        glDepthFunc(GL_LEQUAL);
        for (size_t i = end; i-- > split;)
          if (geom_drawn_[i]) DrawGeom(p, i, true);
      } else {
        for (size_t i = split; i < end; ++i)
          if (geom_drawn_[i]) DrawGeom(p, i, false);
        if (split > begin) glDepthFunc(GL_LEQUAL);
      }
      if (split > begin) {
        TestOcclusion(begin, split);
        for (size_t i = split; i-- > begin;)
          if (geom_drawn_[i]) DrawGeom(p, i, true);
      }
      glDepthFunc(GL_LESS);
    }
  }

  // The inputs of the static layer (kStatic) as floats, compared bit for bit: the request, the
  // per-frame uniforms and the textured geoms' model matrices (with the fixed viewport size,
  // clear values and geom uniforms, everything its pixels depend on).
  void StaticLayerKey(const RenderRequest& request, std::vector<float>* key) const {
    const FrameUniforms& f = frame_;
    key->clear();
    key->insert(key->end(), {request.rgb ? 1.f : 0.f, request.depth ? 1.f : 0.f,
                             request.segmentation ? 1.f : 0.f, static_cast<float>(f.num_lights)});
    const auto add = [&](const float* p, int n) { key->insert(key->end(), p, p + n); };
    add(f.view.data(), 16);
    add(f.proj.data(), 16);
    add(f.eye.data(), 3);
    add(f.ambient.data(), 3);
    for (int i = 0; i < f.num_lights; ++i) {
      add(f.dirs[i].data(), 3);
      add(f.colors[i].data(), 3);
    }
    for (size_t i = texture_ranges_[1].first; i < texture_ranges_[2].second; ++i) {
      const Eigen::Matrix4f model = body_mats_[geoms_[i].body] * geoms_[i].local;
      add(model.data(), 16);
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
    for (Framebuffers& f : framebuffers_)
      if (f.w == w && f.h == h) {
        fbo_ = f.fbo;
        fbo_ms_ = f.fbo_ms;
        fb_ = &f;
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
    fb_ = &framebuffers_.back();
  }

  struct Framebuffers {
    int w = 0, h = 0;
    GLuint fbo = 0, fbo_ms = 0, rb[4] = {}, rb_ms[2] = {};
    // The static layer (DrawGeoms): the textured geoms alone, as of layer_key.
    GLuint layer_fbo = 0, layer_rb[4] = {};
    bool layer_valid = false;
    std::vector<float> layer_key;
  };

  RendererConfig config_;
  EglContext ctx_;
  std::array<Program, 2 * kNumTextures*(kMaxLights + 1)> programs_{};
  FrameUniforms frame_;
  View view_;
  std::array<std::pair<size_t, size_t>, kNumTextures> texture_ranges_{};  // geoms_ index ranges
  GLuint shadow_program_ = 0, vao_ = 0, vbo_ = 0, ibo_ = 0;
  std::deque<Framebuffers> framebuffers_;  // (a deque: fb_ stays valid as it grows)
  Framebuffers* fb_ = nullptr;             // the current size's
  std::vector<float> layer_key_;
  GLuint fbo_ = 0, fbo_ms_ = 0;  // the current size's
  GLuint shadow_fbo_ = 0, shadow_tex_ = 0;
  GLint shadow_mvp_loc_ = -1;
  int shadow_size_ = 0;
  std::vector<GpuGeom> geoms_;
  std::vector<Cluster> clusters_;
  std::vector<Eigen::Matrix4f> body_mats_;
  std::vector<Eigen::Isometry3d> body_iso_;
  // This frame: clusters and geoms in the view frustum, and those still to be drawn in a pass.
  std::vector<uint8_t> cluster_in_view_, geom_in_view_, cluster_drawn_, geom_drawn_;
  size_t split_ = 0;  // occlusion candidates: geoms_[texture_ranges_[0].first, split_)
  std::vector<Probe> probes_;
  std::vector<float> depth_;          // window depths read back for the occlusion test
  std::vector<float> camera_depth_;   // the same as camera depths
  std::vector<float> ray_x_, ray_y_;  // pixel centres' rays (camera frame, z = 1): x, y
  std::vector<GLsizei> draw_counts_;
  std::vector<const void*> draw_offsets_;
  size_t num_bodies_ = 0;
  bool has_scene_ = false;
  bool culling_ = false;
  bool copy_image_ = false;  // glCopyImageSubData is there (GL 4.3 or ARB_copy_image)
};

}  // namespace

std::unique_ptr<Renderer> Renderer::Create(const RendererConfig& config) {
  return std::make_unique<GlRenderer>(config);
}

}  // namespace mtp::sim
