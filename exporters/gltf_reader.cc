// glTF reader: the first skin's joints (or the node tree) and the first animation, resampled per frame
// and converted to our convention (identity rest orientations, world-aligned rest offsets) by
// node_tree::BuildTake, which the FBX reader shares. Every index read from the file is bounds-checked:
// this parser is fuzzed.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <iterator>
#include <optional>

#include <fmt/format.h>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "exporters/gltf.h"
#include "exporters/gltf_internal.h"
#include "exporters/node_tree_internal.h"
#include "exporters/stream_internal.h"

namespace vid2rig {
namespace gltf_internal {
namespace {

// Keeps images undecoded: we never need pixels, and Debian's tinygltf may have no decoder.
bool KeepImageBytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                    const unsigned char* bytes, int size, void*) {
  if (bytes && size > 0) image->image.assign(bytes, bytes + size);
  return true;
}

int ComponentBytes(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

// Reads component `c` of a value stored as `component_type` at `p` (little-endian, as glTF).
double ComponentValue(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const auto v = static_cast<int8_t>(*p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

// A checked view of `count` elements of `element_bytes` each, `stride` apart, from `offset` of a
// bufferView; the defect when it does not fit.
struct Span {
  const unsigned char* first = nullptr;
  size_t stride = 0;
};

std::string ViewSpan(const tinygltf::Model& model, int view_index, size_t offset, size_t count, size_t element_bytes,
                     bool allow_stride, Span* span) {
  if (view_index < 0 || view_index >= static_cast<int>(model.bufferViews.size())) {
    return fmt::format("bufferView {} does not exist", view_index);
  }
  const tinygltf::BufferView& view = model.bufferViews[view_index];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
    return fmt::format("bufferView {} names buffer {}, which does not exist", view_index, view.buffer);
  }
  const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
  if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset) {
    return fmt::format("bufferView {} ({} + {} bytes) extends past buffer {} ({} bytes)", view_index,
                       view.byteOffset, view.byteLength, view.buffer, data.size());
  }
  const size_t stride = allow_stride && view.byteStride != 0 ? view.byteStride : element_bytes;
  if (stride < element_bytes) {
    return fmt::format("bufferView {} byteStride {} is smaller than an element ({} bytes)", view_index, stride,
                       element_bytes);
  }
  if (count > 0) {
    const size_t length = view.byteLength;
    // offset + (count - 1) * stride + element_bytes <= length, without overflow.
    if (offset > length || element_bytes > length - offset || (count - 1) > (length - offset - element_bytes) / stride) {
      return fmt::format("{} elements of {} bytes from offset {} exceed bufferView {} ({} bytes)", count,
                         element_bytes, offset, view_index, length);
    }
  }
  span->first = data.data() + view.byteOffset + offset;
  span->stride = stride;
  return {};
}

// Both the dense part and the sparse parts, or the defect.
struct AccessorSpans {
  bool dense = false;
  Span values;
  Span sparse_indices;
  Span sparse_values;
};

std::string CheckAccessor(const tinygltf::Model& model, int index, AccessorSpans* spans) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
    return fmt::format("accessor {} does not exist", index);
  }
  const tinygltf::Accessor& a = model.accessors[index];
  const int components = ComponentsPerElement(a.type);
  const int bytes = ComponentBytes(a.componentType);
  if (components == 0 || bytes == 0) return fmt::format("accessor {}: unknown type or component type", index);
  if (a.count == 0) return fmt::format("accessor {}: count is 0", index);
  const size_t element_bytes = static_cast<size_t>(components) * bytes;
  if (a.bufferView >= 0) {
    spans->dense = true;
    if (std::string defect = ViewSpan(model, a.bufferView, a.byteOffset, a.count, element_bytes, true, &spans->values);
        !defect.empty()) {
      return fmt::format("accessor {}: {}", index, defect);
    }
  }
  if (a.sparse.isSparse) {
    const int index_bytes = ComponentBytes(a.sparse.indices.componentType);
    if (a.sparse.count <= 0 || static_cast<size_t>(a.sparse.count) > a.count || index_bytes == 0 ||
        a.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT || a.sparse.indices.byteOffset < 0 ||
        a.sparse.values.byteOffset < 0) {
      return fmt::format("accessor {}: bad sparse count, offsets or index type", index);
    }
    if (std::string defect = ViewSpan(model, a.sparse.indices.bufferView, a.sparse.indices.byteOffset,
                                      a.sparse.count, index_bytes, false, &spans->sparse_indices);
        !defect.empty()) {
      return fmt::format("accessor {} sparse indices: {}", index, defect);
    }
    if (std::string defect = ViewSpan(model, a.sparse.values.bufferView, a.sparse.values.byteOffset, a.sparse.count,
                                      element_bytes, false, &spans->sparse_values);
        !defect.empty()) {
      return fmt::format("accessor {} sparse values: {}", index, defect);
    }
  }
  return {};
}

Expected<std::vector<double>> ReadComponents(const tinygltf::Model& model, int index, int expected_components) {
  AccessorSpans spans;
  if (std::string defect = CheckAccessor(model, index, &spans); !defect.empty()) {
    return MakeError(ErrorKind::kInput, defect);
  }
  const tinygltf::Accessor& a = model.accessors[index];
  const int components = ComponentsPerElement(a.type);
  if (expected_components != 0 && components != expected_components) {
    return MakeError(ErrorKind::kInput,
                     fmt::format("accessor {}: {} components per element, expected {}", index, components,
                                 expected_components));
  }
  if (a.count > (size_t{1} << 28) / components) {
    return MakeError(ErrorKind::kInput, fmt::format("accessor {}: too many elements ({})", index, a.count));
  }
  const int bytes = ComponentBytes(a.componentType);
  std::vector<double> values(a.count * components, 0.0);  // no bufferView: zeros (then sparse)
  if (spans.dense) {
    for (size_t i = 0; i < a.count; ++i) {
      const unsigned char* element = spans.values.first + i * spans.values.stride;
      for (int c = 0; c < components; ++c) {
        values[i * components + c] = ComponentValue(element + c * bytes, a.componentType, a.normalized);
      }
    }
  }
  if (a.sparse.isSparse) {
    const int index_bytes = ComponentBytes(a.sparse.indices.componentType);
    for (int k = 0; k < a.sparse.count; ++k) {
      const double target = ComponentValue(spans.sparse_indices.first + static_cast<size_t>(k) * index_bytes,
                                           a.sparse.indices.componentType, false);
      if (!(target >= 0) || target >= static_cast<double>(a.count)) {
        return MakeError(ErrorKind::kInput, fmt::format("accessor {}: sparse index {} out of range", index, target));
      }
      const size_t i = static_cast<size_t>(target);
      const unsigned char* element = spans.sparse_values.first + static_cast<size_t>(k) * spans.sparse_values.stride;
      for (int c = 0; c < components; ++c) {
        values[i * components + c] = ComponentValue(element + c * bytes, a.componentType, a.normalized);
      }
    }
  }
  return values;
}

// tinygltf's message on one line, cut short: a JSON parser's error quotes the text around the fault, which
// in a .gltf can be a whole base64 buffer.
std::string OneShortLine(std::string text) {
  constexpr size_t kMaxChars = 200;
  if (text.empty()) text = "tinygltf could not parse it";
  std::replace(text.begin(), text.end(), '\n', ' ');
  while (!text.empty() && text.back() == ' ') text.pop_back();
  if (text.size() > kMaxChars) text = text.substr(0, kMaxChars) + "...";
  return text;
}

}  // namespace

