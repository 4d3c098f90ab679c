// The GLSL sources of the GL renderer and their compilation (sim/render/gl_shaders.h).
#include "sim/render/gl_shaders.h"

#include <string>

#include "common/error.h"

namespace mtp::sim::internal {
namespace {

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

}  // namespace

void UseProgram(const Program& p, const FrameUniforms& f) {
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
}

void ProgramCache::Create() {
  shadow_.id = Link(kShadowVertexShader, kShadowFragmentShader);
  shadow_.mvp = glGetUniformLocation(shadow_.id, "u_mvp");
}

void ProgramCache::Delete() {
  for (const Program& p : programs_)
    if (p.id) glDeleteProgram(p.id);
  glDeleteProgram(shadow_.id);
}

const Program& ProgramCache::Get(int texture, bool shadows, int num_lights) {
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

}  // namespace mtp::sim::internal
