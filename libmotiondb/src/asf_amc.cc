// Acclaim ASF/AMC reader. The text is scanned line by line (comments from '#' to the end of the
// line, CRLF or LF, parentheses as tokens of their own), checked completely, and only then turned
// into the Skeleton/Motion model, so that a bad file never produces a half-built skeleton.
//
// Rotation order. Acclaim applies the first listed rotation first, about the fixed (parent) axes:
// `axis a b c XYZ` is C = Rz(c) Ry(b) Rx(a), and `dof rx ry rz` is M = Rz Ry Rx (the CMU viewer and
// the common CMU parsers agree). Our Joint composes its rotation channels in listed order
// (R = R(ch0) R(ch1) R(ch2)), so a bone's channels are its dofs in REVERSE order; parse_amc maps
// the k-th AMC value of a bone with n dofs to channel n-1-k.
//
// Translation dofs (the root's TX TY TZ, rare tx/ty/tz on bones) are displacements from the joint's
// rest offset: the stored channel value is offset component + AMC value, because our FK lets a
// position channel replace its offset component (the BVH convention).
#include "motiondb/asf_amc.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <exception>
#include <fstream>
#include <iterator>
#include <new>
#include <string>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

namespace motiondb {

namespace {

constexpr double kDegreesToRadians = 3.14159265358979323846 / 180.0;
constexpr double kMetresPerInch = 0.0254;
constexpr size_t kMaxTokenInMessage = 48;
constexpr size_t kMaxAmcTokens = 64;

// ---------------------------------------------------------------------------------------------
// Scanning

struct TokenLine {
  long number = 0;
  std::vector<std::string_view> tokens;
};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits a line into at most max_tokens tokens; returns false if it holds more (the rest is not
// looked at, so a line of millions of words costs no more than max_tokens string_views).
bool tokenize(std::string_view line, std::vector<std::string_view>* tokens, size_t max_tokens) {
  tokens->clear();
  const size_t hash = line.find('#');
  if (hash != std::string_view::npos) line = line.substr(0, hash);
  size_t i = 0;
  while (i < line.size()) {
    if (is_space(line[i])) {
      ++i;
      continue;
    }
    if (tokens->size() == max_tokens) return false;
    if (line[i] == '(' || line[i] == ')') {
      tokens->push_back(line.substr(i, 1));
      ++i;
      continue;
    }
    const size_t start = i;
    while (i < line.size() && !is_space(line[i]) && line[i] != '(' && line[i] != ')') ++i;
    tokens->push_back(line.substr(start, i - start));
  }
  return true;
}

// Yields the lines that have tokens, with one line of lookahead. A line with more than max_tokens
// tokens is cut there and remembered (overlong_line()); the parsers refuse the input then.
class Scanner {
 public:
  Scanner(std::string_view text, size_t max_tokens) : text_(text), max_tokens_(max_tokens) {}

  const TokenLine* peek() {
    if (!peeked_) {
      peeked_ = true;
      peek_ok_ = read(&lookahead_);
    }
    return peek_ok_ ? &lookahead_ : nullptr;
  }
  bool next(TokenLine* out) {
    if (peek() == nullptr) return false;
    std::swap(*out, lookahead_);
    peeked_ = false;
    return true;
  }
  // Number of the last line read (the last line of the text once the end is reached).
  long last_line() const { return std::max(line_, 1L); }
  // The first line that had more than max_tokens tokens, or 0.
  long overlong_line() const { return overlong_line_; }
  size_t max_tokens() const { return max_tokens_; }

 private:
  bool read(TokenLine* out) {
    while (pos_ < text_.size()) {
      size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      const std::string_view line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      if (!tokenize(line, &out->tokens, max_tokens_) && overlong_line_ == 0) {
        overlong_line_ = line_;
      }
      if (!out->tokens.empty()) {
        out->number = line_;
        return true;
      }
    }
    return false;
  }

  std::string_view text_;
  size_t max_tokens_;
  size_t pos_ = 0;
  long line_ = 0;
  long overlong_line_ = 0;
  TokenLine lookahead_;
  bool peeked_ = false;
  bool peek_ok_ = false;
};

// 'token' for messages: non-printable bytes escaped, long tokens cut.
std::string quote_token(std::string_view token) {
  static const char kHex[] = "0123456789abcdef";
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < kMaxTokenInMessage; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  if (token.size() > kMaxTokenInMessage) out += "...";
  out += "'";
  return out;
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const char x = static_cast<char>(std::tolower(static_cast<unsigned char>(a[i])));
    const char y = static_cast<char>(std::tolower(static_cast<unsigned char>(b[i])));
    if (x != y) return false;
  }
  return true;
}

bool is_keyword(std::string_view token) { return !token.empty() && token[0] == ':'; }

// Parses a whole token as a double (leading '+' allowed). Infinities parse; NaN and out-of-range
// values do not.
bool parse_number(std::string_view token, double* value) {
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  if (token.empty() || token[0] == '+') return false;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end && !std::isnan(*value);
}

bool parse_finite(std::string_view token, double* value) {
  return parse_number(token, value) && std::isfinite(*value);
}

bool all_digits(std::string_view token) {
  if (token.empty()) return false;
  for (char c : token) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

Error error_at(ErrorCode code, std::string_view source, long line, std::string what) {
  return Error(code, at_line(source, line), std::move(what));
}

// Fails if the scanner has cut a line (see Scanner).
Status check_line_lengths(const Scanner& scanner, std::string_view source) {
  if (scanner.overlong_line() == 0) return {};
  return error_at(ErrorCode::kLimitExceeded, source, scanner.overlong_line(),
                  "more than " + std::to_string(scanner.max_tokens()) +
                      " words on one line; no valid line is that long");
}

// Rotation about the fixed axes in `order`, first letter applied first: for "XYZ",
// Rz(angles[2]) Ry(angles[1]) Rx(angles[0]); angles[i] goes with order[i].
Eigen::Quaterniond fixed_axes_rotation(const Eigen::Vector3d& angles, std::string_view order) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 3; ++i) {
    const int axis = order[i] - 'X';
    q = Eigen::Quaterniond(Eigen::AngleAxisd(angles[i], Eigen::Vector3d::Unit(axis))) * q;
  }
  return q.normalized();
}

// "XYZ", "zxy", ...: a permutation of X, Y, Z; returns the upper-case form or "".
std::string axis_order(std::string_view token) {
  if (token.size() != 3) return "";
  std::string out;
  for (char c : token) {
    const char upper = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (upper < 'X' || upper > 'Z' || out.find(upper) != std::string::npos) return "";
    out += upper;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// ASF

struct BoneDef {
  std::string name;
  long begin_line = 0;
  long name_line = 0;
  bool has_direction = false;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  bool has_length = false;
  double length = 0.0;
  Eigen::Vector3d axis_angles = Eigen::Vector3d::Zero();  // file's angle unit
  std::string axis_order = "XYZ";
  std::vector<ChannelType> dofs;     // declared order
  std::vector<AsfBoneLimit> limits;  // declared order, file units; empty or one per dof
  int parent = -1;                   // bone index, -1 = root
  long parent_line = 0;              // :hierarchy line that gave the parent
  std::vector<int> children;
};

class AsfParser {
 public:
  AsfParser(std::string_view text, std::string_view source, const AsfLimits& limits)
      // The longest valid ASF line is a :hierarchy line naming a parent and its children.
      : scanner_(text, static_cast<size_t>(std::max(limits.max_bones, 0L)) + 16),
        source_(source),
        limits_(limits) {}

  Result<AsfSkeleton> run();

 private:
  Error error(long line, std::string what, ErrorCode code = ErrorCode::kInvalidInput) const {
    return error_at(code, source_, line, std::move(what));
  }
  bool at_section_end() {
    return scanner_.peek() == nullptr || is_keyword(scanner_.peek()->tokens[0]);
  }
  Status expect_count(const TokenLine& line, size_t count, std::string_view what) const;
  Status read_vector(const TokenLine& line, size_t first, Eigen::Vector3d* out) const;

  Status parse_units(const TokenLine& header);
  Status parse_root(const TokenLine& header);
  Status parse_bonedata();
  Status parse_bone(long begin_line);
  Status parse_dofs(const TokenLine& line, BoneDef* bone) const;
  Status parse_limits(TokenLine line, BoneDef* bone);
  Status parse_hierarchy(const TokenLine& header);
  void skip_section();
  Result<AsfSkeleton> build();

  Scanner scanner_;
  std::string_view source_;
  AsfLimits limits_;

  std::string name_;
  double length_unit_ = 1.0;
  bool degrees_ = true;
  std::vector<ChannelType> root_order_;
  std::string root_axis_order_ = "XYZ";
  Eigen::Vector3d root_position_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d root_orientation_ = Eigen::Vector3d::Zero();
  std::vector<BoneDef> bones_;
  std::unordered_map<std::string, int> bone_index_;
  std::vector<int> root_children_;  // in :hierarchy order
  bool seen_units_ = false, seen_root_ = false, seen_bonedata_ = false, seen_hierarchy_ = false;
};

Status AsfParser::expect_count(const TokenLine& line, size_t count, std::string_view what) const {
  if (line.tokens.size() != count + 1) {
    return error(line.number, quote_token(line.tokens[0]) + " takes " + std::string(what) +
                                  ", got " + std::to_string(line.tokens.size() - 1) + " value(s)");
  }
  return {};
}

Status AsfParser::read_vector(const TokenLine& line, size_t first, Eigen::Vector3d* out) const {
  for (size_t i = 0; i < 3; ++i) {
    double value = 0.0;
    if (!parse_finite(line.tokens[first + i], &value)) {
      return error(line.number,
                   quote_token(line.tokens[0]) + ": value " + std::to_string(i + 1) +
                       " is not a finite number: " + quote_token(line.tokens[first + i]));
    }
    (*out)[static_cast<int>(i)] = value;
  }
  return {};
}

Result<AsfSkeleton> AsfParser::run() {
  TokenLine line;
  while (scanner_.next(&line)) {
    MOTIONDB_TRY_STATUS(check_line_lengths(scanner_, source_));
    const std::string_view key = line.tokens[0];
    auto once = [&](bool* seen) -> Status {
      if (*seen) return error(line.number, "section " + quote_token(key) + " appears twice");
      *seen = true;
      return {};
    };
    if (iequals(key, ":version")) {
      continue;
    } else if (iequals(key, ":name")) {
      if (line.tokens.size() > 1) name_ = std::string(line.tokens[1]);
    } else if (iequals(key, ":documentation") || iequals(key, ":skin")) {
      skip_section();
    } else if (iequals(key, ":units")) {
      MOTIONDB_TRY_STATUS(once(&seen_units_));
      MOTIONDB_TRY_STATUS(parse_units(line));
    } else if (iequals(key, ":root")) {
      MOTIONDB_TRY_STATUS(once(&seen_root_));
      MOTIONDB_TRY_STATUS(parse_root(line));
    } else if (iequals(key, ":bonedata")) {
      MOTIONDB_TRY_STATUS(once(&seen_bonedata_));
      MOTIONDB_TRY_STATUS(parse_bonedata());
    } else if (iequals(key, ":hierarchy")) {
      MOTIONDB_TRY_STATUS(once(&seen_hierarchy_));
      MOTIONDB_TRY_STATUS(parse_hierarchy(line));
    } else if (is_keyword(key)) {
      return error(line.number, "unknown section " + quote_token(key), ErrorCode::kUnsupported);
    } else {
      return error(line.number,
                   "expected a section keyword (':units', ':root', ':bonedata', "
                   "':hierarchy', ...), got " +
                       quote_token(key));
    }
  }
  MOTIONDB_TRY_STATUS(check_line_lengths(scanner_, source_));
  return build();
}

void AsfParser::skip_section() {
  TokenLine ignored;
  while (!at_section_end()) scanner_.next(&ignored);
}

Status AsfParser::parse_units(const TokenLine& header) {
  if (header.tokens.size() > 1) {
    return error(header.number, "':units' takes its values on the following lines");
  }
  TokenLine line;
  while (!at_section_end()) {
    scanner_.next(&line);
    const std::string_view key = line.tokens[0];
    if (iequals(key, "angle")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one value (deg or rad)"));
      if (iequals(line.tokens[1], "deg") || iequals(line.tokens[1], "degrees")) {
        degrees_ = true;
      } else if (iequals(line.tokens[1], "rad") || iequals(line.tokens[1], "radians")) {
        degrees_ = false;
      } else {
        return error(line.number, "unknown angle unit " + quote_token(line.tokens[1]) +
                                      " (expected deg or rad)");
      }
    } else if (iequals(key, "length") || iequals(key, "mass")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one number"));
      double value = 0.0;
      if (!parse_finite(line.tokens[1], &value) || value <= 0.0) {
        return error(line.number, std::string(key) + " unit must be a positive number, got " +
                                      quote_token(line.tokens[1]));
      }
      if (iequals(key, "length")) length_unit_ = value;
    } else {
      return error(line.number,
                   "unknown unit " + quote_token(key) + " (expected mass, length or angle)");
    }
  }
  return {};
}

Status AsfParser::parse_root(const TokenLine& header) {
  if (header.tokens.size() > 1) {
    return error(header.number, "':root' takes its values on the following lines");
  }
  TokenLine line;
  while (!at_section_end()) {
    scanner_.next(&line);
    const std::string_view key = line.tokens[0];
    if (iequals(key, "order")) {
      if (line.tokens.size() > 7) return error(line.number, "root order lists more than 6 dofs");
      root_order_.clear();
      for (size_t i = 1; i < line.tokens.size(); ++i) {
        static const char* const kNames[] = {"TX", "TY", "TZ", "RX", "RY", "RZ"};
        int found = -1;
        for (int k = 0; k < 6; ++k) {
          if (iequals(line.tokens[i], kNames[k])) found = k;
        }
        if (found < 0) {
          return error(line.number, "unknown root dof " + quote_token(line.tokens[i]) +
                                        " (expected TX TY TZ RX RY RZ)");
        }
        const ChannelType type = static_cast<ChannelType>(found);
        if (std::find(root_order_.begin(), root_order_.end(), type) != root_order_.end()) {
          return error(line.number, "root order repeats " + quote_token(line.tokens[i]));
        }
        root_order_.push_back(type);
      }
    } else if (iequals(key, "axis")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one axis order such as XYZ"));
      root_axis_order_ = axis_order(line.tokens[1]);
      if (root_axis_order_.empty()) {
        return error(line.number, "bad axis order " + quote_token(line.tokens[1]) +
                                      " (expected a permutation of XYZ)");
      }
    } else if (iequals(key, "position") || iequals(key, "orientation")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 3, "three numbers"));
      MOTIONDB_TRY_STATUS(
          read_vector(line, 1, iequals(key, "position") ? &root_position_ : &root_orientation_));
    } else {
      return error(line.number, "unknown root keyword " + quote_token(key));
    }
  }
  return {};
}

Status AsfParser::parse_bonedata() {
  TokenLine line;
  while (!at_section_end()) {
    scanner_.next(&line);
    if (!iequals(line.tokens[0], "begin") || line.tokens.size() != 1) {
      return error(line.number, "expected 'begin' of a bone, got " + quote_token(line.tokens[0]));
    }
    if (static_cast<long>(bones_.size()) >= limits_.max_bones) {
      return error(line.number, "more than " + std::to_string(limits_.max_bones) + " bones (limit)",
                   ErrorCode::kLimitExceeded);
    }
    MOTIONDB_TRY_STATUS(parse_bone(line.number));
  }
  return {};
}

Status AsfParser::parse_dofs(const TokenLine& line, BoneDef* bone) const {
  if (line.tokens.size() > 7) return error(line.number, "more than 6 dofs");
  bone->dofs.clear();
  for (size_t i = 1; i < line.tokens.size(); ++i) {
    static const char* const kNames[] = {"tx", "ty", "tz", "rx", "ry", "rz"};
    const std::string_view token = line.tokens[i];
    if (iequals(token, "l")) {
      return error(line.number,
                   "bone " + quote_token(bone->name) + ": the length dof 'l' is not supported",
                   ErrorCode::kUnsupported);
    }
    int found = -1;
    for (int k = 0; k < 6; ++k) {
      if (iequals(token, kNames[k])) found = k;
    }
    if (found < 0) {
      return error(line.number,
                   "unknown dof " + quote_token(token) + " (expected rx ry rz tx ty tz)");
    }
    const ChannelType type = static_cast<ChannelType>(found);
    if (std::find(bone->dofs.begin(), bone->dofs.end(), type) != bone->dofs.end()) {
      return error(line.number, "dof " + quote_token(token) + " repeats");
    }
    bone->dofs.push_back(type);
  }
  return {};
}

// limits (min max) (min max) ...: one pair per dof, continuing on the following lines that start
// with '('. Infinite bounds ("-inf", "inf") are allowed.
Status AsfParser::parse_limits(TokenLine line, BoneDef* bone) {
  const long first_line = line.number;
  if (bone->dofs.empty()) return error(line.number, "limits given before (or without) 'dof'");
  if (!bone->limits.empty()) return error(line.number, "limits given twice");
  size_t pos = 1;
  while (true) {
    while (pos < line.tokens.size()) {
      const auto& t = line.tokens;
      if (bone->limits.size() == bone->dofs.size()) {
        return error(line.number,
                     "more limit pairs than the " + std::to_string(bone->dofs.size()) + " dof(s)");
      }
      AsfBoneLimit limit;
      if (pos + 3 >= t.size() || t[pos] != "(" || t[pos + 3] != ")") {
        return error(line.number, "limits: expected '(min max)', got " + quote_token(t[pos]));
      }
      if (!parse_number(t[pos + 1], &limit.min) || !parse_number(t[pos + 2], &limit.max)) {
        return error(line.number, "limits: bounds must be numbers or +-inf, got (" +
                                      quote_token(t[pos + 1]) + " " + quote_token(t[pos + 2]) +
                                      ")");
      }
      if (limit.min > limit.max) {
        return error(line.number, "limits: minimum " + std::string(t[pos + 1]) +
                                      " is greater than maximum " + std::string(t[pos + 2]));
      }
      bone->limits.push_back(limit);
      pos += 4;
    }
    const TokenLine* next = scanner_.peek();
    if (bone->limits.size() == bone->dofs.size() || next == nullptr || next->tokens[0] != "(") {
      break;
    }
    scanner_.next(&line);
    pos = 0;
  }
  if (bone->limits.size() != bone->dofs.size()) {
    return error(first_line, "limits: " + std::to_string(bone->limits.size()) + " pair(s) for " +
                                 std::to_string(bone->dofs.size()) + " dof(s)");
  }
  return {};
}

Status AsfParser::parse_bone(long begin_line) {
  BoneDef bone;
  bone.begin_line = begin_line;
  TokenLine line;
  while (true) {
    if (at_section_end()) {
      return error(scanner_.peek() ? scanner_.peek()->number : scanner_.last_line(),
                   "bone block opened at line " + std::to_string(begin_line) + " has no 'end'");
    }
    scanner_.next(&line);
    const std::string_view key = line.tokens[0];
    if (iequals(key, "end")) {
      if (line.tokens.size() != 1) return error(line.number, "text after 'end'");
      break;
    } else if (iequals(key, "begin")) {
      return error(line.number,
                   "bone block opened at line " + std::to_string(begin_line) + " has no 'end'");
    } else if (iequals(key, "id")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one value"));
    } else if (iequals(key, "name")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one name"));
      bone.name = std::string(line.tokens[1]);
      bone.name_line = line.number;
    } else if (iequals(key, "direction")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 3, "three numbers"));
      MOTIONDB_TRY_STATUS(read_vector(line, 1, &bone.direction));
      bone.has_direction = true;
    } else if (iequals(key, "length")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one number"));
      if (!parse_finite(line.tokens[1], &bone.length) || bone.length < 0.0) {
        return error(line.number,
                     "bone length must be a number >= 0, got " + quote_token(line.tokens[1]));
      }
      bone.has_length = true;
    } else if (iequals(key, "axis")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 4, "three angles and an axis order"));
      MOTIONDB_TRY_STATUS(read_vector(line, 1, &bone.axis_angles));
      bone.axis_order = axis_order(line.tokens[4]);
      if (bone.axis_order.empty()) {
        return error(line.number, "bad axis order " + quote_token(line.tokens[4]) +
                                      " (expected a permutation of XYZ)");
      }
    } else if (iequals(key, "dof")) {
      if (!bone.dofs.empty()) return error(line.number, "dof given twice");
      MOTIONDB_TRY_STATUS(parse_dofs(line, &bone));
      if (!bone.limits.empty()) return error(line.number, "dof after limits");
    } else if (iequals(key, "limits")) {
      MOTIONDB_TRY_STATUS(parse_limits(line, &bone));
    } else if (iequals(key, "bodymass") || iequals(key, "cofmass")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one number"));
    } else {
      return error(line.number, "unknown bone keyword " + quote_token(key));
    }
  }
  if (bone.name.empty()) return error(begin_line, "bone has no 'name'");
  if (!bone.has_direction)
    return error(begin_line, "bone " + quote_token(bone.name) + " has no 'direction'");
  if (!bone.has_length)
    return error(begin_line, "bone " + quote_token(bone.name) + " has no 'length'");
  if (!(bone.direction * bone.length).allFinite()) {
    return error(begin_line, "bone " + quote_token(bone.name) + ": direction * length overflows");
  }
  if (iequals(bone.name, "root")) {
    return error(bone.name_line, "a bone may not be called 'root' (the root is implicit)");
  }
  if (all_digits(bone.name) || is_keyword(bone.name)) {
    return error(bone.name_line, "bone name " + quote_token(bone.name) +
                                     " cannot be used in an AMC file, where a number starts a "
                                     "frame and ':' a keyword");
  }
  const auto inserted = bone_index_.emplace(bone.name, static_cast<int>(bones_.size()));
  if (!inserted.second) {
    return error(bone.name_line,
                 "duplicate bone name " + quote_token(bone.name) + " (first defined at line " +
                     std::to_string(bones_[inserted.first->second].name_line) + ")");
  }
  bones_.push_back(std::move(bone));
  return {};
}

