// The only translation unit that includes FLANN. Why it looks the way it does:
//  - FLANN aborts the process (a second throw from ~LoadArchive) on a file that does not fit the
//    dataset, and segfaults on a missing one, so every byte is checked here first and FLANN then
//    parses the already-validated bytes from memory (fmemopen), never the file itself.
//  - FLANN keeps no data set, so the points live in our header file and in Impl, and the
//    flann::Matrix handed to FLANN points into Impl's own buffer (Matrix does not own memory).
//  - FLANN's save ignores fclose errors; we serialize to memory (open_memstream) and write the
//    bytes ourselves, checking every call, then re-read them.
//  - FLANN's search is approximate and its tie order arbitrary, so every candidate it returns is
//    re-ranked by one exactly defined distance (double accumulation), sorted by (distance, id).
#include "motiondb/phase_index.h"

#include <fcntl.h>
#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_index.h>
#include <flann/algorithms/kmeans_index.h>
#include <flann/general.h>
#include <flann/util/matrix.h>
#include <flann/util/serialization.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <system_error>
#include <utility>

#include "crc32c.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "phase_index.cc writes the id and point arrays as raw little-endian memory"
#endif

namespace motiondb {
namespace {

namespace fs = std::filesystem;
using FlannDistance = flann::L2<float>;
using FlannIndex = flann::NNIndex<FlannDistance>;

constexpr char kMagic[8] = {'M', 'D', 'B', 'I', 'D', 'X', '\r', '\n'};
constexpr std::uint32_t kDistanceEuclidean = 1;
constexpr std::size_t kPayloadNameBytes = 64;
constexpr std::size_t kMaxStemLength = 40;
constexpr int kTuningK = 10;
constexpr std::uint64_t kMaxPayloadSize = 1ull << 40;

// Byte offsets of the v1 header fields (doc/index_format.md, "Header").
enum Offset : std::size_t {
  kOffMagic = 0,
  kOffFormatVersion = 8,
  kOffHeaderSize = 12,
  kOffDbSchemaVersion = 16,
  kOffPhase = 20,
  kOffFeatureDim = 24,
  kOffDistance = 28,
  kOffAlgorithm = 32,
  kOffRequestedAlgorithm = 36,
  kOffNumPoints = 40,
  kOffModelId = 48,
  kOffRbmSha = 56,
  kOffMetricSha = 88,
  kOffSegmentsSha = 120,
  kOffSegmentIdsSha = 152,
  kOffPointsSha = 184,
  kOffBuildId = 216,
  kOffPayloadSize = 224,
  kOffPayloadSha = 232,
  kOffPayloadName = 264,
  kOffKdTreeTrees = 328,
  kOffKMeansBranching = 332,
  kOffKMeansIterations = 336,
  kOffSearchChecks = 340,
  kOffTuningQueries = 344,
  kOffTuningK = 348,
  kOffTuningSeed = 352,
  kOffMeasuredRecall = 360,
  kOffExactSeconds = 368,
  kOffApproxSeconds = 376,
  kOffReserved = 384,
  kOffCrcV1 = 388,  // always header_size - 4
};
static_assert(kOffCrcV1 + 4 == kIndexHeaderSizeV1, "v1 layout and kIndexHeaderSizeV1 disagree");

// ---------------------------------------------------------------------------------------------
// Little-endian field codec.

void put_u32(std::string* out, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) (*out)[at + i] = static_cast<char>((v >> (8 * i)) & 0xFFu);
}
void put_u64(std::string* out, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) (*out)[at + i] = static_cast<char>((v >> (8 * i)) & 0xFFu);
}
void put_f64(std::string* out, std::size_t at, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  put_u64(out, at, bits);
}
void put_digest(std::string* out, std::size_t at, const Sha256Digest& d) {
  std::memcpy(out->data() + at, d.data(), d.size());
}
std::uint32_t get_u32(std::string_view in, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t{static_cast<std::uint8_t>(in[at + i])} << (8 * i);
  return v;
}
std::uint64_t get_u64(std::string_view in, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= std::uint64_t{static_cast<std::uint8_t>(in[at + i])} << (8 * i);
  return v;
}
double get_f64(std::string_view in, std::size_t at) {
  const std::uint64_t bits = get_u64(in, at);
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}
Sha256Digest get_digest(std::string_view in, std::size_t at) {
  Sha256Digest d;
  std::memcpy(d.data(), in.data() + at, d.size());
  return d;
}

std::string hex16(std::uint64_t v) {
  static const char kDigits[] = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i, v >>= 4) s[i] = kDigits[v & 0xFu];
  return s;
}

bool is_zero(const Sha256Digest& d) {
  return std::all_of(d.begin(), d.end(), [](std::uint8_t b) { return b == 0; });
}

Error corrupt(std::string_view where, std::string what) {
  return Error(ErrorCode::kCorrupt, std::string(where), std::move(what));
}

std::string path_string(const fs::path& p) { return p.string(); }

Sha256Digest digest_of(const void* data, std::size_t size) {
  Sha256 hasher;
  hasher.update(data, size);
  return hasher.finish();
}

Sha256Digest ids_digest(const std::vector<std::int64_t>& ids) {
  return digest_of(ids.data(), ids.size() * sizeof(std::int64_t));
}

Sha256Digest points_digest(const IndexMatrix& points) {
  return digest_of(points.data(), static_cast<std::size_t>(points.size()) * sizeof(float));
}

// build_id: the first 8 bytes (little-endian) of SHA-256(payload_sha256 ‖ points_sha256 ‖
// segment_ids_sha256), so that a payload's name changes whenever its content or data does.
std::uint64_t derive_build_id(const Sha256Digest& payload, const Sha256Digest& points,
                              const Sha256Digest& ids) {
  Sha256 hasher;
  hasher.update(payload.data(), payload.size());
  hasher.update(points.data(), points.size());
  hasher.update(ids.data(), ids.size());
  const Sha256Digest d = hasher.finish();
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= std::uint64_t{d[i]} << (8 * i);
  return v;
}

