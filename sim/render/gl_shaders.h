// The GL renderer's shader programs: the GLSL sources (the scene program in its texture, shadow
// and light-count variants, and the depth-only shadow program), compiling and linking them, the
// per-frame uniforms every scene program gets, and the cache that links each variant on first
// use. Internal to sim/render; every call needs the renderer's context current.
#pragma once

#include <epoxy/gl.h>

#include <Eigen/Core>
#include <array>

namespace mtp::sim::internal {

constexpr int kMaxLights = 4;    // directional lights (the shaders' light arrays hold 4)
constexpr int kNumTextures = 3;  // none, "wood", "ground" (the shaders' TEXTURE 0, 1, 2)

// Uniform locations of a scene program.
struct Uniforms {
  GLint model, normal_mat, view, proj, color, seg, eye, ambient, light_dir, light_color, light_vp,
      shadow_map;
};

struct Program {
  GLuint id = 0;
  Uniforms u{};
};

// The depth-only program of the shadow maps: positions times u_mvp.
struct ShadowProgram {
  GLuint id = 0;
  GLint mvp = -1;
};

// Per-frame values every scene program gets.
struct FrameUniforms {
  Eigen::Matrix4f view, proj;
  Eigen::Vector3f eye, ambient;
  int num_lights = 0;
  std::array<Eigen::Vector3f, kMaxLights> dirs, colors;
  std::array<Eigen::Matrix4f, kMaxLights> light_vp;
  bool shadows = false;
};

// Puts `p` in use and sets the per-frame uniforms `f` (the shadow ones only with f.shadows; the
// shadow sampler reads texture unit 0).
void UseProgram(const Program& p, const FrameUniforms& f);

// The scene programs, one per texture / shadow / light-count variant, each linked on first use,
// and the shadow program.
class ProgramCache {
 public:
  // Links the shadow program.
  void Create();
  // Deletes the scene programs linked so far, then the shadow program.
  void Delete();
  // The scene program for a texture (0 none, 1 wood, 2 ground), with or without shadows, with
  // `num_lights` directional lights (0 to kMaxLights). Throws (MTP_CHECK) if GLSL fails.
  const Program& Get(int texture, bool shadows, int num_lights);
  const ShadowProgram& shadow() const { return shadow_; }

 private:
  std::array<Program, 2 * kNumTextures*(kMaxLights + 1)> programs_{};
  ShadowProgram shadow_;
};

}  // namespace mtp::sim::internal