Status AsfParser::parse_hierarchy(const TokenLine& header) {
  if (header.tokens.size() > 1) {
    return error(header.number, "':hierarchy' takes its lines after 'begin' on the next line");
  }
  TokenLine line;
  if (at_section_end()) {
    return error(scanner_.last_line(), "':hierarchy' must start with a 'begin' line");
  }
  scanner_.next(&line);
  if (!iequals(line.tokens[0], "begin") || line.tokens.size() != 1) {
    return error(line.number, "':hierarchy' must start with a 'begin' line");
  }
  const long begin_line = line.number;
  while (true) {
    if (at_section_end()) {
      return error(
          scanner_.peek() ? scanner_.peek()->number : scanner_.last_line(),
          ":hierarchy block opened at line " + std::to_string(begin_line) + " has no 'end'");
    }
    scanner_.next(&line);
    if (iequals(line.tokens[0], "end")) {
      if (line.tokens.size() != 1) return error(line.number, "text after 'end'");
      return {};
    }
    int parent = -1;
    if (line.tokens[0] != "root") {
      const auto it = bone_index_.find(std::string(line.tokens[0]));
      if (it == bone_index_.end()) {
        return error(line.number, "unknown bone " + quote_token(line.tokens[0]) + " in :hierarchy");
      }
      parent = it->second;
    }
    for (size_t i = 1; i < line.tokens.size(); ++i) {
      if (line.tokens[i] == "root") {
        return error(line.number, "'root' cannot be the child of a bone");
      }
      const auto it = bone_index_.find(std::string(line.tokens[i]));
      if (it == bone_index_.end()) {
        return error(line.number, "unknown bone " + quote_token(line.tokens[i]) + " in :hierarchy");
      }
      BoneDef& child = bones_[it->second];
      if (it->second == parent) {
        return error(line.number, "bone " + quote_token(child.name) + " is its own parent");
      }
      if (child.parent_line != 0) {
        return error(line.number, "bone " + quote_token(child.name) +
                                      " already has a parent (line " +
                                      std::to_string(child.parent_line) + ")");
      }
      child.parent = parent;
      child.parent_line = line.number;
      (parent >= 0 ? bones_[parent].children : root_children_).push_back(it->second);
    }
  }
}

