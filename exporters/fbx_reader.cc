// FBX reader through Assimp: the skin's bones (or the skeleton around the animated joints) and the first
// animation, resampled per frame and converted to our convention by node_tree::BuildTake, as the glTF
// reader is. FBX says its own unit (UnitScaleFactor, centimetres per unit), axes (UpAxis, FrontAxis,
// CoordAxis and their signs) and, mostly, frame rate (TimeMode), so only a file without a TimeMode has its
// rate guessed from its key times.
#include <pthread.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <iterator>
#include <span>
#include <unordered_set>

#include <assimp/config.h>
#include <fmt/format.h>

#include "exporters/fbx.h"
#include "exporters/fbx_internal.h"
#include "exporters/node_tree_internal.h"
#include "exporters/stream_internal.h"

namespace vid2rig {
namespace fbx_internal {

Status OnLargeStack(const std::function<Status()>& work) {
  struct Job {
    const std::function<Status()>* work;
    Status result;
  } job{&work, {}};
  const auto run = [](void* arg) -> void* {
    Job& j = *static_cast<Job*>(arg);
    try {
      j.result = (*j.work)();
    } catch (const std::exception& e) {
      j.result = MakeError(ErrorKind::kInput, fmt::format("the FBX reader failed: {}", e.what()));
    } catch (...) {
      j.result = MakeError(ErrorKind::kInput, "the FBX reader failed");
    }
    return nullptr;
  };
  // Smaller stacks where 1 GiB cannot be reserved (overcommit off, ulimit -v): still far deeper than 8 MiB.
  for (size_t stack_bytes : {size_t{1} << 30, size_t{256} << 20, size_t{64} << 20}) {
    pthread_attr_t attributes;
    if (pthread_attr_init(&attributes) != 0) break;
    pthread_t thread;
    const bool started = pthread_attr_setstacksize(&attributes, stack_bytes) == 0 &&
                         pthread_create(&thread, &attributes, run, &job) == 0;
    pthread_attr_destroy(&attributes);
    if (started) {
      pthread_join(thread, nullptr);
      return job.result;
    }
  }
  run(&job);  // no thread to be had: the caller's own stack
  return job.result;
}

// Assimp 5.2.5 gives two clusters whose nodes share a name one aiBone, listed twice, and its scene
// destructor then frees it twice (an abort). The repeats are dropped as soon as the scene is loaded; the
// name itself is refused by SeedJoints.
void DropRepeatedBones(const aiScene* scene) {
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    aiMesh* mesh = scene->mMeshes[m];
    std::unordered_set<const aiBone*> seen;
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      if (mesh->mBones[b] && !seen.insert(mesh->mBones[b]).second) mesh->mBones[b] = nullptr;
    }
    unsigned kept = 0;
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      if (mesh->mBones[b]) mesh->mBones[kept++] = mesh->mBones[b];
    }
    mesh->mNumBones = kept;
  }
}

Expected<LoadedScene> LoadScene(std::span<const uint8_t> bytes) {
  if (bytes.empty()) return MakeError(ErrorKind::kInput, "FBX file is empty");
  LoadedScene loaded;
  try {
    loaded.importer = std::make_unique<Assimp::Importer>();
    loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
    loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_TEXTURES, false);
    // Assimp drops a curve of one key equal to the static value: a one-frame bake would lose its animation.
    loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_OPTIMIZE_EMPTY_ANIMATION_CURVES, false);
    loaded.scene = loaded.importer->ReadFileFromMemory(bytes.data(), bytes.size(), 0, "fbx");
  } catch (const std::exception& e) {
    return MakeError(ErrorKind::kInput, fmt::format("not an FBX file Assimp reads ({})", e.what()));
  }
  if (!loaded.scene || !loaded.scene->mRootNode) {
    return MakeError(ErrorKind::kInput, fmt::format("not an FBX file Assimp reads ({})", loaded.importer->GetErrorString()));
  }
  DropRepeatedBones(loaded.scene);
  return loaded;
}

