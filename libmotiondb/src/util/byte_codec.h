// Private to libmotiondb: the one little-endian byte codec (LevelDB's util/coding.h). Every
// fixed-width field the library puts into a file, a blob or a hash input goes through here, so the
// bytes are the same on every host: integers by shifts, doubles as their IEEE-754 bit patterns.
//  - Offset accessors read and write a field at a byte offset of a buffer the caller has sized
//    (the .mdbidx header's fixed layout). They do not check bounds: the caller has.
//  - ByteWriter appends fields in order; ByteReader reads them in order and never reads past the
//    end (each read returns false and leaves its output untouched if too few bytes remain).
#ifndef MOTIONDB_SRC_BYTE_CODEC_H_
#define MOTIONDB_SRC_BYTE_CODEC_H_

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

namespace motiondb::byte_codec {

inline std::uint64_t f64_bits(double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

inline double f64_from_bits(std::uint64_t bits) {
  double value = 0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

// `value` as sizeof(U) bytes at `out`, least significant first.
template <class U>
void store_le(char* out, U value) {
  static_assert(std::is_unsigned_v<U>, "encode signed values through their unsigned type");
  for (std::size_t i = 0; i < sizeof(U); ++i) {
    out[i] = static_cast<char>((value >> (8 * i)) & 0xFFu);
  }
}

// The sizeof(U) bytes at `in`, least significant first.
template <class U>
U load_le(const char* in) {
  static_assert(std::is_unsigned_v<U>, "decode signed values through their unsigned type");
  U value = 0;
  for (std::size_t i = 0; i < sizeof(U); ++i) {
    value |= static_cast<U>(static_cast<U>(static_cast<unsigned char>(in[i])) << (8 * i));
  }
  return value;
}

// --- Offset accessors: the field at byte `at`; [at, at + width) must lie inside the buffer. ---

inline void put_u32_at(std::string* out, std::size_t at, std::uint32_t value) {
  store_le(out->data() + at, value);
}
inline void put_u64_at(std::string* out, std::size_t at, std::uint64_t value) {
  store_le(out->data() + at, value);
}
inline void put_f64_at(std::string* out, std::size_t at, double value) {
  put_u64_at(out, at, f64_bits(value));
}
inline void put_bytes_at(std::string* out, std::size_t at, const void* data, std::size_t size) {
  if (size > 0) std::memcpy(out->data() + at, data, size);
}

inline std::uint32_t get_u32_at(std::string_view in, std::size_t at) {
  return load_le<std::uint32_t>(in.data() + at);
}
inline std::uint64_t get_u64_at(std::string_view in, std::size_t at) {
  return load_le<std::uint64_t>(in.data() + at);
}
inline double get_f64_at(std::string_view in, std::size_t at) {
  return f64_from_bits(get_u64_at(in, at));
}
inline void get_bytes_at(std::string_view in, std::size_t at, void* out, std::size_t size) {
  if (size > 0) std::memcpy(out, in.data() + at, size);
}

// --- Streams ---------------------------------------------------------------------------------

class ByteWriter {
 public:
  ByteWriter() = default;
  // Continues after `prefix` (a tag or magic the caller starts with).
  explicit ByteWriter(std::string prefix) : out_(std::move(prefix)) {}

  void bytes(std::string_view data) { out_.append(data.data(), data.size()); }
  void u8(std::uint8_t value) { out_.push_back(static_cast<char>(value)); }
  void u32(std::uint32_t value) { append(value); }
  void i32(std::int32_t value) { u32(static_cast<std::uint32_t>(value)); }
  void u64(std::uint64_t value) { append(value); }
  void i64(std::int64_t value) { u64(static_cast<std::uint64_t>(value)); }
  void f64(double value) { u64(f64_bits(value)); }
  // A u32 byte count, then the bytes.
  void string(std::string_view text) {
    u32(static_cast<std::uint32_t>(text.size()));
    bytes(text);
  }

  void reserve(std::size_t size) { out_.reserve(size); }
  std::size_t size() const { return out_.size(); }
  const std::string& data() const { return out_; }
  // The bytes written; the writer is empty afterwards.
  std::string take() { return std::move(out_); }

 private:
  template <class U>
  void append(U value) {
    char buffer[sizeof(U)];
    store_le(buffer, value);
    out_.append(buffer, sizeof buffer);
  }

  std::string out_;
};

class ByteReader {
 public:
  explicit ByteReader(std::string_view data) : data_(data) {}

  bool bytes(std::size_t count, std::string_view* out) {
    if (remaining() < count) return false;
    *out = data_.substr(pos_, count);
    pos_ += count;
    return true;
  }
  bool u32(std::uint32_t* out) { return read(out); }
  bool u64(std::uint64_t* out) { return read(out); }
  bool i64(std::int64_t* out) {
    std::uint64_t bits = 0;
    if (!u64(&bits)) return false;
    *out = static_cast<std::int64_t>(bits);
    return true;
  }
  bool f64(double* out) {
    std::uint64_t bits = 0;
    if (!u64(&bits)) return false;
    *out = f64_from_bits(bits);
    return true;
  }
  std::size_t position() const { return pos_; }
  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  template <class U>
  bool read(U* out) {
    if (remaining() < sizeof(U)) return false;
    *out = load_le<U>(data_.data() + pos_);
    pos_ += sizeof(U);
    return true;
  }

  std::string_view data_;
  std::size_t pos_ = 0;
};

}  // namespace motiondb::byte_codec

#endif  // MOTIONDB_SRC_BYTE_CODEC_H_
