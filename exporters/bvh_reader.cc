// exporters/bvh_reader.cc — BVH to Take: token-based hierarchy, line-based frame data, file units.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <glm/vec3.hpp>

#include "exporters/bvh.h"
#include "exporters/bvh_internal.h"
#include "skeleton/euler.h"

namespace vid2rig {
namespace {

using bvh_internal::Channel;
using bvh_internal::Lexer;
using bvh_internal::Shown;
using bvh_internal::Token;

struct JointSpec {
  std::string name;
  int parent = -1;
  glm::dvec3 offset{0.0};
  std::optional<glm::dvec3> end_site;
  std::vector<Channel> channels;
  bool has_channels = false;
};

std::unexpected<Error> Fail(int line, std::string_view what) {
  return MakeError(ErrorKind::kInput, fmt::format("line {}: {}", line, what));
}

// A joint name: the tokens after ROOT/JOINT up to '{' on the same line, joined with '_' (some
// exporters write names with spaces); made unique against the names so far.
Expected<std::string> ReadJointName(Lexer& lexer, int keyword_line, bvh_internal::UniqueNames* names) {
  std::string name;
  for (Token t = lexer.Peek(); !t.text.empty() && t.line == keyword_line && t.text != "{"; t = lexer.Peek()) {
    if (!name.empty()) name += '_';
    name += t.text;
    lexer.Next();
  }
  if (name.empty()) return Fail(keyword_line, "joint without a name");
  return names->Take(name);
}

Status ExpectOpenBrace(Lexer& lexer) {
  const Token t = lexer.Next();
  if (t.text != "{") return Fail(t.line, fmt::format("expected '{{', found {}", Shown(t.text)));
  return {};
}

Expected<glm::dvec3> ReadOffset(Lexer& lexer) {
  glm::dvec3 offset;
  for (int i = 0; i < 3; ++i) {
    const Token t = lexer.Next();
    const auto value = bvh_internal::ParseNumber(t.text);
    if (!value) return Fail(t.line, fmt::format("OFFSET needs 3 numbers, found {}", Shown(t.text)));
    if (!std::isfinite(*value)) return Fail(t.line, fmt::format("non-finite OFFSET value {}", Shown(t.text)));
    offset[i] = *value;
  }
  return offset;
}

Status ReadChannels(Lexer& lexer, int keyword_line, JointSpec* joint) {
  if (joint->has_channels) return Fail(keyword_line, fmt::format("second CHANNELS line for joint '{}'", joint->name));
  joint->has_channels = true;
  const Token count_token = lexer.Next();
  const auto count = bvh_internal::ParseInteger(count_token.text);
  if (!count || *count < 0 || *count > 6) {
    return Fail(count_token.line, fmt::format("CHANNELS count must be 0..6, found {}", Shown(count_token.text)));
  }
  for (long long i = 0; i < *count; ++i) {
    const Token t = lexer.Next();
    const auto channel = bvh_internal::ParseChannel(t.text);
    if (!channel) {
      return Fail(t.line, fmt::format("CHANNELS {} lists {} names, then {}, not a channel name", *count, i, Shown(t.text)));
    }
    joint->channels.push_back(*channel);
  }
  return {};
}

// The hierarchy from HIERARCHY to MOTION (consumed), in file (depth-first) order. Iterative, so a
// deeply nested hostile file cannot overflow the stack.
Expected<std::vector<JointSpec>> ReadHierarchy(Lexer& lexer) {
  Token t = lexer.Next();
  if (t.text != "HIERARCHY") return Fail(t.line, fmt::format("expected HIERARCHY, found {}", Shown(t.text)));
  t = lexer.Next();
  if (t.text != "ROOT") return Fail(t.line, fmt::format("expected ROOT, found {}", Shown(t.text)));

  struct Open {
    int joint;
    bool end_site;
  };
  std::vector<JointSpec> joints;
  bvh_internal::UniqueNames taken_names;
  std::vector<Open> open;
  const auto open_joint = [&](int keyword_line, int parent) -> Status {
    if (joints.size() >= static_cast<size_t>(bvh_internal::kMaxJoints)) {
      return Fail(keyword_line, fmt::format("more than {} joints", bvh_internal::kMaxJoints));
    }
    auto name = ReadJointName(lexer, keyword_line, &taken_names);
    if (!name) return std::unexpected(name.error());
    if (auto s = ExpectOpenBrace(lexer); !s) return s;
    JointSpec& joint = joints.emplace_back();
    joint.name = std::move(*name);
    joint.parent = parent;
    open.push_back(Open{static_cast<int>(joints.size()) - 1, false});
    return {};
  };
  if (auto s = open_joint(t.line, -1); !s) return std::unexpected(s.error());

  while (!open.empty()) {
    t = lexer.Next();
    const Open current = open.back();
    JointSpec& joint = joints[current.joint];
    if (t.text.empty()) return Fail(t.line, "file ends inside the hierarchy");
    if (t.text == "}") {
      open.pop_back();
    } else if (t.text == "OFFSET") {
      auto offset = ReadOffset(lexer);
      if (!offset) return std::unexpected(offset.error());
      if (!current.end_site) {
        joint.offset = *offset;
      } else if (!joint.end_site) {
        joint.end_site = *offset;
      }
    } else if (current.end_site) {
      return Fail(t.line, fmt::format("only OFFSET may appear in an End Site, found {}", Shown(t.text)));
    } else if (t.text == "CHANNELS") {
      if (auto s = ReadChannels(lexer, t.line, &joint); !s) return std::unexpected(s.error());
    } else if (t.text == "JOINT") {
      if (auto s = open_joint(t.line, current.joint); !s) return std::unexpected(s.error());
    } else if (t.text == "End") {
      const Token site = lexer.Next();
      if (site.text != "Site") return Fail(site.line, fmt::format("expected 'Site' after 'End', found {}", Shown(site.text)));
      if (auto s = ExpectOpenBrace(lexer); !s) return std::unexpected(s.error());
      open.push_back(Open{current.joint, true});
    } else if (t.text == "ROOT") {
      return Fail(t.line, "ROOT inside another joint's braces");
    } else if (t.text == "MOTION") {
      return Fail(t.line, fmt::format("MOTION before the hierarchy is closed ({} '}}' missing)", open.size()));
    } else {
      return Fail(t.line, fmt::format("unexpected {} in the hierarchy", Shown(t.text)));
    }
  }
  t = lexer.Next();
  if (t.text == "ROOT") return Fail(t.line, "second ROOT: only one skeleton per file is supported");
  if (t.text != "MOTION") return Fail(t.line, fmt::format("expected MOTION after the hierarchy, found {}", Shown(t.text)));
  return joints;
}

// The value after a "Frames:" / "Time:" label, also when written without a space ("Frames:24").
Expected<Token> ReadLabelledValue(Lexer& lexer, std::string_view label) {
  const Token t = lexer.Next();
  if (!t.text.starts_with(label)) return Fail(t.line, fmt::format("expected '{}', found {}", label, Shown(t.text)));
  if (t.text.size() > label.size()) return Token{t.text.substr(label.size()), t.line};
  return lexer.Next();
}

struct MotionHeader {
  long long frame_count = 0;
  double frame_time_s = 0;
};

Expected<MotionHeader> ReadMotionHeader(Lexer& lexer) {
  MotionHeader header;
  const auto frames = ReadLabelledValue(lexer, "Frames:");
  if (!frames) return std::unexpected(frames.error());
  const auto count = bvh_internal::ParseInteger(frames->text);
  if (!count || *count < 0) return Fail(frames->line, fmt::format("bad frame count {}", Shown(frames->text)));
  header.frame_count = *count;
  const Token frame = lexer.Next();
  if (frame.text != "Frame") return Fail(frame.line, fmt::format("expected 'Frame Time:', found {}", Shown(frame.text)));
  const auto time = ReadLabelledValue(lexer, "Time:");
  if (!time) return std::unexpected(time.error());
  const auto seconds = bvh_internal::ParseNumber(time->text);
  if (!seconds || !std::isfinite(*seconds) || *seconds <= 0) {
    return Fail(time->line, fmt::format("Frame Time must be a positive number, found {}", Shown(time->text)));
  }
  header.frame_time_s = *seconds;
  return header;
}

// Reads one frame line into `values` (exactly `expected` numbers, all finite).
Status ReadFrameLine(std::string_view line, int line_number, size_t expected, std::vector<double>* values) {
  values->clear();
  size_t found = 0;
  std::string bad;
  bvh_internal::ForEachToken(line, [&](std::string_view token) {
    ++found;
    if (found > expected) return true;  // keep counting for the message
    const auto value = bvh_internal::ParseNumber(token);
    if (!value) {
      bad = fmt::format("{} is not a number", Shown(token));
      return false;
    }
    if (!std::isfinite(*value)) {
      bad = fmt::format("non-finite value {}", Shown(token));
      return false;
    }
    values->push_back(*value);
    return true;
  });
  if (!bad.empty()) return Fail(line_number, bad);
  if (found != expected) return Fail(line_number, fmt::format("expected {} values, found {}", expected, found));
  return {};
}

// Fills the take's skeleton from the parsed hierarchy (offsets in file units, as read).
Skeleton SkeletonFrom(const std::vector<JointSpec>& joints) {
  Skeleton skeleton;
  for (const JointSpec& j : joints) {
    skeleton.names.push_back(j.name);
    skeleton.parents.push_back(static_cast<int16_t>(j.parent));
    skeleton.rest_offsets_m.push_back(glm::vec3(j.offset));
    skeleton.end_sites_m.push_back(j.end_site ? std::optional<glm::vec3>(glm::vec3(*j.end_site)) : std::nullopt);
  }
  return skeleton;
}

// Turns the values of one frame into the root translation, local rotations and (when any non-root
// joint has position channels) local translations of that frame.
void StoreFrame(const std::vector<JointSpec>& joints, const std::vector<double>& values, int frame,
                bool store_translations, Animation* animation) {
  const size_t joint_count = joints.size();
  const size_t base = static_cast<size_t>(frame) * joint_count;
  size_t column = 0;
  for (size_t j = 0; j < joint_count; ++j) {
    const JointSpec& joint = joints[j];
    std::array<char, 6> axes{};
    std::array<double, 6> degrees{};
    size_t rotations = 0;
    glm::dvec3 position = joint.offset;
    for (const Channel& channel : joint.channels) {
      const double value = values[column++];
      const int axis = channel.axis - 'X';
      if (!channel.position) {
        axes[rotations] = channel.axis;
        degrees[rotations++] = value;
      } else if (joint.parent < 0) {
        position[axis] += value;  // root: OFFSET + channels
      } else {
        position[axis] = value;  // others: channels replace the OFFSET
      }
    }
    animation->local_rotations[base + j] =
        QuatFromEulerDegrees(std::span(axes.data(), rotations), std::span(degrees.data(), rotations));
    if (joint.parent < 0) animation->root_translations_m[frame] = glm::vec3(position);
    if (store_translations) animation->local_translations_m[base + j] = glm::vec3(position);
  }
}

// True when some non-root position channel changes over the clip (beyond 1e-6 relative).
bool TranslationsVary(const std::vector<JointSpec>& joints, const std::vector<double>& first_values,
                      const std::vector<double>& values) {
  size_t column = 0;
  for (const JointSpec& joint : joints) {
    for (const Channel& channel : joint.channels) {
      const size_t c = column++;
      if (!channel.position || joint.parent < 0) continue;
      if (std::abs(values[c] - first_values[c]) > 1e-6 * std::max(1.0, std::abs(first_values[c]))) return true;
    }
  }
  return false;
}

}  // namespace

Expected<Take> ReadBvh(std::istream& in, const ImportOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "bad import options");
  const std::string text = bvh_internal::ReadAll(in);
  if (in.bad()) return MakeError(ErrorKind::kInput, "cannot read the BVH stream");
  Lexer lexer(text);
  auto joints = ReadHierarchy(lexer);
  if (!joints) return std::unexpected(joints.error());
  const auto header = ReadMotionHeader(lexer);
  if (!header) return std::unexpected(header.error());