int FlatNodes::Find(const aiString& name) const {
  const auto found = by_name.find(name.C_Str());
  return found == by_name.end() ? kNone : found->second;
}

Expected<int> FlatNodes::Named(const aiString& name, std::string_view what) const {
  const int n = Find(name);
  if (n == kAmbiguous) {
    return MakeError(ErrorKind::kInput, fmt::format("{} names '{}', which several nodes are called: cannot tell which "
                                                    "one it means", what, name.C_Str()));
  }
  if (n == kNone) return MakeError(ErrorKind::kInput, fmt::format("{} names '{}', which no node is called", what, name.C_Str()));
  return n;
}

FlatNodes Flatten(const aiScene& scene) {
  FlatNodes flat;
  std::vector<std::pair<const aiNode*, int>> stack = {{scene.mRootNode, -1}};
  while (!stack.empty()) {
    const auto [node, parent] = stack.back();
    stack.pop_back();
    const int index = static_cast<int>(flat.nodes.size());
    flat.nodes.push_back(node);
    flat.parent.push_back(parent);
    const auto [at, added] = flat.by_name.emplace(node->mName.C_Str(), index);
    if (!added) at->second = FlatNodes::kAmbiguous;
    for (unsigned c = node->mNumChildren; c-- > 0;) stack.push_back({node->mChildren[c], index});
  }
  return flat;
}

std::vector<bool> SkeletalNodes(const aiScene& scene, const FlatNodes& flat) {
  // Skeletal: not the scene root, a Null object, a mesh, a camera or a light.
  std::unordered_set<std::string> not_bones;
  for (unsigned i = 0; i < scene.mNumCameras; ++i) not_bones.insert(scene.mCameras[i]->mName.C_Str());
  for (unsigned i = 0; i < scene.mNumLights; ++i) not_bones.insert(scene.mLights[i]->mName.C_Str());
  std::vector<bool> skeletal(flat.nodes.size(), false);
  for (size_t n = 1; n < flat.nodes.size(); ++n) {
    bool null = false;
    if (flat.nodes[n]->mMetaData) flat.nodes[n]->mMetaData->Get("IsNull", null);
    skeletal[n] = !null && flat.nodes[n]->mNumMeshes == 0 && !not_bones.count(flat.nodes[n]->mName.C_Str());
  }
  return skeletal;
}

Expected<std::vector<int>> SeedJoints(const aiScene& scene, const FlatNodes& flat) {
  std::vector<int> seed;
  std::vector<bool> taken(flat.nodes.size(), false);
  const auto take = [&](int n) {
    if (!taken[n]) taken[n] = true, seed.push_back(n);
  };
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh* mesh = scene.mMeshes[m];
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      // A bone of no node is skipped here and reported by the validator.
      if (flat.Find(mesh->mBones[b]->mName) == FlatNodes::kNone) continue;
      Expected<int> n = flat.Named(mesh->mBones[b]->mName, fmt::format("mesh {} bone {}", mesh->mName.C_Str(), b));
      if (!n) return std::unexpected(n.error());
      take(*n);
    }
  }
  if (!seed.empty() || scene.mNumAnimations == 0) return seed;
  const size_t nodes = flat.nodes.size();
  const std::vector<bool> skeletal = SkeletalNodes(scene, flat);
  // Each skeletal node's skeleton: the topmost of its unbroken run of skeletal ancestors (parents come first
  // in the flattening, so one pass). The skeleton with the most keyed nodes is the character's.
  std::vector<int> top(nodes, -1);
  for (size_t n = 1; n < nodes; ++n) {
    if (skeletal[n]) top[n] = skeletal[flat.parent[n]] ? top[flat.parent[n]] : static_cast<int>(n);
  }
  std::unordered_map<int, int> keyed;  // top -> keyed nodes in its skeleton
  const aiAnimation* animation = scene.mAnimations[0];
  for (unsigned c = 0; c < animation->mNumChannels; ++c) {
    const aiString& name = animation->mChannels[c]->mNodeName;
    if (flat.Find(name) == FlatNodes::kNone) continue;  // the validator reports it
    Expected<int> n = flat.Named(name, fmt::format("animation channel {}", c));
    if (!n) return std::unexpected(n.error());
    if (skeletal[*n]) ++keyed[top[*n]];
  }
  int chosen = -1, most = 0;
  for (const auto& [root, count] : keyed) {
    if (count > most || (count == most && root < chosen)) chosen = root, most = count;
  }
  if (chosen < 0) return seed;
  // Its nodes: below a Null helper, a prop mesh or a camera inside it, a node has a top of its own.
  for (size_t n = chosen; n < nodes; ++n) {
    if (top[n] == chosen) take(static_cast<int>(n));
  }
  return seed;
}

}  // namespace fbx_internal