Result<AsfSkeleton> AsfParser::build() {
  const double angle_scale = degrees_ ? kDegreesToRadians : 1.0;
  auto to_channels = [](std::vector<ChannelType> dofs) {
    std::reverse(dofs.begin(), dofs.end());
    return dofs;
  };
  auto convert_limits = [&](const BoneDef& bone) {
    std::vector<AsfBoneLimit> out = bone.limits;
    for (size_t i = 0; i < out.size(); ++i) {
      if (is_rotation(bone.dofs[i])) {
        out[i].min *= angle_scale;
        out[i].max *= angle_scale;
      }
    }
    return out;
  };

  AsfSkeleton result;
  result.angles_in_degrees = degrees_;
  Skeleton& skeleton = result.skeleton;
  skeleton.name = name_;
  skeleton.metres_per_unit = kMetresPerInch / length_unit_;

  int column = 0;
  auto add_joint = [&](Joint joint) {
    joint.first_channel = column;
    column += static_cast<int>(joint.channels.size());
    skeleton.joints.push_back(std::move(joint));
    return skeleton.num_joints() - 1;
  };

  Joint root;
  root.name = "root";
  root.offset = root_position_;
  root.axis = fixed_axes_rotation(root_orientation_ * angle_scale, root_axis_order_);
  root.channels = to_channels(root_order_);
  add_joint(std::move(root));
  result.limits.emplace_back();

  // Depth-first from the root, children in :hierarchy order. Stack entries: (bone, parent joint).
  std::vector<std::pair<int, int>> stack;
  for (auto it = root_children_.rbegin(); it != root_children_.rend(); ++it) {
    stack.emplace_back(*it, 0);
  }
  std::vector<bool> placed(bones_.size(), false);
  while (!stack.empty()) {
    const auto [b, parent_joint] = stack.back();
    stack.pop_back();
    const BoneDef& bone = bones_[b];
    placed[b] = true;
    Joint joint;
    joint.name = bone.name;
    joint.parent = parent_joint;
    if (bone.parent >= 0) joint.offset = bones_[bone.parent].direction * bones_[bone.parent].length;
    joint.axis = fixed_axes_rotation(bone.axis_angles * angle_scale, bone.axis_order);
    joint.channels = to_channels(bone.dofs);
    const int index = add_joint(std::move(joint));
    result.limits.push_back(convert_limits(bone));
    if (bone.children.empty()) {
      Joint tip;
      tip.name = bone.name + "_end";
      tip.parent = index;
      tip.offset = bone.direction * bone.length;
      tip.end_site = true;
      add_joint(std::move(tip));
      result.limits.emplace_back();
    }
    for (auto it = bone.children.rbegin(); it != bone.children.rend(); ++it) {
      stack.emplace_back(*it, index);
    }
  }
  for (size_t b = 0; b < bones_.size(); ++b) {
    if (!placed[b]) {
      return error(bones_[b].name_line, "bone " + quote_token(bones_[b].name) +
                                            " is not connected to the root in :hierarchy");
    }
  }
  MOTIONDB_TRY_STATUS(skeleton.validate(source_));
  return result;
}

