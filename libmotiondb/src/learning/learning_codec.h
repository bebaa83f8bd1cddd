// Private helpers for the versioned little-endian blobs of rbm.cc and metric.cc: byte_codec's
// writer and reader (fixed-width fields, explicit byte order, doubles as their IEEE-754 bit
// patterns, so the blobs are identical on every host), the SHA-256 trailer both formats end
// with, the checks both readers make, and how their messages print a double.
#ifndef MOTIONDB_SRC_LEARNING_CODEC_H_
#define MOTIONDB_SRC_LEARNING_CODEC_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "motiondb/error.h"
#include "motiondb/sha256.h"
#include "util/byte_codec.h"

namespace motiondb::learning_codec {

constexpr std::size_t kDigestBytes = 32;

using ByteReader = byte_codec::ByteReader;

// A double as the options checks and blob readers' messages print it: six significant digits.
inline std::string str(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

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

// The checks every blob reader (Rbm::deserialize, deserialize_metric) makes before it trusts the
// header's counts, and the errors they give: kCorrupt "<kind> blob: <what>" at `where`, and
// kUnsupported for a format version this library does not read.
class BlobChecks {
 public:
  // kind: "metric", "RBM"; a_kind: the same with its article ("a metric", "an RBM").
  BlobChecks(std::string_view blob, std::string_view where, std::string kind, std::string a_kind)
      : blob_(blob), where_(where), kind_(std::move(kind)), a_kind_(std::move(a_kind)) {}

  const std::string& where() const { return where_; }

  Error corrupt(const std::string& what) const {
    return Error(ErrorCode::kCorrupt, where_, kind_ + " blob: " + what);
  }

  // The blob begins with `magic` and holds at least header_bytes plus the digest.
  std::optional<Error> prefix(std::string_view magic, std::size_t header_bytes) const {
    const std::size_t prefix = std::min(blob_.size(), magic.size());
    if (blob_.substr(0, prefix) != magic.substr(0, prefix)) {
      return corrupt("bad magic (not " + a_kind_ + " blob)");
    }
    if (blob_.size() < header_bytes + kDigestBytes) {
      return corrupt("truncated: " + std::to_string(blob_.size()) +
                     " bytes, the header alone needs " +
                     std::to_string(header_bytes + kDigestBytes));
    }
    return std::nullopt;
  }

  // A reader of the blob just past its magic, when prefix(magic, header_bytes) finds no problem;
  // else that problem.
  Result<ByteReader> header_reader(std::string_view magic, std::size_t header_bytes) const {
    if (auto problem = prefix(magic, header_bytes)) return *problem;
    ByteReader in(blob_);
    std::string_view read_magic;
    (void)in.bytes(magic.size(), &read_magic);  // the prefix holds it
    return in;
  }

  // The error for a header that declares `version`, not `supported`: a damaged blob (digest
  // mismatch) is corrupt; an intact one was written by another version of the library.
  Error unsupported_version(std::uint32_t version, std::uint32_t supported) const {
    if (!digest_matches(blob_)) return corrupt("digest mismatch");
    return Error(ErrorCode::kUnsupported, where_,
                 kind_ + " blob format version " + std::to_string(version) +
                     ", this library reads " + std::to_string(supported) +
                     "; retrain with `motiondb index`");
  }

  // The blob is exactly the `expected` bytes its header declares, digest included, and the
  // digest matches.
  std::optional<Error> declared_size(std::uint64_t expected) const {
    if (blob_.size() < expected) {
      return corrupt("truncated: " + std::to_string(blob_.size()) + " bytes, the header declares " +
                     std::to_string(expected));
    }
    if (blob_.size() > expected) {
      return corrupt(std::to_string(blob_.size() - expected) + " trailing bytes after " +
                     std::to_string(expected));
    }
    if (!digest_matches(blob_)) return corrupt("digest mismatch");
    return std::nullopt;
  }

 private:
  std::string_view blob_;
  std::string where_;
  std::string kind_;
  std::string a_kind_;
};

}  // namespace motiondb::learning_codec

#endif  // MOTIONDB_SRC_LEARNING_CODEC_H_