namespace {

using node_tree::LocalPose;
using node_tree::Path;
using node_tree::Track;

glm::dmat4 ToGlm(const aiMatrix4x4& m) {
  glm::dmat4 out;
  for (int row = 0; row < 4; ++row) {
    for (int column = 0; column < 4; ++column) out[column][row] = m[row][column];  // Assimp is row-major
  }
  return out;
}

bool Finite(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c) {
    if (!std::isfinite(m[c][0] + m[c][1] + m[c][2] + m[c][3])) return false;
  }
  return true;
}

template <typename T>
T SceneSetting(const aiScene& scene, const char* key, T fallback) {
  T value = fallback;
  if (scene.mMetaData) scene.mMetaData->Get(key, value);
  return value;
}

// The file's axes to ours (X the subject's left, Y up, Z toward the viewer): FBX names which file axis is
// up, which is front (toward the viewer) and which is the third (coord) one, each with a sign. A
// left-handed set (DirectX's: Y up, Z front, -X coord) gives a mirror, which is kept: without it the
// subject's left would come out on its right. BuildTake turns a mirrored root into proper rotations.
Expected<glm::dmat4> OursFromFile(const aiScene& scene) {
  const int up = SceneSetting<int>(scene, "UpAxis", 1), front = SceneSetting<int>(scene, "FrontAxis", 2);
  const int coord = SceneSetting<int>(scene, "CoordAxis", 0);
  if (up < 0 || up > 2 || front < 0 || front > 2 || coord < 0 || coord > 2 || up == front || up == coord ||
      front == coord) {
    return MakeError(ErrorKind::kInput, fmt::format("the file's axes are inconsistent (UpAxis {}, FrontAxis {}, "
                                                    "CoordAxis {}: three different axes 0-2 expected)", up, front, coord));
  }
  const auto sign = [&](const char* key) { return SceneSetting<int>(scene, key, 1) < 0 ? -1.0 : 1.0; };
  glm::dmat4 ours(0.0);
  ours[coord][0] = sign("CoordAxisSign");  // column = file axis, row = our axis
  ours[up][1] = sign("UpAxisSign");
  ours[front][2] = sign("FrontAxisSign");
  ours[3][3] = 1;
  return ours;
}

// Centimetres per file unit: FBX's UnitScaleFactor (1 when absent), which Assimp may store either way.
double CentimetresPerUnit(const aiScene& scene) {
  const double as_float = SceneSetting<float>(scene, "UnitScaleFactor", 0.0f);
  const double value = as_float != 0 ? as_float : SceneSetting<double>(scene, "UnitScaleFactor", 1.0);
  return value > 0 && std::isfinite(value) ? value : 1.0;
}

