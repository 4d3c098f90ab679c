#include "sim/mesh_file.h"

#include <assimp/postprocess.h>

#include <assimp/Importer.hpp>
#include <filesystem>
#include <utility>
#include <vector>

#include "common/config.h"
#include "common/error.h"

namespace mtp::sim {

std::string ResolveMeshPath(const std::string& path) {
  if (!path.empty() && path[0] == '/') return path;
  return AssetPath(path);
}

const aiScene& ReadMeshFile(Assimp::Importer& importer, const std::string& path, unsigned flags,
                            const std::string& where) {
  const std::string file = ResolveMeshPath(path);
  const std::string prefix = where.empty() ? "" : where + ": ";
  if (!std::filesystem::exists(file))
    throw InputError(Msg(prefix, "mesh file '", file, "' does not exist"));
  const aiScene* scene = importer.ReadFile(file, flags | aiProcess_Triangulate);
  if (scene == nullptr || scene->mRootNode == nullptr)
    throw InputError(
        Msg(prefix, "cannot read mesh file '", file, "': ", importer.GetErrorString()));
  bool any_triangle = false;
  for (unsigned m = 0; m < scene->mNumMeshes && !any_triangle; ++m)
    for (unsigned f = 0; f < scene->mMeshes[m]->mNumFaces && !any_triangle; ++f)
      any_triangle = scene->mMeshes[m]->mFaces[f].mNumIndices == 3;
  if (!any_triangle) throw InputError(Msg(prefix, "mesh file '", file, "' has no triangles"));
  return *scene;
}

void ForEachMesh(const aiScene& scene,
                 const std::function<void(const aiMesh&, const aiMatrix4x4&)>& visit) {
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack{{scene.mRootNode, aiMatrix4x4()}};
  while (!stack.empty()) {
    const auto [node, parent] = stack.back();
    stack.pop_back();
    const aiMatrix4x4 t = parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) visit(*scene.mMeshes[node->mMeshes[m]], t);
    // Children in reverse onto the stack: visited in file order.
    for (unsigned c = node->mNumChildren; c-- > 0;) stack.push_back({node->mChildren[c], t});
  }
}

}  // namespace mtp::sim
