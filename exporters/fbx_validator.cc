// FBX validator: what Assimp's scene shows of the rig, then the take the reader makes of it.
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "exporters/fbx.h"
#include "exporters/fbx_internal.h"
#include "exporters/stream_internal.h"

namespace vid2rig {
namespace {

void CheckSkins(const aiScene& scene, const fbx_internal::FlatNodes& flat, std::vector<std::string>* defects) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[m];
    if (mesh.mNumBones == 0) continue;
    std::vector<double> weight_sum(mesh.mNumVertices, 0.0);
    bool weights_finite = true;
    for (unsigned b = 0; b < mesh.mNumBones; ++b) {
      const aiBone& bone = *mesh.mBones[b];
      if (flat.Find(bone.mName) == fbx_internal::FlatNodes::kNone) {
        defects->push_back(fmt::format("mesh {}: bone {} names no node", mesh.mName.C_Str(), bone.mName.C_Str()));
      }
      for (unsigned w = 0; w < bone.mNumWeights; ++w) {
        const aiVertexWeight& weight = bone.mWeights[w];
        if (!std::isfinite(weight.mWeight) || weight.mWeight < 0 || weight.mVertexId >= mesh.mNumVertices) {
          weights_finite = false;
          continue;
        }
        weight_sum[weight.mVertexId] += weight.mWeight;
      }
    }
    if (!weights_finite) defects->push_back(fmt::format("mesh {}: a bone weight is negative, not finite or of no vertex", mesh.mName.C_Str()));
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      // A vertex no bone weighs is legal (it stays in the bind pose); one weighed partly is not.
      if (weight_sum[v] != 0 && std::abs(weight_sum[v] - 1) > 1e-3) {
        defects->push_back(fmt::format("mesh {}: weights of vertex {} sum to {:.6g}, not 1", mesh.mName.C_Str(), v, weight_sum[v]));
        break;  // one line per mesh: a broken skin has thousands
      }
    }
  }
}

void CheckAnimations(const aiScene& scene, const fbx_internal::FlatNodes& flat, std::vector<std::string>* defects) {
  if (scene.mNumAnimations == 0) defects->push_back("no animation");
  for (unsigned a = 0; a < scene.mNumAnimations; ++a) {
    const aiAnimation& animation = *scene.mAnimations[a];
    for (unsigned c = 0; c < animation.mNumChannels; ++c) {
      const aiNodeAnim& channel = *animation.mChannels[c];
      if (flat.Find(channel.mNodeName) == fbx_internal::FlatNodes::kNone) {
        defects->push_back(fmt::format("animation {} channel {}: node {} does not exist", a, c, channel.mNodeName.C_Str()));
      }
    }
  }
}

}  // namespace

std::vector<std::string> ValidateFbx(std::span<const uint8_t> bytes) {
  std::vector<std::string> defects;
  const Status status = fbx_internal::OnLargeStack([&]() -> Status {
    Expected<fbx_internal::LoadedScene> loaded = fbx_internal::LoadScene(bytes);
    if (!loaded) {
      defects.push_back(loaded.error().message);
      return {};
    }
    const aiScene& scene = *loaded->scene;
    const fbx_internal::FlatNodes flat = fbx_internal::Flatten(scene);
    Expected<std::vector<int>> seed = fbx_internal::SeedJoints(scene, flat);
    if (!seed) defects.push_back(seed.error().message);
    if (seed && seed->empty()) defects.push_back("no skeleton (no bones, no animated joints)");
    CheckSkins(scene, flat, &defects);
    CheckAnimations(scene, flat, &defects);
    if (defects.empty()) {
      // Key times, quaternions, transforms, axes and the take itself: what the reader refuses is a defect.
      if (Expected<Take> take = fbx_internal::TakeFromScene(scene, ImportOptions{}); !take) {
        defects.push_back(take.error().message);
      }
    }
    return {};
  });
  if (!status) defects.push_back(status.error().message);
  return defects;
}

std::vector<std::string> ValidateFbx(std::istream& in, const ImportOptions&) {
  Expected<std::vector<uint8_t>> bytes = ReadStream(in, "FBX");
  return bytes ? ValidateFbx(*bytes) : std::vector<std::string>{bytes.error().message};
}

}  // namespace vid2rig
