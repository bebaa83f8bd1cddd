// SHA-256 (FIPS 180-4) of byte strings: the identity of imported files (take.sha256), of skeleton
// structures (skeleton.sha256) and of the data an index header ties itself to. Streaming
// (Sha256::update ... finish) or one-shot (sha256()); digests print as 64 lower-case hex digits.
#ifndef MOTIONDB_SHA256_H_
#define MOTIONDB_SHA256_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "motiondb/error.h"

namespace motiondb {

using Sha256Digest = std::array<std::uint8_t, 32>;

// Incremental hasher. update() may be called any number of times with any split of the input; the
// digest depends only on the concatenated bytes. After finish() the object is reset and can hash
// a new message.
class Sha256 {
 public:
  // use_cpu_extensions: compress with the x86 SHA extensions (SHA-NI) where the CPU has them,
  // about 10x fewer instructions per byte than the portable code; false forces the portable code
  // (tests compare the two). The digest is the same either way.
  explicit Sha256(bool use_cpu_extensions = true);
  // Whether this CPU has the SHA extensions (and SSE4.1) this build can use.
  static bool cpu_extensions_available();

  void update(const void* data, std::size_t size);
  void update(std::string_view bytes) { update(bytes.data(), bytes.size()); }
  Sha256Digest finish();

 private:
  void reset();
  void compress(const std::uint8_t* blocks, std::size_t count);  // count blocks of 64 bytes

  bool use_extensions_ = false;

  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_;
  std::size_t buffered_ = 0;       // bytes in buffer_
  std::uint64_t total_bytes_ = 0;  // message length so far
};

Sha256Digest sha256(std::string_view bytes);

// 64 lower-case hex digits.
std::string to_hex(const Sha256Digest& digest);
// Parses 64 hex digits (either case); kInvalidInput otherwise.
Result<Sha256Digest> sha256_from_hex(std::string_view hex);

}  // namespace motiondb

#endif  // MOTIONDB_SHA256_H_
