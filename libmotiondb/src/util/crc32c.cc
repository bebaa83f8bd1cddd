// CRC-32C through Boost.CRC (header-only, installed with Boost): Castagnoli's polynomial, initial
// value and final XOR all ones, input and remainder reflected.
#include "crc32c.h"

#include <boost/crc.hpp>

namespace motiondb {
namespace {

using Crc32cComputer = boost::crc_optimal<32, 0x1EDC6F41, ~0u, ~0u, true, true>;

// Boost keeps the interim remainder unreflected and before the final XOR; a finished CRC-32C is
// its reflection XOR all ones. This undoes that, so that a computation can resume from a result.
std::uint32_t interim_remainder_of(std::uint32_t crc) {
  std::uint32_t value = ~crc;
  std::uint32_t reflected = 0;
  for (int bit = 0; bit < 32; ++bit) {
    reflected = (reflected << 1) | (value & 1u);
    value >>= 1;
  }
  return reflected;
}

}  // namespace

std::uint32_t crc32c(const void* data, std::size_t size, std::uint32_t crc) {
  Crc32cComputer computer(interim_remainder_of(crc));
  if (size > 0) computer.process_bytes(data, size);
  return computer.checksum();
}

}  // namespace motiondb
