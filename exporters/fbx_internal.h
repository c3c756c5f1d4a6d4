// exporters/fbx_internal.h — Assimp helpers shared by the FBX reader and validator (private: only
// exporters/fbx_*.cc include it, so no Assimp type leaks into the public headers).
#pragma once

#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include "skeleton/status.h"

namespace vid2rig::fbx_internal {

// An FBX file as Assimp reads it (no post-processing; pivot helper nodes folded into their node). The
// scene belongs to the importer.
struct LoadedScene {
  std::unique_ptr<Assimp::Importer> importer;
  const aiScene* scene = nullptr;
};
Expected<LoadedScene> LoadScene(std::span<const uint8_t> bytes);

// The nodes depth first from the root (index 0), with the index of each node's parent (-1 for the root).
struct FlatNodes {
  std::vector<const aiNode*> nodes;
  std::vector<int> parent;
  std::unordered_map<std::string, int> by_name;  // the first node of each name
  int Find(const aiString& name) const;          // the first node of that name, or -1
};
FlatNodes Flatten(const aiScene& scene);

// The nodes that are joints before their ancestors are added: the bones of every mesh, or without a skin
// the animated nodes of the first animation that are not FBX Null objects (the armature object above the
// bones is a Null, animated by Blender's export with the unit scale).
std::vector<int> SeedJoints(const aiScene& scene, const FlatNodes& flat);

}  // namespace vid2rig::fbx_internal
