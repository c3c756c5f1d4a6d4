// FBX reader through Assimp: the skin's bones (or the animated joints) and the first animation, resampled
// per frame and converted to our convention by node_tree::BuildTake, as the glTF reader is. FBX says its
// own unit (UnitScaleFactor, centimetres per unit) and axes (UpAxis, FrontAxis, CoordAxis and their
// signs), so nothing is guessed.
#include <cmath>
#include <exception>
#include <iterator>

#include <assimp/config.h>
#include <fmt/format.h>

#include "exporters/fbx.h"
#include "exporters/fbx_internal.h"
#include "exporters/node_tree_internal.h"

namespace vid2rig {
namespace fbx_internal {

Expected<LoadedScene> LoadScene(std::span<const uint8_t> bytes) {
  if (bytes.empty()) return MakeError(ErrorKind::kInput, "FBX file is empty");
  LoadedScene loaded;
  try {
    loaded.importer = std::make_unique<Assimp::Importer>();
    loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
    loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_TEXTURES, false);
    loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_CAMERAS, false);
    loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_LIGHTS, false);
    loaded.scene = loaded.importer->ReadFileFromMemory(bytes.data(), bytes.size(), 0, "fbx");
  } catch (const std::exception& e) {
    return MakeError(ErrorKind::kInput, fmt::format("not an FBX file Assimp reads ({})", e.what()));
  }
  if (!loaded.scene || !loaded.scene->mRootNode) {
    return MakeError(ErrorKind::kInput, fmt::format("not an FBX file Assimp reads ({})", loaded.importer->GetErrorString()));
  }
  return loaded;
}

int FlatNodes::Find(const aiString& name) const {
  const auto found = by_name.find(name.C_Str());
  return found == by_name.end() ? -1 : found->second;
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
    flat.by_name.emplace(node->mName.C_Str(), index);
    for (unsigned c = node->mNumChildren; c-- > 0;) stack.push_back({node->mChildren[c], index});
  }
  return flat;
}

