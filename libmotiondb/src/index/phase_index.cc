// PhaseIndex: load, save and search. The other parts of the module, each in its own file:
//   phase_index_format.{h,cc}  the .mdbidx header layout, its encoder and its pure parser
//   phase_index_exact.{h,cc}   the one exact distance and the exact scan
//   phase_index_flann.{h,cc}   FLANN behind an opaque handle (the only file including FLANN)
//   phase_index_build.cc       PhaseIndex::build and the measured choice of structure
// Loading maps both files (mapped_file.h) and checks them here before FLANN sees a byte: the header
// every time, the content's SHA-256 unless the check record (phase_index_check_record.h) vouches
// for the files; saving writes both through write_file_atomically (file_io.h), payload first,
// header last.
#include "motiondb/phase_index.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <system_error>
#include <utility>

#include "motiondb/file_io.h"
#include "phase_index_check_record.h"
#include "phase_index_exact.h"
#include "phase_index_flann.h"
#include "phase_index_format.h"
#include "phase_index_impl.h"
#include "util/mapped_file.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "phase_index.cc writes the id and point arrays as raw little-endian memory"
#endif

namespace motiondb {
namespace {

namespace fs = std::filesystem;
using phase_index_detail::check_flann_header;
using phase_index_detail::corrupt;
using phase_index_detail::derive_build_id;
using phase_index_detail::deserialize_flann;
using phase_index_detail::digest_of;
using phase_index_detail::encode_header;
using phase_index_detail::Hit;
using phase_index_detail::ids_digest;
using phase_index_detail::payload_file_name;
using phase_index_detail::points_digest;
using phase_index_detail::search_flann;
using phase_index_detail::valid_stem;

std::string path_string(const fs::path& p) { return p.string(); }
std::string uint_string(std::uint64_t v) { return std::to_string(v); }

}  // namespace

const char* index_algorithm_name(IndexAlgorithm algorithm) {
  switch (algorithm) {
    case IndexAlgorithm::kAuto:
      return "auto";
    case IndexAlgorithm::kLinear:
      return "linear";
    case IndexAlgorithm::kKdTree:
      return "kdtree";
    case IndexAlgorithm::kKMeans:
      return "kmeans";
  }
  return "unknown";
}

std::uint64_t IndexHeaderInfo::file_size() const {
  return std::uint64_t{header_size} +
         num_points * (sizeof(std::int64_t) + std::uint64_t{feature_dim} * sizeof(float));
}

PhaseIndex::PhaseIndex(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PhaseIndex::PhaseIndex(PhaseIndex&& other) noexcept = default;
PhaseIndex& PhaseIndex::operator=(PhaseIndex&& other) noexcept = default;
PhaseIndex::~PhaseIndex() = default;

const IndexHeaderInfo& PhaseIndex::info() const { return impl_->info; }
const std::vector<std::int64_t>& PhaseIndex::segment_ids() const { return impl_->ids; }
IndexMatrixView PhaseIndex::points() const { return impl_->points(); }
bool PhaseIndex::content_hashed() const { return impl_->content_hashed; }
const std::vector<IndexTuningTrial>& PhaseIndex::tuning_trials() const { return impl_->trials; }

// ---------------------------------------------------------------------------------------------
// Search.

Result<std::vector<std::vector<Neighbour>>> PhaseIndex::search_batch(
    const Eigen::Ref<const IndexMatrix>& queries, int k) const {
  const Impl& im = *impl_;
  if (k < 0) {
    return Error(ErrorCode::kInvalidInput, "search", "k must be >= 0, got " + std::to_string(k));
  }
  if (queries.cols() != static_cast<Eigen::Index>(im.info.feature_dim)) {
    return Error(ErrorCode::kInvalidInput, "search",
                 "query has " + std::to_string(queries.cols()) + " values, the index " +
                     std::to_string(im.info.feature_dim));
  }
  if (!queries.allFinite()) {
    return Error(ErrorCode::kInvalidInput, "search", "query contains a NaN or infinite value");
  }
  const IndexMatrix q = queries;  // contiguous, as FLANN and the scanner want it
  const auto n = static_cast<std::size_t>(im.info.num_points);
  const std::size_t kk = std::min(static_cast<std::size_t>(k), n);
  std::vector<std::vector<Hit>> hits;
  if (im.flann == nullptr || kk == n || kk == 0) {
    hits = im.exact().search(q, kk, im.ids);
  } else {
    MOTIONDB_TRY(hits, search_flann(*im.flann, im.points(), q, kk,
                                    static_cast<int>(im.info.search_checks), im.ids));
  }
  std::vector<std::vector<Neighbour>> out(hits.size());
  for (std::size_t j = 0; j < hits.size(); ++j) {
    out[j].reserve(hits[j].size());
    for (const Hit& h : hits[j]) out[j].push_back({im.ids[h.row], h.distance});
  }
  return out;
}

Result<std::vector<Neighbour>> PhaseIndex::search(const Eigen::Ref<const Eigen::RowVectorXf>& query,
                                                  int k) const {
  const IndexMatrix q = query;
  MOTIONDB_TRY(auto lists, search_batch(q, k));
  return std::move(lists.front());
}

// ---------------------------------------------------------------------------------------------
// Files.

namespace {

using phase_index_detail::check_record_path;
using phase_index_detail::check_record_vouches;
using phase_index_detail::CheckRecord;
using phase_index_detail::file_identity;
using phase_index_detail::files_were_stable;
using phase_index_detail::read_check_record;
using phase_index_detail::realtime_ns;
using phase_index_detail::write_check_record;

bool is_payload_of_stem(const std::string& name, std::string_view stem) {
  const std::size_t expected = stem.size() + 1 + 16 + std::strlen(kIndexPayloadExtension);
  if (name.size() != expected || name.compare(0, stem.size(), stem) != 0 ||
      name[stem.size()] != '-' ||
      name.compare(expected - std::strlen(kIndexPayloadExtension), std::string::npos,
                   kIndexPayloadExtension) != 0) {
    return false;
  }
  return std::all_of(name.begin() + static_cast<std::ptrdiff_t>(stem.size() + 1),
                     name.begin() + static_cast<std::ptrdiff_t>(stem.size() + 17),
                     [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

// The header file and payload, mapped and checked, before FLANN.
struct OpenedFiles {
  IndexHeaderInfo info;
  MappedFile header;
  MappedFile payload;  // empty for kLinear
  bool content_hashed = false;

  const float* points() const {
    return reinterpret_cast<const float*>(header.bytes().data() + info.header_size +
                                          info.num_points * sizeof(std::int64_t));
  }
  const std::int64_t* ids() const {
    return reinterpret_cast<const std::int64_t*>(header.bytes().data() + info.header_size);
  }
};

Result<MappedFile> map_payload(const fs::path& payload_path, const std::string& where,
                               std::string_view store_name) {
  Result<MappedFile> mapped = MappedFile::open(payload_path, "payload");
  if (mapped.ok()) return mapped;
  const bool missing = mapped.error().code() == ErrorCode::kNotFound;
  return Error(
      mapped.error().code(), payload_path.string(),
      (missing ? std::string("payload named by ") + where + " is missing" : mapped.error().what()) +
          "; run `motiondb index --db " + std::string(store_name) + "`");
}

// The content checks of the header file the check record can stand in for: every byte of the ids
// and the points against their SHA-256, finite points, distinct ids. (The payload's SHA-256 is
// checked with its size, in open_index_files.)
Status hash_content(const OpenedFiles& f, const std::string& where) {
  const IndexHeaderInfo& info = f.info;
  const auto n = static_cast<std::size_t>(info.num_points);
  f.header.advise_sequential();
  if (digest_of(f.ids(), n * sizeof(std::int64_t)) != info.segment_ids_sha256) {
    return corrupt(where, "segment ids do not match their SHA-256 in the header");
  }
  const IndexMatrixView points(f.points(), static_cast<Eigen::Index>(n),
                               static_cast<Eigen::Index>(info.feature_dim));
  if (points_digest(points) != info.points_sha256) {
    return corrupt(where, "points do not match their SHA-256 in the header");
  }
  if (!points.allFinite()) return corrupt(where, "points contain a NaN or infinite value");
  std::vector<std::int64_t> sorted(f.ids(), f.ids() + n);
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
    return corrupt(where, "a segment id appears twice");
  }
  return {};
}

Result<OpenedFiles> open_index_files(const fs::path& header_path,
                                     const std::optional<IndexIdentity>& expected,
                                     std::string_view store_name, const IndexLoadOptions& options) {
  const std::string where = path_string(header_path);
  CheckRecord now;
  now.stat_time_ns = realtime_ns();  // before either fstat: conservative for files_were_stable
  OpenedFiles f;
  {
    Result<MappedFile> mapped = MappedFile::open(header_path, "index header");
    if (!mapped.ok()) {
      if (mapped.error().code() != ErrorCode::kNotFound) return mapped.error();
      return Error(
          ErrorCode::kNotFound, where,
          "index header does not exist; run `motiondb index --db " + std::string(store_name) + "`");
    }
    f.header = std::move(mapped).value();
  }
  const std::string_view bytes = f.header.bytes();
  MOTIONDB_TRY(
      f.info,
      read_index_header(bytes.substr(0, std::min<std::size_t>(bytes.size(), kMaxIndexHeaderSize)),
                        where));
  const IndexHeaderInfo& info = f.info;
  if (bytes.size() != info.file_size()) {
    return corrupt(where, "file is " + uint_string(bytes.size()) + " bytes, its header describes " +
                              uint_string(info.file_size()) + " (" + uint_string(info.header_size) +
                              " + " + uint_string(info.num_points) + " x (8 + 4 x " +
                              uint_string(info.feature_dim) + ")); truncated or overwritten");
  }
  if (expected) MOTIONDB_TRY_STATUS(check_index_identity(info, *expected, where, store_name));

  const bool linear = info.algorithm == IndexAlgorithm::kLinear;
  const fs::path payload_path = linear ? fs::path() : header_path.parent_path() / info.payload_name;
  // Mapped now for its identity; a failure is reported where the checks reach the payload.
  Result<MappedFile> payload =
      linear ? Result<MappedFile>(MappedFile()) : map_payload(payload_path, where, store_name);
  now.header_sha256 = digest_of(bytes.data(), info.header_size);
  now.header_file = file_identity(f.header.stat());
  now.has_payload = !linear;
  if (!linear && payload.ok()) now.payload_file = file_identity(payload.value().stat());
  const fs::path record_path = check_record_path(header_path);
  std::optional<CheckRecord> recorded;
  if (options.check == IndexLoadOptions::Check::kIfChanged && payload.ok()) {
    recorded = read_check_record(record_path);
  }
  const bool vouched = recorded.has_value() && check_record_vouches(*recorded, now);
  f.content_hashed = !vouched;
  if (!vouched) MOTIONDB_TRY_STATUS(hash_content(f, where));
  if (derive_build_id(info.payload_sha256, info.points_sha256, info.segment_ids_sha256) !=
      info.build_id) {
    return corrupt(where, "build_id does not match the digests it is derived from");
  }
  if (!linear) {
    if (!payload.ok()) return payload.error();
    f.payload = std::move(payload).value();
    const std::string pwhere = path_string(payload_path);
    if (f.payload.bytes().size() != info.payload_size) {
      return corrupt(pwhere, "payload is " + uint_string(f.payload.bytes().size()) + " bytes, " +
                                 where + " records " + uint_string(info.payload_size) +
                                 " (truncated, or from another build)");
    }
    // Always, record or not: the ids and points are read by this library's own code, safe
    // whatever their values, but FLANN trusts the payload it parses (a damaged one can end the
    // process), and the record cannot see bytes changed underneath the file system.
    f.payload.advise_sequential();
    if (digest_of(f.payload.bytes().data(), f.payload.bytes().size()) != info.payload_sha256) {
      return corrupt(pwhere, "payload's SHA-256 differs from the one " + where +
                                 " records (damaged, or from another build)");
    }
    MOTIONDB_TRY_STATUS(check_flann_header(f.payload.bytes(), info.algorithm, info.num_points,
                                           info.feature_dim, pwhere));
  }
  if (!vouched && options.record && files_were_stable(now, options.stable_seconds)) {
    write_check_record(record_path, now);
  }
  return f;
}

}  // namespace

Result<IndexHeaderInfo> verify_index_files(const fs::path& header_path,
                                           const std::optional<IndexIdentity>& expected,
                                           std::string_view store_name) {
  try {
    IndexLoadOptions options;
    options.check = IndexLoadOptions::Check::kFull;
    MOTIONDB_TRY(auto files, open_index_files(header_path, expected, store_name, options));
    return files.info;
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, path_string(header_path), "out of memory");
  }
}

Result<PhaseIndex> PhaseIndex::load(const fs::path& header_path, const IndexIdentity& expected,
                                    std::string_view store_name, const IndexLoadOptions& options) {
  try {
    MOTIONDB_TRY(auto files, open_index_files(header_path, expected, store_name, options));
    auto im = std::make_unique<Impl>();
    im->info = std::move(files.info);
    im->ids.assign(files.ids(), files.ids() + im->info.num_points);
    im->points_data = files.points();
    im->content_hashed = files.content_hashed;
    im->header_file = std::move(files.header);
    im->payload_file = std::move(files.payload);
    if (im->info.algorithm != IndexAlgorithm::kLinear) {
      // FLANN reaches rows by its tree, not in file order: no read-ahead around each row.
      im->header_file.advise_random();
      const std::string pwhere = path_string(header_path.parent_path() / im->info.payload_name);
      MOTIONDB_TRY(im->flann, deserialize_flann(im->payload_bytes(), im->points(),
                                                im->flann_params(), pwhere));
    }
    return PhaseIndex(std::move(im));
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, path_string(header_path), "out of memory");
  }
}

Status PhaseIndex::save(const fs::path& dir, std::string_view stem) const {
  const Impl& im = *impl_;
  const std::string dir_where = path_string(dir);
  if (!valid_stem(stem)) {
    return Error(ErrorCode::kInvalidInput, dir_where,
                 "index stem '" + std::string(stem) + "' must be 1..40 of [A-Za-z0-9_.-]");
  }
  try {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) {
      return Error(ErrorCode::kIoError, dir_where, "cannot create the index directory");
    }
    IndexHeaderInfo info = im.info;
    const bool has_payload = info.algorithm != IndexAlgorithm::kLinear;
    const fs::path payload_path =
        has_payload ? dir / payload_file_name(stem, info.build_id) : fs::path();
    bool payload_existed = false;
    if (has_payload) {
      info.payload_name = payload_file_name(stem, info.build_id);
      payload_existed = fs::exists(payload_path, ec);
      MOTIONDB_TRY_STATUS(write_file_atomically(payload_path, {im.payload_bytes()}));
    }
    const std::string header = encode_header(info);
    const std::string_view ids(reinterpret_cast<const char*>(im.ids.data()),
                               im.ids.size() * sizeof(std::int64_t));
    const std::string_view points(reinterpret_cast<const char*>(im.points_data),
                                  static_cast<std::size_t>(im.points().size()) * sizeof(float));
    const fs::path header_path = dir / (std::string(stem) + kIndexHeaderExtension);
    const Status written = write_file_atomically(header_path, {header, ids, points});
    if (!written.ok()) {
      if (has_payload && !payload_existed) ::unlink(payload_path.c_str());
      return written;
    }
    // info() describes the files last written (the header says so too).
    impl_->info.payload_name = info.payload_name;
    impl_->info.header_crc32c = read_index_header(header, dir_where).value().header_crc32c;
    // The new header is the commit record: only now may older payloads of this stem go.
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (is_payload_of_stem(name, stem) && name != info.payload_name) {
        std::error_code ignored;
        fs::remove(entry.path(), ignored);
      }
    }
    return {};
  } catch (const std::exception& e) {
    return Error(ErrorCode::kIoError, dir_where,
                 std::string("saving the index failed: ") + e.what());
  }
}

}  // namespace motiondb
