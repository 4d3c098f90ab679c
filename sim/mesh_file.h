// Mesh files (OBJ, glTF, STL) read with assimp: one path rule and one error rule for the
// collision shapes (sim/deterministic_bullet.h) and the renderer's meshes (sim/render/mesh.h).
#pragma once

#include <assimp/scene.h>

#include <functional>
#include <string>

namespace Assimp {
class Importer;
}

namespace mtp::sim {

// Resolves a mesh path: absolute paths stay, others are taken relative to assets/ (AssetPath).
std::string ResolveMeshPath(const std::string& path);

// Reads mesh file `path` (resolved by ResolveMeshPath) with `importer` (its properties set by
// the caller) and assimp post-processing `flags` (aiProcess_Triangulate is always added). A
// missing or unreadable file, or one without triangles, is an InputError naming `where` (the
// shape or body that uses it) and the file. The scene lives as long as `importer`.
const aiScene& ReadMeshFile(Assimp::Importer& importer, const std::string& path, unsigned flags,
                            const std::string& where);

// Calls `visit` for every mesh of `scene` with its node's transform (the product of the node
// transforms from the root), so that multi-part files keep their layout.
void ForEachMesh(
    const aiScene& scene,
    const std::function<void(const aiMesh& mesh, const aiMatrix4x4& transform)>& visit);

}  // namespace mtp::sim
