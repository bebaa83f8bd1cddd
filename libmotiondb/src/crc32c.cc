#include "crc32c.h"

#include <array>

namespace motiondb {
namespace {

constexpr std::uint32_t kReflectedPolynomial = 0x82F63B78u;

constexpr std::array<std::uint32_t, 256> make_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t byte = 0; byte < 256; ++byte) {
    std::uint32_t value = byte;
    for (int bit = 0; bit < 8; ++bit) {
      value = (value & 1u) ? (value >> 1) ^ kReflectedPolynomial : value >> 1;
    }
    table[byte] = value;
  }
  return table;
}

constexpr std::array<std::uint32_t, 256> kTable = make_table();

}  // namespace

std::uint32_t crc32c(const void* data, std::size_t size, std::uint32_t crc) {
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  // The running register is kept inverted between calls, so that chaining works.
  std::uint32_t value = ~crc;
  for (std::size_t i = 0; i < size; ++i) {
    value = kTable[(value ^ bytes[i]) & 0xFFu] ^ (value >> 8);
  }
  return ~value;
}

}  // namespace motiondb
