// libFuzzer target: read_index_header must accept or reject any bytes without crashing, hanging
// or reading out of bounds. Each input is parsed twice: as it is (which almost always stops at the
// CRC), and with the CRC-32C recomputed where the input's header_size puts it, so that mutations
// also reach the field checks behind the CRC. Seed corpus: tests/golden/index_v1/*.mdbidx.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "../../libmotiondb/src/util/crc32c.h"
#include "motiondb/phase_index.h"

namespace {

void parse(std::string_view bytes) {
  const auto info = motiondb::read_index_header(bytes, "fuzz.mdbidx");
  if (info.ok()) {
    (void)info.value().file_size();
    (void)motiondb::check_index_identity(info.value(), motiondb::IndexIdentity{}, "fuzz.mdbidx");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  parse(bytes);
  if (size < 16) return 0;
  std::string fixed(bytes);
  std::uint32_t header_size = 0;
  for (int i = 0; i < 4; ++i) header_size |= std::uint32_t{data[12 + i]} << (8 * i);
  if (header_size < 16 || header_size > size) return 0;
  const std::uint32_t crc = motiondb::crc32c(fixed.data(), header_size - 4);
  for (int i = 0; i < 4; ++i)
    fixed[header_size - 4 + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  parse(fixed);
  return 0;
}
