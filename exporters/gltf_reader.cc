// glTF reader: the first skin's joints (or the node tree) and the first animation, resampled per frame
// and converted to our convention (identity rest orientations, world-aligned rest offsets).
//
// For node n, Nworld_n(t) is its world matrix at time t and Nworld_n(rest) the one from the static TRS.
// Our joint j gets world_from_joint W_j(t) = rot(Nworld_j(t))·rot(Nworld_j(rest))⁻¹ and the local
// rotation Q_j = W_p⁻¹·W_j; rest offsets are rest world position differences. The ancestors of the
// skeleton's root (armature rotations, unit scales) are baked in because everything goes through
// world matrices. Every index read from the file is bounds-checked: this parser is fuzzed.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <iterator>
#include <optional>
#include <unordered_set>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/gtx/matrix_decompose.hpp>

#include "exporters/gltf.h"
#include "exporters/gltf_internal.h"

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
    return MakeError(ErrorKind::kInput, fmt::format("not a readable glTF file: {}", e.what()));
  }
  if (!loaded) {
    std::string line = error.empty() ? std::string("tinygltf could not parse it") : error;
    std::replace(line.begin(), line.end(), '\n', ' ');
    while (!line.empty() && line.back() == ' ') line.pop_back();
    return MakeError(ErrorKind::kInput, "not a readable glTF file: " + line);
  }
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

constexpr int kMaxFrames = 1'000'000;
constexpr size_t kMaxSamples = 50'000'000;  // frames x nodes evaluated; bounds work on hostile files
constexpr double kDefaultFps = 30.0;
constexpr double kKeySnap = 1e-3;  // share of a key interval

// A node's local transform: TRS, or a static matrix that no channel animates.
struct LocalPose {
  glm::dvec3 translation{0.0};
  glm::dquat rotation{1, 0, 0, 0};
  glm::dvec3 scale{1.0};
  std::optional<glm::dmat4> matrix;

  glm::dmat4 Matrix() const {
    if (matrix) return *matrix;
    return glm::translate(glm::dmat4(1.0), translation) * glm::mat4_cast(rotation) * glm::scale(glm::dmat4(1.0), scale);
  }
};

bool Finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