// The first animation's channels as tracks of `flat`'s nodes (shifted by `first_node`), times in seconds.
Expected<std::vector<Track>> ReadTracks(const aiScene& scene, const fbx_internal::FlatNodes& flat, int first_node) {
  std::vector<Track> tracks;
  if (scene.mNumAnimations == 0) return tracks;
  const aiAnimation& animation = *scene.mAnimations[0];
  // Assimp counts ticks in frames of the file's TimeMode, or in seconds (1 a second) without one; 0 means
  // it did not say, and 25 is what it then assumes.
  const double seconds_per_tick = 1.0 / (animation.mTicksPerSecond > 0 ? animation.mTicksPerSecond : 25.0);
  for (unsigned c = 0; c < animation.mNumChannels; ++c) {
    const aiNodeAnim& channel = *animation.mChannels[c];
    if (flat.Find(channel.mNodeName) == fbx_internal::FlatNodes::kNone) continue;  // moves nothing
    Expected<int> named = flat.Named(channel.mNodeName, fmt::format("animation channel {}", c));
    if (!named) return std::unexpected(named.error());
    const int node = *named;
    const std::string where = fmt::format("animation channel {} ({})", c, channel.mNodeName.C_Str());
    const auto add = [&](Path path, unsigned keys, auto key_at) -> Status {
      if (keys == 0) return {};
      Track track;
      track.node = first_node + node;
      track.path = path;
      for (unsigned k = 0; k < keys; ++k) {
        const auto& key = key_at(k);
        // Float seconds: 1e-7 s apart at an hour. CheckTrack refuses what does not fit.
        track.times.push_back(static_cast<float>(key.mTime * seconds_per_tick));
        if constexpr (std::is_same_v<std::decay_t<decltype(key)>, aiQuatKey>) {
          for (double v : {key.mValue.x, key.mValue.y, key.mValue.z, key.mValue.w}) track.values.push_back(static_cast<float>(v));
        } else {
          for (float v : {key.mValue.x, key.mValue.y, key.mValue.z}) track.values.push_back(v);
        }
      }
      if (Status checked = node_tree::CheckTrack(track, where); !checked) return checked;
      tracks.push_back(std::move(track));
      return {};
    };
    Status status = add(Path::kTranslation, channel.mNumPositionKeys, [&](unsigned k) -> const aiVectorKey& {
      return channel.mPositionKeys[k];
    });
    if (status) {
      status = add(Path::kRotation, channel.mNumRotationKeys, [&](unsigned k) -> const aiQuatKey& {
        return channel.mRotationKeys[k];
      });
    }
    if (status) {
      status = add(Path::kScale, channel.mNumScalingKeys, [&](unsigned k) -> const aiVectorKey& {
        return channel.mScalingKeys[k];
      });
    }
    if (!status) return std::unexpected(status.error());
  }
  return tracks;
}