bool valid_stem(std::string_view stem) {
  if (stem.empty() || stem.size() > kMaxStemLength || stem.front() == '.') return false;
  return std::all_of(stem.begin(), stem.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
}

std::string payload_file_name(std::string_view stem, std::uint64_t build_id) {
  return std::string(stem) + "-" + hex16(build_id) + kIndexPayloadExtension;
}

// ---------------------------------------------------------------------------------------------
// The one distance every search result carries.

float exact_distance(const float* x, const float* q, int dim) {
  double sum = 0;
  for (int i = 0; i < dim; ++i) {
    const double t = static_cast<double>(x[i]) - static_cast<double>(q[i]);
    sum += t * t;
  }
  return static_cast<float>(std::sqrt(sum));
}

struct Hit {
  float distance;
  std::uint32_t row;
};

// Sorts by (distance, segment id) and keeps the first k.
void rank_hits(std::vector<Hit>* hits, const std::vector<std::int64_t>& ids, std::size_t k) {
  const auto less = [&ids](const Hit& a, const Hit& b) {
    if (a.distance != b.distance) return a.distance < b.distance;
    return ids[a.row] < ids[b.row];
  };
  if (hits->size() > k) {
    std::partial_sort(hits->begin(), hits->begin() + static_cast<std::ptrdiff_t>(k), hits->end(),
                      less);
    hits->resize(k);
  } else {
    std::sort(hits->begin(), hits->end(), less);
  }
}

// ---------------------------------------------------------------------------------------------
// Exact scan. Squared distances are first estimated in float by a blocked GEMM,
//   ‖x−q‖² = ‖x−μ‖² + ‖q−μ‖² − 2(x·(q−μ) − μ·(q−μ)),
// with μ the data mean (centring only the queries keeps the norms, hence the rounding error,
// small without touching the rows, so one query costs one pass over the matrix); every row whose
// estimate could still be among the k best is then re-ranked by exact_distance. The estimate's
// error is at most eps = (dim+16)·2⁻²³·(max‖x−μ‖² + ‖q−μ‖² + 2(max‖x‖ + ‖μ‖)‖q−μ‖) — a generous
// multiple of the γ_n bound for dot products — and the k-th smallest estimate T exceeds the true
// k-th distance by at most eps, so keeping every row with estimate ≤ (T + 2·eps)·(1+2⁻¹⁸) keeps
// every row the brute-force scan could rank in the top k, ties and the float rounding of the
// square root included. The result is therefore identical to a full scan with exact_distance.
class ExactScanner {
 public:
  void init(const IndexMatrix* points) {
    points_ = points;
    const auto n = points->rows();
    const auto d = points->cols();
    Eigen::RowVectorXd mean = Eigen::RowVectorXd::Zero(d);
    for (Eigen::Index r = 0; r < n; ++r) mean += points->row(r).cast<double>();
    mean /= static_cast<double>(std::max<Eigen::Index>(n, 1));
    mean_ = mean.cast<float>();
    const Eigen::RowVectorXd mean_f = mean_.cast<double>();
    mean_length_ = mean_f.norm();
    norms_.resize(n);
    max_norm_ = 0;
    max_length_ = 0;
    for (Eigen::Index r = 0; r < n; ++r) {
      const Eigen::RowVectorXd x = points->row(r).cast<double>();
      norms_[r] = static_cast<float>((x - mean_f).squaredNorm());
      max_norm_ = std::max(max_norm_, double{norms_[r]});
      max_length_ = std::max(max_length_, x.norm());
    }
  }

  // queries: m rows, contiguous row-major, dim columns. Returns, per query, the k best rows.
  std::vector<std::vector<Hit>> search(const IndexMatrix& queries, std::size_t k,
                                       const std::vector<std::int64_t>& ids) const {
    const IndexMatrix& x = *points_;
    const Eigen::Index n = x.rows();
    const int dim = static_cast<int>(x.cols());
    const Eigen::Index m = queries.rows();
    std::vector<std::vector<Hit>> out(static_cast<std::size_t>(m));
    if (k == 0 || n == 0) return out;
    if (k >= static_cast<std::size_t>(n)) {
      for (Eigen::Index j = 0; j < m; ++j) {
        auto& hits = out[static_cast<std::size_t>(j)];
        hits.reserve(static_cast<std::size_t>(n));
        for (Eigen::Index r = 0; r < n; ++r) {
          hits.push_back({exact_distance(x.row(r).data(), queries.row(j).data(), dim),
                          static_cast<std::uint32_t>(r)});
        }
        rank_hits(&hits, ids, k);
      }
      return out;
    }
    // Small batches go one query at a time (a GEMV): a skinny GEMM repacks the whole matrix
    // for too little work (measured: 8 queries cost 2x more each than 1 or 64).
    const Eigen::Index kQueryBlock = m < 16 ? 1 : 64;
    constexpr Eigen::Index kRowBlock = 2048;
    const double eps_factor = (dim + 16) * std::ldexp(1.0, -23);
    const double widen = 1 + std::ldexp(1.0, -18);
    const std::size_t first_capacity = std::max<std::size_t>(4 * k, 256);
    struct Candidate {
      float estimate;
      std::uint32_t row;
    };
    // Allocated once per call: large allocations cost page faults on every query block.
    const Eigen::Index max_b = std::min(kQueryBlock, m);
    IndexMatrix centered(max_b, dim);
    Eigen::VectorXf offset(max_b);  // ‖q−μ‖² + 2μ·(q−μ): estimate = ‖x−μ‖² + offset − 2x·(q−μ)
    Eigen::MatrixXf gram(std::min(kRowBlock, n), max_b);
    std::vector<double> eps(static_cast<std::size_t>(max_b));
    std::vector<float> limit(eps.size());
    std::vector<std::size_t> capacity(eps.size());
    std::vector<std::vector<Candidate>> candidates(eps.size());
    for (auto& c : candidates) c.reserve(first_capacity + 1);
    // Keeps the k best estimates of query j and every row within the margin of the k-th.
    const auto prune = [&](std::size_t j) {
      auto& c = candidates[j];
      if (c.size() < k) return;
      std::nth_element(
          c.begin(), c.begin() + static_cast<std::ptrdiff_t>(k - 1), c.end(),
          [](const Candidate& a, const Candidate& o) { return a.estimate < o.estimate; });
      const double kth = c[k - 1].estimate;
      limit[j] = std::min(limit[j], static_cast<float>((kth + 2.0 * eps[j]) * widen +
                                                       std::numeric_limits<float>::min()));
      const float lim = limit[j];
      c.erase(std::remove_if(c.begin(), c.end(),
                             [lim](const Candidate& a) { return a.estimate > lim; }),
              c.end());
      capacity[j] = std::max(capacity[j], 2 * c.size());
    };
    for (Eigen::Index q0 = 0; q0 < m; q0 += kQueryBlock) {
      const Eigen::Index b = std::min(kQueryBlock, m - q0);
      centered.topRows(b) = queries.middleRows(q0, b).rowwise() - mean_;
      const Eigen::RowVectorXd mean = mean_.cast<double>();
      for (Eigen::Index j = 0; j < b; ++j) {
        const Eigen::RowVectorXd c = centered.row(j).cast<double>();
        const double qn = c.squaredNorm();
        offset[j] = static_cast<float>(qn + 2.0 * c.dot(mean));
        eps[j] = eps_factor * (max_norm_ + qn + 2.0 * (max_length_ + mean_length_) * std::sqrt(qn));
        limit[j] = std::numeric_limits<float>::infinity();
        capacity[j] = first_capacity;
        candidates[j].clear();
      }
      for (Eigen::Index r0 = 0; r0 < n; r0 += kRowBlock) {
        const Eigen::Index rr = std::min(kRowBlock, n - r0);
        gram.topLeftCorner(rr, b).noalias() =
            x.middleRows(r0, rr) * centered.topRows(b).transpose();
        for (Eigen::Index col = 0; col < b; ++col) {
          const auto j = static_cast<std::size_t>(col);
          float lim = limit[j];
          const float off = offset[col];
          const float* g = gram.col(col).data();
          auto& c = candidates[j];
          for (Eigen::Index r = 0; r < rr; ++r) {
            const float estimate = norms_[r0 + r] + off - 2.0f * g[r];
            if (estimate > lim) continue;
            c.push_back({estimate, static_cast<std::uint32_t>(r0 + r)});
            if (c.size() >= capacity[j]) {
              prune(j);
              lim = limit[j];
            }
          }
        }
      }
      for (Eigen::Index col = 0; col < b; ++col) {
        const auto j = static_cast<std::size_t>(col);
        prune(j);
        auto& hits = out[static_cast<std::size_t>(q0 + col)];
        hits.reserve(candidates[j].size());
        const float* q = queries.row(q0 + col).data();
        for (const Candidate& c : candidates[j]) {
          hits.push_back({exact_distance(x.row(c.row).data(), q, dim), c.row});
        }
        rank_hits(&hits, ids, k);
      }
    }
    return out;
  }

 private:
  const IndexMatrix* points_ = nullptr;
  Eigen::RowVectorXf mean_;
  Eigen::VectorXf norms_;   // ‖x−μ‖² per row
  double max_norm_ = 0;     // max ‖x−μ‖²
  double max_length_ = 0;   // max ‖x‖
  double mean_length_ = 0;  // ‖μ‖
};

// ---------------------------------------------------------------------------------------------
// FLANN, behind four functions. Every call is wrapped: FLANN throws FLANNException (a
// std::runtime_error) and std::bad_alloc.

struct FlannParams {
  IndexAlgorithm algorithm = IndexAlgorithm::kLinear;
  int trees = 0, branching = 0, iterations = 0, checks = 0;
};

flann::flann_algorithm_t flann_type(IndexAlgorithm algorithm) {
  return algorithm == IndexAlgorithm::kKdTree ? flann::FLANN_INDEX_KDTREE
                                              : flann::FLANN_INDEX_KMEANS;
}

// `dataset` must outlive the returned index (flann::Matrix does not own memory).
std::unique_ptr<FlannIndex> make_flann_index(const flann::Matrix<float>& dataset,
                                             const FlannParams& p) {
  if (p.algorithm == IndexAlgorithm::kKdTree) {
    return std::make_unique<flann::KDTreeIndex<FlannDistance>>(dataset,
                                                               flann::KDTreeIndexParams(p.trees));
  }
  return std::make_unique<flann::KMeansIndex<FlannDistance>>(
      dataset,
      flann::KMeansIndexParams(p.branching, p.iterations, flann::FLANN_CENTERS_RANDOM, 0.2f));
}

flann::Matrix<float> flann_view(const IndexMatrix& points) {
  return flann::Matrix<float>(const_cast<float*>(points.data()),
                              static_cast<std::size_t>(points.rows()),
                              static_cast<std::size_t>(points.cols()));
}

Result<std::unique_ptr<FlannIndex>> build_flann(const IndexMatrix& points, const FlannParams& p,
                                                std::string_view where) {
  try {
    auto index = make_flann_index(flann_view(points), p);
    index->buildIndex();
    return index;
  } catch (const std::exception& e) {
    return Error(ErrorCode::kInternal, std::string(where),
                 std::string("FLANN failed to build the ") + index_algorithm_name(p.algorithm) +
                     " index: " + e.what());
  }
}

Result<std::string> serialize_flann(const FlannIndex& index, std::string_view where) {
  char* buffer = nullptr;
  std::size_t length = 0;
  FILE* stream = open_memstream(&buffer, &length);
  if (stream == nullptr) {
    return Error(ErrorCode::kIoError, std::string(where), "open_memstream failed");
  }
  std::string error;
  try {
    const_cast<FlannIndex&>(index).saveIndex(stream);
  } catch (const std::exception& e) {
    error = std::string("FLANN failed to serialize the index: ") + e.what();
  }
  const bool closed = std::fclose(stream) == 0;
  std::string bytes =
      (buffer != nullptr && error.empty() && closed) ? std::string(buffer, length) : std::string();
  std::free(buffer);
  if (!error.empty()) return Error(ErrorCode::kInternal, std::string(where), error);
  if (!closed || bytes.empty()) {
    return Error(ErrorCode::kIoError, std::string(where), "serializing the FLANN index failed");
  }
  return bytes;
}

// FLANN's own header, at the start of its (otherwise LZ4-compressed) file, in host layout.
Status check_flann_header(std::string_view payload, IndexAlgorithm algorithm, std::uint64_t rows,
                          std::uint32_t cols, std::string_view where) {
  flann::IndexHeaderStruct head;
  if (payload.size() < sizeof head) {
    return corrupt(where, "payload is " + std::to_string(payload.size()) +
                              " bytes, shorter than FLANN's header");
  }
  std::memcpy(&head, payload.data(), sizeof head);
  if (std::strncmp(head.signature, "FLANN_INDEX_v", 13) != 0) {
    return corrupt(where, "payload does not start with FLANN's signature");
  }
  if (head.data_type != flann::FLANN_FLOAT32) {
    return corrupt(where, "payload holds a FLANN index of another element type");
  }
  if (head.index_type != flann_type(algorithm)) {
    return corrupt(where, std::string("payload is not a FLANN ") + index_algorithm_name(algorithm) +
                              " index as the header says");
  }
  if (head.rows != rows || head.cols != cols) {
    return corrupt(where, "payload indexes " + std::to_string(head.rows) + " x " +
                              std::to_string(head.cols) + " points, header says " +
                              std::to_string(rows) + " x " + std::to_string(cols));
  }
  if (head.compression != 1 || head.first_block_size == 0 ||
      head.first_block_size >= payload.size()) {
    return corrupt(where, "payload's FLANN block layout is invalid");
  }
  return {};
}

// `payload` must already be validated (SHA-256 against the header, check_flann_header).
Result<std::unique_ptr<FlannIndex>> deserialize_flann(std::string* payload,
                                                      const IndexMatrix& points,
                                                      const FlannParams& p,
                                                      std::string_view where) {
  FILE* stream = fmemopen(payload->data(), payload->size(), "rb");
  if (stream == nullptr) {
    return Error(ErrorCode::kIoError, std::string(where), "fmemopen failed");
  }
  std::unique_ptr<FlannIndex> index;
  std::string error;
  try {
    index = make_flann_index(flann_view(points), p);
    index->loadIndex(stream);
  } catch (const std::exception& e) {
    error = e.what();
  }
  std::fclose(stream);
  if (!error.empty()) {
    return corrupt(where, "FLANN rejected the payload: " + error);
  }
  if (index->size() != static_cast<std::size_t>(points.rows()) ||
      index->veclen() != static_cast<std::size_t>(points.cols())) {
    return corrupt(where, "FLANN's loaded index does not match the header's counts");
  }
  return index;
}

// FLANN's candidates for each query, re-ranked exactly.
Result<std::vector<std::vector<Hit>>> search_flann(const FlannIndex& index,
                                                   const IndexMatrix& points,
                                                   const IndexMatrix& queries, std::size_t k,
                                                   int checks,
                                                   const std::vector<std::int64_t>& ids) {
  const auto m = static_cast<std::size_t>(queries.rows());
  const int dim = static_cast<int>(points.cols());
  std::vector<std::size_t> rows(m * k, std::numeric_limits<std::size_t>::max());
  std::vector<float> squared(m * k);
  flann::Matrix<std::size_t> row_matrix(rows.data(), m, k);
  flann::Matrix<float> dist_matrix(squared.data(), m, k);
  flann::SearchParams params(checks, 0.0f, true);
  params.cores = 1;
  try {
    index.knnSearch(flann_view(queries), row_matrix, dist_matrix, k, params);
  } catch (const std::exception& e) {
    return Error(ErrorCode::kInternal, "", std::string("FLANN search failed: ") + e.what());
  }
  std::vector<std::vector<Hit>> out(m);
  const auto n = static_cast<std::size_t>(points.rows());
  for (std::size_t j = 0; j < m; ++j) {
    std::vector<std::uint32_t> found;
    for (std::size_t i = 0; i < k; ++i) {
      if (rows[j * k + i] < n) found.push_back(static_cast<std::uint32_t>(rows[j * k + i]));
    }
    std::sort(found.begin(), found.end());
    found.erase(std::unique(found.begin(), found.end()), found.end());
    auto& hits = out[j];
    for (std::uint32_t r : found) {
      hits.push_back({exact_distance(points.row(r).data(), queries.row(j).data(), dim), r});
    }
    rank_hits(&hits, ids, k);
  }
  return out;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

// ---------------------------------------------------------------------------------------------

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

struct PhaseIndex::Impl {
  IndexHeaderInfo info;
  IndexMatrix points;
  std::vector<std::int64_t> ids;
  ExactScanner exact;
  std::unique_ptr<FlannIndex> flann;  // null for kLinear; indexes `points`
  std::string payload;                // FLANN's serialization of `flann`
  std::vector<IndexTuningTrial> trials;

  FlannParams flann_params() const {
    return {info.algorithm, static_cast<int>(info.kdtree_trees),
            static_cast<int>(info.kmeans_branching), static_cast<int>(info.kmeans_iterations),
            static_cast<int>(info.search_checks)};
  }
};

PhaseIndex::PhaseIndex(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PhaseIndex::PhaseIndex(PhaseIndex&& other) noexcept = default;
PhaseIndex& PhaseIndex::operator=(PhaseIndex&& other) noexcept = default;
PhaseIndex::~PhaseIndex() = default;

const IndexHeaderInfo& PhaseIndex::info() const { return impl_->info; }
const std::vector<std::int64_t>& PhaseIndex::segment_ids() const { return impl_->ids; }
const IndexMatrix& PhaseIndex::points() const { return impl_->points; }
const std::vector<IndexTuningTrial>& PhaseIndex::tuning_trials() const { return impl_->trials; }

// ---------------------------------------------------------------------------------------------
// Search.

Result<std::vector<std::vector<Neighbour>>> PhaseIndex::search_batch(
    const Eigen::Ref<const IndexMatrix>& queries, int k) const {
  const Impl& im = *impl_;
  if (k < 0) {
    return Error(ErrorCode::kInvalidInput, "search", "k must be >= 0, got " + std::to_string(k));
  }
  if (queries.cols() != im.points.cols()) {
    return Error(ErrorCode::kInvalidInput, "search",
                 "query has " + std::to_string(queries.cols()) + " values, the index " +
                     std::to_string(im.points.cols()));
  }
  if (!queries.allFinite()) {
    return Error(ErrorCode::kInvalidInput, "search", "query contains a NaN or infinite value");
  }
  const IndexMatrix q = queries;  // contiguous, as FLANN and the scanner want it
  const auto n = static_cast<std::size_t>(im.points.rows());
  const std::size_t kk = std::min(static_cast<std::size_t>(k), n);
  std::vector<std::vector<Hit>> hits;
  if (im.flann == nullptr || kk == n || kk == 0) {
    hits = im.exact.search(q, kk, im.ids);
  } else {
    MOTIONDB_TRY(hits, search_flann(*im.flann, im.points, q, kk,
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
// Build and the measured choice of algorithm.

namespace {

Status check_options(const IndexBuildOptions& o) {
  const auto bad = [](std::string what) {
    return Error(ErrorCode::kInvalidInput, "index build options", std::move(what));
  };
  if (static_cast<std::uint32_t>(o.algorithm) > 3) return bad("unknown algorithm");
  if (o.kdtree_trees < 1 || o.kdtree_trees > 64) return bad("kdtree_trees must be in 1..64");
  if (o.kmeans_branching < 2 || o.kmeans_branching > 1024) {
    return bad("kmeans_branching must be in 2..1024");
  }
  if (o.kmeans_iterations < 1 || o.kmeans_iterations > 1000) {
    return bad("kmeans_iterations must be in 1..1000");
  }
  if (o.search_checks < 0 || o.search_checks > (1 << 20)) {
    return bad("search_checks must be in 0..1048576");
  }
  if (o.max_checks < 16 || o.max_checks > (1 << 20))
    return bad("max_checks must be in 16..1048576");
  if (!(o.target_recall > 0 && o.target_recall <= 1)) return bad("target_recall must be in (0, 1]");
  if (!(o.min_speedup >= 0) || !std::isfinite(o.min_speedup)) {
    return bad("min_speedup must be finite and >= 0");
  }
  if (o.tuning_queries < 0 || o.tuning_queries > 100000) {
    return bad("tuning_queries must be in 0..100000");
  }
  return {};
}

struct HeldOut {
  IndexMatrix base, queries;
  std::vector<std::int64_t> base_ids;
};

// The held-out split: `count` rows drawn without replacement by a partial Fisher-Yates shuffle
// driven by std::mt19937_64(seed) (its output sequence is fixed by the standard; we reduce it
// ourselves rather than through a distribution, whose algorithm is not).
HeldOut split_held_out(const IndexMatrix& points, const std::vector<std::int64_t>& ids,
                       std::size_t count, std::uint64_t seed) {
  const auto n = static_cast<std::size_t>(points.rows());
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t j = i + static_cast<std::size_t>(rng() % (n - i));
    std::swap(order[i], order[j]);
  }
  std::vector<bool> held(n, false);
  for (std::size_t i = 0; i < count; ++i) held[order[i]] = true;
  HeldOut h;
  h.base.resize(static_cast<Eigen::Index>(n - count), points.cols());
  h.queries.resize(static_cast<Eigen::Index>(count), points.cols());
  Eigen::Index b = 0, q = 0;
  for (std::size_t r = 0; r < n; ++r) {
    const auto row = static_cast<Eigen::Index>(r);
    if (held[r]) {
      h.queries.row(q++) = points.row(row);
    } else {
      h.base.row(b++) = points.row(row);
      h.base_ids.push_back(ids[r]);
    }
  }
  return h;
}

// Fraction of the true k nearest (by distance: ties count) that `found` recovered.
double recall_at_k(const std::vector<std::vector<Hit>>& exact,
                   const std::vector<std::vector<Hit>>& found) {
  std::size_t hit = 0, total = 0;
  for (std::size_t j = 0; j < exact.size(); ++j) {
    if (exact[j].empty()) continue;
    const float kth = exact[j].back().distance;
    std::size_t h = 0;
    for (const Hit& f : found[j]) h += f.distance <= kth ? 1 : 0;
    hit += std::min(h, exact[j].size());
    total += exact[j].size();
  }
  return total == 0 ? 1.0 : static_cast<double>(hit) / static_cast<double>(total);
}

struct Choice {
  FlannParams params;  // kLinear: no FLANN
  std::uint32_t tuning_queries = 0;
  double recall = 1.0, exact_seconds = 0, approx_seconds = 0;
};

template <class F>
double time_best_of_two(F&& run) {
  auto start = std::chrono::steady_clock::now();
  run();
  const double first = seconds_since(start);
  if (first > 0.5) return first;
  start = std::chrono::steady_clock::now();
  run();
  return std::min(first, seconds_since(start));
}

// Measures `candidates` on the held-out split and returns the choice (kLinear if none qualifies
// and `allow_linear`; otherwise the best of the first candidate's ladder).
Result<Choice> choose_structure(const IndexMatrix& points, const std::vector<std::int64_t>& ids,
                                const std::vector<FlannParams>& candidates, bool allow_linear,
                                const IndexBuildOptions& o, std::vector<IndexTuningTrial>* trials,
                                std::string_view where) {
  const auto n = static_cast<std::size_t>(points.rows());
  const std::size_t s = std::min(static_cast<std::size_t>(o.tuning_queries), n / 5);
  Choice choice;
  if (s == 0) {  // too few points to measure anything
    if (allow_linear) return choice;
    choice.params = candidates.front();
    if (choice.params.checks == 0) choice.params.checks = 128;
    return choice;
  }
  const HeldOut h = split_held_out(points, ids, s, o.seed);
  ExactScanner scanner;
  scanner.init(&h.base);
  const std::size_t k = std::min<std::size_t>(kTuningK, h.base.rows());
  std::vector<std::vector<Hit>> exact;
  const double exact_time =
      time_best_of_two([&] { exact = scanner.search(h.queries, k, h.base_ids); });
  const double exact_per_query = exact_time / static_cast<double>(s);

  bool have_best = false;
  Choice best;
  double best_speedup = -1;
  Choice fallback;  // explicit algorithm that never reached the target: its best recall
  fallback.recall = -1;
  for (const FlannParams& candidate : candidates) {
    // Candidates come cheapest-to-build first; the first that qualifies is kept (k-means trees
    // take 5-10x longer to build than k-d forests on the measured shapes, for similar speed-ups).
    if (allow_linear && have_best && best_speedup >= o.min_speedup &&
        static_cast<std::int64_t>(n) < o.compare_structures_above) {
      break;
    }
    const auto build_start = std::chrono::steady_clock::now();
    MOTIONDB_TRY(auto index, build_flann(h.base, candidate, where));
    const double build_seconds = seconds_since(build_start);
    std::vector<int> ladder;
    if (candidate.checks > 0) {
      ladder.push_back(candidate.checks);
    } else {
      for (int c = 16; c <= o.max_checks; c *= 2) ladder.push_back(c);
    }
    for (int checks : ladder) {
      std::vector<std::vector<Hit>> found;
      Status failed;
      const double t = time_best_of_two([&] {
        auto r = search_flann(*index, h.base, h.queries, k, checks, h.base_ids);
        if (r.ok()) {
          found = std::move(r).value();
        } else {
          failed = r.error();
        }
      });
      if (!failed.ok()) return failed.error();
      const double recall = recall_at_k(exact, found);
      const double per_query = t / static_cast<double>(s);
      trials->push_back(
          {candidate.algorithm, checks, recall, per_query, exact_per_query, build_seconds});
      Choice c;
      c.params = candidate;
      c.params.checks = checks;
      c.tuning_queries = static_cast<std::uint32_t>(s);
      c.recall = recall;
      c.exact_seconds = exact_per_query;
      c.approx_seconds = per_query;
      if (recall > fallback.recall) fallback = c;
      if (recall >= o.target_recall) {
        const double speedup = per_query > 0 ? exact_per_query / per_query : 1e9;
        if (speedup > best_speedup) {
          best = c;
          best_speedup = speedup;
          have_best = true;
        }
        break;
      }
      // More checks only cost more; once slower than the exact scan, stop (when it may win).
      if (allow_linear && per_query * o.min_speedup > exact_per_query) break;
    }
  }
  if (allow_linear) {
    if (have_best && best_speedup >= o.min_speedup) return best;
    Choice linear;
    linear.tuning_queries = static_cast<std::uint32_t>(s);
    linear.exact_seconds = exact_per_query;
    linear.approx_seconds = exact_per_query;
    return linear;
  }
  return have_best ? best : fallback;
}

Status check_build_input(const IndexMatrix& points, const std::vector<std::int64_t>& ids,
                         const IndexIdentity& identity) {
  const auto bad = [](std::string what) {
    return Error(ErrorCode::kInvalidInput, "index build", std::move(what));
  };
  if (points.rows() == 0) return bad("no points: the phase has no segments");
  if (static_cast<std::uint64_t>(points.rows()) > kMaxIndexPoints) return bad("too many points");
  if (points.cols() == 0 || static_cast<std::uint64_t>(points.cols()) > kMaxIndexFeatureDim) {
    return bad("feature dimension " + std::to_string(points.cols()) + " outside 1.." +
               std::to_string(kMaxIndexFeatureDim));
  }
  if (static_cast<std::size_t>(points.rows()) != ids.size()) {
    return bad(std::to_string(points.rows()) + " points but " + std::to_string(ids.size()) +
               " segment ids");
  }
  if (identity.phase < 1 || identity.phase > 7) {
    return bad("phase " + std::to_string(identity.phase) + " outside 1..7");
  }
  for (Eigen::Index r = 0; r < points.rows(); ++r) {
    if (!points.row(r).allFinite()) {
      return bad("point of segment " + std::to_string(ids[static_cast<std::size_t>(r)]) +
                 " contains a NaN or infinite value");
    }
  }
  std::vector<std::int64_t> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
  if (dup != sorted.end()) return bad("segment id " + std::to_string(*dup) + " appears twice");
  return {};
}

}  // namespace

Result<PhaseIndex> PhaseIndex::build(const IndexMatrix& points,
                                     std::vector<std::int64_t> segment_ids,
                                     const IndexIdentity& identity,
                                     const IndexBuildOptions& options) {
  MOTIONDB_TRY_STATUS(check_options(options));
  MOTIONDB_TRY_STATUS(check_build_input(points, segment_ids, identity));
  const std::string where = "phase " + std::to_string(identity.phase) + " index";
  try {
    auto im = std::make_unique<Impl>();
    im->points = points;
    im->ids = std::move(segment_ids);

    const IndexAlgorithm requested = options.exact ? IndexAlgorithm::kLinear : options.algorithm;
    FlannParams kd{IndexAlgorithm::kKdTree, options.kdtree_trees, 0, 0, options.search_checks};
    FlannParams km{IndexAlgorithm::kKMeans, 0, options.kmeans_branching, options.kmeans_iterations,
                   options.search_checks};
    Choice choice;
    if (requested == IndexAlgorithm::kAuto && im->points.rows() >= options.exact_below) {
      const std::vector<FlannParams> both = {kd, km};
      MOTIONDB_TRY(choice,
                   choose_structure(im->points, im->ids, both, true, options, &im->trials, where));
    } else if (requested == IndexAlgorithm::kKdTree || requested == IndexAlgorithm::kKMeans) {
      const std::vector<FlannParams> one = {requested == IndexAlgorithm::kKdTree ? kd : km};
      MOTIONDB_TRY(choice,
                   choose_structure(im->points, im->ids, one, false, options, &im->trials, where));
    }

    IndexHeaderInfo& info = im->info;
    info.identity = identity;
    info.feature_dim = static_cast<std::uint32_t>(im->points.cols());
    info.num_points = static_cast<std::uint64_t>(im->points.rows());
    info.algorithm = choice.params.algorithm;
    info.requested_algorithm = requested;
    if (info.algorithm == IndexAlgorithm::kKdTree) {
      info.kdtree_trees = static_cast<std::uint32_t>(choice.params.trees);
    } else if (info.algorithm == IndexAlgorithm::kKMeans) {
      info.kmeans_branching = static_cast<std::uint32_t>(choice.params.branching);
      info.kmeans_iterations = static_cast<std::uint32_t>(choice.params.iterations);
    }
    info.search_checks = info.algorithm == IndexAlgorithm::kLinear
                             ? 0
                             : static_cast<std::uint32_t>(choice.params.checks);
    info.tuning_queries = choice.tuning_queries;
    info.tuning_k = choice.tuning_queries > 0 ? kTuningK : 0;
    info.tuning_seed = choice.tuning_queries > 0 ? options.seed : 0;
    info.measured_recall = choice.recall;
    info.exact_seconds_per_query = choice.exact_seconds;
    info.approx_seconds_per_query = choice.approx_seconds;
    info.segment_ids_sha256 = ids_digest(im->ids);
    info.points_sha256 = points_digest(im->points);

    im->exact.init(&im->points);
    if (info.algorithm != IndexAlgorithm::kLinear) {
      MOTIONDB_TRY(im->flann, build_flann(im->points, im->flann_params(), where));
      MOTIONDB_TRY(im->payload, serialize_flann(*im->flann, where));
      info.payload_size = im->payload.size();
      info.payload_sha256 = digest_of(im->payload.data(), im->payload.size());
    }
    info.build_id =
        derive_build_id(info.payload_sha256, info.points_sha256, info.segment_ids_sha256);
    return PhaseIndex(std::move(im));
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, where, "out of memory while building the index");
  }
}

// ---------------------------------------------------------------------------------------------
// The header: encode and the pure parser.

namespace {

std::string encode_header(const IndexHeaderInfo& info) {
  std::string h(kIndexHeaderSizeV1, '\0');
  std::memcpy(h.data() + kOffMagic, kMagic, sizeof kMagic);
  put_u32(&h, kOffFormatVersion, kIndexFormatVersion);
  put_u32(&h, kOffHeaderSize, kIndexHeaderSizeV1);
  put_u32(&h, kOffDbSchemaVersion, info.identity.db_schema_version);
  put_u32(&h, kOffPhase, info.identity.phase);
  put_u32(&h, kOffFeatureDim, info.feature_dim);
  put_u32(&h, kOffDistance, kDistanceEuclidean);
  put_u32(&h, kOffAlgorithm, static_cast<std::uint32_t>(info.algorithm));
  put_u32(&h, kOffRequestedAlgorithm, static_cast<std::uint32_t>(info.requested_algorithm));
  put_u64(&h, kOffNumPoints, info.num_points);
  put_u64(&h, kOffModelId, static_cast<std::uint64_t>(info.identity.model_id));
  put_digest(&h, kOffRbmSha, info.identity.rbm_sha256);
  put_digest(&h, kOffMetricSha, info.identity.metric_weights_sha256);
  put_digest(&h, kOffSegmentsSha, info.identity.segments_sha256);
  put_digest(&h, kOffSegmentIdsSha, info.segment_ids_sha256);
  put_digest(&h, kOffPointsSha, info.points_sha256);
  put_u64(&h, kOffBuildId, info.build_id);
  put_u64(&h, kOffPayloadSize, info.payload_size);
  put_digest(&h, kOffPayloadSha, info.payload_sha256);
  std::memcpy(h.data() + kOffPayloadName, info.payload_name.data(),
              std::min(info.payload_name.size(), kPayloadNameBytes - 1));
  put_u32(&h, kOffKdTreeTrees, info.kdtree_trees);
  put_u32(&h, kOffKMeansBranching, info.kmeans_branching);
  put_u32(&h, kOffKMeansIterations, info.kmeans_iterations);
  put_u32(&h, kOffSearchChecks, info.search_checks);
  put_u32(&h, kOffTuningQueries, info.tuning_queries);
  put_u32(&h, kOffTuningK, info.tuning_k);
  put_u64(&h, kOffTuningSeed, info.tuning_seed);
  put_f64(&h, kOffMeasuredRecall, info.measured_recall);
  put_f64(&h, kOffExactSeconds, info.exact_seconds_per_query);
  put_f64(&h, kOffApproxSeconds, info.approx_seconds_per_query);
  put_u32(&h, kOffReserved, 0);
  put_u32(&h, kOffCrcV1, crc32c(h.data(), kOffCrcV1));
  return h;
}

std::string uint_string(std::uint64_t v) { return std::to_string(v); }

// Field ranges and consistency, after the CRC matched.
Status check_header_fields(const IndexHeaderInfo& i, std::string_view raw_name,
                           std::string_view where) {
  const auto bad = [where](std::string what) { return corrupt(where, std::move(what)); };
  if (i.identity.phase < 1 || i.identity.phase > 7) {
    return bad("phase " + uint_string(i.identity.phase) + " outside 1..7");
  }
  if (i.feature_dim < 1 || i.feature_dim > kMaxIndexFeatureDim) {
    return bad("feature_dim " + uint_string(i.feature_dim) + " outside 1.." +
               uint_string(kMaxIndexFeatureDim));
  }
  if (i.num_points < 1 || i.num_points > kMaxIndexPoints) {
    return bad("num_points " + uint_string(i.num_points) + " outside 1.." +
               uint_string(kMaxIndexPoints));
  }
  const auto algorithm = static_cast<std::uint32_t>(i.algorithm);
  if (algorithm < 1 || algorithm > 3)
    return bad("algorithm " + uint_string(algorithm) + " unknown");
  if (static_cast<std::uint32_t>(i.requested_algorithm) > 3) {
    return bad("requested_algorithm " +
               uint_string(static_cast<std::uint32_t>(i.requested_algorithm)) + " unknown");
  }
  // The name: NUL-padded, nothing after the first NUL.
  const std::size_t len =
      raw_name.find('\0') == std::string_view::npos ? raw_name.size() : raw_name.find('\0');
  if (len == raw_name.size() || raw_name.find_first_not_of('\0', len) != std::string_view::npos) {
    return bad("payload_name is not NUL-padded");
  }
  const bool linear = i.algorithm == IndexAlgorithm::kLinear;
  if (linear) {
    if (i.payload_size != 0 || !is_zero(i.payload_sha256) || len != 0) {
      return bad("a linear index names a payload");
    }
    if (i.kdtree_trees != 0 || i.kmeans_branching != 0 || i.kmeans_iterations != 0 ||
        i.search_checks != 0) {
      return bad("a linear index has search-structure parameters");
    }
  } else {
    if (i.payload_size == 0 || i.payload_size > kMaxPayloadSize) {
      return bad("payload_size " + uint_string(i.payload_size) + " outside 1.." +
                 uint_string(kMaxPayloadSize));
    }
    const std::string suffix = "-" + hex16(i.build_id) + kIndexPayloadExtension;
    if (len <= suffix.size() ||
        i.payload_name.compare(len - suffix.size(), suffix.size(), suffix) != 0 ||
        !valid_stem(std::string_view(i.payload_name).substr(0, len - suffix.size()))) {
      return bad("payload_name '" + i.payload_name + "' is not '<stem>" + suffix + "'");
    }
    if (i.search_checks < 1 || i.search_checks > (1u << 20)) {
      return bad("search_checks " + uint_string(i.search_checks) + " outside 1..1048576");
    }
    if (i.algorithm == IndexAlgorithm::kKdTree) {
      if (i.kdtree_trees < 1 || i.kdtree_trees > 64 || i.kmeans_branching != 0 ||
          i.kmeans_iterations != 0) {
        return bad("kdtree parameters out of range");
      }
    } else if (i.kdtree_trees != 0 || i.kmeans_branching < 2 || i.kmeans_branching > 1024 ||
               i.kmeans_iterations < 1 || i.kmeans_iterations > 1000) {
      return bad("kmeans parameters out of range");
    }
  }
  if (i.tuning_queries > i.num_points || (i.tuning_queries == 0) != (i.tuning_k == 0) ||
      i.tuning_k > i.num_points) {
    return bad("tuning counts out of range");
  }
  if (!(i.measured_recall >= 0 && i.measured_recall <= 1) ||
      !(i.exact_seconds_per_query >= 0 && std::isfinite(i.exact_seconds_per_query)) ||
      !(i.approx_seconds_per_query >= 0 && std::isfinite(i.approx_seconds_per_query))) {
    return bad("measured recall or timings out of range");
  }
  return {};
}

}  // namespace

Result<IndexHeaderInfo> read_index_header(std::string_view bytes, std::string_view where) {
  if (bytes.size() < 16) {
    return corrupt(
        where, "file is " + uint_string(bytes.size()) + " bytes, too short for an index header");
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    return corrupt(where, "not a motiondb index: bad magic (expected \"MDBIDX\\r\\n\")");
  }
  IndexHeaderInfo info;
  info.format_version = get_u32(bytes, kOffFormatVersion);
  if (info.format_version == 0) return corrupt(where, "format version 0 is invalid");
  if (info.format_version > kIndexFormatVersion) {
    return Error(ErrorCode::kUnsupported, std::string(where),
                 "format version " + uint_string(info.format_version) +
                     " is newer than this library (reads " + uint_string(kIndexFormatVersion) +
                     "); upgrade motiondb or rebuild with `motiondb index`");
  }
  // Only version 1 exists; older versions would get their own branch here.
  info.header_size = get_u32(bytes, kOffHeaderSize);
  if (info.header_size < kIndexHeaderSizeV1 || info.header_size > kMaxIndexHeaderSize ||
      info.header_size % 8 != 0) {
    return corrupt(where, "header size " + uint_string(info.header_size) +
                              " is invalid (a multiple of 8 in " + uint_string(kIndexHeaderSizeV1) +
                              ".." + uint_string(kMaxIndexHeaderSize) + ")");
  }
  if (bytes.size() < info.header_size) {
    return corrupt(where, "file is " + uint_string(bytes.size()) + " bytes, shorter than its " +
                              uint_string(info.header_size) + "-byte header");
  }
  const std::size_t crc_at = info.header_size - 4;
  info.header_crc32c = get_u32(bytes, crc_at);
  const std::uint32_t actual = crc32c(bytes.data(), crc_at);
  if (actual != info.header_crc32c) {
    return corrupt(where, "header CRC-32C mismatch (stored " + hex16(info.header_crc32c).substr(8) +
                              ", computed " + hex16(actual).substr(8) + ")");
  }
  if (get_u32(bytes, kOffDistance) != kDistanceEuclidean) {
    return corrupt(where, "distance " + uint_string(get_u32(bytes, kOffDistance)) +
                              " unknown (1 = Euclidean)");
  }
  if (get_u32(bytes, kOffReserved) != 0) return corrupt(where, "reserved field is not zero");
  info.identity.db_schema_version = get_u32(bytes, kOffDbSchemaVersion);
  info.identity.phase = get_u32(bytes, kOffPhase);
  info.feature_dim = get_u32(bytes, kOffFeatureDim);
  info.algorithm = static_cast<IndexAlgorithm>(get_u32(bytes, kOffAlgorithm));
  info.requested_algorithm = static_cast<IndexAlgorithm>(get_u32(bytes, kOffRequestedAlgorithm));
  info.num_points = get_u64(bytes, kOffNumPoints);
  info.identity.model_id = static_cast<std::int64_t>(get_u64(bytes, kOffModelId));
  info.identity.rbm_sha256 = get_digest(bytes, kOffRbmSha);
  info.identity.metric_weights_sha256 = get_digest(bytes, kOffMetricSha);
  info.identity.segments_sha256 = get_digest(bytes, kOffSegmentsSha);
  info.segment_ids_sha256 = get_digest(bytes, kOffSegmentIdsSha);
  info.points_sha256 = get_digest(bytes, kOffPointsSha);
  info.build_id = get_u64(bytes, kOffBuildId);
  info.payload_size = get_u64(bytes, kOffPayloadSize);
  info.payload_sha256 = get_digest(bytes, kOffPayloadSha);
  const std::string_view raw_name = bytes.substr(kOffPayloadName, kPayloadNameBytes);
  info.payload_name = std::string(raw_name.substr(0, raw_name.find('\0')));
  info.kdtree_trees = get_u32(bytes, kOffKdTreeTrees);
  info.kmeans_branching = get_u32(bytes, kOffKMeansBranching);
  info.kmeans_iterations = get_u32(bytes, kOffKMeansIterations);
  info.search_checks = get_u32(bytes, kOffSearchChecks);
  info.tuning_queries = get_u32(bytes, kOffTuningQueries);
  info.tuning_k = get_u32(bytes, kOffTuningK);
  info.tuning_seed = get_u64(bytes, kOffTuningSeed);
  info.measured_recall = get_f64(bytes, kOffMeasuredRecall);
  info.exact_seconds_per_query = get_f64(bytes, kOffExactSeconds);
  info.approx_seconds_per_query = get_f64(bytes, kOffApproxSeconds);
  MOTIONDB_TRY_STATUS(check_header_fields(info, raw_name, where));
  return info;
}

Status check_index_identity(const IndexHeaderInfo& info, const IndexIdentity& expected,
                            std::string_view where, std::string_view store_name) {
  const auto stale = [&](const char* field, const std::string& have, const std::string& want) {
    return Error(ErrorCode::kStale, std::string(where),
                 std::string("built with ") + field + " " + have + ", the store has " + want +
                     "; run `motiondb index --db " + std::string(store_name) + "`");
  };
  const IndexIdentity& got = info.identity;
  if (got.db_schema_version != expected.db_schema_version) {
    return stale("db_schema_version", uint_string(got.db_schema_version),
                 uint_string(expected.db_schema_version));
  }
  if (got.phase != expected.phase) {
    return stale("phase", uint_string(got.phase), uint_string(expected.phase));
  }
  if (got.model_id != expected.model_id) {
    return stale("model_id", std::to_string(got.model_id), std::to_string(expected.model_id));
  }
  if (got.rbm_sha256 != expected.rbm_sha256) {
    return stale("rbm_sha256", to_hex(got.rbm_sha256), to_hex(expected.rbm_sha256));
  }
  if (got.metric_weights_sha256 != expected.metric_weights_sha256) {
    return stale("metric_weights_sha256", to_hex(got.metric_weights_sha256),
                 to_hex(expected.metric_weights_sha256));
  }
  if (got.segments_sha256 != expected.segments_sha256) {
    return stale("segments_sha256", to_hex(got.segments_sha256), to_hex(expected.segments_sha256));
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Files.

namespace {

std::string errno_text() { return std::strerror(errno); }

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  // Closes now, reporting the result (close can report a deferred write error).
  bool close() {
    const int fd = fd_;
    fd_ = -1;
    return fd < 0 || ::close(fd) == 0;
  }

 private:
  int fd_;
};

bool read_at(int fd, void* buffer, std::size_t size, std::uint64_t offset) {
  auto* p = static_cast<char*>(buffer);
  while (size > 0) {
    const ssize_t got = ::pread(fd, p, size, static_cast<off_t>(offset));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return false;
    p += got;
    size -= static_cast<std::size_t>(got);
    offset += static_cast<std::uint64_t>(got);
  }
  return true;
}

bool write_all(int fd, const char* p, std::size_t size) {
  while (size > 0) {
    const ssize_t put = ::write(fd, p, size);
    if (put < 0 && errno == EINTR) continue;
    if (put <= 0) return false;
    p += put;
    size -= static_cast<std::size_t>(put);
  }
  return true;
}

// Writes the concatenation of `chunks` to `path`.tmp, syncs it, re-reads it to check its size and
// SHA-256, and renames it over `path`. On any failure the temporary file is removed.
Status write_file_atomically(const fs::path& path, const std::vector<std::string_view>& chunks) {
  const fs::path tmp = fs::path(path.string() + ".tmp");
  const std::string where = path_string(tmp);
  const auto fail = [&](const std::string& what) {
    const std::string reason = errno_text();
    ::unlink(tmp.c_str());
    return Error(ErrorCode::kIoError, where, what + ": " + reason);
  };
  Sha256 hasher;
  std::uint64_t total = 0;
  {
    Fd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (fd.get() < 0) return fail("cannot create");
    for (std::string_view c : chunks) {
      if (!write_all(fd.get(), c.data(), c.size())) return fail("write failed");
      hasher.update(c.data(), c.size());
      total += c.size();
    }
    if (::fsync(fd.get()) != 0) return fail("fsync failed");
    if (!fd.close()) return fail("close failed");
  }
  const Sha256Digest written = hasher.finish();
  {
    Fd fd(::open(tmp.c_str(), O_RDONLY | O_CLOEXEC));
    struct stat st;
    if (fd.get() < 0 || ::fstat(fd.get(), &st) != 0) return fail("cannot reopen to verify");
    if (static_cast<std::uint64_t>(st.st_size) != total) {
      errno = EIO;
      return fail("wrote " + uint_string(total) + " bytes but the file has " +
                  uint_string(static_cast<std::uint64_t>(st.st_size)));
    }
    std::string buffer(1 << 20, '\0');
    for (std::uint64_t at = 0; at < total;) {
      const std::size_t n =
          static_cast<std::size_t>(std::min<std::uint64_t>(buffer.size(), total - at));
      if (!read_at(fd.get(), buffer.data(), n, at)) return fail("cannot re-read to verify");
      hasher.update(buffer.data(), n);
      at += n;
    }
    if (hasher.finish() != written) {
      errno = EIO;
      return fail("re-read content differs from what was written");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return fail("cannot rename to " + path.string());
  return {};
}

void sync_directory(const fs::path& dir) {
  Fd fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() >= 0) ::fsync(fd.get());
}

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

// Everything read and checked from a header file and its payload, before FLANN.
struct LoadedFiles {
  IndexHeaderInfo info;
  std::vector<std::int64_t> ids;
  IndexMatrix points;
  std::string payload;
};

Result<LoadedFiles> read_index_files(const fs::path& header_path,
                                     const std::optional<IndexIdentity>& expected,
                                     std::string_view store_name) {
  const std::string where = path_string(header_path);
  Fd fd(::open(header_path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) {
    const bool missing = errno == ENOENT;
    return Error(missing ? ErrorCode::kNotFound : ErrorCode::kIoError, where,
                 missing ? "index header does not exist; run `motiondb index --db " +
                               std::string(store_name) + "`"
                         : "cannot open: " + errno_text());
  }
  struct stat st;
  if (::fstat(fd.get(), &st) != 0 || !S_ISREG(st.st_mode)) {
    return Error(ErrorCode::kIoError, where, "not a readable regular file");
  }
  const auto file_size = static_cast<std::uint64_t>(st.st_size);
  std::string head(
      static_cast<std::size_t>(std::min<std::uint64_t>(file_size, kMaxIndexHeaderSize)), '\0');
  if (!read_at(fd.get(), head.data(), head.size(), 0)) {
    return Error(ErrorCode::kIoError, where, "cannot read the header: " + errno_text());
  }
  LoadedFiles f;
  MOTIONDB_TRY(f.info, read_index_header(head, where));
  const IndexHeaderInfo& info = f.info;
  if (file_size != info.file_size()) {
    return corrupt(where, "file is " + uint_string(file_size) + " bytes, its header describes " +
                              uint_string(info.file_size()) + " (" + uint_string(info.header_size) +
                              " + " + uint_string(info.num_points) + " x (8 + 4 x " +
                              uint_string(info.feature_dim) + ")); truncated or overwritten");
  }
  if (expected) MOTIONDB_TRY_STATUS(check_index_identity(info, *expected, where, store_name));

  const auto n = static_cast<std::size_t>(info.num_points);
  f.ids.resize(n);
  if (!read_at(fd.get(), f.ids.data(), n * sizeof(std::int64_t), info.header_size)) {
    return Error(ErrorCode::kIoError, where, "cannot read the segment ids: " + errno_text());
  }
  if (ids_digest(f.ids) != info.segment_ids_sha256) {
    return corrupt(where, "segment ids do not match their SHA-256 in the header");
  }
  f.points.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(info.feature_dim));
  if (!read_at(fd.get(), f.points.data(), static_cast<std::size_t>(f.points.size()) * sizeof(float),
               info.header_size + n * sizeof(std::int64_t))) {
    return Error(ErrorCode::kIoError, where, "cannot read the points: " + errno_text());
  }
  if (points_digest(f.points) != info.points_sha256) {
    return corrupt(where, "points do not match their SHA-256 in the header");
  }
  if (!f.points.allFinite()) return corrupt(where, "points contain a NaN or infinite value");
  std::vector<std::int64_t> sorted = f.ids;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
    return corrupt(where, "a segment id appears twice");
  }
  if (derive_build_id(info.payload_sha256, info.points_sha256, info.segment_ids_sha256) !=
      info.build_id) {
    return corrupt(where, "build_id does not match the digests it is derived from");
  }
  if (info.algorithm == IndexAlgorithm::kLinear) return f;

  const fs::path payload_path = header_path.parent_path() / info.payload_name;
  const std::string pwhere = path_string(payload_path);
  Fd pfd(::open(payload_path.c_str(), O_RDONLY | O_CLOEXEC));
  if (pfd.get() < 0) {
    const bool missing = errno == ENOENT;
    return Error(missing ? ErrorCode::kNotFound : ErrorCode::kIoError, pwhere,
                 (missing ? std::string("payload named by ") + where + " is missing"
                          : "cannot open: " + errno_text()) +
                     "; run `motiondb index --db " + std::string(store_name) + "`");
  }
  struct stat pst;
  if (::fstat(pfd.get(), &pst) != 0 || !S_ISREG(pst.st_mode)) {
    return Error(ErrorCode::kIoError, pwhere, "not a readable regular file");
  }
  if (static_cast<std::uint64_t>(pst.st_size) != info.payload_size) {
    return corrupt(pwhere, "payload is " + uint_string(static_cast<std::uint64_t>(pst.st_size)) +
                               " bytes, " + where + " records " + uint_string(info.payload_size) +
                               " (truncated, or from another build)");
  }
  f.payload.resize(static_cast<std::size_t>(info.payload_size));
  if (!read_at(pfd.get(), f.payload.data(), f.payload.size(), 0)) {
    return Error(ErrorCode::kIoError, pwhere, "cannot read: " + errno_text());
  }
  if (digest_of(f.payload.data(), f.payload.size()) != info.payload_sha256) {
    return corrupt(pwhere, "payload's SHA-256 differs from the one " + where +
                               " records (damaged, or from another build)");
  }
  MOTIONDB_TRY_STATUS(
      check_flann_header(f.payload, info.algorithm, info.num_points, info.feature_dim, pwhere));
  return f;
}

}  // namespace

Result<IndexHeaderInfo> verify_index_files(const fs::path& header_path,
                                           const std::optional<IndexIdentity>& expected,
                                           std::string_view store_name) {
  try {
    MOTIONDB_TRY(auto files, read_index_files(header_path, expected, store_name));
    return files.info;
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, path_string(header_path), "out of memory");
  }
}

Result<PhaseIndex> PhaseIndex::load(const fs::path& header_path, const IndexIdentity& expected,
                                    std::string_view store_name) {
  try {
    MOTIONDB_TRY(auto files, read_index_files(header_path, expected, store_name));
    auto im = std::make_unique<Impl>();
    im->info = std::move(files.info);
    im->ids = std::move(files.ids);
    im->points = std::move(files.points);
    im->payload = std::move(files.payload);
    im->exact.init(&im->points);
    if (im->info.algorithm != IndexAlgorithm::kLinear) {
      const std::string pwhere = path_string(header_path.parent_path() / im->info.payload_name);
      MOTIONDB_TRY(im->flann,
                   deserialize_flann(&im->payload, im->points, im->flann_params(), pwhere));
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
      MOTIONDB_TRY_STATUS(write_file_atomically(payload_path, {im.payload}));
    }
    const std::string header = encode_header(info);
    const std::string_view ids(reinterpret_cast<const char*>(im.ids.data()),
                               im.ids.size() * sizeof(std::int64_t));
    const std::string_view points(reinterpret_cast<const char*>(im.points.data()),
                                  static_cast<std::size_t>(im.points.size()) * sizeof(float));
    const fs::path header_path = dir / (std::string(stem) + kIndexHeaderExtension);
    const Status written = write_file_atomically(header_path, {header, ids, points});
    if (!written.ok()) {
      if (has_payload && !payload_existed) ::unlink(payload_path.c_str());
      return written;
    }
    sync_directory(dir);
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
