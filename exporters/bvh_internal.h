// exporters/bvh_internal.h — private helpers shared by the BVH reader and validator: a whitespace
// tokenizer that knows line numbers, number parsing, channel names and frame-line scanning.
#pragma once

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <istream>
#include <iterator>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>

#include <fmt/format.h>

namespace vid2rig::bvh_internal {

// Hard limits shared by reader and validator, so hostile files cannot exhaust memory.
inline constexpr int kMaxJoints = 10'000;
inline constexpr long long kMaxValues = 10'000'000;

inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

// Whole stream as text, without a UTF-8 byte-order mark.
inline std::string ReadAll(std::istream& in) {
  std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);
  return text;
}

struct Token {
  std::string_view text;  // empty at the end of the input
  int line = 0;           // 1-based line the token starts on
};

// Yields whitespace-separated tokens (spaces, tabs, CR, LF) one at a time, tracking line numbers.
class Lexer {
 public:
  explicit Lexer(std::string_view text) : text_(text) {}

  Token Next() {
    SkipSpace();
    const size_t start = pos_;
    while (pos_ < text_.size() && !IsSpace(text_[pos_])) ++pos_;
    return Token{text_.substr(start, pos_ - start), line_};
  }
  Token Peek() {
    const size_t pos = pos_;
    const int line = line_;
    const Token token = Next();
    pos_ = pos;
    line_ = line;
    return token;
  }
  // The rest of the current line (after the last token), then the lines below: for line-based parts.
  std::string_view Rest() const { return text_.substr(pos_); }
  int line() const { return line_; }

 private:
  void SkipSpace() {
    while (pos_ < text_.size() && IsSpace(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }

  std::string_view text_;
  size_t pos_ = 0;
  int line_ = 1;
};

// Splits line-based text; each call returns the next line without its CR/LF, false at the end.
class LineReader {
 public:
  LineReader(std::string_view text, int first_line) : text_(text), next_line_(first_line) {}

  bool Next(std::string_view* line, int* line_number) {
    if (pos_ >= text_.size()) return false;
    size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    *line = text_.substr(pos_, end - pos_);
    *line_number = next_line_++;
    pos_ = end + 1;
    return true;
  }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int next_line_;
};

// Calls visit(token) for every whitespace-separated token of `line`; stops early when visit returns false.
template <typename Visit>
void ForEachToken(std::string_view line, Visit&& visit) {
  size_t pos = 0;
  while (pos < line.size()) {
    while (pos < line.size() && IsSpace(line[pos])) ++pos;
    const size_t start = pos;
    while (pos < line.size() && !IsSpace(line[pos])) ++pos;
    if (pos > start && !visit(line.substr(start, pos - start))) return;
  }
}

inline bool IsBlank(std::string_view line) {
  for (char c : line) {
    if (!IsSpace(c)) return false;
  }
  return true;
}

// The whole token as a number (a leading '+' allowed, "nan"/"inf" parse: callers check finiteness).
inline std::optional<double> ParseNumber(std::string_view token) {
  if (token.starts_with('+')) token.remove_prefix(1);
  if (token.empty()) return std::nullopt;
  double value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) return std::nullopt;
  return value;
}

inline std::optional<long long> ParseInteger(std::string_view token) {
  if (token.starts_with('+')) token.remove_prefix(1);
  long long value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (token.empty() || error != std::errc() || end != token.data() + token.size()) return std::nullopt;
  return value;
}

// Quoted token for messages, cut short and made printable so a binary file cannot flood the
// one-line message.
inline std::string Shown(std::string_view token) {
  if (token.empty()) return "end of file";
  std::string shown(token.substr(0, 32));
  for (char& c : shown) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  return "'" + shown + (token.size() > 32 ? "...'" : "'");
}

// A channel: its axis ('X', 'Y', 'Z') and whether it is a translation rather than a rotation.
struct Channel {
  char axis = 'X';
  bool position = false;
};

// "Xposition" .. "Zrotation" (case-insensitive, as some exporters write "XPOSITION"); nullopt otherwise.
inline std::optional<Channel> ParseChannel(std::string_view name) {
  if (name.size() != 9) return std::nullopt;
  const char axis = static_cast<char>(std::toupper(static_cast<unsigned char>(name[0])));
  if (axis != 'X' && axis != 'Y' && axis != 'Z') return std::nullopt;
  std::string rest(name.substr(1));
  for (char& c : rest) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (rest == "position") return Channel{axis, true};
  if (rest == "rotation") return Channel{axis, false};
  return std::nullopt;
}

// Keywords that end a CHANNELS name list or a joint name.
inline bool IsHierarchyKeyword(std::string_view token) {
  return token == "ROOT" || token == "JOINT" || token == "End" || token == "OFFSET" || token == "CHANNELS" ||
         token == "{" || token == "}" || token == "MOTION" || token == "HIERARCHY";
}

// Hands out unique names: a repeated "Hand" becomes "Hand_2", "Hand_3"... in amortised O(1), so
// 10,000 joints of the same name stay fast.
class UniqueNames {
 public:
  std::string Take(const std::string& name) {
    std::string unique = name;
    int& next = next_suffix_[name];
    while (taken_.contains(unique)) unique = fmt::format("{}_{}", name, next = std::max(next + 1, 2));
    taken_.insert(unique);
    return unique;
  }

 private:
  std::unordered_set<std::string> taken_;
  std::unordered_map<std::string, int> next_suffix_;
};

}  // namespace vid2rig::bvh_internal
