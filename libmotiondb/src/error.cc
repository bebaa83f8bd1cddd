#include "motiondb/error.h"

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

std::string Error::to_string() const {
  if (where_.empty()) return what_;
  return where_ + ": " + what_;
}

std::string at_line(std::string_view source, long line) {
  std::string out(source);
  out += ':';
  out += std::to_string(line);
  return out;
}

}  // namespace motiondb
