#include "motiondb/error.h"

#include <charconv>
#include <cmath>
#include <string>

namespace motiondb {

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidInput:
      return "invalid input";
    case ErrorCode::kNotFound:
      return "not found";
    case ErrorCode::kIoError:
      return "I/O error";
    case ErrorCode::kCorrupt:
      return "corrupt";
    case ErrorCode::kStale:
      return "stale";
    case ErrorCode::kUnsupported:
      return "unsupported";
    case ErrorCode::kLimitExceeded:
      return "limit exceeded";
    case ErrorCode::kInternal:
      return "internal error";
  }
  return "unknown error";
}

namespace {

// Control bytes as C escapes: a file name with a newline must not split its message in two.
void append_one_line(std::string_view text, std::string* out) {
  static constexpr char kHex[] = "0123456789abcdef";
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte != 0x7f) {
      out->push_back(c);
    } else if (c == '\n') {
      out->append("\\n");
    } else if (c == '\r') {
      out->append("\\r");
    } else if (c == '\t') {
      out->append("\\t");
    } else {
      out->append({'\\', 'x', kHex[byte >> 4], kHex[byte & 15]});
    }
  }
}

}  // namespace

std::string Error::to_string() const {
  std::string out;
  out.reserve(where_.size() + what_.size() + 2);
  append_one_line(where_, &out);
  if (!where_.empty()) out += ": ";
  append_one_line(what_, &out);
  return out;
}

std::string at_line(std::string_view source, long line) {
  std::string out(source);
  out += ':';
  out += std::to_string(line);
  return out;
}

std::string number_text(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  return std::string(buffer, std::to_chars(buffer, buffer + sizeof buffer, value).ptr);
}

}  // namespace motiondb
