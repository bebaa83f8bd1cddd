// Private to libmotiondb: what the Acclaim ASF reader (asf.cc) and AMC reader (amc.cc) share —
// the line scanner and tokenizer, number and keyword helpers, error positions, the rotation-order
// helpers, whole-file reading and the exception guard. Inline: the AMC frame loop runs through it.
#ifndef MOTIONDB_SRC_ASF_AMC_LEXER_H_
#define MOTIONDB_SRC_ASF_AMC_LEXER_H_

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

#include "motiondb/asf_amc.h"
#include "motiondb/error.h"

namespace motiondb::asf_amc_lexer {

inline constexpr double kDegreesToRadians = 3.14159265358979323846 / 180.0;
inline constexpr double kMetresPerInch = 0.0254;
inline constexpr size_t kMaxTokenInMessage = 48;
inline constexpr size_t kMaxAmcTokens = 64;

// ---------------------------------------------------------------------------------------------
// Scanning

struct TokenLine {
  long number = 0;
  std::vector<std::string_view> tokens;
};

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// Splits a line into at most max_tokens tokens; returns false if it holds more (the rest is not
// looked at, so a line of millions of words costs no more than max_tokens string_views).
inline bool tokenize(std::string_view line, std::vector<std::string_view>* tokens,
                     size_t max_tokens) {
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
inline std::string quote_token(std::string_view token) {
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

inline bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const char x = static_cast<char>(std::tolower(static_cast<unsigned char>(a[i])));
    const char y = static_cast<char>(std::tolower(static_cast<unsigned char>(b[i])));
    if (x != y) return false;
  }
  return true;
}

inline bool is_keyword(std::string_view token) { return !token.empty() && token[0] == ':'; }

// Parses a whole token as a double (leading '+' allowed). Infinities parse; NaN and out-of-range
// values do not.
inline bool parse_number(std::string_view token, double* value) {
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  if (token.empty() || token[0] == '+') return false;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end && !std::isnan(*value);
}

inline bool parse_finite(std::string_view token, double* value) {
  return parse_number(token, value) && std::isfinite(*value);
}

inline bool all_digits(std::string_view token) {
  if (token.empty()) return false;
  for (char c : token) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

inline Error error_at(ErrorCode code, std::string_view source, long line, std::string what) {
  return Error(code, at_line(source, line), std::move(what));
}

// Fails if the scanner has cut a line (see Scanner).
inline Status check_line_lengths(const Scanner& scanner, std::string_view source) {
  if (scanner.overlong_line() == 0) return {};
  return error_at(ErrorCode::kLimitExceeded, source, scanner.overlong_line(),
                  "more than " + std::to_string(scanner.max_tokens()) +
                      " words on one line; no valid line is that long");
}

// Rotation about the fixed axes in `order`, first letter applied first: for "XYZ",
// Rz(angles[2]) Ry(angles[1]) Rx(angles[0]); angles[i] goes with order[i].
inline Eigen::Quaterniond fixed_axes_rotation(const Eigen::Vector3d& angles,
                                              std::string_view order) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 3; ++i) {
    const int axis = order[i] - 'X';
    q = Eigen::Quaterniond(Eigen::AngleAxisd(angles[i], Eigen::Vector3d::Unit(axis))) * q;
  }
  return q.normalized();
}

// "XYZ", "zxy", ...: a permutation of X, Y, Z; returns the upper-case form or "".
inline std::string axis_order(std::string_view token) {
  if (token.size() != 3) return "";
  std::string out;
  for (char c : token) {
    const char upper = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (upper < 'X' || upper > 'Z' || out.find(upper) != std::string::npos) return "";
    out += upper;
  }
  return out;
}

// Reads a whole file into memory.
inline Result<std::string> read_text(const std::filesystem::path& path) {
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

}  // namespace motiondb::asf_amc_lexer

#endif  // MOTIONDB_SRC_ASF_AMC_LEXER_H_
