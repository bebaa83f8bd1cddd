// CRC-32C (Castagnoli, polynomial 0x1EDC6F41, reflected 0x82F63B78, initial value and final XOR
// 0xFFFFFFFF), as in iSCSI (RFC 3720) and ext4: the checksum of an index file's header
// (doc/index_format.md). Computed by Boost.CRC (crc32c.cc); headers are a few hundred bytes.
#ifndef MOTIONDB_SRC_CRC32C_H_
#define MOTIONDB_SRC_CRC32C_H_

#include <cstddef>
#include <cstdint>

namespace motiondb {

// CRC-32C of `size` bytes at `data`. To checksum data in pieces, pass the previous result as
// `crc`: crc32c(b, nb, crc32c(a, na)) == crc32c(a ‖ b).
std::uint32_t crc32c(const void* data, std::size_t size, std::uint32_t crc = 0);

}  // namespace motiondb

#endif  // MOTIONDB_SRC_CRC32C_H_
