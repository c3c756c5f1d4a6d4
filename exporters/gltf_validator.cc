// glTF structural checker: the defects that make importers fail or animate wrongly, one line each.
#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include <fmt/format.h>

#include "exporters/gltf.h"
#include "exporters/gltf_internal.h"
#include "exporters/stream_internal.h"

namespace vid2rig {
namespace {

using gltf_internal::AccessorDefect;
using gltf_internal::ReadFloats;
using gltf_internal::ReadUints;

constexpr double kUnitQuaternionTolerance = 1e-3;
constexpr double kWeightSumTolerance = 1e-2;  // normalised UNSIGNED_BYTE weights round by up to 4 x 1/510

int Count(const tinygltf::Model& model, int accessor) {
  return static_cast<int>(model.accessors[accessor].count);
}

void CheckBufferViews(const tinygltf::Model& model, std::vector<std::string>* defects) {
  for (size_t v = 0; v < model.bufferViews.size(); ++v) {
    const tinygltf::BufferView& view = model.bufferViews[v];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
      defects->push_back(fmt::format("bufferView {}: buffer {} does not exist", v, view.buffer));
      continue;
    }
    const size_t size = model.buffers[view.buffer].data.size();
    if (view.byteOffset > size || view.byteLength > size - view.byteOffset) {
      defects->push_back(fmt::format("bufferView {}: bytes {}..{} lie outside buffer {} ({} bytes)", v, view.byteOffset,
                                     view.byteOffset + view.byteLength, view.buffer, size));
    }
  }
}

// Accessors whose every byte exists; the other checks read only these.
std::vector<bool> CheckAccessors(const tinygltf::Model& model, std::vector<std::string>* defects) {
  std::vector<bool> readable(model.accessors.size(), false);
  for (size_t a = 0; a < model.accessors.size(); ++a) {
    const std::string defect = AccessorDefect(model, static_cast<int>(a));
    readable[a] = defect.empty();
    if (!defect.empty()) defects->push_back(defect);
  }
  return readable;
}

void CheckAnimations(const tinygltf::Model& model, const std::vector<bool>& readable, std::vector<std::string>* defects) {
  const int accessors = static_cast<int>(model.accessors.size());
  auto usable = [&](int a) { return a >= 0 && a < accessors && readable[a]; };
  for (size_t i = 0; i < model.animations.size(); ++i) {
    const tinygltf::Animation& animation = model.animations[i];
    std::vector<std::string> sampler_paths(animation.samplers.size());
    for (size_t c = 0; c < animation.channels.size(); ++c) {
      const tinygltf::AnimationChannel& channel = animation.channels[c];
      if (channel.target_node < 0 || channel.target_node >= static_cast<int>(model.nodes.size())) {
        defects->push_back(fmt::format("animation {} channel {}: target node {} does not exist", i, c, channel.target_node));
      }
      if (channel.sampler < 0 || channel.sampler >= static_cast<int>(animation.samplers.size())) {
        defects->push_back(fmt::format("animation {} channel {}: sampler {} does not exist", i, c, channel.sampler));
      } else {
        sampler_paths[channel.sampler] = channel.target_path;
      }
    }
    // Samplers usually share one key time accessor (ours do, all 17): its defects are reported once, at
    // the first sampler that reads it, not once per sampler.
    std::set<int> times_checked;
    for (size_t s = 0; s < animation.samplers.size(); ++s) {
      const tinygltf::AnimationSampler& sampler = animation.samplers[s];
      const std::string where = fmt::format("animation {} sampler {}", i, s);
      if (!usable(sampler.input) || !usable(sampler.output)) {
        defects->push_back(fmt::format("{}: input {} or output {} is not a readable accessor", where, sampler.input,
                                       sampler.output));
        continue;
      }
      const tinygltf::Accessor& input = model.accessors[sampler.input];
      if (input.type != TINYGLTF_TYPE_SCALAR || input.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
        defects->push_back(fmt::format("{}: key times are not float scalars", where));
        continue;
      }
      const bool first_reader = times_checked.insert(sampler.input).second;
      if (first_reader && (input.minValues.size() != 1 || input.maxValues.size() != 1)) {
        defects->push_back(fmt::format("{}: key time accessor {} has no min/max", where, sampler.input));
      }
      const Expected<std::vector<float>> times = ReadFloats(model, sampler.input, 1);
      if (times && first_reader && !times->empty() && input.minValues.size() == 1 && input.maxValues.size() == 1) {
        // The spec requires the bounds to be the keys' own: players use them for the clip's length. Within
        // a few float steps, for tools that print 6 digits.
        const auto [low, high] = std::minmax_element(times->begin(), times->end());
        const auto off = [](double declared, float actual) {
          return !(std::abs(declared - actual) <= 1e-5 * std::max(1.0, std::abs(static_cast<double>(actual))));
        };
        if (off(input.minValues[0], *low) || off(input.maxValues[0], *high)) {
          defects->push_back(fmt::format("{}: key time accessor {} declares min/max {:g}/{:g}, its keys span {:g}/{:g}",
                                         where, sampler.input, input.minValues[0], input.maxValues[0], *low, *high));
        }
      }
      if (times && first_reader) {
        for (size_t k = 0; k < times->size(); ++k) {
          if (!std::isfinite((*times)[k]) || (*times)[k] < 0) {
            defects->push_back(fmt::format("{}: key time {} of accessor {} is negative or not finite", where, k, sampler.input));
            break;
          }
          if (k > 0 && !((*times)[k] > (*times)[k - 1])) {
            defects->push_back(fmt::format("{}: key times of accessor {} not increasing at key {}", where, sampler.input, k));
            break;
          }
        }
      }
      const std::string& path = sampler_paths[s];
      const int keys = Count(model, sampler.input);
      const int per_key = sampler.interpolation == "CUBICSPLINE" ? 3 : 1;
      const int outputs = Count(model, sampler.output);
      if (path != "weights" && outputs != keys * per_key) {
        defects->push_back(fmt::format("{}: {} outputs for {} keys ({} expected with {})", where, outputs, keys,
                                       keys * per_key, sampler.interpolation));
      }
      if (path == "weights" && outputs % (keys * per_key) != 0) {
        defects->push_back(fmt::format("{}: {} morph weight outputs are not a multiple of {} keys", where, outputs, keys));
      }
      if (path != "rotation") continue;
      const Expected<std::vector<float>> rotations = ReadFloats(model, sampler.output, 4);
      if (!rotations) {
        defects->push_back(fmt::format("{}: rotation output is not VEC4", where));
        continue;
      }
      for (size_t k = 0; k * 4 < rotations->size(); ++k) {
        if (per_key == 3 && k % 3 != 1) continue;  // CUBICSPLINE tangents need not be unit
        const float* q = &(*rotations)[k * 4];
        const double norm = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] + double(q[3]) * q[3]);
        if (!(std::abs(norm - 1.0) <= kUnitQuaternionTolerance)) {
          defects->push_back(fmt::format("{}: rotation at key {} is not a unit quaternion (length {:.6g})", where,
                                         per_key == 3 ? k / 3 : k, norm));
          break;
        }
      }
    }
  }
}

