// Private helpers for the versioned little-endian blobs of rbm.cc and metric.cc: a writer that
// appends fixed-width fields, a reader that never reads past the end, and the SHA-256 trailer
// both formats end with. Byte order is explicit (shifts), so the blobs are identical on every
// host; doubles travel as their IEEE-754 bit patterns.
#ifndef MOTIONDB_SRC_LEARNING_CODEC_H_
#define MOTIONDB_SRC_LEARNING_CODEC_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "motiondb/sha256.h"

namespace motiondb::learning_codec {

constexpr std::size_t kDigestBytes = 32;

class ByteWriter {
 public:
  void bytes(std::string_view data) { out_.append(data.data(), data.size()); }
  void u32(std::uint32_t value) {
    for (int shift = 0; shift < 32; shift += 8) out_.push_back(static_cast<char>(value >> shift));
  }
  void u64(std::uint64_t value) {
    for (int shift = 0; shift < 64; shift += 8) out_.push_back(static_cast<char>(value >> shift));
  }
  void i64(std::int64_t value) { u64(static_cast<std::uint64_t>(value)); }
  void f64(double value) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    u64(bits);
  }
  // Appends the SHA-256 of everything written so far and returns the finished blob.
  std::string finish_with_digest() {
    const Sha256Digest digest = sha256(out_);
    out_.append(reinterpret_cast<const char*>(digest.data()), digest.size());
    return std::move(out_);
  }
  std::size_t size() const { return out_.size(); }

 private:
  std::string out_;
};

// Reads fields in order. Each read returns false (and leaves the output untouched) if fewer bytes
// remain than the field needs; callers check the total size first, so this is a second guard.
class ByteReader {
 public:
  explicit ByteReader(std::string_view data) : data_(data) {}

  bool bytes(std::size_t count, std::string_view* out) {
    if (remaining() < count) return false;
    *out = data_.substr(pos_, count);
    pos_ += count;
    return true;
  }
  bool u32(std::uint32_t* out) {
    if (remaining() < 4) return false;
    std::uint32_t value = 0;
    for (int i = 0; i < 4; ++i) value |= static_cast<std::uint32_t>(byte(pos_ + i)) << (8 * i);
    pos_ += 4;
    *out = value;
    return true;
  }
  bool u64(std::uint64_t* out) {
    if (remaining() < 8) return false;
    std::uint64_t value = 0;
    for (int i = 0; i < 8; ++i) value |= static_cast<std::uint64_t>(byte(pos_ + i)) << (8 * i);
    pos_ += 8;
    *out = value;
    return true;
  }
  bool i64(std::int64_t* out) {
    std::uint64_t bits = 0;
    if (!u64(&bits)) return false;
    *out = static_cast<std::int64_t>(bits);
    return true;
  }
  bool f64(double* out) {
    std::uint64_t bits = 0;
    if (!u64(&bits)) return false;
    std::memcpy(out, &bits, sizeof bits);
    return true;
  }
  std::size_t position() const { return pos_; }
  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  std::uint8_t byte(std::size_t at) const { return static_cast<std::uint8_t>(data_[at]); }

  std::string_view data_;
  std::size_t pos_ = 0;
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
