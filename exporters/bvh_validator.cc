// exporters/bvh_validator.cc — structural BVH check that keeps going after a defect, independent of
// the reader, so a reader bug cannot hide a broken file (and vice versa); on a structurally clean file the
// reader runs last, so that what it refuses (names that are not UTF-8, say) is a defect too.
#include <cmath>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "exporters/bvh.h"
#include "exporters/bvh_internal.h"

namespace vid2rig {
namespace {

using bvh_internal::Lexer;
using bvh_internal::Shown;
using bvh_internal::Token;

// Collects defect lines, capped so a garbage file gives a readable report.
class Defects {
 public:
  void Add(std::string line) {
    if (++count_ <= kMaxListed) lines_.push_back(std::move(line));
  }
  std::vector<std::string> Finish() {
    if (count_ > kMaxListed) lines_.push_back(fmt::format("... and {} more defects", count_ - kMaxListed));
    return std::move(lines_);
  }

 private:
  static constexpr long long kMaxListed = 200;
  std::vector<std::string> lines_;
  long long count_ = 0;
};

struct HierarchySummary {
  bool found_motion = false;
  long long channel_count = 0;  // channel names listed, which is what frame lines must match
};

void CheckJointName(Lexer& lexer, const Token& keyword, Defects* defects) {
  bool named = false;
  for (Token t = lexer.Peek(); !t.text.empty() && t.line == keyword.line && t.text != "{"; t = lexer.Peek()) {
    named = true;
    lexer.Next();
  }
  if (!named) defects->Add(fmt::format("line {}: {} without a name", keyword.line, keyword.text));
}

void CheckOffset(Lexer& lexer, int line, Defects* defects) {
  for (int i = 0; i < 3; ++i) {
    const Token t = lexer.Peek();
    const auto value = bvh_internal::ParseNumber(t.text);
    if (!value || !std::isfinite(*value)) {
      defects->Add(fmt::format("line {}: OFFSET needs 3 finite numbers, found {}", line, i));
      return;
    }
    lexer.Next();
  }
}

// Returns the number of channel names listed after CHANNELS.
long long CheckChannels(Lexer& lexer, int line, Defects* defects) {
  const Token count_token = lexer.Next();
  const auto declared = bvh_internal::ParseInteger(count_token.text);
  if (!declared) defects->Add(fmt::format("line {}: CHANNELS count {} is not an integer", line, Shown(count_token.text)));
  long long listed = 0;
  for (Token t = lexer.Peek(); !t.text.empty() && !bvh_internal::IsHierarchyKeyword(t.text); t = lexer.Peek()) {
    if (!bvh_internal::ParseChannel(t.text)) defects->Add(fmt::format("line {}: unknown channel {}", t.line, Shown(t.text)));
    ++listed;
    lexer.Next();
  }
  if (declared && *declared != listed) {
    defects->Add(fmt::format("line {}: CHANNELS {} but {} channel names listed", line, *declared, listed));
  }
  return listed;
}

HierarchySummary CheckHierarchy(Lexer& lexer, Defects* defects) {
  HierarchySummary summary;
  if (lexer.Peek().text == "HIERARCHY") {
    lexer.Next();
  } else {
    defects->Add(fmt::format("line {}: missing HIERARCHY", lexer.Peek().line));
  }
  int depth = 0, roots = 0, joints = 0;
  for (Token t = lexer.Next(); !t.text.empty(); t = lexer.Next()) {
    if (t.text == "MOTION") {
      summary.found_motion = true;
      break;
    }
    if (t.text == "ROOT") {
      if (++roots > 1) defects->Add(fmt::format("line {}: second ROOT (most importers read only one)", t.line));
      if (depth != 0) defects->Add(fmt::format("line {}: ROOT inside another joint's braces", t.line));
      ++joints;
      CheckJointName(lexer, t, defects);
    } else if (t.text == "JOINT") {
      if (depth == 0) defects->Add(fmt::format("line {}: JOINT outside any ROOT", t.line));
      ++joints;
      CheckJointName(lexer, t, defects);
    } else if (t.text == "End") {
      if (lexer.Peek().text == "Site") {
        lexer.Next();
      } else {
        defects->Add(fmt::format("line {}: 'End' not followed by 'Site'", t.line));
      }
    } else if (t.text == "{") {
      ++depth;
    } else if (t.text == "}") {
      if (depth == 0) {
        defects->Add(fmt::format("line {}: '}}' without a matching '{{'", t.line));
      } else {
        --depth;
      }
    } else if (t.text == "OFFSET") {
      CheckOffset(lexer, t.line, defects);
    } else if (t.text == "CHANNELS") {
      summary.channel_count += CheckChannels(lexer, t.line, defects);
    } else {
      defects->Add(fmt::format("line {}: unexpected {} in the hierarchy", t.line, Shown(t.text)));
    }
  }
  if (depth > 0) defects->Add(fmt::format("unbalanced braces: {} '{{' not closed before MOTION", depth));
  if (roots == 0) defects->Add("no ROOT joint");
  if (joints > bvh_internal::kMaxJoints) defects->Add(fmt::format("{} joints, more than {}", joints, bvh_internal::kMaxJoints));
  if (!summary.found_motion) defects->Add("missing MOTION section");
  return summary;
}

// The value token after a label such as "Frames:" (also "Frames:24"); empty text when the label is absent.
Token LabelledValue(Lexer& lexer, std::string_view label) {
  const Token t = lexer.Peek();
  if (!t.text.starts_with(label)) return Token{{}, t.line};
  lexer.Next();
  if (t.text.size() > label.size()) return Token{t.text.substr(label.size()), t.line};
  return lexer.Next();
}

// Returns the declared frame count, or -1 when it is missing or bad.
long long CheckMotionHeader(Lexer& lexer, Defects* defects) {
  long long frames = -1;
  const Token count = LabelledValue(lexer, "Frames:");
  if (count.text.empty()) {
    defects->Add(fmt::format("line {}: missing 'Frames:'", count.line));
  } else if (auto n = bvh_internal::ParseInteger(count.text); !n || *n < 0) {
    defects->Add(fmt::format("line {}: bad frame count {}", count.line, Shown(count.text)));
  } else {
    frames = *n;
  }
  const Token frame = lexer.Peek();
  if (frame.text == "Frame") lexer.Next();
  const Token time = frame.text == "Frame" ? LabelledValue(lexer, "Time:") : Token{{}, frame.line};
  if (time.text.empty()) {
    defects->Add(fmt::format("line {}: missing 'Frame Time:'", time.line));
  } else if (auto s = bvh_internal::ParseNumber(time.text); !s || !std::isfinite(*s) || *s <= 0) {
    defects->Add(fmt::format("line {}: Frame Time {} must be a positive number", time.line, Shown(time.text)));
  }
  return frames;
}

void CheckFrames(Lexer& lexer, long long declared_frames, long long channel_count, Defects* defects) {
  bvh_internal::LineReader lines(lexer.Rest(), lexer.line());
  std::string_view line;
  int line_number = 0;
  if (lines.Next(&line, &line_number) && !bvh_internal::IsBlank(line)) {
    defects->Add(fmt::format("line {}: text after the frame header; frame values start on the next line", line_number));
  }
  long long frame = 0;
  while (lines.Next(&line, &line_number)) {
    if (bvh_internal::IsBlank(line)) continue;
    long long values = 0;
    std::string bad;
    bvh_internal::ForEachToken(line, [&](std::string_view token) {
      ++values;
      if (bad.empty()) {
        const auto value = bvh_internal::ParseNumber(token);
        if (!value) bad = fmt::format("non-numeric value {}", Shown(token));
        else if (!std::isfinite(*value)) bad = fmt::format("non-finite value {}", Shown(token));
      }
      return true;
    });
    if (!bad.empty()) defects->Add(fmt::format("frame {} (line {}): {}", frame, line_number, bad));
    if (values != channel_count) {
      defects->Add(fmt::format("frame {} (line {}): {} values, expected {}", frame, line_number, values, channel_count));
    }
    ++frame;
  }
  if (declared_frames >= 0 && frame != declared_frames) {
    defects->Add(fmt::format("'Frames: {}' but {} frame lines", declared_frames, frame));
  } else if (frame == 0) {
    defects->Add("no frames: a BVH without motion plays nothing and converts to nothing");
  }
}

}  // namespace

std::vector<std::string> ValidateBvh(std::istream& in, const ImportOptions&) {
  Defects defects;
  std::string text = bvh_internal::ReadAll(in);
  Lexer lexer(text);
  const HierarchySummary hierarchy = CheckHierarchy(lexer, &defects);
  if (hierarchy.found_motion) {
    const long long frames = CheckMotionHeader(lexer, &defects);
    CheckFrames(lexer, frames, hierarchy.channel_count, &defects);
  }
  std::vector<std::string> lines = defects.Finish();
  if (lines.empty()) {
    // Names, offsets and the take itself: what the reader refuses is a defect, as for the other formats.
    std::istringstream again(std::move(text));  // the last use: no third copy of a large file
    if (Expected<Take> take = ReadBvh(again, ImportOptions{}); !take) lines.push_back(take.error().message);
  }
  return lines;
}

}  // namespace vid2rig