// ---------------------------------------------------------------------------------------------
// AMC

struct AmcBone {
  int joint = 0;
  int first_channel = 0;
  int count = 0;
};

class AmcParser {
 public:
  AmcParser(std::string_view text, std::string_view source, const AsfSkeleton& asf,
            const AsfLimits& limits)
      // The longest valid AMC line is a bone name and its at most 6 values.
      : text_(text), scanner_(text, kMaxAmcTokens), source_(source), asf_(asf), limits_(limits) {}

  Result<Motion> run(double frame_time);

 private:
  Error error(long line, std::string what, ErrorCode code = ErrorCode::kInvalidInput) const {
    return error_at(code, source_, line, std::move(what));
  }
  void index_skeleton();
  Status reserve_rows(std::string_view text);
  Status start_frame(const TokenLine& line);
  Status finish_frame(long line);
  Status read_bone(const TokenLine& line);

  std::string_view text_;
  Scanner scanner_;
  std::string_view source_;
  const AsfSkeleton& asf_;
  AsfLimits limits_;

  std::unordered_map<std::string_view, AmcBone> bones_;
  std::vector<double> rest_row_;  // channel values of an absent bone: 0 rotation, offset position
  std::vector<double> data_;      // frames x channels, row-major
  std::vector<long> seen_in_frame_;  // per joint: frame count when last given, for duplicates
  long frames_ = 0;
  long long frame_number_ = 0;
  long frame_line_ = 0;
  int num_channels_ = 0;
  bool degrees_ = true;
  bool fully_specified_ = false;
  bool seen_angle_keyword_ = false;
};

