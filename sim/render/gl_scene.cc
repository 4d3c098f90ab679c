// Meshing a scene into the GL renderer's vertex and index buffers (sim/render/gl_scene.h).
#include "sim/render/gl_scene.h"

#include <algorithm>
#include <cstdint>
#include <string>

#include "common/config_fields.h"
#include "common/error.h"
#include "sim/render/mesh.h"

namespace mtp::sim::internal {
namespace {

int TextureId(const std::string& name, const std::string& body) {
  if (name.empty()) return 0;
  if (name == "wood") return 1;
  if (name == "ground") return 2;
  throw InputError(
      UnknownName("texture", name, {"\"\"", "wood", "ground"}, Msg("body '", body, "'")));
}

// Meshes the visible geoms of `scene` into `all` (in scene order), with their clusters.
void MeshGeoms(const SceneDescription& scene, MeshData* all, std::vector<GpuGeom>* geoms,
               std::vector<Cluster>* clusters) {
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
      gg.cluster_begin = clusters->size();
      AppendClusters(m, clusters);
      gg.cluster_end = clusters->size();
      gg.first = all->indices.size();
      gg.count = static_cast<GLsizei>(m.indices.size());
      all->Append(m);
      geoms->push_back(gg);
    }
  }
}

// Untextured geoms may be drawn after the geoms that follow them (GlRenderer::DrawGeoms): appends
// their triangles again, in reverse order, to `all`.
void AppendReversed(std::vector<GpuGeom>* geoms, MeshData* all) {
  std::vector<uint32_t> reversed;
  for (GpuGeom& g : *geoms) {
    if (g.texture != 0) continue;
    g.reversed_first = all->indices.size() + reversed.size();
    for (size_t t = g.first + g.count; t > g.first; t -= 3)
      reversed.insert(reversed.end(), all->indices.begin() + (t - 3), all->indices.begin() + t);
  }
  all->indices.insert(all->indices.end(), reversed.begin(), reversed.end());
}

// Sorts the geoms by texture (stable: scene order within a group) and sets the groups' ranges.
void GroupByTexture(GpuScene* s) {
  std::vector<GpuGeom>& geoms = s->geoms;
  std::stable_sort(geoms.begin(), geoms.end(),
                   [](const GpuGeom& a, const GpuGeom& b) { return a.texture < b.texture; });
  for (int t = 0; t < kNumTextures; ++t) {
    auto lo = std::lower_bound(geoms.begin(), geoms.end(), t,
                               [](const GpuGeom& g, int v) { return g.texture < v; });
    auto hi = std::upper_bound(geoms.begin(), geoms.end(), t,
                               [](int v, const GpuGeom& g) { return v < g.texture; });
    s->texture_ranges[t] = {static_cast<size_t>(lo - geoms.begin()),
                            static_cast<size_t>(hi - geoms.begin())};
  }
}

}  // namespace

void SceneBuffers::Create() {
  glGenVertexArrays(1, &vao_);
  glGenBuffers(1, &vbo_);
  glGenBuffers(1, &ibo_);
}

void SceneBuffers::Delete() {
  glDeleteVertexArrays(1, &vao_);
  glDeleteBuffers(1, &vbo_);
  glDeleteBuffers(1, &ibo_);
}

GpuScene SceneBuffers::Upload(const SceneDescription& scene) {
  GpuScene s;
  MeshData all;
  MeshGeoms(scene, &all, &s.geoms, &s.clusters);
  AppendReversed(&s.geoms, &all);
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
  GroupByTexture(&s);
  return s;
}

}  // namespace mtp::sim::internal
