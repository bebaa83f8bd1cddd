// Per-phase nearest-neighbour index: the last stage of `motiondb index` and the first of `motiondb
// query`. For one motion phase it holds the segments' feature vectors after the RBM transform and
// the metric scaling (√a ⊙ rbm(x), so that plain Euclidean distance is the learned metric), the
// store's segment ids of those rows, and optionally an approximate search structure (FLANN k-d
// forest or hierarchical k-means) over them.
//
// Data flow: store (segments, model) -> caller scales features -> PhaseIndex::build -> save ->
// <dir>/<stem>.mdbidx (+ <stem>-<build_id>.flann) -> PhaseIndex::load -> search -> Neighbours.
//
// On disk (doc/index_format.md is normative): the header file <stem>.mdbidx carries the identity of
// the store and model the index was built from, the chosen algorithm and its measured recall, the
// segment ids and the scaled feature matrix, SHA-256 digests of everything and a CRC-32C of the
// header; it is written last and is the commit record. The FLANN payload <stem>-<build_id>.flann
// exists only for approximate algorithms. load() checks every byte before FLANN sees any, so a
// damaged, truncated, foreign or stale file is an Error (kCorrupt, kStale, kNotFound,
// kUnsupported), never a crash.
//
// Distances are Euclidean (not squared) in the scaled feature space. Results are sorted by
// (distance, segment_id), so equal distances come out in ascending id order on every run.
#ifndef MOTIONDB_PHASE_INDEX_H_
#define MOTIONDB_PHASE_INDEX_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/sha256.h"

namespace motiondb {

inline constexpr std::uint32_t kIndexFormatVersion = 1;
inline constexpr std::uint32_t kIndexHeaderSizeV1 = 392;        // bytes of the v1 fixed header
inline constexpr std::uint32_t kMaxIndexHeaderSize = 1u << 16;  // a newer minor version may append
inline constexpr std::uint32_t kMaxIndexFeatureDim = 1u << 16;
inline constexpr std::uint64_t kMaxIndexPoints = (1ull << 31) - 1;
inline constexpr char kIndexHeaderExtension[] = ".mdbidx";
inline constexpr char kIndexPayloadExtension[] = ".flann";

using IndexMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// Rows an index holds: its own matrix after build(), the mapped file after load().
using IndexMatrixView = Eigen::Map<const IndexMatrix>;

enum class IndexAlgorithm : std::uint32_t {
  kAuto = 0,    // build options only: exact below a size, else measured (IndexBuildOptions)
  kLinear = 1,  // exact scan (blocked Eigen GEMM, candidates re-ranked in double); no payload
  kKdTree = 2,  // FLANN randomized k-d forest
  kKMeans = 3,  // FLANN hierarchical k-means tree
};
// "auto", "linear", "kdtree", "kmeans".
const char* index_algorithm_name(IndexAlgorithm algorithm);

// What ties an index to the store and model it was built from. load() compares every field with
// the caller's expectation and refuses a mismatch as kStale, naming the field.
struct IndexIdentity {
  std::uint32_t db_schema_version = 0;  // PRAGMA user_version of the store
  std::uint32_t phase = 0;    // integer value of motiondb::Phase: 1..5 (P1..P5), 6 motion, 7 hold
  std::int64_t model_id = 0;  // row in table model
  Sha256Digest rbm_sha256{};  // of the serialized RBM the features went through
  Sha256Digest metric_weights_sha256{};  // of the metric weights that scaled them
  // The caller's digest of the store rows the points came from (for example SHA-256 over this
  // phase's segment ids and raw features, in row order). Compared here, never computed; a caller
  // that does not track it passes zeros at build and load.
  Sha256Digest segments_sha256{};
};

// How build() chooses and parameterises the search structure. Defaults are measured
// (doc/index_format.md, "Choosing the algorithm"). kAuto: below exact_below points, exact.
// Otherwise a k-d forest, then (only if the forest did not qualify) a k-means tree, is built on
// the points minus tuning_queries held-out rows and searched with them at checks 16, 32, ...;
// the first structure whose recall@10 reaches target_recall while being min_speedup times
// faster than the exact scan on the same batch is rebuilt on all points; if none does, exact.
struct IndexBuildOptions {
  IndexAlgorithm algorithm = IndexAlgorithm::kAuto;
  int kdtree_trees = 4;       // kKdTree: trees in the forest, 1..64
  int kmeans_branching = 32;  // kKMeans: children per node, 2..1024
  int kmeans_iterations = 7;  // kKMeans: Lloyd iterations per node, 1..1000
  // FLANN leaf checks per query for approximate algorithms (1..1<<20). 0 = tune: the smallest
  // of 16, 32, 64, ... max_checks whose held-out recall reaches target_recall.
  int search_checks = 0;
  int max_checks = 8192;
  // kAuto with fewer points than this: exact, without measuring (an exact scan of a few thousand
  // rows costs well under a millisecond per query and is deterministic).
  std::int64_t exact_below = 10000;
  // kAuto with at least this many points measures the k-means tree even when the k-d forest
  // already qualifies, and keeps the faster at target_recall. Below it the k-d forest, 5-10x
  // cheaper to build, is kept once it qualifies; at a million points the k-means tree measured
  // 14x faster than the exact scan against the forest's 5.7x (doc/performance.md, section 3).
  std::int64_t compare_structures_above = 200000;
  double target_recall = 0.95;  // recall@10 on the held-out sample an approximate index must reach
  double min_speedup = 1.5;     // ... and how much faster than the exact scan it must be (kAuto)
  int tuning_queries = 200;     // held-out rows used as queries (at most a fifth of the points)
  std::uint64_t seed = 1;       // chooses the held-out rows (std::mt19937_64)
};

// One search result: a store segment and its Euclidean distance from the query.
struct Neighbour {
  std::int64_t segment_id = 0;
  float distance = 0;  // Euclidean, not squared, in the scaled feature space

