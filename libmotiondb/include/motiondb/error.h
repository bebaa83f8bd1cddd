// Error and Result<T>: how every libmotiondb function that reads user-controlled input reports
// failure. An Error says what went wrong and where ("walk.bvh:212", "store.db: table take, id 4",
// "indices/phase_2.mdbidx"), and prints as "where: what". Nothing in libmotiondb lets an exception
// escape; exceptions from third-party code are caught where they are called and become Errors.
#ifndef MOTIONDB_ERROR_H_
#define MOTIONDB_ERROR_H_

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace motiondb {

enum class ErrorCode {
  kInvalidInput,   // malformed file, bad label, value out of range
  kNotFound,       // missing file, take, joint or index
  kIoError,        // read/write/rename failed
  kCorrupt,        // checksums or structure of our own files/store do not match
  kStale,          // an index or model no longer fits the store
  kUnsupported,    // a valid input this version cannot handle (e.g. a newer schema)
  kLimitExceeded,  // declared sizes beyond the library's limits
  kInternal,       // a third-party library failed unexpectedly
};

const char* error_code_name(ErrorCode code);

class [[nodiscard]] Error {
 public:
  Error(ErrorCode code, std::string where, std::string what)
      : code_(code), where_(std::move(where)), what_(std::move(what)) {}

  ErrorCode code() const { return code_; }
  const std::string& where() const { return where_; }
  const std::string& what() const { return what_; }
  // "where: what", or just "what" when where is empty; always one line: control bytes (a
  // newline in a file name, say) are written as C escapes ("\n", "\x1b").
  std::string to_string() const;

 private:
  ErrorCode code_;
  std::string where_;
  std::string what_;
};

// "source:line" helper for parsers.
std::string at_line(std::string_view source, long line);

// A number as messages spell it: the shortest text that reads back as the same double ("0.005",
// "2e-05", "1e+300"; "nan", "inf", "-inf").
std::string number_text(double value);

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Result(Error error) : state_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return state_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const T& value() const& {
    assert(ok());
    return std::get<0>(state_);
  }
  T& value() & {
    assert(ok());
    return std::get<0>(state_);
  }
  // By value, so that `for (auto& x : f().value())` on a temporary Result stays valid.
  T value() && {
    assert(ok());
    return std::get<0>(std::move(state_));
  }
  const Error& error() const {
    assert(!ok());
    return std::get<1>(state_);
  }

 private:
  std::variant<T, Error> state_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return !error_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Error& error() const {
    assert(!ok());
    return *error_;
  }

 private:
  std::optional<Error> error_;
};

using Status = Result<void>;

}  // namespace motiondb

#define MOTIONDB_CONCAT_INNER_(a, b) a##b
#define MOTIONDB_CONCAT_(a, b) MOTIONDB_CONCAT_INNER_(a, b)

// MOTIONDB_TRY(auto x, expr): evaluates expr (a Result<T>); returns its Error from the enclosing
// function on failure, else declares x with the value.
#define MOTIONDB_TRY(decl, expr)                              \
  auto MOTIONDB_CONCAT_(motiondb_try_, __LINE__) = (expr);    \
  if (!MOTIONDB_CONCAT_(motiondb_try_, __LINE__).ok())        \
    return MOTIONDB_CONCAT_(motiondb_try_, __LINE__).error(); \
  decl = std::move(MOTIONDB_CONCAT_(motiondb_try_, __LINE__)).value()

// MOTIONDB_TRY_STATUS(expr): evaluates expr (a Result<void>) and returns its Error on failure.
#define MOTIONDB_TRY_STATUS(expr)                                \
  do {                                                           \
    auto motiondb_status_ = (expr);                              \
    if (!motiondb_status_.ok()) return motiondb_status_.error(); \
  } while (0)

#endif  // MOTIONDB_ERROR_H_
