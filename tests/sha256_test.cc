#include "motiondb/sha256.h"

#include <catch2/catch.hpp>
#include <cctype>
#include <string>

namespace {

using motiondb::sha256;
using motiondb::sha256_from_hex;
using motiondb::to_hex;

// Bytes (i * 7 + 3) mod 256, i = 0..n-1.
std::string pattern_bytes(int n) {
  std::string bytes(static_cast<std::size_t>(n), '\0');
  for (int i = 0; i < n; ++i)
    bytes[static_cast<std::size_t>(i)] = static_cast<char>((i * 7 + 3) % 256);
  return bytes;
}

}  // namespace

TEST_CASE("sha256 matches the FIPS 180-2 appendix B vectors", "[sha256]") {
  CHECK(to_hex(sha256("abc")) ==
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(to_hex(sha256("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")) ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  CHECK(to_hex(sha256(std::string(1000000, 'a'))) ==
        "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST_CASE("sha256 of the empty message", "[sha256]") {
  CHECK(to_hex(sha256("")) == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST_CASE("sha256 pads correctly around the 56- and 64-byte block boundaries", "[sha256]") {
  // Reference digests computed with Python's hashlib (an independent implementation).
  const std::pair<int, const char*> vectors[] = {
      {55, "e7313d333c272e639f790978283f9eb392e843d0f29b7016828bb1daa4aac70b"},
      {56, "4324d65f3c103567f5589c710bc08f8523f929a9272e3af36fc968e52abc6c27"},
      {57, "35df609437dcfea3279283ab79fd554e2bf78f8f7ae2de532d8ee300b09e8f73"},
      {63, "81c80242132f230c3bd41b3e63bbcff16107339549214a99614ff26664625055"},
      {64, "39e3d7b6b5d075d37d053ad89b24b41bef4f3c29760c84447cab3f3be1882241"},
      {65, "aacca6ff74fdbb296d165a45cecfa04e5127bc008770fbbdd48006f2d2fae95e"},
      {119, "9ce7368e4daf32341631b492e80359dc9f594b48453cd0dd5bf0b19279cc177e"},
      {120, "7836b787757e95e58b3ca5aec90b1b004e8deba1e50e9675af9cabf1a13a04b5"},
      {128, "d2742f1f4ac6bb7ca2b239ee18402ba8b3f9f8e652d2a72973c2b9ba11c08cf6"},
  };
  for (const auto& [length, expected] : vectors) {
    INFO("length " << length);
    CHECK(to_hex(sha256(pattern_bytes(length))) == expected);
  }
}

TEST_CASE("Sha256::update gives the same digest for every split of the input", "[sha256]") {
  const std::string message = pattern_bytes(300);
  const std::string whole = to_hex(sha256(message));
  motiondb::Sha256 hasher;
  for (std::size_t cut = 0; cut <= message.size(); cut += 7) {
    for (std::size_t second = cut; second <= message.size(); second += 61) {
      hasher.update(message.substr(0, cut));
      hasher.update(message.substr(cut, second - cut));
      hasher.update(message.substr(second));
      INFO("cuts at " << cut << ", " << second);
      REQUIRE(to_hex(hasher.finish()) == whole);  // finish() also resets for the next round
    }
  }
  // Byte by byte.
  for (char c : message) hasher.update(&c, 1);
  CHECK(to_hex(hasher.finish()) == whole);
}

TEST_CASE("sha256 of different messages differ", "[sha256]") {
  CHECK(sha256("abc") != sha256("abd"));
  CHECK(sha256(std::string(1, '\0')) != sha256(""));
}

TEST_CASE("sha256_from_hex parses what to_hex prints and rejects the rest", "[sha256]") {
  const motiondb::Sha256Digest digest = sha256("round trip");
  const auto parsed = sha256_from_hex(to_hex(digest));
  REQUIRE(parsed.ok());
  CHECK(parsed.value() == digest);

  std::string upper = to_hex(digest);
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  const auto parsed_upper = sha256_from_hex(upper);
  REQUIRE(parsed_upper.ok());
  CHECK(parsed_upper.value() == digest);

  const auto short_hex = sha256_from_hex("abcd");
  REQUIRE_FALSE(short_hex.ok());
  CHECK_THAT(short_hex.error().what(), Catch::Contains("64 hex digits, got 4"));

  std::string bad = to_hex(digest);
  bad[10] = 'g';
  const auto not_hex = sha256_from_hex(bad);
  REQUIRE_FALSE(not_hex.ok());
  CHECK_THAT(not_hex.error().what(), Catch::Contains("position 10"));
}

TEST_CASE("Sha256 with and without the CPU's SHA extensions gives the same digests", "[sha256]") {
  // The FIPS and hashlib vectors above run through the default (extensions where available);
  // this pins the portable code to the same answers, at lengths around every block boundary
  // and in bulk.
  INFO("SHA extensions available: " << motiondb::Sha256::cpu_extensions_available());
  for (int length = 0; length <= 1100; length += (length < 200 ? 1 : 37)) {
    const std::string message = pattern_bytes(length);
    motiondb::Sha256 fast;
    motiondb::Sha256 portable(/*use_cpu_extensions=*/false);
    fast.update(message);
    portable.update(message);
    INFO("length " << length);
    REQUIRE(to_hex(fast.finish()) == to_hex(portable.finish()));
  }
  motiondb::Sha256 portable(false);
  portable.update(std::string(1000000, 'a'));
  CHECK(to_hex(portable.finish()) ==
        "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}