  bool operator==(const Neighbour& other) const {
    return segment_id == other.segment_id && distance == other.distance;
  }
  bool operator!=(const Neighbour& other) const { return !(*this == other); }
};

// Every field of a .mdbidx header (doc/index_format.md), as read_index_header() parses it.
struct IndexHeaderInfo {
  std::uint32_t format_version = kIndexFormatVersion;
  std::uint32_t header_size = kIndexHeaderSizeV1;
  IndexIdentity identity;
  std::uint32_t feature_dim = 0;
  std::uint64_t num_points = 0;
  IndexAlgorithm algorithm = IndexAlgorithm::kLinear;
  IndexAlgorithm requested_algorithm = IndexAlgorithm::kAuto;  // what the build options asked for
  std::uint32_t kdtree_trees = 0;                              // 0 unless kKdTree
  std::uint32_t kmeans_branching = 0;                          // 0 unless kKMeans
  std::uint32_t kmeans_iterations = 0;                         // 0 unless kKMeans
  std::uint32_t search_checks = 0;                             // 0 for kLinear
  // The measurement the choice rests on: recall@tuning_k of the chosen structure, built on the
  // points minus tuning_queries held-out rows and queried with them, against the exact scan.
  // tuning_queries == 0: not measured (kLinear has recall 1 by construction).
  std::uint32_t tuning_queries = 0;
  std::uint32_t tuning_k = 0;
  std::uint64_t tuning_seed = 0;
  double measured_recall = 1.0;
  double exact_seconds_per_query = 0;   // exact scan, batch of tuning_queries, this machine
  double approx_seconds_per_query = 0;  // chosen structure, same batch
  std::uint64_t build_id = 0;  // names the payload; derived from the payload and data digests
  Sha256Digest segment_ids_sha256{};
  Sha256Digest points_sha256{};
  std::string payload_name;  // "<stem>-<build_id as 16 hex>.flann"; empty for kLinear/unsaved
  std::uint64_t payload_size = 0;
  Sha256Digest payload_sha256{};
  std::uint32_t header_crc32c = 0;