// A skinned file's rest pose is its bind pose, not the nodes' static transforms (which Blender writes in
// the pose of the scene's frame): a bone's bind world is its mesh node's world times the inverse of its
// offset matrix (mesh space to bone space). Bones keep the first mesh's binding; other nodes keep theirs.
// `static_local` is indexed like the tree (file node n at n + 1); the bind pose comes back the same way, or
// empty for a file without a skin.
Expected<std::vector<LocalPose>> BindPose(const aiScene& scene, const fbx_internal::FlatNodes& flat,
                                          const std::vector<LocalPose>& static_local) {
  const size_t nodes = flat.nodes.size();
  std::vector<glm::dmat4> world(nodes);
  for (size_t n = 0; n < nodes; ++n) {
    const glm::dmat4 local = static_local[n + 1].Matrix();
    world[n] = n == 0 ? local : world[flat.parent[n]] * local;  // parents come first in the flattening
  }
  std::vector<int> mesh_node(scene.mNumMeshes, -1);
  for (size_t n = 0; n < nodes; ++n) {
    for (unsigned i = 0; i < flat.nodes[n]->mNumMeshes; ++i) {
      const unsigned m = flat.nodes[n]->mMeshes[i];
      if (m < scene.mNumMeshes && mesh_node[m] < 0) mesh_node[m] = static_cast<int>(n);
    }
  }
  std::vector<bool> bound(nodes, false);
  std::vector<glm::dmat4> bound_world(nodes);
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    if (mesh_node[m] < 0) continue;
    for (unsigned b = 0; b < scene.mMeshes[m]->mNumBones; ++b) {
      const aiBone& bone = *scene.mMeshes[m]->mBones[b];
      const int n = flat.Find(bone.mName);
      if (n < 0 || bound[n]) continue;
      const glm::dmat4 offset = ToGlm(bone.mOffsetMatrix);
      if (!Finite(offset) || std::abs(glm::determinant(offset)) < 1e-12) {
        return MakeError(ErrorKind::kInput, fmt::format("bone {}: degenerate bind (offset) matrix", bone.mName.C_Str()));
      }
      bound_world[n] = world[mesh_node[m]] * glm::inverse(offset);
      bound[n] = true;
    }
  }
  if (std::none_of(bound.begin(), bound.end(), [](bool b) { return b; })) return std::vector<LocalPose>{};
  // Top-down: a bound node at its bind world, any other at its static place under its parent's bind world
  // (a skin may leave out a bone in the middle of a chain: Maya writes clusters only for the bones that
  // deform).
  std::vector<glm::dmat4> bind_world(nodes);
  std::vector<LocalPose> bind_local = static_local;
  for (size_t n = 0; n < nodes; ++n) {
    const glm::dmat4 parent_world = n == 0 ? glm::dmat4(1.0) : bind_world[flat.parent[n]];
    bind_world[n] = bound[n] ? bound_world[n] : parent_world * static_local[n + 1].Matrix();
    if (bound[n]) bind_local[n + 1] = LocalPose::FromMatrix(glm::inverse(parent_world) * bind_world[n]);
  }
  return bind_local;
}

// The frame rate the file declares (its TimeMode, which Assimp turns into ticks per second), or 0 when it
// declares none (the default mode, where Assimp counts in seconds and the key spacing has to tell).
double DeclaredFps(const aiScene& scene) {
  if (scene.mNumAnimations == 0 || SceneSetting<int>(scene, "FrameRate", 0) == 0) return 0;
  const double fps = scene.mAnimations[0]->mTicksPerSecond;
  return fps >= 0.01 && fps <= 1000 ? node_tree::SnapNtsc(fps) : 0;  // Assimp's 29.9700262 is 30000/1001
}

// A leaf joint's End Site: the node's vid2rig_end_site property (ours: the glTF extra that Blender keeps as a
// bone property and writes to the FBX), else its first child that is no joint, has no children and is
// skeletal (Mixamo's HeadTop_End, a leaf bone the skin leaves out), at its rest place in the joint's frame.
// A prop, a camera or a locator Null under a hand is not a limb's tip.
void AddEndSites(const aiScene& scene, const fbx_internal::FlatNodes& flat, std::span<const int> order,
                 std::span<const LocalPose> rest, node_tree::NodeTree* tree) {
  const std::vector<bool> skeletal = fbx_internal::SkeletalNodes(scene, flat);
  std::vector<bool> is_joint(tree->Size(), false);
  for (int n : order) {
    if (n >= 0) is_joint[n] = true;
  }
  tree->end_sites.assign(tree->Size(), std::nullopt);
  for (int n : order) {
    if (n < 0) continue;
    const std::vector<int>& children = tree->children[n];
    if (std::any_of(children.begin(), children.end(), [&](int c) { return is_joint[c]; })) continue;
    if (aiVector3D ours; flat.nodes[n - 1]->mMetaData &&
                         flat.nodes[n - 1]->mMetaData->Get(std::string(node_tree::kEndSiteProperty), ours)) {
      tree->end_sites[n] = glm::dvec3(ours.x, ours.y, ours.z);
      continue;
    }
    for (int c : children) {
      const glm::dvec3 tip(rest[c].Matrix()[3]);
      if (tree->children[c].empty() && skeletal[c - 1] && glm::length(tip) > 0) {  // tree node c is flat node c - 1
        tree->end_sites[n] = tip;
        break;
      }
    }
  }
}

}  // namespace