void CheckSkins(const tinygltf::Model& model, const std::vector<bool>& readable, std::vector<std::string>* defects) {
  const int nodes = static_cast<int>(model.nodes.size());
  for (size_t s = 0; s < model.skins.size(); ++s) {
    const tinygltf::Skin& skin = model.skins[s];
    std::set<int> seen;
    for (int joint : skin.joints) {
      if (joint < 0 || joint >= nodes) {
        defects->push_back(fmt::format("skin {}: joint node {} does not exist", s, joint));
      } else if (!seen.insert(joint).second) {
        defects->push_back(fmt::format("skin {}: joint node {} is listed twice", s, joint));
      }
    }
    if (skin.joints.empty()) defects->push_back(fmt::format("skin {}: no joints", s));
    if (skin.skeleton < -1 || skin.skeleton >= nodes) {
      defects->push_back(fmt::format("skin {}: skeleton node {} does not exist", s, skin.skeleton));
    }
    const int ibm = skin.inverseBindMatrices;
    if (ibm < 0) continue;  // optional: identity matrices
    if (ibm >= static_cast<int>(model.accessors.size()) || !readable[ibm]) {
      defects->push_back(fmt::format("skin {}: inverseBindMatrices accessor {} is not readable", s, ibm));
    } else if (model.accessors[ibm].type != TINYGLTF_TYPE_MAT4) {
      defects->push_back(fmt::format("skin {}: inverseBindMatrices are not MAT4", s));
    } else if (model.accessors[ibm].count < skin.joints.size()) {
      defects->push_back(fmt::format("skin {}: {} inverseBindMatrices for {} joints", s, model.accessors[ibm].count,
                                     skin.joints.size()));
    }
  }
}