Expected<LocalPose> StaticPose(const tinygltf::Node& node, int index) {
  LocalPose pose;
  if (node.matrix.size() == 16) {
    glm::dmat4 m;
    std::copy(node.matrix.begin(), node.matrix.end(), glm::value_ptr(m));
    pose.matrix = m;
    glm::dvec3 skew;
    glm::dvec4 perspective;
    if (!glm::decompose(m, pose.scale, pose.rotation, pose.translation, skew, perspective)) {
      pose.scale = glm::dvec3(1.0);
      pose.rotation = glm::dquat(1, 0, 0, 0);
      pose.translation = glm::dvec3(m[3]);
    }
    pose.rotation = glm::normalize(pose.rotation);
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

enum class Path { kTranslation, kRotation, kScale };

// One animated property of one node, read and checked.
struct Track {
  int node = -1;
  Path path = Path::kTranslation;
  enum class Interpolation { kLinear, kStep, kCubic } interpolation = Interpolation::kLinear;
  std::vector<float> times;
  std::vector<float> values;  // 3 or 4 components per key (CUBICSPLINE: the value points only)

  int Components() const { return path == Path::kRotation ? 4 : 3; }
  glm::dvec4 Value(size_t key) const {
    const float* v = &values[key * Components()];
    return path == Path::kRotation ? glm::dvec4(v[0], v[1], v[2], v[3]) : glm::dvec4(v[0], v[1], v[2], 0);
  }

  // The property at time t (clamped to the first and last key).
  glm::dvec4 Sample(double t) const {
    const size_t keys = times.size();
    if (keys == 1 || t <= times.front()) return Value(0);
    if (t >= times.back()) return Value(keys - 1);
    const size_t next = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin());
    const size_t previous = next - 1;
    if (interpolation == Interpolation::kStep || next >= keys) return Value(previous);
    const double span = static_cast<double>(times[next]) - times[previous];
    double a = span > 0 ? std::clamp((t - times[previous]) / span, 0.0, 1.0) : 0.0;
    // Float key times drift from f / fps by ~1e-7 s: a sample that close to a key takes the key itself.
    if (a < kKeySnap) a = 0;
    if (a > 1 - kKeySnap) a = 1;
    const glm::dvec4 v0 = Value(previous), v1 = Value(next);
    if (path != Path::kRotation) return glm::mix(v0, v1, a);
    const glm::dquat q = glm::slerp(glm::dquat(v0.w, v0.x, v0.y, v0.z), glm::dquat(v1.w, v1.x, v1.y, v1.z), a);
    return {q.x, q.y, q.z, q.w};
  }
};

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
    for (size_t k = 0; k < keys; ++k) {
      if (!std::isfinite((*times)[k]) || (k > 0 && (*times)[k] < (*times)[k - 1])) {
        return MakeError(ErrorKind::kInput, fmt::format("{}: key times not increasing at key {}", where, k));
      }
    }
    track.times = std::move(*times);
    track.values.resize(keys * components);
    for (size_t k = 0; k < keys; ++k) {
      const size_t source = (k * per_key + (per_key == 3 ? 1 : 0)) * components;  // CUBICSPLINE: skip tangents
      for (size_t i = 0; i < components; ++i) {
        const float v = (*values)[source + i];
        if (!std::isfinite(v)) return MakeError(ErrorKind::kInput, fmt::format("{}: non-finite value", where));
        track.values[k * components + i] = v;
      }
      if (track.path == Path::kRotation) {
        float* q = &track.values[k * 4];
        const float norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (norm < 1e-6f) return MakeError(ErrorKind::kInput, fmt::format("{}: zero quaternion at key {}", where, k));
        for (int i = 0; i < 4; ++i) q[i] /= norm;
      }
    }
    tracks.push_back(std::move(track));
  }
  return tracks;
}

// Frame rate and frame times from the key times: fps = 1 / median key interval.
struct Timing {
  double fps = kDefaultFps;
  double start_s = 0;
  int frame_count = 1;
};

// Whole frames per second, except the NTSC rates (29.97 = 30000/1001...), which video takes carry and
// which rounding would turn into a drift of a frame every ~33 s.
double RoundFps(double keys_per_second) {
  for (double ntsc : {24000.0 / 1001, 30000.0 / 1001, 60000.0 / 1001, 120000.0 / 1001}) {
    if (std::abs(keys_per_second - ntsc) < 2e-4 * ntsc) return ntsc;
  }
  return std::clamp(std::round(keys_per_second), 1.0, 240.0);
}

Expected<Timing> ChooseTiming(const std::vector<Track>& tracks) {
  Timing timing;
  std::vector<double> intervals;
  double start = INFINITY, end = -INFINITY;
  for (const Track& track : tracks) {
    start = std::min<double>(start, track.times.front());
    end = std::max<double>(end, track.times.back());
    for (size_t k = 1; k < track.times.size(); ++k) {
      const double dt = static_cast<double>(track.times[k]) - track.times[k - 1];
      if (dt > 1e-6) intervals.push_back(dt);
    }
  }
  if (tracks.empty()) return timing;
  timing.start_s = start;
  if (intervals.empty()) return timing;
  const auto middle = intervals.begin() + intervals.size() / 2;
  std::nth_element(intervals.begin(), middle, intervals.end());
  timing.fps = RoundFps(1.0 / *middle);
  const double frames = std::floor((end - start) * timing.fps + 0.5) + 1;
  if (!(frames <= kMaxFrames)) {
    return MakeError(ErrorKind::kInput, fmt::format("animation too long ({} s at {} fps)", end - start, timing.fps));
  }
  timing.frame_count = static_cast<int>(frames);
  return timing;
}

// Parents of every node (first parent wins), with cycles rejected; and an order that visits parents first.
struct Hierarchy {
  std::vector<int> parent;
  std::vector<int> parents_first;
};