std::vector<int> SeedJoints(const aiScene& scene, const FlatNodes& flat) {
  std::vector<int> seed;
  std::vector<bool> taken(flat.nodes.size(), false);
  const auto take = [&](int n) {
    if (n >= 0 && !taken[n]) taken[n] = true, seed.push_back(n);
  };
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh* mesh = scene.mMeshes[m];
    for (unsigned b = 0; b < mesh->mNumBones; ++b) take(flat.Find(mesh->mBones[b]->mName));
  }
  if (!seed.empty() || scene.mNumAnimations == 0) return seed;
  const aiAnimation* animation = scene.mAnimations[0];
  for (unsigned c = 0; c < animation->mNumChannels; ++c) {
    const int n = flat.Find(animation->mChannels[c]->mNodeName);
    bool is_null = false;
    if (n >= 0 && flat.nodes[n]->mMetaData) flat.nodes[n]->mMetaData->Get("IsNull", is_null);
    if (!is_null) take(n);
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
// up, which is front (toward the viewer) and which is the third (coord) one, each with a sign.
glm::dmat4 OursFromFile(const aiScene& scene) {
  const int up = SceneSetting<int>(scene, "UpAxis", 1), front = SceneSetting<int>(scene, "FrontAxis", 2);
  const int coord = SceneSetting<int>(scene, "CoordAxis", 0);
  if (up < 0 || up > 2 || front < 0 || front > 2 || coord < 0 || coord > 2 || up == front || up == coord ||
      front == coord) {
    return glm::dmat4(1.0);  // inconsistent settings: take the file as it is
  }
  const auto sign = [&](const char* key) { return SceneSetting<int>(scene, key, 1) < 0 ? -1.0 : 1.0; };
  glm::dmat4 ours(0.0);
  ours[coord][0] = sign("CoordAxisSign");  // column = file axis, row = our axis
  ours[up][1] = sign("UpAxisSign");
  ours[front][2] = sign("FrontAxisSign");
  ours[3][3] = 1;
  if (glm::determinant(ours) < 0) ours[coord][0] = -ours[coord][0];  // a left-handed file: mirror its coord axis
  return ours;
}

// The first animation's channels as tracks of `flat`'s nodes (shifted by `first_node`), times in seconds.
Expected<std::vector<Track>> ReadTracks(const aiScene& scene, const fbx_internal::FlatNodes& flat, int first_node) {
  std::vector<Track> tracks;
  if (scene.mNumAnimations == 0) return tracks;
  const aiAnimation& animation = *scene.mAnimations[0];
  // Assimp's convention: 0 ticks per second means the file did not say; 25 is what it then assumes.
  const double seconds_per_tick = 1.0 / (animation.mTicksPerSecond > 0 ? animation.mTicksPerSecond : 25.0);
  for (unsigned c = 0; c < animation.mNumChannels; ++c) {
    const aiNodeAnim& channel = *animation.mChannels[c];
    const int node = flat.Find(channel.mNodeName);
    if (node < 0) continue;  // a channel of nothing moves nothing
    const std::string where = fmt::format("animation channel {} ({})", c, channel.mNodeName.C_Str());
    const auto add = [&](Path path, unsigned keys, auto key_at) -> Status {
      if (keys == 0) return {};
      Track track;
      track.node = first_node + node;
      track.path = path;
      for (unsigned k = 0; k < keys; ++k) {
        const auto& key = key_at(k);
        const double t = key.mTime * seconds_per_tick;
        if (!std::isfinite(t) || (k > 0 && t < track.times.back())) {
          return MakeError(ErrorKind::kInput, fmt::format("{}: key times not increasing at key {}", where, k));
        }
        track.times.push_back(static_cast<float>(t));
        if constexpr (std::is_same_v<std::decay_t<decltype(key)>, aiQuatKey>) {
          const aiQuaternion& q = key.mValue;
          const double norm = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
          if (!std::isfinite(norm) || norm < 1e-6) {
            return MakeError(ErrorKind::kInput, fmt::format("{}: zero or non-finite rotation at key {}", where, k));
          }
          for (double v : {q.x, q.y, q.z, q.w}) track.values.push_back(static_cast<float>(v / norm));
        } else {
          const aiVector3D& v = key.mValue;
          if (!std::isfinite(v.x + v.y + v.z)) {
            return MakeError(ErrorKind::kInput, fmt::format("{}: non-finite value at key {}", where, k));
          }
          for (float x : {v.x, v.y, v.z}) track.values.push_back(x);
        }
      }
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

}  // namespace

Expected<Take> ReadFbx(std::istream& in, const ImportOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "bad import options");
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return MakeError(ErrorKind::kInput, "could not read the FBX stream");
  Expected<fbx_internal::LoadedScene> loaded = fbx_internal::LoadScene(bytes);
  if (!loaded) return std::unexpected(loaded.error());
  const aiScene& scene = *loaded->scene;
  const fbx_internal::FlatNodes flat = fbx_internal::Flatten(scene);
  const std::vector<int> file_seed = fbx_internal::SeedJoints(scene, flat);
  if (file_seed.empty()) return MakeError(ErrorKind::kInput, "FBX file has no skeleton (no bones, no animated joints)");

  // Node 0 turns the file's axes into ours; the file's nodes follow, shifted by one.
  node_tree::NodeTree tree;
  std::vector<LocalPose> rest_local;
  tree.parent.push_back(-1);
  tree.children.push_back({1});
  tree.names.push_back("");
  rest_local.push_back(LocalPose::FromMatrix(options.fix_up_axis ? OursFromFile(scene) : glm::dmat4(1.0)));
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
  std::vector<int> seed;
  for (int n : file_seed) seed.push_back(n + 1);
  const std::vector<int> order = node_tree::OrderJoints(tree, seed);

  Expected<std::vector<Track>> tracks = ReadTracks(scene, flat, 1);
  if (!tracks) return std::unexpected(tracks.error());
  Expected<node_tree::Timing> timing = node_tree::ChooseTiming(*tracks);
  if (!timing) return std::unexpected(timing.error());
  const double centimetres_per_unit = SceneSetting<float>(scene, "UnitScaleFactor", 1.0f);
  const double metres_per_unit = options.metres_per_unit > 0 ? options.metres_per_unit
                                 : centimetres_per_unit > 0 && std::isfinite(centimetres_per_unit)
                                     ? 0.01 * centimetres_per_unit
                                     : 0.01;
  return node_tree::BuildTake(tree, order, rest_local, *tracks, *timing, metres_per_unit, "FBX");
}

}  // namespace vid2rig