void AmcParser::index_skeleton() {
  const Skeleton& skeleton = asf_.skeleton;
  num_channels_ = skeleton.num_channels();
  rest_row_.assign(static_cast<size_t>(num_channels_), 0.0);
  seen_in_frame_.assign(static_cast<size_t>(skeleton.num_joints()), 0);
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Joint& joint = skeleton.joints[j];
    if (joint.end_site) continue;
    bones_.emplace(joint.name,
                   AmcBone{j, joint.first_channel, static_cast<int>(joint.channels.size())});
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (!is_rotation(joint.channels[c])) {
        rest_row_[joint.first_channel + c] = joint.offset[channel_axis(joint.channels[c])];
      }
    }
  }
}

// Counts the frame number lines (first word all digits, as in run()) before anything is
// allocated: a bone absent from a frame is at rest, so a few bytes of text ("17\n") cost a whole
// row of the channel matrix, and frames x channels must stay within AsfLimits::max_values.
Status AmcParser::reserve_rows(std::string_view text) {
  long long frames = 0;
  long line = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    ++line;
    size_t i = pos;
    while (i < end && is_space(text[i])) ++i;
    const size_t start = i;
    while (i < end && !is_space(text[i]) && text[i] != '#' && text[i] != '(' && text[i] != ')') {
      ++i;
    }
    pos = end + 1;
    if (!all_digits(text.substr(start, i - start))) continue;
    ++frames;
    if (frames * num_channels_ > limits_.max_values) {
      return error(line,
                   "frame line " + std::to_string(frames) + " makes " +
                       std::to_string(frames * num_channels_) + " channel values (" +
                       std::to_string(num_channels_) +
                       " channels per frame), more than the limit of " +
                       std::to_string(limits_.max_values) + " (AsfLimits::max_values)",
                   ErrorCode::kLimitExceeded);
    }
  }
  data_.reserve(static_cast<size_t>(frames * num_channels_));
  return {};
}