Expected<Hierarchy> ReadHierarchy(const tinygltf::Model& model) {
  const int nodes = static_cast<int>(model.nodes.size());
  Hierarchy h;
  h.parent.assign(nodes, -1);
  for (int n = 0; n < nodes; ++n) {
    for (int child : model.nodes[n].children) {
      if (child < 0 || child >= nodes) {
        return MakeError(ErrorKind::kInput, fmt::format("node {}: child {} does not exist", n, child));
      }
      if (child != n && h.parent[child] < 0) h.parent[child] = n;
    }
  }
  std::vector<int> depth(nodes, -1);
  for (int n = 0; n < nodes; ++n) {
    int steps = 0;
    for (int a = h.parent[n]; a >= 0; a = h.parent[a]) {
      if (++steps > nodes) return MakeError(ErrorKind::kInput, "the node hierarchy has a cycle");
    }
    depth[n] = steps;
  }
  h.parents_first.resize(nodes);
  for (int n = 0; n < nodes; ++n) h.parents_first[n] = n;
  std::stable_sort(h.parents_first.begin(), h.parents_first.end(), [&](int a, int b) { return depth[a] < depth[b]; });
  return h;
}

// Nodes that become joints: the first skin's, or the first node tree with children in the first scene.
Expected<std::vector<int>> SeedJoints(const tinygltf::Model& model, const Hierarchy& h) {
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

// The joints' nodes closed under "ancestors up to the common root" of each tree, in depth-first order.
// More than one tree (a forest) gets a synthetic root, written as -1.
std::vector<int> OrderJoints(const tinygltf::Model& model, const Hierarchy& h, const std::vector<int>& seed) {
  const int nodes = static_cast<int>(model.nodes.size());
  auto path_to_top = [&](int n) {
    std::vector<int> path;
    for (int a = n; a >= 0; a = h.parent[a]) path.push_back(a);
    std::reverse(path.begin(), path.end());  // top first
    return path;
  };
  // Common root per tree: the longest shared prefix of the joints' paths from the tree's top.
  std::vector<std::vector<int>> tree_prefix;  // one per tree, in first-seen order
  std::vector<bool> selected(nodes, false);
  for (int joint : seed) {
    const std::vector<int> path = path_to_top(joint);
    auto tree = std::find_if(tree_prefix.begin(), tree_prefix.end(), [&](const auto& p) { return p[0] == path[0]; });
    if (tree == tree_prefix.end()) {
      tree_prefix.push_back(path);
    } else {
      size_t shared = 0;
      while (shared < tree->size() && shared < path.size() && (*tree)[shared] == path[shared]) ++shared;
      tree->resize(shared);
    }
  }
  for (int joint : seed) {
    const std::vector<int> path = path_to_top(joint);
    const auto& prefix = *std::find_if(tree_prefix.begin(), tree_prefix.end(), [&](const auto& p) { return p[0] == path[0]; });
    for (size_t i = prefix.size() - 1; i < path.size(); ++i) selected[path[i]] = true;
  }
  std::vector<int> order;
  if (tree_prefix.size() > 1) order.push_back(-1);
  for (const auto& prefix : tree_prefix) {
    std::vector<int> stack = {prefix.back()};
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      order.push_back(n);
      const std::vector<int>& children = model.nodes[n].children;
      for (auto c = children.rbegin(); c != children.rend(); ++c) {
        if (selected[*c] && h.parent[*c] == n) stack.push_back(*c);
      }
    }
  }
  return order;
}

std::vector<std::string> JointNames(const tinygltf::Model& model, const std::vector<int>& order) {
  std::vector<std::string> names;
  std::unordered_set<std::string> used;
  for (int n : order) {
    std::string name = n < 0 ? "Root" : model.nodes[n].name;
    if (name.empty()) name = fmt::format("node{}", n);
    for (int k = 1; !used.insert(name).second; ++k) name = fmt::format("{}_{}", n < 0 ? "Root" : model.nodes[n].name, k);
    names.push_back(name);
  }
  return names;
}

