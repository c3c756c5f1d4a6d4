// exporters/bvh_writer.cc — Take to BVH: tab-indented hierarchy, ZXY Euler channels, one line per frame.
#include <cctype>
#include <cmath>
#include <iterator>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "exporters/bvh.h"
#include "exporters/bvh_internal.h"
#include "skeleton/euler.h"

namespace vid2rig {
namespace {

constexpr std::string_view kRootChannels = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation";
constexpr std::string_view kRotationChannels = "CHANNELS 3 Zrotation Xrotation Yrotation";

// Single-token, unique joint names: whitespace (and braces, which line-based readers split on) -> '_'.
std::vector<std::string> BvhNames(const Skeleton& skeleton) {
  std::vector<std::string> names;
  bvh_internal::UniqueNames unique_names;
  for (int j = 0; j < skeleton.JointCount(); ++j) {
    std::string name = skeleton.names[j];
    for (char& c : name) {
      if (std::isspace(static_cast<unsigned char>(c)) || c == '{' || c == '}') c = '_';
    }
    if (name.empty()) name = fmt::format("joint{}", j);
    names.push_back(unique_names.Take(name));
  }
  return names;
}

// Leaf tip in the joint's frame: the stored End Site, else a quarter of the incoming bone beyond it.
glm::vec3 EndSite(const Skeleton& skeleton, int joint) {
  if (skeleton.end_sites_m[joint]) return *skeleton.end_sites_m[joint];
  const glm::vec3 bone_m = joint == 0 ? glm::vec3(0) : skeleton.rest_offsets_m[joint];
  const float length_m = glm::length(bone_m);
  if (length_m == 0) return glm::vec3(0, 0.05f, 0);
  return 0.25f * bone_m;
}

struct ValueFormat {
  int decimals = 6;
  double rounds_to_zero = 0.5e-6;  // |values| below this are written as 0, not "-0.000000"
};

// Appends " value"; false when the value is not finite.
bool AppendValue(double value, const ValueFormat& format, std::string* line) {
  if (!std::isfinite(value)) return false;
  if (std::abs(value) < format.rounds_to_zero) value = 0;
  if (!line->empty()) line->push_back(' ');
  fmt::format_to(std::back_inserter(*line), "{:.{}f}", value, format.decimals);
  return true;
}

// " x y z" of a rest offset in metres, to a micrometre, as the motion lines are written.
std::string OffsetText(const glm::vec3& offset_m) {
  std::string text;
  for (int axis = 0; axis < 3; ++axis) AppendValue(offset_m[axis], ValueFormat{}, &text);
  return text;
}

// Writes the hierarchy and returns the joints in file order (a pre-order walk; equal to the
// skeleton's order when it is depth-first, as the body model's is).
std::vector<int> WriteHierarchy(const Skeleton& skeleton, const std::vector<std::string>& names,
                                bool animated_translations, std::string* text) {
  const int n = skeleton.JointCount();
  std::vector<std::vector<int>> children(n);
  for (int j = 1; j < n; ++j) children[skeleton.parents[j]].push_back(j);

  std::vector<int> order;
  auto out = std::back_inserter(*text);
  fmt::format_to(out, "HIERARCHY\n");
  // Iterative walk: (joint, next child index) pairs, so deep chains cannot overflow the stack.
  std::vector<std::pair<int, size_t>> stack{{0, 0}};
  const auto open = [&](int joint, size_t depth) {
    const std::string indent(depth, '\t');
    const glm::vec3 offset_m = joint == 0 ? glm::vec3(0) : skeleton.rest_offsets_m[joint];
    fmt::format_to(out, "{}{} {}\n{}{{\n", indent, joint == 0 ? "ROOT" : "JOINT", names[joint], indent);
    fmt::format_to(out, "{}\tOFFSET {}\n", indent, OffsetText(offset_m));
    fmt::format_to(out, "{}\t{}\n", indent, joint == 0 || animated_translations ? kRootChannels : kRotationChannels);
    order.push_back(joint);
  };
  open(0, 0);
  while (!stack.empty()) {
    auto& [joint, next] = stack.back();
    const size_t depth = stack.size() - 1;
    if (next < children[joint].size()) {
      const int child = children[joint][next++];
      open(child, depth + 1);
      stack.emplace_back(child, 0);
      continue;
    }
    const std::string indent(depth, '\t');
    if (children[joint].empty()) {
      fmt::format_to(out, "{0}\tEnd Site\n{0}\t{{\n{0}\t\tOFFSET {1}\n{0}\t}}\n", indent, OffsetText(EndSite(skeleton, joint)));
    }
    fmt::format_to(out, "{}}}\n", indent);
    stack.pop_back();
  }
  return order;
}

}  // namespace

Status WriteBvh(const Take& take, const ExportOptions& options, std::ostream& out) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, fmt::format("bvh_decimals {} is not in 1..9", options.bvh_decimals));
  if (auto s = take.Validate(); !s) return s;
  const Skeleton& skeleton = take.skeleton;
  const Animation& animation = take.animation;
  const int joint_count = skeleton.JointCount();
  const bool animated_translations = !animation.local_translations_m.empty();
  const ValueFormat format{options.bvh_decimals, 0.5 * std::pow(10.0, -options.bvh_decimals)};

  std::string text;
  const std::vector<int> order = WriteHierarchy(skeleton, BvhNames(skeleton), animated_translations, &text);
  fmt::format_to(std::back_inserter(text), "MOTION\nFrames: {}\nFrame Time: {:.10g}\n", animation.frame_count,
                 1.0 / animation.fps);
  out << text;

  std::vector<glm::dvec3> previous_zxy(joint_count);
  std::string line;
  for (int f = 0; f < animation.frame_count; ++f) {
    line.clear();
    const size_t base = static_cast<size_t>(f) * joint_count;
    bool finite = true;
    for (const int j : order) {
      if (j == 0 || animated_translations) {
        const glm::vec3 t_m = j == 0 ? animation.root_translations_m[f] : animation.local_translations_m[base + j];
        for (int axis = 0; axis < 3; ++axis) finite &= AppendValue(t_m[axis], format, &line);
      }
      const glm::dvec3 zxy = EulerZxyDegreesFromQuat(animation.local_rotations[base + j], f > 0 ? &previous_zxy[j] : nullptr);
      previous_zxy[j] = zxy;
      for (int axis = 0; axis < 3; ++axis) finite &= AppendValue(zxy[axis], format, &line);
    }
    if (!finite) return MakeError(ErrorKind::kInput, fmt::format("BVH frame {}: non-finite value", f));
    line += '\n';
    out.write(line.data(), static_cast<std::streamsize>(line.size()));
  }
  out.flush();
  if (!out) return MakeError(ErrorKind::kOutput, "could not write the BVH");
  return {};
}

}  // namespace vid2rig