Expected<tinygltf::Model> LoadModel(std::span<const uint8_t> bytes, const std::string& base_directory) {
  if (bytes.size() > 0xFFFFFFFFu) return MakeError(ErrorKind::kInput, "glTF file larger than 4 GiB");
  tinygltf::Model model;
  std::string error, warning;
  bool loaded = false;
  try {
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&KeepImageBytes, nullptr);
    const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    const auto length = static_cast<unsigned int>(bytes.size());
    loaded = binary ? loader.LoadBinaryFromMemory(&model, &error, &warning, bytes.data(), length, base_directory)
                    : loader.LoadASCIIFromString(&model, &error, &warning, reinterpret_cast<const char*>(bytes.data()),
                                                 length, base_directory);
  } catch (const std::exception& e) {
    error = e.what();
  }
  if (!loaded) return MakeError(ErrorKind::kInput, "not a readable glTF file: " + OneShortLine(error));
  return model;
}

int ComponentsPerElement(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT2: return 4;
    case TINYGLTF_TYPE_MAT3: return 9;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

std::string AccessorDefect(const tinygltf::Model& model, int index) {
  AccessorSpans spans;
  return CheckAccessor(model, index, &spans);
}

Expected<std::vector<float>> ReadFloats(const tinygltf::Model& model, int index, int expected_components) {
  Expected<std::vector<double>> values = ReadComponents(model, index, expected_components);
  if (!values) return std::unexpected(values.error());
  return std::vector<float>(values->begin(), values->end());
}

Expected<std::vector<uint32_t>> ReadUints(const tinygltf::Model& model, int index, int expected_components) {
  Expected<std::vector<double>> values = ReadComponents(model, index, expected_components);
  if (!values) return std::unexpected(values.error());
  std::vector<uint32_t> result(values->size());
  for (size_t i = 0; i < values->size(); ++i) {
    const double v = (*values)[i];
    result[i] = v >= 0 && v < 4294967296.0 ? static_cast<uint32_t>(v) : 0xFFFFFFFFu;
  }
  return result;
}

}  // namespace gltf_internal