Status AmcParser::start_frame(const TokenLine& line) {
  if (line.tokens.size() != 1) {
    return error(line.number, "a frame number line must hold only the number, got " +
                                  std::to_string(line.tokens.size()) + " tokens");
  }
  long long number = 0;
  const std::string_view token = line.tokens[0];
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), number);
  if (ec != std::errc() || ptr != token.data() + token.size() || number > limits_.max_frames) {
    return error(line.number,
                 "frame number " + quote_token(token) + " is beyond the limit of " +
                     std::to_string(limits_.max_frames) + " frames",
                 ErrorCode::kLimitExceeded);
  }
  if (frames_ > 0) {
    MOTIONDB_TRY_STATUS(finish_frame(line.number));
    if (number != frame_number_ + 1) {
      return error(line.number, "frame number " + std::to_string(number) + " does not follow " +
                                    std::to_string(frame_number_) +
                                    " (frame numbers must count up by one)");
    }
  }
  if (frames_ >= limits_.max_frames) {
    return error(line.number, "more than " + std::to_string(limits_.max_frames) + " frames",
                 ErrorCode::kLimitExceeded);
  }
  frame_number_ = number;
  frame_line_ = line.number;
  ++frames_;
  data_.insert(data_.end(), rest_row_.begin(), rest_row_.end());
  return {};
}