// World matrices of every node for one set of local poses.
void WorldMatrices(const Hierarchy& h, const std::vector<LocalPose>& local, std::vector<glm::dmat4>* world) {
  world->resize(local.size());
  for (int n : h.parents_first) {
    const glm::dmat4 m = local[n].Matrix();
    (*world)[n] = h.parent[n] < 0 ? m : (*world)[h.parent[n]] * m;
  }
}

// The rotation part of a world matrix (scale and shear removed by Gram-Schmidt).
glm::dquat RotationOf(const glm::dmat4& m) {
  glm::dvec3 x(m[0]), y(m[1]), z(m[2]);
  if (glm::dot(glm::cross(x, y), z) < 0) z = -z;  // mirrored: keep a proper rotation
  if (glm::length(x) < 1e-12 || glm::length(y) < 1e-12) return glm::dquat(1, 0, 0, 0);
  x = glm::normalize(x);
  y = y - glm::dot(y, x) * x;
  if (glm::length(y) < 1e-12) return glm::dquat(1, 0, 0, 0);
  y = glm::normalize(y);
  z = glm::cross(x, y);
  return glm::normalize(glm::quat_cast(glm::dmat3(x, y, z)));
}

}  // namespace

Expected<Take> ReadGltf(std::istream& in, const ImportOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "bad import options");
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return MakeError(ErrorKind::kInput, "could not read the glTF stream");
  Expected<tinygltf::Model> loaded = gltf_internal::LoadModel(bytes, options.base_directory);
  if (!loaded) return std::unexpected(loaded.error());
  const tinygltf::Model& model = *loaded;
  const int node_count = static_cast<int>(model.nodes.size());
  if (node_count == 0) return MakeError(ErrorKind::kInput, "glTF file has no nodes");

  Expected<Hierarchy> hierarchy = ReadHierarchy(model);
  if (!hierarchy) return std::unexpected(hierarchy.error());
  Expected<std::vector<int>> seed = SeedJoints(model, *hierarchy);
  if (!seed) return std::unexpected(seed.error());
  const std::vector<int> order = OrderJoints(model, *hierarchy, *seed);
  const int joints = static_cast<int>(order.size());
  if (joints > 32767) return MakeError(ErrorKind::kInput, "glTF skeleton has more than 32767 joints");

  std::vector<LocalPose> rest_local(node_count);
  for (int n = 0; n < node_count; ++n) {
    Expected<LocalPose> pose = StaticPose(model.nodes[n], n);
    if (!pose) return std::unexpected(pose.error());
    rest_local[n] = *pose;
  }
  Expected<std::vector<Track>> tracks = ReadTracks(model);
  if (!tracks) return std::unexpected(tracks.error());
  Expected<Timing> timing = ChooseTiming(*tracks);
  if (!timing) return std::unexpected(timing.error());
  const int frames = timing->frame_count;
  if (static_cast<size_t>(frames) * node_count > kMaxSamples) {
    return MakeError(ErrorKind::kInput, fmt::format("animation too large ({} frames x {} nodes)", frames, node_count));
  }
  // glTF is metres by definition; an explicit unit overrides it.
  const double metres_per_unit = options.metres_per_unit > 0 ? options.metres_per_unit : 1.0;

  Take take;
  Skeleton& skeleton = take.skeleton;
  skeleton.names = JointNames(model, order);
  std::vector<int> joint_of_node(node_count, -1);
  for (int j = 0; j < joints; ++j) {
    if (order[j] >= 0) joint_of_node[order[j]] = j;
  }
  for (int j = 0; j < joints; ++j) {
    const int n = order[j];
    int parent = -1;
    if (j > 0) parent = n >= 0 && hierarchy->parent[n] >= 0 ? joint_of_node[hierarchy->parent[n]] : -1;
    if (j > 0 && parent < 0) parent = 0;  // a tree's top under the synthetic root
    skeleton.parents.push_back(static_cast<int16_t>(parent));
  }

  // World pose of every joint (position and orientation) at rest and per frame; the synthetic root stays
  // at the origin.
  auto joint_poses = [&](const std::vector<glm::dmat4>& world, std::vector<glm::dvec3>* position_m,
                         std::vector<glm::dquat>* orientation) {
    position_m->assign(joints, glm::dvec3(0.0));
    orientation->assign(joints, glm::dquat(1, 0, 0, 0));
    for (int j = 0; j < joints; ++j) {
      if (order[j] < 0) continue;
      (*position_m)[j] = metres_per_unit * glm::dvec3(world[order[j]][3]);
      (*orientation)[j] = RotationOf(world[order[j]]);
    }
  };
  std::vector<glm::dmat4> world;
  WorldMatrices(*hierarchy, rest_local, &world);
  std::vector<glm::dvec3> rest_position_m;
  std::vector<glm::dquat> rest_orientation;
  joint_poses(world, &rest_position_m, &rest_orientation);
  for (int j = 0; j < joints; ++j) {
    const int p = skeleton.parents[j];
    skeleton.rest_offsets_m.push_back(glm::vec3(p < 0 ? rest_position_m[j] : rest_position_m[j] - rest_position_m[p]));
    skeleton.end_sites_m.push_back(std::nullopt);
  }

  Animation& animation = take.animation;
  animation.fps = timing->fps;
  animation.frame_count = frames;
  animation.root_translations_m.resize(frames);
  animation.local_rotations.resize(static_cast<size_t>(frames) * joints);
  // Joint origins in the parent's (animated, world-aligned-at-rest) frame; kept only where they move.
  std::vector<glm::vec3> local_translations_m(static_cast<size_t>(frames) * joints);
  bool translations_move = false;
  const double tolerance_m = 1e-5;

  std::vector<LocalPose> local = rest_local;
  std::vector<glm::dvec3> position_m;
  std::vector<glm::dquat> orientation, world_from_joint(joints);
  for (int f = 0; f < frames; ++f) {
    const double t = timing->start_s + f / timing->fps;
    local = rest_local;
    for (const Track& track : *tracks) {
      LocalPose& pose = local[track.node];
      pose.matrix.reset();  // an animated node is TRS (decomposed when the file gave a matrix)
      const glm::dvec4 v = track.Sample(t);
      switch (track.path) {
        case Path::kTranslation: pose.translation = glm::dvec3(v); break;
        case Path::kRotation: pose.rotation = glm::normalize(glm::dquat(v.w, v.x, v.y, v.z)); break;
        case Path::kScale: pose.scale = glm::dvec3(v); break;
      }
    }
    WorldMatrices(*hierarchy, local, &world);
    joint_poses(world, &position_m, &orientation);
    const size_t base = static_cast<size_t>(f) * joints;
    for (int j = 0; j < joints; ++j) {
      world_from_joint[j] = glm::normalize(orientation[j] * glm::inverse(rest_orientation[j]));
      const int p = skeleton.parents[j];
      glm::dquat q = p < 0 ? world_from_joint[j] : glm::normalize(glm::inverse(world_from_joint[p]) * world_from_joint[j]);
      if (f > 0 && glm::dot(glm::dquat(animation.local_rotations[base - joints + j]), q) < 0) q = -q;
      animation.local_rotations[base + j] = glm::normalize(glm::quat(q));
      if (p < 0) {
        animation.root_translations_m[f] = glm::vec3(position_m[j]);
        local_translations_m[base + j] = skeleton.rest_offsets_m[j];
        continue;
      }
      const glm::dvec3 offset_m = glm::inverse(world_from_joint[p]) * (position_m[j] - position_m[p]);
      local_translations_m[base + j] = glm::vec3(offset_m);
      if (glm::length(offset_m - glm::dvec3(skeleton.rest_offsets_m[j])) > tolerance_m) translations_move = true;
    }
  }
  if (translations_move) animation.local_translations_m = std::move(local_translations_m);

  if (auto valid = take.Validate(); !valid) {
    return MakeError(ErrorKind::kInput, "glTF gives an invalid take: " + valid.error().message);
  }
  // A take a reader accepts must be one every writer can write.
  if (auto status = take.Validate(); !status) return std::unexpected(status.error());
  return take;
}

}  // namespace vid2rig