  // header_size + num_points * (8 + 4 * feature_dim): the exact size of a valid .mdbidx file.
  std::uint64_t file_size() const;
};

// How load() checks the content (doc/index_format.md, "Loading"). The header — magic, version,
// size, CRC-32C, every field's range, the file sizes, the identity against the store and the
// build id — is checked on every load, and so is the payload's SHA-256 (FLANN trusts the payload
// it parses). The SHA-256 of the segment ids and the points (and the finite-value and
// duplicate-id checks) run in full when `check` is kFull, or with kIfChanged when the files'
// identity (device, inode, size, mtime, ctime, header SHA-256) differs from what
// "<stem>.mdbidx.checked" recorded at their last full check.
struct IndexLoadOptions {
  enum class Check { kIfChanged, kFull };
  Check check = Check::kIfChanged;
  // After a full check that passed, write the record (best effort: a read-only folder is fine).
  bool record = true;
  // Written only for files unchanged for this long before the check: a change in the same
  // timestamp tick as the check could otherwise keep the recorded ctime.
  double stable_seconds = 2.0;
};

// One measurement build() made while choosing the structure (kept in memory only, for
// `motiondb index --verbose` and benchmarks; a loaded index has none).
struct IndexTuningTrial {
  IndexAlgorithm algorithm = IndexAlgorithm::kKdTree;
  int checks = 0;
  double recall = 0;                   // recall@10 on the held-out queries
  double seconds_per_query = 0;        // this structure at these checks
  double exact_seconds_per_query = 0;  // the exact scan on the same queries
  double build_seconds = 0;            // building this structure on the held-in rows
};

class PhaseIndex {
 public:
  PhaseIndex(PhaseIndex&& other) noexcept;
  PhaseIndex& operator=(PhaseIndex&& other) noexcept;
  PhaseIndex(const PhaseIndex&) = delete;
  PhaseIndex& operator=(const PhaseIndex&) = delete;
  ~PhaseIndex();

  // Builds an index over `points` (one row per segment, already RBM-transformed and metric-scaled)
  // whose row i is segment `segment_ids[i]`. The index keeps its own copy of both. kInvalidInput
  // for no rows, a row count that differs from the ids, duplicate ids, non-finite values, a phase
  // outside 1..7, or options out of range; kInternal if FLANN fails. With kAuto the choice is
  // measured on this data and machine (IndexHeaderInfo records it), so two builds of a large set
  // may differ; FLANN's trees are also randomized (std::random_device) — an exact index is
  // byte-for-byte reproducible, an approximate one is reproducible only through save + load.
  static Result<PhaseIndex> build(const IndexMatrix& points, std::vector<std::int64_t> segment_ids,
                                  const IndexIdentity& identity,
                                  const IndexBuildOptions& options = {});

  // Opens <dir>/<stem>.mdbidx (+ payload) written by save(), checking, in this order: magic,
  // format version, header size, header CRC, field ranges, file size against the counts (before
  // allocating), identity against `expected` (kStale, naming the field, both values and "run
  // `motiondb index --db <store_name>`"), the SHA-256 of the ids and points, then the payload's
  // existence, size, SHA-256 and FLANN header; only then FLANN parses it (from memory).
  //
  // The files are mapped (mmap), not read: ids and points are used in place, so a load costs
  // the pages the searches touch. With IndexLoadOptions::kIfChanged (the default) the hashes of
  // the ids and points are skipped when the check record vouches for the files (see
  // IndexLoadOptions); the payload's is not.
  static Result<PhaseIndex> load(const std::filesystem::path& header_path,
                                 const IndexIdentity& expected,
                                 std::string_view store_name = "<store>",
                                 const IndexLoadOptions& options = {});

