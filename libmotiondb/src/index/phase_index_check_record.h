// Private to libmotiondb: the record of an index's last full content check, kept beside the header
// as "<stem>.mdbidx.checked" (doc/index_format.md, "Loading"). PhaseIndex::load hashes the segment
// ids and the points (gigabytes at a million segments) only when the files are not the ones the
// record describes; the header is read, CRC-checked and compared with the store, and the FLANN
// payload hashed (FLANN trusts what it parses), on every load regardless.
//
// A record describes both files as fstat saw them on the open descriptor before any byte was read:
// device, inode, size, mtime and ctime (nanoseconds), plus the SHA-256 of the header's bytes and
// the time of that fstat. ctime cannot be set from user space: writing a byte, truncating,
// renaming over, or setting mtime back (touch -d, utimensat) all move it, so any such change
// makes the record not vouch and the next load hashes everything again. A record is only written
// when both files were unchanged for `stable_seconds` before the fstat, so that a change within
// the same timestamp tick as the check (timestamps are coarse: a jiffy on ext4, 2 s on FAT) or
// racing it cannot leave the same ctime. What the record cannot see: bytes changed on the medium
// underneath the file system (bit rot) — in the ids and points only, which no value makes unsafe
// to read; `motiondb verify` hashes everything every time.
//
// Why a file beside the index and not a row in the store: queries open the store read-only and
// run concurrently with imports, which hold its write lock; a query writing a row would wait on
// an import or make one wait, and would need a schema migration. The record is about the bytes
// of a file, so it lives with the file (a copied index folder has other inodes and is checked
// again). Concurrent queries each write it with a private temporary name and rename, so a reader
// sees a whole record or none; its own SHA-256 makes a damaged record a cache miss, never trust.
#ifndef MOTIONDB_SRC_PHASE_INDEX_CHECK_RECORD_H_
#define MOTIONDB_SRC_PHASE_INDEX_CHECK_RECORD_H_

#include <sys/stat.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "motiondb/sha256.h"

namespace motiondb::phase_index_detail {

inline constexpr char kCheckRecordExtension[] = ".checked";

struct FileIdentity {
  std::uint64_t device = 0;
  std::uint64_t inode = 0;
  std::uint64_t size = 0;
  std::int64_t mtime_ns = 0;
  std::int64_t ctime_ns = 0;

  bool operator==(const FileIdentity& o) const {
    return device == o.device && inode == o.inode && size == o.size && mtime_ns == o.mtime_ns &&
           ctime_ns == o.ctime_ns;
  }
};
FileIdentity file_identity(const struct stat& st);

struct CheckRecord {
  Sha256Digest header_sha256{};  // of the header_size bytes at the start of the .mdbidx
  FileIdentity header_file;
  bool has_payload = false;
  FileIdentity payload_file;      // when has_payload
  std::int64_t stat_time_ns = 0;  // CLOCK_REALTIME at the fstat, before any byte was read
};

// "<header_path>.checked".
std::filesystem::path check_record_path(const std::filesystem::path& header_path);

std::string encode_check_record(const CheckRecord& record);
// The record, or none for anything that is not a whole, self-consistent record.
std::optional<CheckRecord> decode_check_record(std::string_view bytes);

// Whether `recorded` vouches for the files described by `now` (same header bytes, same identity
// of both files; stat_time_ns is not compared).
bool check_record_vouches(const CheckRecord& recorded, const CheckRecord& now);

// Whether the files of `now` had been unchanged for `stable_seconds` when they were stat'ed.
bool files_were_stable(const CheckRecord& now, double stable_seconds);

// The record at `path`, or none if it is missing, unreadable or damaged.
std::optional<CheckRecord> read_check_record(const std::filesystem::path& path);
// Writes the record (private temporary + rename). Best effort: a read-only folder only means
// the next load checks again, so failures are ignored.
void write_check_record(const std::filesystem::path& path, const CheckRecord& record);

// CLOCK_REALTIME in nanoseconds.
std::int64_t realtime_ns();

}  // namespace motiondb::phase_index_detail

#endif  // MOTIONDB_SRC_PHASE_INDEX_CHECK_RECORD_H_