Expected<Take> fbx_internal::TakeFromScene(const aiScene& scene, const ImportOptions& options) {
  const fbx_internal::FlatNodes flat = fbx_internal::Flatten(scene);
  Expected<std::vector<int>> file_seed = fbx_internal::SeedJoints(scene, flat);
  if (!file_seed) return std::unexpected(file_seed.error());
  if (file_seed->empty()) return MakeError(ErrorKind::kInput, "FBX file has no skeleton (no bones, no animated joints)");
  // Before the per-joint work, which grows with joints x depth on a hostile chain.
  if (Status count = node_tree::CheckJointCount(file_seed->size(), "FBX"); !count) return std::unexpected(count.error());
  Expected<glm::dmat4> ours_from_file = options.fix_up_axis ? OursFromFile(scene) : glm::dmat4(1.0);
  if (!ours_from_file) return std::unexpected(ours_from_file.error());

  // Node 0 turns the file's axes into ours; the file's nodes follow, shifted by one.
  node_tree::NodeTree tree;
  std::vector<LocalPose> rest_local;
  tree.parent.push_back(-1);
  tree.children.push_back({1});
  tree.names.push_back("");
  rest_local.push_back(LocalPose::FromMatrix(*ours_from_file));
  tree.children.resize(flat.nodes.size() + 1);
  for (size_t n = 0; n < flat.nodes.size(); ++n) {
    tree.parent.push_back(flat.parent[n] + 1);  // the file's root (-1) goes under node 0
    tree.names.push_back(flat.nodes[n]->mName.C_Str());
    if (n > 0) tree.children[flat.parent[n] + 1].push_back(static_cast<int>(n) + 1);
    const glm::dmat4 local = ToGlm(flat.nodes[n]->mTransformation);
    if (!Finite(local)) {
      return MakeError(ErrorKind::kInput, fmt::format("node {}: non-finite transform", flat.nodes[n]->mName.C_Str()));
    }
    rest_local.push_back(LocalPose::FromMatrix(local));
  }
  Expected<std::vector<LocalPose>> bind_local = BindPose(scene, flat, rest_local);
  if (!bind_local) return std::unexpected(bind_local.error());
  std::vector<int> seed;
  for (int n : *file_seed) seed.push_back(n + 1);
  Expected<std::vector<int>> order = node_tree::OrderJoints(tree, seed);
  if (!order) return std::unexpected(order.error());
  AddEndSites(scene, flat, *order, bind_local->empty() ? rest_local : *bind_local, &tree);

  Expected<std::vector<Track>> tracks = ReadTracks(scene, flat, 1);
  if (!tracks) return std::unexpected(tracks.error());
  Expected<node_tree::Timing> timing = node_tree::ChooseTiming(*tracks, DeclaredFps(scene));
  if (!timing) return std::unexpected(timing.error());
  const double metres_per_unit =
      options.metres_per_unit > 0 ? options.metres_per_unit : 0.01 * CentimetresPerUnit(scene);
  return node_tree::BuildTake(tree, *order, rest_local, *tracks, *timing, metres_per_unit, "FBX", *bind_local);
}

Expected<Take> ReadFbx(std::istream& in, const ImportOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "bad import options");
  Expected<std::vector<uint8_t>> bytes = ReadStream(in, "FBX");
  if (!bytes) return std::unexpected(bytes.error());
  Expected<Take> take = MakeError(ErrorKind::kInput, "FBX file not read");
  const Status status = fbx_internal::OnLargeStack([&]() -> Status {
    Expected<fbx_internal::LoadedScene> loaded = fbx_internal::LoadScene(*bytes);
    take = loaded ? fbx_internal::TakeFromScene(*loaded->scene, options) : Expected<Take>(std::unexpected(loaded.error()));
    return {};  // the scene is freed here too, on the large stack
  });
  if (!status) return std::unexpected(status.error());
  return take;
}

}  // namespace vid2rig
