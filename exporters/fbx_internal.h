// exporters/fbx_internal.h — Assimp helpers shared by the FBX reader and validator (private: only
// exporters/fbx_*.cc include it, so no Assimp type leaks into the public headers).
#pragma once

#include <functional>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include "exporters/export_options.h"
#include "skeleton/animation.h"
#include "skeleton/status.h"

namespace vid2rig::fbx_internal {

// Runs `work` on a thread with a 1 GiB stack (reserved, touched only as used) and waits for it. Assimp's
// FBX parser and its node destructor recurse once per hierarchy level, so a hostile file 15 000 levels deep
// overflowed the default 8 MiB stack (a crash, not an error). An exception `work` throws comes back as an
// error.
Status OnLargeStack(const std::function<Status()>& work);

// An FBX file as Assimp reads it (no post-processing; pivot helper nodes folded into their node; curves
// with one key kept, so a one-frame bake still animates its joints). The scene belongs to the importer;
// load, use and free it inside OnLargeStack.
struct LoadedScene {
  std::unique_ptr<Assimp::Importer> importer;
  const aiScene* scene = nullptr;
};
Expected<LoadedScene> LoadScene(std::span<const uint8_t> bytes);

// The nodes depth first from the root (index 0), with the index of each node's parent (-1 for the root).
// Bones and animation channels name their node, but Assimp does not make node names unique (two
// characters, two armatures): a name that several nodes share is refused rather than bound to one.
struct FlatNodes {
  static constexpr int kNone = -1, kAmbiguous = -2;
  std::vector<const aiNode*> nodes;
  std::vector<int> parent;
  std::unordered_map<std::string, int> by_name;  // kAmbiguous for a shared name
  int Find(const aiString& name) const;          // the node of that name, kNone or kAmbiguous
  // Find, with the error for a name of no node or of several ("what" says who names it).
  Expected<int> Named(const aiString& name, std::string_view what) const;
};
FlatNodes Flatten(const aiScene& scene);

// The nodes that are joints before their ancestors are added: the bones of every mesh; without a skin, a
// skeleton: an unbroken tree of skeletal nodes (not the scene root, a Null object, a mesh, a camera or a
// light), the one with the most nodes the first animation keys. So bones that are not keyed stay joints,
// and neither the armature object above the bones (a Null, which Blender animates with the unit scale),
// a helper Null inside, a prop nor a camera becomes one. Errors for a bone or channel name that several
// nodes share.
Expected<std::vector<int>> SeedJoints(const aiScene& scene, const FlatNodes& flat);

// Per flat node: whether it can be a bone (not the scene root, a Null, a mesh, a camera or a light).
std::vector<bool> SkeletalNodes(const aiScene& scene, const FlatNodes& flat);

// The take of a loaded scene (ReadFbx after loading; ValidateFbx runs it on the scene it checked, so that
// what the reader refuses is a defect). Run it on the large stack, as Assimp's own calls.
Expected<Take> TakeFromScene(const aiScene& scene, const ImportOptions& options);

}  // namespace vid2rig::fbx_internal
