#include "phase_index_check_record.h"

#include <algorithm>
#include <cstring>
#include <ctime>

#include "motiondb/file_io.h"
#include "util/byte_codec.h"

namespace motiondb::phase_index_detail {

namespace {

constexpr char kMagic[] = "MDBCHK1\n";  // 8 bytes, without the NUL
constexpr std::size_t kMagicSize = 8;

std::int64_t ns_of(const struct timespec& t) {
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + static_cast<std::int64_t>(t.tv_nsec);
}

void put_identity(byte_codec::ByteWriter* w, const FileIdentity& f) {
  w->u64(f.device);
  w->u64(f.inode);
  w->u64(f.size);
  w->i64(f.mtime_ns);
  w->i64(f.ctime_ns);
}

bool get_identity(byte_codec::ByteReader* r, FileIdentity* f) {
  return r->u64(&f->device) && r->u64(&f->inode) && r->u64(&f->size) && r->i64(&f->mtime_ns) &&
         r->i64(&f->ctime_ns);
}

std::int64_t last_change_ns(const FileIdentity& f) { return std::max(f.mtime_ns, f.ctime_ns); }

}  // namespace

FileIdentity file_identity(const struct stat& st) {
  FileIdentity f;
  f.device = static_cast<std::uint64_t>(st.st_dev);
  f.inode = static_cast<std::uint64_t>(st.st_ino);
  f.size = static_cast<std::uint64_t>(st.st_size);
  f.mtime_ns = ns_of(st.st_mtim);
  f.ctime_ns = ns_of(st.st_ctim);
  return f;
}

std::filesystem::path check_record_path(const std::filesystem::path& header_path) {
  return std::filesystem::path(header_path.string() + kCheckRecordExtension);
}

std::string encode_check_record(const CheckRecord& record) {
  byte_codec::ByteWriter w{std::string(kMagic, kMagicSize)};
  w.bytes(std::string_view(reinterpret_cast<const char*>(record.header_sha256.data()),
                           record.header_sha256.size()));
  put_identity(&w, record.header_file);
  w.u32(record.has_payload ? 1 : 0);
  put_identity(&w, record.has_payload ? record.payload_file : FileIdentity{});
  w.i64(record.stat_time_ns);
  const Sha256Digest self = sha256(w.data());
  w.bytes(std::string_view(reinterpret_cast<const char*>(self.data()), self.size()));
  return w.take();
}

std::optional<CheckRecord> decode_check_record(std::string_view bytes) {
  constexpr std::size_t kDigest = sizeof(Sha256Digest);
  if (bytes.size() <= kMagicSize + kDigest || bytes.compare(0, kMagicSize, kMagic) != 0) {
    return std::nullopt;
  }
  const std::string_view body = bytes.substr(0, bytes.size() - kDigest);
  const Sha256Digest self = sha256(body);
  if (std::memcmp(self.data(), bytes.data() + body.size(), kDigest) != 0) return std::nullopt;
  byte_codec::ByteReader r(body.substr(kMagicSize));
  CheckRecord record;
  std::string_view digest;
  std::uint32_t has_payload = 0;
  if (!r.bytes(kDigest, &digest) || !get_identity(&r, &record.header_file) ||
      !r.u32(&has_payload) || has_payload > 1 || !get_identity(&r, &record.payload_file) ||
      !r.i64(&record.stat_time_ns) || r.remaining() != 0) {
    return std::nullopt;
  }
  std::memcpy(record.header_sha256.data(), digest.data(), kDigest);
  record.has_payload = has_payload == 1;
  return record;
}

bool check_record_vouches(const CheckRecord& recorded, const CheckRecord& now) {
  return recorded.header_sha256 == now.header_sha256 && recorded.header_file == now.header_file &&
         recorded.has_payload == now.has_payload &&
         (!now.has_payload || recorded.payload_file == now.payload_file);
}

bool files_were_stable(const CheckRecord& now, double stable_seconds) {
  std::int64_t changed = last_change_ns(now.header_file);
  if (now.has_payload) changed = std::max(changed, last_change_ns(now.payload_file));
  return static_cast<double>(now.stat_time_ns - changed) >= stable_seconds * 1e9;
}

std::optional<CheckRecord> read_check_record(const std::filesystem::path& path) {
  ReadFileOptions options;
  options.what = "index check record";
  options.max_bytes = 4096;
  const Result<std::string> bytes = read_file(path, options);
  if (!bytes.ok()) return std::nullopt;
  return decode_check_record(bytes.value());
}

void write_check_record(const std::filesystem::path& path, const CheckRecord& record) {
  AtomicWriteOptions options;
  options.private_temp = true;
  (void)write_file_atomically(path, {encode_check_record(record)}, options);
}

std::int64_t realtime_ns() {
  struct timespec t;
  ::clock_gettime(CLOCK_REALTIME, &t);
  return ns_of(t);
}

}  // namespace motiondb::phase_index_detail
