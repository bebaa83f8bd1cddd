#include "motiondb/error.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <string>

namespace motiondb {
namespace {

Result<int> half(int x) {
  if (x % 2 != 0) return Error(ErrorCode::kInvalidInput, "half", std::to_string(x) + " is odd");
  return x / 2;
}

Result<int> quarter(int x) {
  MOTIONDB_TRY(const int h, half(x));
  MOTIONDB_TRY(const int q, half(h));
  return q;
}

Status check_even(int x) {
  MOTIONDB_TRY_STATUS(half(x).ok() ? Status() : Status(half(x).error()));
  return {};
}

TEST_CASE("Error prints as where: what", "[error]") {
  const Error error(ErrorCode::kCorrupt, "a.bvh:3", "bad number");
  CHECK(error.to_string() == "a.bvh:3: bad number");
  CHECK(error.code() == ErrorCode::kCorrupt);
  CHECK(Error(ErrorCode::kIoError, "", "disk full").to_string() == "disk full");
  CHECK(std::string(error_code_name(ErrorCode::kStale)) == "stale");
  CHECK(at_line("walk.bvh", 212) == "walk.bvh:212");
}

TEST_CASE("MOTIONDB_TRY propagates the first error and unwraps values", "[error]") {
  REQUIRE(quarter(8).ok());
  CHECK(quarter(8).value() == 2);
  const Result<int> failed = quarter(6);
  REQUIRE_FALSE(failed.ok());
  CHECK(failed.error().to_string() == "half: 3 is odd");
  CHECK(check_even(4).ok());
  REQUIRE_FALSE(check_even(5).ok());
  CHECK(check_even(5).error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("issue 24: Error::to_string is one line whatever the file name holds", "[error]") {
  const Error error(ErrorCode::kInvalidInput, "odd\nname\r.bvh", "bad\tvalue \x1b[31m");
  CHECK(error.to_string() == "odd\\nname\\r.bvh: bad\\tvalue \\x1b[31m");
  CHECK(error.where() == "odd\nname\r.bvh");  // the fields keep their bytes
  CHECK(Error(ErrorCode::kIoError, "", std::string("nul\0byte", 8)).to_string() == "nul\\x00byte");
  CHECK(Error(ErrorCode::kIoError, "caf\xc3\xa9.bvh", "ok").to_string() == "caf\xc3\xa9.bvh: ok");
}

TEST_CASE("number_text spells the shortest round-trip form", "[error]") {
  CHECK(number_text(0.005) == "0.005");
  CHECK(number_text(2e-5) == "2e-05");
  CHECK(number_text(1e300) == "1e+300");
  CHECK(number_text(120.0) == "120");
  CHECK(number_text(-0.25) == "-0.25");
  CHECK(number_text(std::nan("")) == "nan");
  CHECK(number_text(-HUGE_VAL) == "-inf");
  const double third = 1.0 / 3.0;
  CHECK(std::stod(number_text(third)) == third);
}

}  // namespace
}  // namespace motiondb