// A :FULLY-SPECIFIED file must give every bone that has dofs in every frame; a frame that lacks
// one is most likely a truncated file, not a rest pose.
Status AmcParser::finish_frame(long line) {
  if (!fully_specified_) return {};
  for (int j = 0; j < asf_.skeleton.num_joints(); ++j) {
    const Joint& joint = asf_.skeleton.joints[j];
    if (joint.end_site || joint.channels.empty()) continue;
    if (seen_in_frame_[j] != frames_) {
      return error(line, "frame " + std::to_string(frame_number_) + " (line " +
                             std::to_string(frame_line_) + ") lacks bone " +
                             quote_token(joint.name) + " although the file is :FULLY-SPECIFIED");
    }
  }
  return {};
}

Status AmcParser::read_bone(const TokenLine& line) {
  const std::string_view name = line.tokens[0];
  if (frames_ == 0) {
    return error(line.number, "bone data " + quote_token(name) + " before the first frame number");
  }
  const auto it = bones_.find(name);
  if (it == bones_.end()) {
    return error(line.number, "unknown bone " + quote_token(name) + " (not in the ASF skeleton)");
  }
  const AmcBone& bone = it->second;
  if (seen_in_frame_[bone.joint] == frames_) {
    return error(line.number, "bone " + quote_token(name) + " appears twice in frame " +
                                  std::to_string(frame_number_) +
                                  " (a frame number line may be missing)");
  }
  seen_in_frame_[bone.joint] = frames_;
  const size_t given = line.tokens.size() - 1;
  if (given != static_cast<size_t>(bone.count)) {
    return error(line.number, "bone " + quote_token(name) + " has " + std::to_string(given) +
                                  " value(s), the ASF declares " + std::to_string(bone.count) +
                                  " dof(s)");
  }
  const Joint& joint = asf_.skeleton.joints[bone.joint];
  double* row = data_.data() + static_cast<size_t>(frames_ - 1) * num_channels_;
  for (int k = 0; k < bone.count; ++k) {
    double value = 0.0;
    if (!parse_finite(line.tokens[1 + k], &value)) {
      return error(line.number, "bone " + quote_token(name) + ": value " + std::to_string(k + 1) +
                                    " is not a finite number: " + quote_token(line.tokens[1 + k]));
    }
    const int c = bone.count - 1 - k;  // channels are the dofs reversed (see top of file)
    const ChannelType type = joint.channels[c];
    double stored = 0.0;
    if (is_rotation(type)) {
      stored = degrees_ ? value * kDegreesToRadians : value;
    } else {
      stored = joint.offset[channel_axis(type)] + value;
    }
    if (!std::isfinite(stored)) {
      return error(line.number,
                   "bone " + quote_token(name) + ": value " + std::to_string(k + 1) + " overflows");
    }
    row[bone.first_channel + c] = stored;
  }
  return {};
}

