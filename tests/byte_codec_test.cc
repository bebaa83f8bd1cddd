#include "../libmotiondb/src/util/byte_codec.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace motiondb {
namespace {

using byte_codec::ByteReader;
using byte_codec::ByteWriter;

std::string bytes_of(std::initializer_list<unsigned> values) {
  std::string out;
  for (unsigned v : values) out.push_back(static_cast<char>(v));
  return out;
}

TEST_CASE("ByteWriter writes fixed-width fields least significant byte first", "[byte_codec]") {
  ByteWriter w("T");
  w.u8(0xAB);
  w.u32(0x01020304u);
  w.i32(-2);
  w.u64(0x0102030405060708ull);
  w.i64(-1);
  w.f64(1.0);  // 0x3FF0000000000000
  w.string("hi");
  CHECK(w.data() ==
        "T" + bytes_of({0xAB, 4, 3, 2, 1,    0xFE, 0xFF, 0xFF, 0xFF, 8,    7,    6,    5,
                        4,    3, 2, 1, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0,
                        0,    0, 0, 0, 0,    0xF0, 0x3F, 2,    0,    0,    0,    'h',  'i'}));
  CHECK(w.size() == 40);
  const std::string taken = w.take();
  CHECK(taken.size() == 40);
  CHECK(w.size() == 0);
}

TEST_CASE("ByteReader reads back what ByteWriter wrote", "[byte_codec]") {
  ByteWriter w;
  w.u32(0xDEADBEEFu);
  w.u64(std::numeric_limits<std::uint64_t>::max());
  w.i64(std::numeric_limits<std::int64_t>::min());
  w.f64(-0.0);
  w.f64(std::numeric_limits<double>::infinity());
  w.bytes("tail");
  const std::string blob = w.take();
  ByteReader r(blob);
  std::uint32_t a = 0;
  std::uint64_t b = 0;
  std::int64_t c = 0;
  double d = 1, e = 0;
  std::string_view tail;
  REQUIRE(r.u32(&a));
  REQUIRE(r.u64(&b));
  REQUIRE(r.i64(&c));
  REQUIRE(r.f64(&d));
  REQUIRE(r.f64(&e));
  CHECK(r.position() == 36);
  REQUIRE(r.bytes(4, &tail));
  CHECK(a == 0xDEADBEEFu);
  CHECK(b == std::numeric_limits<std::uint64_t>::max());
  CHECK(c == std::numeric_limits<std::int64_t>::min());
  CHECK(d == 0.0);
  CHECK(std::signbit(d));
  CHECK(e == std::numeric_limits<double>::infinity());
  CHECK(tail == "tail");
  CHECK(r.remaining() == 0);
}

TEST_CASE("ByteReader refuses to read past the end and leaves the output untouched",
          "[byte_codec]") {
  const std::string blob = bytes_of({1, 2, 3, 4, 5, 6, 7});
  ByteReader r(blob);
  std::uint64_t wide = 42;
  CHECK_FALSE(r.u64(&wide));
  CHECK(wide == 42);
  std::uint32_t narrow = 0;
  REQUIRE(r.u32(&narrow));
  CHECK(narrow == 0x04030201u);
  CHECK_FALSE(r.u32(&narrow));
  CHECK(narrow == 0x04030201u);
  std::string_view rest;
  CHECK_FALSE(r.bytes(4, &rest));
  REQUIRE(r.bytes(3, &rest));
  CHECK(rest == bytes_of({5, 6, 7}));
  double value = 3.5;
  CHECK_FALSE(r.f64(&value));
  CHECK(value == 3.5);
}

TEST_CASE("offset accessors put and get fields at a byte offset", "[byte_codec]") {
  std::string buffer(24, '\0');
  byte_codec::put_u32_at(&buffer, 1, 0x0A0B0C0Du);
  byte_codec::put_u64_at(&buffer, 8, 0x1122334455667788ull);
  byte_codec::put_f64_at(&buffer, 16, -2.5);
  CHECK(buffer.substr(0, 6) == bytes_of({0, 0x0D, 0x0C, 0x0B, 0x0A, 0}));
  CHECK(buffer.substr(8, 8) == bytes_of({0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11}));
  CHECK(byte_codec::get_u32_at(buffer, 1) == 0x0A0B0C0Du);
  CHECK(byte_codec::get_u64_at(buffer, 8) == 0x1122334455667788ull);
  CHECK(byte_codec::get_f64_at(buffer, 16) == -2.5);
  const char digest[3] = {'x', 'y', 'z'};
  byte_codec::put_bytes_at(&buffer, 5, digest, sizeof digest);
  char back[3] = {};
  byte_codec::get_bytes_at(buffer, 5, back, sizeof back);
  CHECK(std::string(back, 3) == "xyz");
}

TEST_CASE("stream and offset encodings agree", "[byte_codec]") {
  const std::uint64_t seed = GENERATE(1ull, 0x8000000000000000ull, 0x0123456789ABCDEFull);
  INFO("value " << seed);
  ByteWriter w;
  w.u64(seed);
  w.u32(static_cast<std::uint32_t>(seed >> 7));
  const std::string streamed = w.take();
  std::string placed(12, '\0');
  byte_codec::put_u64_at(&placed, 0, seed);
  byte_codec::put_u32_at(&placed, 8, static_cast<std::uint32_t>(seed >> 7));
  CHECK(streamed == placed);
}

}  // namespace
}  // namespace motiondb