namespace {

using gltf_internal::ReadFloats;

using node_tree::LocalPose;
using node_tree::Path;
using node_tree::Track;

bool Finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

Expected<LocalPose> StaticPose(const tinygltf::Node& node, int index) {
  LocalPose pose;
  if (node.matrix.size() == 16) {
    glm::dmat4 m;
    std::copy(node.matrix.begin(), node.matrix.end(), glm::value_ptr(m));
    pose = LocalPose::FromMatrix(m);
  } else {
    if (node.translation.size() == 3) pose.translation = {node.translation[0], node.translation[1], node.translation[2]};
    if (node.rotation.size() == 4) {
      pose.rotation = glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    }
    if (node.scale.size() == 3) pose.scale = {node.scale[0], node.scale[1], node.scale[2]};
  }
  const double norm = glm::length(pose.rotation);
  if (!Finite(pose.translation) || !Finite(pose.scale) || !std::isfinite(norm) || norm < 1e-6) {
    return MakeError(ErrorKind::kInput, fmt::format("node {}: non-finite or degenerate transform", index));
  }
  if (pose.matrix) {
    const glm::dmat4& m = *pose.matrix;
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(m[c][0] + m[c][1] + m[c][2] + m[c][3])) {
        return MakeError(ErrorKind::kInput, fmt::format("node {}: non-finite matrix", index));
      }
    }
  }
  pose.rotation = pose.rotation / norm;
  return pose;
}