  size_t value_count = 0;
  bool has_joint_translations = false;
  for (const JointSpec& j : *joints) {
    value_count += j.channels.size();
    if (j.parent >= 0) {
      for (const Channel& c : j.channels) has_joint_translations |= c.position;
    }
  }
  // Bounds the allocations too: frames x joints rotations, even for a file without channels.
  const size_t per_frame = std::max<size_t>({value_count, joints->size(), 1});
  if (static_cast<double>(per_frame) * static_cast<double>(header->frame_count) >
      static_cast<double>(bvh_internal::kMaxValues)) {
    return MakeError(ErrorKind::kInput, fmt::format("{} frames x {} channels is more than {} values",
                                                    header->frame_count, value_count, bvh_internal::kMaxValues));
  }

  Take take;
  take.skeleton = SkeletonFrom(*joints);
  Animation& animation = take.animation;
  const int frame_count = static_cast<int>(header->frame_count);
  const size_t joint_count = joints->size();
  animation.fps = 1.0 / header->frame_time_s;
  animation.frame_count = frame_count;
  animation.root_translations_m.resize(frame_count);
  animation.local_rotations.resize(static_cast<size_t>(frame_count) * joint_count);
  if (has_joint_translations) animation.local_translations_m.resize(static_cast<size_t>(frame_count) * joint_count);