Result<Motion> AmcParser::run(double frame_time) {
  if (!(frame_time > 0.0) || !std::isfinite(frame_time)) {
    return error(1, "frame time must be a positive number of seconds");
  }
  MOTIONDB_TRY_STATUS(asf_.skeleton.validate(source_));
  index_skeleton();
  MOTIONDB_TRY_STATUS(reserve_rows(text_));
  degrees_ = asf_.angles_in_degrees;

  TokenLine line;
  while (scanner_.next(&line)) {
    MOTIONDB_TRY_STATUS(check_line_lengths(scanner_, source_));
    const std::string_view first = line.tokens[0];
    if (is_keyword(first)) {
      const bool known = iequals(first, ":FULLY-SPECIFIED") || iequals(first, ":DEGREES") ||
                         iequals(first, ":RADIANS");
      if (!known) {
        return error(line.number, "unknown AMC keyword " + quote_token(first),
                     ErrorCode::kUnsupported);
      }
      if (frames_ > 0) return error(line.number, quote_token(first) + " after the first frame");
      if (line.tokens.size() != 1) return error(line.number, "text after " + quote_token(first));
      if (iequals(first, ":FULLY-SPECIFIED")) {
        fully_specified_ = true;
      } else {
        const bool degrees = iequals(first, ":DEGREES");
        if (seen_angle_keyword_ && degrees != degrees_) {
          return error(line.number, "both :DEGREES and :RADIANS given");
        }
        seen_angle_keyword_ = true;
        degrees_ = degrees;
      }
    } else if (all_digits(first)) {
      MOTIONDB_TRY_STATUS(start_frame(line));
    } else {
      MOTIONDB_TRY_STATUS(read_bone(line));
    }
  }
  if (frames_ == 0) return error(scanner_.last_line(), "no frames");
  MOTIONDB_TRY_STATUS(finish_frame(scanner_.last_line()));

  Motion motion;
  motion.skeleton = asf_.skeleton;
  motion.frame_time = frame_time;
  motion.channels = Eigen::Map<const ChannelMatrix>(data_.data(), frames_, num_channels_);
  return motion;
}

// Reads a whole file into memory.
Result<std::string> read_text(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return Error(ErrorCode::kNotFound, path.string(), "no such file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(ErrorCode::kIoError, path.string(), "cannot open for reading");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Error(ErrorCode::kIoError, path.string(), "read failed");
  return text;
}

// Allocation failure and other library exceptions become Errors at this boundary.
template <class F>
auto guarded(std::string_view source, F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, std::string(source), "out of memory");
  } catch (const std::exception& e) {
    return Error(ErrorCode::kInternal, std::string(source), e.what());
  }
}

}  // namespace

Result<AsfSkeleton> parse_asf(std::string_view text, std::string_view source_name,
                              const AsfLimits& limits) {
  return guarded(source_name, [&] { return AsfParser(text, source_name, limits).run(); });
}

Result<AsfSkeleton> read_asf(const std::filesystem::path& path, const AsfLimits& limits) {
  return guarded(path.string(), [&]() -> Result<AsfSkeleton> {
    MOTIONDB_TRY(const std::string text, read_text(path));
    return parse_asf(text, path.string(), limits);
  });
}

Result<Motion> parse_amc(std::string_view text, std::string_view source_name,
                         const AsfSkeleton& skeleton, double frame_time, const AsfLimits& limits) {
  return guarded(source_name,
                 [&] { return AmcParser(text, source_name, skeleton, limits).run(frame_time); });
}

Result<Motion> read_amc(const std::filesystem::path& path, const AsfSkeleton& skeleton,
                        double frame_time, const AsfLimits& limits) {
  return guarded(path.string(), [&]() -> Result<Motion> {
    MOTIONDB_TRY(const std::string text, read_text(path));
    return parse_amc(text, path.string(), skeleton, frame_time, limits);
  });
}

}  // namespace motiondb