Expected<std::vector<Track>> ReadTracks(const tinygltf::Model& model) {
  std::vector<Track> tracks;
  if (model.animations.empty()) return tracks;
  const tinygltf::Animation& animation = model.animations[0];
  for (size_t c = 0; c < animation.channels.size(); ++c) {
    const tinygltf::AnimationChannel& channel = animation.channels[c];
    Track track;
    if (channel.target_path == "translation") {
      track.path = Path::kTranslation;
    } else if (channel.target_path == "rotation") {
      track.path = Path::kRotation;
    } else if (channel.target_path == "scale") {
      track.path = Path::kScale;
    } else {
      continue;  // morph weights and extensions do not move joints
    }
    const std::string where = fmt::format("animation 0 channel {}", c);
    if (channel.target_node < 0 || channel.target_node >= static_cast<int>(model.nodes.size())) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: target node {} does not exist", where, channel.target_node));
    }
    if (channel.sampler < 0 || channel.sampler >= static_cast<int>(animation.samplers.size())) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: sampler {} does not exist", where, channel.sampler));
    }
    const tinygltf::AnimationSampler& sampler = animation.samplers[channel.sampler];
    track.node = channel.target_node;
    if (sampler.interpolation == "STEP") {
      track.interpolation = Track::Interpolation::kStep;
    } else if (sampler.interpolation == "CUBICSPLINE") {
      track.interpolation = Track::Interpolation::kCubic;
    }
    Expected<std::vector<float>> times = ReadFloats(model, sampler.input, 1);
    if (!times) return std::unexpected(WithContext(times.error(), where + " input: "));
    Expected<std::vector<float>> values = ReadFloats(model, sampler.output, track.Components());
    if (!values) return std::unexpected(WithContext(values.error(), where + " output: "));
    const size_t keys = times->size();
    const size_t per_key = track.interpolation == Track::Interpolation::kCubic ? 3 : 1;
    const size_t components = track.Components();
    if (values->size() < keys * per_key * components) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: {} output values for {} keys", where,
                                                      values->size() / components, keys));
    }
    track.times = std::move(*times);
    track.values.resize(keys * components);
    for (size_t k = 0; k < keys; ++k) {
      // CUBICSPLINE keys are in-tangent, value, out-tangent.
      const auto key = values->begin() + k * per_key * components;
      std::copy_n(key + (per_key == 3 ? components : 0), components, track.values.begin() + k * components);
      if (per_key == 3) {
        track.tangents.insert(track.tangents.end(), key, key + components);
        track.tangents.insert(track.tangents.end(), key + 2 * components, key + 3 * components);
      }
    }
    if (Status checked = node_tree::CheckTrack(track, where); !checked) return std::unexpected(checked.error());
    tracks.push_back(std::move(track));
  }
  return tracks;
}

// The node tree: parents (first parent wins), children and names; a cycle is refused (ParentsFirst).
Expected<node_tree::NodeTree> ReadTree(const tinygltf::Model& model) {
  const int nodes = static_cast<int>(model.nodes.size());
  node_tree::NodeTree tree;
  tree.parent.assign(nodes, -1);
  tree.children.resize(nodes);
  tree.end_sites.resize(nodes);
  for (int n = 0; n < nodes; ++n) {
    tree.names.push_back(model.nodes[n].name);
    const tinygltf::Value& extras = model.nodes[n].extras;
    if (extras.IsObject() && extras.Has(std::string(node_tree::kEndSiteProperty))) {
      const tinygltf::Value& xyz = extras.Get(std::string(node_tree::kEndSiteProperty));
      if (xyz.IsArray() && xyz.ArrayLen() == 3 && xyz.Get(0).IsNumber() && xyz.Get(1).IsNumber() && xyz.Get(2).IsNumber()) {
        const glm::dvec3 tip(xyz.Get(0).GetNumberAsDouble(), xyz.Get(1).GetNumberAsDouble(), xyz.Get(2).GetNumberAsDouble());
        if (std::isfinite(tip.x + tip.y + tip.z)) tree.end_sites[n] = tip;  // else ignored, like any foreign extra
      }
    }
    for (int child : model.nodes[n].children) {
      if (child < 0 || child >= nodes) {
        return MakeError(ErrorKind::kInput, fmt::format("node {}: child {} does not exist", n, child));
      }
      if (child != n && tree.parent[child] < 0) tree.parent[child] = n;
    }
  }
  for (int n = 0; n < nodes; ++n) {
    for (int child : model.nodes[n].children) {
      if (tree.parent[child] == n) tree.children[n].push_back(child);
    }
  }
  // Refused here, before SeedJoints walks the tree.
  if (auto order = node_tree::ParentsFirst(tree); !order) return std::unexpected(order.error());
  return tree;
}

