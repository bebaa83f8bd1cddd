// The only translation unit that includes FLANN. Why it looks the way it does:
//  - FLANN aborts the process (a second throw from ~LoadArchive) on a file that does not fit the
//    dataset, and segfaults on a missing one, so every byte is checked first (phase_index.cc) and
//    FLANN then parses the already-validated bytes from memory (fmemopen), never the file itself.
//  - FLANN keeps no data set, so the flann::Matrix handed to FLANN points into the caller's
//    buffer (Matrix does not own memory).
//  - FLANN's save ignores fclose errors; we serialize to memory (open_memstream) and the caller
//    writes the bytes itself, checking every call.
//  - FLANN's search is approximate and its tie order arbitrary, so every candidate it returns is
//    re-ranked by one exactly defined distance (double accumulation), sorted by (distance, id).
#include "phase_index_flann.h"

#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_index.h>
#include <flann/algorithms/kmeans_index.h>
#include <flann/config.h>
#include <flann/general.h>
#include <flann/util/matrix.h>
#include <flann/util/saving.h>
#include <flann/util/serialization.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

#include "phase_index_format.h"

namespace motiondb::phase_index_detail {

using FlannDistance = flann::L2<float>;
using FlannNNIndex = flann::NNIndex<FlannDistance>;

struct FlannIndex {
  std::unique_ptr<FlannNNIndex> nn;
};

void FlannIndexDeleter::operator()(FlannIndex* index) const { delete index; }

namespace {

flann::flann_algorithm_t flann_type(IndexAlgorithm algorithm) {
  return algorithm == IndexAlgorithm::kKdTree ? flann::FLANN_INDEX_KDTREE
                                              : flann::FLANN_INDEX_KMEANS;
}

// `dataset` must outlive the returned index (flann::Matrix does not own memory).
std::unique_ptr<FlannNNIndex> make_flann_index(const flann::Matrix<float>& dataset,
                                               const FlannParams& p) {
  if (p.algorithm == IndexAlgorithm::kKdTree) {
    return std::make_unique<flann::KDTreeIndex<FlannDistance>>(dataset,
                                                               flann::KDTreeIndexParams(p.trees));
  }
  return std::make_unique<flann::KMeansIndex<FlannDistance>>(
      dataset,
      flann::KMeansIndexParams(p.branching, p.iterations, flann::FLANN_CENTERS_RANDOM, 0.2f));
}

template <class Rows>
flann::Matrix<float> flann_view(const Rows& points) {
  return flann::Matrix<float>(const_cast<float*>(points.data()),
                              static_cast<std::size_t>(points.rows()),
                              static_cast<std::size_t>(points.cols()));
}

}  // namespace

Result<FlannIndexPtr> build_flann(const IndexMatrixView& points, const FlannParams& p,
                                  std::string_view where) {
  try {
    FlannIndexPtr index(new FlannIndex{make_flann_index(flann_view(points), p)});
    index->nn->buildIndex();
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
    index.nn->saveIndex(stream);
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

namespace {

// FLANN's block framing after its header (flann/util/serialization.h, SaveArchive): the first
// block (`first_block` bytes), then per block its size (a size_t) and its bytes, then a size of
// 0 that ends the file. FLANN's LoadArchive reads that 0 in its destructor and throws there when
// it is missing or not 0, which ends the process (a destructor is noexcept): so every size must
// lie inside the payload and the 0 must be exactly its last bytes before FLANN reads a byte.
Status check_flann_blocks(std::string_view payload, std::size_t first_block,
                          std::string_view where) {
  constexpr std::size_t kMaxBlock = LZ4_COMPRESSBOUND(BLOCK_BYTES);
  std::size_t offset = sizeof(flann::IndexHeaderStruct);
  std::size_t block = first_block;
  for (;;) {
    if (block == 0 || block >= kMaxBlock || block > payload.size() - offset) {
      return corrupt(where, "payload's FLANN block layout is invalid (a block of " +
                                std::to_string(block) + " bytes at byte " + std::to_string(offset) +
                                " of " + std::to_string(payload.size()) + ")");
    }
    offset += block;
    if (payload.size() - offset < sizeof(std::size_t)) {
      return corrupt(where, "payload's FLANN blocks do not end with their end marker");
    }
    std::memcpy(&block, payload.data() + offset, sizeof(std::size_t));
    offset += sizeof(std::size_t);
    if (block == 0) break;
  }
  if (offset != payload.size()) {
    return corrupt(where, "payload has " + std::to_string(payload.size() - offset) +
                              " bytes after FLANN's end marker");
  }
  return {};
}

// Whether an enum field copied from a file holds `value`, without loading it as the enum (a
// damaged byte need not be a valid enumerator).
template <typename Enum>
bool holds_enumerator(const Enum& field, Enum value) {
  std::underlying_type_t<Enum> bits;
  static_assert(sizeof bits == sizeof field);
  std::memcpy(&bits, &field, sizeof bits);
  return bits == static_cast<std::underlying_type_t<Enum>>(value);
}

}  // namespace

// FLANN's own header is at the start of its (otherwise LZ4-compressed) file, in host layout.
Status check_flann_header(std::string_view payload, IndexAlgorithm algorithm, std::uint64_t rows,
                          std::uint32_t cols, std::string_view where) {
  flann::IndexHeaderStruct head;
  if (payload.size() < sizeof head) {
    return corrupt(where, "payload is " + std::to_string(payload.size()) +
                              " bytes, shorter than FLANN's header");
  }
  std::memcpy(&head, payload.data(), sizeof head);
  // The exact signature and version this FLANN writes: an older signature would take FLANN's
  // v1.0 reading path, which trusts the sizes it finds.
  if (std::strncmp(head.signature, FLANN_SIGNATURE_, sizeof head.signature) != 0) {
    return corrupt(where, "payload does not start with FLANN's signature");
  }
  if (std::strncmp(head.version, FLANN_VERSION_, sizeof head.version) != 0) {
    return corrupt(
        where, "payload was written by another FLANN version than " + std::string(FLANN_VERSION_));
  }
  if (!holds_enumerator(head.data_type, flann::FLANN_FLOAT32)) {
    return corrupt(where, "payload holds a FLANN index of another element type");
  }
  if (!holds_enumerator(head.index_type, flann_type(algorithm))) {
    return corrupt(where, std::string("payload is not a FLANN ") + index_algorithm_name(algorithm) +
                              " index as the header says");
  }
  if (head.rows != rows || head.cols != cols) {
    return corrupt(where, "payload indexes " + std::to_string(head.rows) + " x " +
                              std::to_string(head.cols) + " points, header says " +
                              std::to_string(rows) + " x " + std::to_string(cols));
  }
  if (head.compression != 1) return corrupt(where, "payload's FLANN block layout is invalid");
  return check_flann_blocks(payload, head.first_block_size, where);
}

Result<FlannIndexPtr> deserialize_flann(std::string_view payload, const IndexMatrixView& points,
                                        const FlannParams& p, std::string_view where) {
  // "rb": fmemopen only reads the buffer, which may be a read-only mapping.
  FILE* stream = fmemopen(const_cast<char*>(payload.data()), payload.size(), "rb");
  if (stream == nullptr) {
    return Error(ErrorCode::kIoError, std::string(where), "fmemopen failed");
  }
  FlannIndexPtr index;
  std::string error;
  try {
    index.reset(new FlannIndex{make_flann_index(flann_view(points), p)});
    index->nn->loadIndex(stream);
  } catch (const std::exception& e) {
    error = e.what();
  }
  std::fclose(stream);
  if (!error.empty()) {
    return corrupt(where, "FLANN rejected the payload: " + error);
  }
  if (index->nn->size() != static_cast<std::size_t>(points.rows()) ||
      index->nn->veclen() != static_cast<std::size_t>(points.cols())) {
    return corrupt(where, "FLANN's loaded index does not match the header's counts");
  }
  return index;
}

Result<std::vector<std::vector<Hit>>> search_flann(const FlannIndex& index,
                                                   const IndexMatrixView& points,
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
    index.nn->knnSearch(flann_view(queries), row_matrix, dist_matrix, k, params);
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

}  // namespace motiondb::phase_index_detail
