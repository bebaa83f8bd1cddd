// Private helpers for the versioned little-endian blobs of rbm.cc and metric.cc: byte_codec's
// writer and reader (fixed-width fields, explicit byte order, doubles as their IEEE-754 bit
// patterns, so the blobs are identical on every host) and the SHA-256 trailer both formats end
// with.
#ifndef MOTIONDB_SRC_LEARNING_CODEC_H_
#define MOTIONDB_SRC_LEARNING_CODEC_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "byte_codec.h"
#include "motiondb/sha256.h"

namespace motiondb::learning_codec {

constexpr std::size_t kDigestBytes = 32;

using ByteReader = byte_codec::ByteReader;

// byte_codec's writer, finished by the SHA-256 trailer both blob formats end with.
class ByteWriter : public byte_codec::ByteWriter {
 public:
  // Appends the SHA-256 of everything written so far and returns the finished blob.
  std::string finish_with_digest() {
    const Sha256Digest digest = sha256(data());
    bytes(std::string_view(reinterpret_cast<const char*>(digest.data()), digest.size()));
    return take();
  }
};

// True if the last 32 bytes of blob are the SHA-256 of the bytes before them.
inline bool digest_matches(std::string_view blob) {
  if (blob.size() < kDigestBytes) return false;
  const std::string_view body = blob.substr(0, blob.size() - kDigestBytes);
  const Sha256Digest digest = sha256(body);
  return std::memcmp(digest.data(), blob.data() + body.size(), kDigestBytes) == 0;
}

// What is wrong with the start of a blob (`a_kind`: "a metric", "an RBM") that must begin with
// magic and hold at least header_bytes plus the digest; empty if nothing is.
inline std::string blob_prefix_problem(std::string_view blob, std::string_view magic,
                                       std::size_t header_bytes, const std::string& a_kind) {
  const std::size_t prefix = std::min(blob.size(), magic.size());
  if (blob.substr(0, prefix) != magic.substr(0, prefix)) {
    return "bad magic (not " + a_kind + " blob)";
  }
  if (blob.size() < header_bytes + kDigestBytes) {
    return "truncated: " + std::to_string(blob.size()) + " bytes, the header alone needs " +
           std::to_string(header_bytes + kDigestBytes);
  }
  return {};
}

}  // namespace motiondb::learning_codec

#endif  // MOTIONDB_SRC_LEARNING_CODEC_H_