  // Frame data is line-based: the rest of the "Frame Time:" line must be empty, then one line per frame.
  bvh_internal::LineReader lines(lexer.Rest(), lexer.line());
  std::string_view line;
  int line_number = 0;
  if (lines.Next(&line, &line_number) && !bvh_internal::IsBlank(line)) {
    return Fail(line_number, "frame values must start on the line after 'Frame Time:'");
  }
  std::vector<double> values, first_values;
  bool translations_vary = false;
  int frame = 0;
  while (lines.Next(&line, &line_number)) {
    if (bvh_internal::IsBlank(line)) continue;
    if (frame >= frame_count) return Fail(line_number, fmt::format("more frame lines than 'Frames: {}'", frame_count));
    if (auto s = ReadFrameLine(line, line_number, value_count, &values); !s) return std::unexpected(s.error());
    if (frame == 0) first_values = values;
    if (has_joint_translations && !translations_vary) translations_vary = TranslationsVary(*joints, first_values, values);
    StoreFrame(*joints, values, frame, has_joint_translations, &animation);
    ++frame;
  }
  if (frame < frame_count) {
    return Fail(line_number, fmt::format("'Frames: {}' but the file ends after {} frame lines", frame_count, frame));
  }

  if (has_joint_translations && !translations_vary) {
    // Constant position channels are just the rest offsets, written the Bandai way: fold them in.
    if (frame_count > 0) {
      for (size_t j = 1; j < joint_count; ++j) take.skeleton.rest_offsets_m[j] = animation.local_translations_m[j];
    }
    animation.local_translations_m.clear();
  }
  if (auto s = take.Validate(); !s) return std::unexpected(WithContext(s.error(), "BVH: "));
  // A take a reader accepts must be one every writer can write.
  if (auto status = take.Validate(); !status) return std::unexpected(status.error());
  return take;
}

}  // namespace vid2rig