void CheckSkinnedMeshes(const tinygltf::Model& model, const std::vector<bool>& readable,
                        std::vector<std::string>* defects) {
  const int accessors = static_cast<int>(model.accessors.size());
  // Fewest joints of any skin a mesh is drawn with: JOINTS_n must index within it.
  std::vector<int> joint_limit(model.meshes.size(), -1);
  for (const tinygltf::Node& node : model.nodes) {
    if (node.mesh < 0 || node.mesh >= static_cast<int>(model.meshes.size())) continue;
    if (node.skin < 0 || node.skin >= static_cast<int>(model.skins.size())) continue;
    const int joints = static_cast<int>(model.skins[node.skin].joints.size());
    int& limit = joint_limit[node.mesh];
    limit = limit < 0 ? joints : std::min(limit, joints);
  }
  for (size_t m = 0; m < model.meshes.size(); ++m) {
    for (size_t p = 0; p < model.meshes[m].primitives.size(); ++p) {
      const auto& attributes = model.meshes[m].primitives[p].attributes;
      const std::string where = fmt::format("mesh {} primitive {}", m, p);
      std::vector<double> weight_sums;
      for (const auto& [name, accessor] : attributes) {
        if (accessor < 0 || accessor >= accessors) {
          defects->push_back(fmt::format("{}: {} accessor {} does not exist", where, name, accessor));
          continue;
        }
        if (!readable[accessor]) continue;  // reported with the accessor
        if (name.starts_with("WEIGHTS_")) {
          const Expected<std::vector<float>> weights = ReadFloats(model, accessor, 4);
          if (!weights) {
            defects->push_back(fmt::format("{}: {} is not VEC4", where, name));
            continue;
          }
          weight_sums.resize(weights->size() / 4, 0.0);
          for (size_t v = 0; v < weight_sums.size(); ++v) {
            for (int c = 0; c < 4; ++c) weight_sums[v] += (*weights)[v * 4 + c];
          }
        } else if (name.starts_with("JOINTS_") && joint_limit[m] >= 0) {
          const Expected<std::vector<uint32_t>> joints = ReadUints(model, accessor, 4);
          if (!joints) {
            defects->push_back(fmt::format("{}: {} is not VEC4", where, name));
            continue;
          }
          for (size_t i = 0; i < joints->size(); ++i) {
            if ((*joints)[i] >= static_cast<uint32_t>(joint_limit[m])) {
              defects->push_back(fmt::format("{}: {} vertex {} uses joint {} of a {}-joint skin", where, name, i / 4,
                                             (*joints)[i], joint_limit[m]));
              break;
            }
          }
        }
      }
      for (size_t v = 0; v < weight_sums.size(); ++v) {
        if (!(std::abs(weight_sums[v] - 1.0) <= kWeightSumTolerance)) {
          defects->push_back(fmt::format("{}: weights of vertex {} sum to {:.6g}, not 1", where, v, weight_sums[v]));
          break;
        }
      }
    }
  }
}

}  // namespace

std::vector<std::string> ValidateGltf(std::span<const uint8_t> bytes, const std::string& base_directory) {
  Expected<tinygltf::Model> model = gltf_internal::LoadModel(bytes, base_directory);
  if (!model) return {model.error().message};
  std::vector<std::string> defects;
  CheckBufferViews(*model, &defects);
  const std::vector<bool> readable = CheckAccessors(*model, &defects);
  CheckAnimations(*model, readable, &defects);
  CheckSkins(*model, readable, &defects);
  CheckSkinnedMeshes(*model, readable, &defects);
  if (defects.empty()) {
    // The node tree (children that exist, no cycle), transforms, tracks and the take itself: what the
    // reader refuses is a defect.
    if (Expected<Take> take = gltf_internal::TakeFromModel(*model, ImportOptions{}); !take) {
      defects.push_back(take.error().message);
    }
  }
  return defects;
}

std::vector<std::string> ValidateGltf(std::istream& in, const ImportOptions& options) {
  Expected<std::vector<uint8_t>> bytes = ReadStream(in, "glTF");
  return bytes ? ValidateGltf(*bytes, options.base_directory) : std::vector<std::string>{bytes.error().message};
}

}  // namespace vid2rig