// Nodes that become joints: the first skin's, or the first node tree with children in the first scene.
Expected<std::vector<int>> SeedJoints(const tinygltf::Model& model, const node_tree::NodeTree& h) {
  const int nodes = static_cast<int>(model.nodes.size());
  std::vector<int> seed;
  if (!model.skins.empty() && !model.skins[0].joints.empty()) {
    for (int joint : model.skins[0].joints) {
      if (joint < 0 || joint >= nodes) {
        return MakeError(ErrorKind::kInput, fmt::format("skin 0: joint node {} does not exist", joint));
      }
      seed.push_back(joint);
    }
    return seed;
  }
  std::vector<int> roots;
  const int scene = model.defaultScene >= 0 && model.defaultScene < static_cast<int>(model.scenes.size())
                        ? model.defaultScene
                        : (model.scenes.empty() ? -1 : 0);
  if (scene >= 0) {
    for (int n : model.scenes[scene].nodes) {
      if (n < 0 || n >= nodes) return MakeError(ErrorKind::kInput, fmt::format("scene {}: node {} does not exist", scene, n));
      roots.push_back(n);
    }
  } else {
    for (int n = 0; n < nodes; ++n) {
      if (h.parent[n] < 0) roots.push_back(n);
    }
  }
  if (roots.empty()) return MakeError(ErrorKind::kInput, "glTF file has no nodes");
  // Depth-first over the scene for the first node with children; the hierarchy is acyclic here.
  std::vector<int> stack(roots.rbegin(), roots.rend());
  int top = -1;
  while (!stack.empty() && top < 0) {
    const int n = stack.back();
    stack.pop_back();
    if (!model.nodes[n].children.empty()) top = n;
    for (auto c = model.nodes[n].children.rbegin(); c != model.nodes[n].children.rend(); ++c) {
      if (h.parent[*c] == n) stack.push_back(*c);  // each node once, even in a malformed DAG
    }
  }
  if (top < 0) top = roots.front();
  stack = {top};
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    seed.push_back(n);
    for (int c : model.nodes[n].children) {
      if (h.parent[c] == n) stack.push_back(c);
    }
  }
  return seed;
}

}  // namespace

Expected<Take> ReadGltf(std::istream& in, const ImportOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "bad import options");
  Expected<std::vector<uint8_t>> bytes = ReadStream(in, "glTF");
  if (!bytes) return std::unexpected(bytes.error());
  Expected<tinygltf::Model> loaded = gltf_internal::LoadModel(*bytes, options.base_directory);
  if (!loaded) return std::unexpected(loaded.error());
  return gltf_internal::TakeFromModel(*loaded, options);
}

Expected<Take> gltf_internal::TakeFromModel(const tinygltf::Model& model, const ImportOptions& options) {
  const int node_count = static_cast<int>(model.nodes.size());
  if (node_count == 0) return MakeError(ErrorKind::kInput, "glTF file has no nodes");

  Expected<node_tree::NodeTree> tree = ReadTree(model);
  if (!tree) return std::unexpected(tree.error());
  Expected<std::vector<int>> seed = SeedJoints(model, *tree);
  if (!seed) return std::unexpected(seed.error());
  Expected<std::vector<int>> order = node_tree::OrderJoints(*tree, *seed);
  if (!order) return std::unexpected(order.error());
  if (Status count = node_tree::CheckJointCount(order->size(), "glTF"); !count) return std::unexpected(count.error());

  std::vector<LocalPose> rest_local(node_count);
  for (int n = 0; n < node_count; ++n) {
    Expected<LocalPose> pose = StaticPose(model.nodes[n], n);
    if (!pose) return std::unexpected(pose.error());
    rest_local[n] = *pose;
  }
  Expected<std::vector<Track>> tracks = ReadTracks(model);
  if (!tracks) return std::unexpected(tracks.error());
  Expected<node_tree::Timing> timing = node_tree::ChooseTiming(*tracks);
  if (!timing) return std::unexpected(timing.error());
  // glTF is metres by definition; an explicit unit overrides it.
  const double metres_per_unit = options.metres_per_unit > 0 ? options.metres_per_unit : 1.0;
  return node_tree::BuildTake(*tree, *order, rest_local, *tracks, *timing, metres_per_unit, "glTF");
}

}  // namespace vid2rig
