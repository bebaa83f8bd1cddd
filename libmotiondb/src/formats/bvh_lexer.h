// Private to libmotiondb: what the BVH reader (bvh_reader.cc) and writer (bvh_writer.cc) share —
// the character classes and the token scanner the reader runs over the text (the writer replaces
// the same characters in joint names), the angle units, and the unit guess (bvh.h documents the
// rule; the reader applies it, the writer picks a unit the reader will guess back). Everything is
// inline: the scanner runs in the frame loop.
#ifndef MOTIONDB_SRC_BVH_LEXER_H_
#define MOTIONDB_SRC_BVH_LEXER_H_

#include <Eigen/Core>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "motiondb/motion.h"

namespace motiondb::bvh_lexer {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kRadiansPerDegree = kPi / 180.0;
inline constexpr double kDegreesPerRadian = 180.0 / kPi;

// ---------------------------------------------------------------------------------------------
// Characters and tokens

// Character classes by table: one load instead of five compares in the frame loop.
inline constexpr unsigned char kBlank = 1;    // ' ', '\t', '\r', '\v', '\f'
inline constexpr unsigned char kNewline = 2;  // '\n'
struct CharClasses {
  unsigned char of[256] = {};
  constexpr CharClasses() {
    for (unsigned char c : {' ', '\t', '\r', '\v', '\f'}) of[c] = kBlank;
    of[static_cast<unsigned char>('\n')] = kNewline;
  }
};
inline constexpr CharClasses kClasses;

inline bool is_blank(char c) { return kClasses.of[static_cast<unsigned char>(c)] == kBlank; }
inline bool is_space(char c) { return kClasses.of[static_cast<unsigned char>(c)] != 0; }
inline bool is_brace(char c) { return c == '{' || c == '}'; }

inline char ascii_lower(char c) {
  return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
}

// Case-insensitive comparison with a lower-case ASCII keyword.
inline bool keyword_is(std::string_view token, std::string_view keyword) {
  if (token.size() != keyword.size()) return false;
  for (size_t i = 0; i < token.size(); ++i) {
    if (ascii_lower(token[i]) != keyword[i]) return false;
  }
  return true;
}

// A token for an error message: quoted, at most 40 characters, non-printable bytes escaped, so a
// hostile file cannot make a message huge or unreadable.
inline std::string shown(std::string_view token) {
  constexpr size_t kMaxShown = 40;
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\x%02X", c);
      out += hex;
    }
  }
  if (token.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

inline std::string describe(std::string_view token) {
  return token.empty() ? std::string("the end of the line") : shown(token);
}

enum class NumberStatus { kOk, kNotANumber, kOutOfRange, kNotFinite };

// Parses a whole token as a double (optional leading '+', as some exporters write it).
inline NumberStatus parse_double(std::string_view token, double* value) {
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (first != last && *first == '+' && last - first > 1 && first[1] != '-') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, *value);
  if (ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  if (ec != std::errc() || ptr != last) return NumberStatus::kNotANumber;
  return std::isfinite(*value) ? NumberStatus::kOk : NumberStatus::kNotFinite;
}

// Walks the text, counting lines. Tokens are runs of non-space characters; '{' and '}' are tokens
// of their own even when glued to a word. Tokens never span lines, so line() after reading a token
// is that token's line.
class Scanner {
 public:
  explicit Scanner(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {}

  long line() const { return line_; }
  // The line to name at the end of the input: the last line that has text, not the empty one
  // after a final newline.
  long end_line() const { return (line_ > 1 && p_ == end_ && p_[-1] == '\n') ? line_ - 1 : line_; }
  const char* pos() const { return p_; }
  const char* end() const { return end_; }
  bool at_end() const { return p_ == end_; }

  void skip_blanks() {
    while (p_ != end_ && is_blank(*p_)) ++p_;
  }
  void skip_space() {
    while (p_ != end_ && is_space(*p_)) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
  }
  bool at_line_end() {
    skip_blanks();
    return p_ == end_ || *p_ == '\n';
  }
  // The next token on any line; empty at the end of the input.
  std::string_view next_token() {
    skip_space();
    return read_token();
  }
  // The next token on the current line; empty at the end of the line.
  std::string_view next_token_on_line() {
    skip_blanks();
    return read_token();
  }
  // Consumes `word` (lower-case, matched case-insensitively) if the text continues with it.
  bool consume(std::string_view word) {
    if (static_cast<size_t>(end_ - p_) < word.size()) return false;
    for (size_t i = 0; i < word.size(); ++i) {
      if (ascii_lower(p_[i]) != word[i]) return false;
    }
    p_ += word.size();
    return true;
  }
  bool consume_char(char c) {
    if (p_ == end_ || *p_ != c) return false;
    ++p_;
    return true;
  }
  // Moves back to an earlier position on the current line.
  void rewind(const char* position) { p_ = position; }
  void skip_bom() {
    if (end_ - p_ >= 3 && std::memcmp(p_, "\xEF\xBB\xBF", 3) == 0) p_ += 3;
  }

 private:
  std::string_view read_token() {
    if (p_ == end_ || *p_ == '\n') return {};
    const char* start = p_;
    if (is_brace(*p_)) {
      ++p_;
    } else {
      while (p_ != end_ && !is_space(*p_) && !is_brace(*p_)) ++p_;
    }
    return {start, static_cast<size_t>(p_ - start)};
  }

  const char* p_;
  const char* end_;
  long line_ = 1;
};

inline bool parse_channel_name(std::string_view token, ChannelType* type) {
  static constexpr std::pair<std::string_view, ChannelType> kNames[] = {
      {"xposition", ChannelType::kXposition}, {"yposition", ChannelType::kYposition},
      {"zposition", ChannelType::kZposition}, {"xrotation", ChannelType::kXrotation},
      {"yrotation", ChannelType::kYrotation}, {"zrotation", ChannelType::kZrotation},
  };
  for (const auto& [name, value] : kNames) {
    if (keyword_is(token, name)) {
      *type = value;
      return true;
    }
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Unit guess (the rule is documented in bvh.h)

inline double rest_pose_size(const Skeleton& skeleton) {
  if (skeleton.joints.empty()) return 0.0;
  std::vector<Eigen::Vector3d> position(skeleton.joints.size());
  // The origin counts: the root's OFFSET (the hips' height above the floor) is part of the scale.
  Eigen::Vector3d low = Eigen::Vector3d::Zero();
  Eigen::Vector3d high = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < skeleton.joints.size(); ++i) {
    const Joint& joint = skeleton.joints[i];
    const bool has_parent = joint.parent >= 0 && static_cast<size_t>(joint.parent) < i;
    position[i] = joint.offset + (has_parent ? position[joint.parent] : Eigen::Vector3d::Zero());
    low = low.cwiseMin(position[i]);
    high = high.cwiseMax(position[i]);
  }
  const double size = (high - low).maxCoeff();
  return std::isfinite(size) ? size : 0.0;
}

inline double guess_metres_per_unit(double rest_size) {
  if (rest_size <= 20.0) return 1.0;
  if (rest_size <= 1000.0) return 0.01;
  return 0.001;
}

}  // namespace motiondb::bvh_lexer

#endif  // MOTIONDB_SRC_BVH_LEXER_H_