  // Writes <dir>/<stem>.mdbidx and, for approximate algorithms, <dir>/<stem>-<build_id>.flann:
  // each to "<name>.tmp", synced, size and SHA-256 re-read, renamed (payload first, header last),
  // then the directory is synced. Payloads "<stem>-<16 hex>.flann" other than the new one are
  // removed after the header is in place. `dir` is created if missing. The stem is 1..40 of
  // [A-Za-z0-9_.-], not starting with '.'. On failure the previous files are untouched and the
  // temporary ones removed (kIoError or kInvalidInput). After a successful save,
  // info().payload_name and info().header_crc32c describe the files written (a freshly built
  // index has them empty / 0); do not call save concurrently with other calls on the same index.
  Status save(const std::filesystem::path& dir, std::string_view stem) const;

  // Both searches are const and may run from several threads at once. For many queries prefer
  // search_batch: the exact scan then runs as a blocked GEMM (several times faster per query).
  //
  // The k nearest segments to `query` (feature_dim() values, same scaling as the points), sorted by
  // (distance, segment_id). k >= size() returns every point, exactly. kLinear returns exactly what
  // a brute-force scan returns: distance = float(sqrt(Σ_i (double(x_i) - double(q_i))²)), summed
  // in order i = 0..dim-1, smallest k by (distance, segment_id). Approximate algorithms return
  // FLANN's candidates re-ranked by that same distance. kInvalidInput for a wrong length, a
  // non-finite value or k < 0.
  Result<std::vector<Neighbour>> search(const Eigen::Ref<const Eigen::RowVectorXf>& query,
                                        int k) const;
  // One result list per query row; same contract as search().
  Result<std::vector<std::vector<Neighbour>>> search_batch(
      const Eigen::Ref<const IndexMatrix>& queries, int k) const;

  const IndexHeaderInfo& info() const;
  IndexAlgorithm algorithm() const { return info().algorithm; }
  std::int64_t size() const { return static_cast<std::int64_t>(info().num_points); }
  int feature_dim() const { return static_cast<int>(info().feature_dim); }
  // Row i of points() is segment segment_ids()[i]. The view lives as long as the index.
  const std::vector<std::int64_t>& segment_ids() const;
  IndexMatrixView points() const;
  // Whether load() hashed the ids and points (false: its check record vouched for the files).
  // True for a built index.
  bool content_hashed() const;
  // The measurements behind the choice (empty for exact-by-size builds and loaded indices).
  const std::vector<IndexTuningTrial>& tuning_trials() const;

 private:
  struct Impl;
  explicit PhaseIndex(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Parses and checks the fixed header at the start of `bytes` (a whole .mdbidx file or just its
// first header_size bytes): magic, version, header size, CRC-32C, then every field's range and
// consistency. Bounded, allocation-free beyond the result, and never crashes on any input (it is
// the fuzz target). It does not look at the data sections or the payload. `where` prefixes
// errors. kCorrupt, or kUnsupported for a format version newer than kIndexFormatVersion.
Result<IndexHeaderInfo> read_index_header(std::string_view bytes, std::string_view where);

// kStale if `info` was built for another store or model than `expected`: names the first
// differing field (db_schema_version, phase, model_id, rbm_sha256, metric_weights_sha256,
// segments_sha256), both values, and "run `motiondb index --db <store_name>`".
Status check_index_identity(const IndexHeaderInfo& info, const IndexIdentity& expected,
                            std::string_view where, std::string_view store_name = "<store>");

// Everything load() checks except handing the payload to FLANN — for `motiondb verify`. With
// `expected`, the identity too. Always hashes everything (IndexLoadOptions::kFull) and, when that
// passes, writes the check record the next load can trust.
Result<IndexHeaderInfo> verify_index_files(const std::filesystem::path& header_path,
                                           const std::optional<IndexIdentity>& expected,
                                           std::string_view store_name = "<store>");

}  // namespace motiondb

#endif  // MOTIONDB_PHASE_INDEX_H_
