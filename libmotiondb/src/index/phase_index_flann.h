// Private to libmotiondb: FLANN behind an opaque handle. phase_index_flann.cc is the only file
// that includes <flann/...>. Every call is wrapped: FLANN throws FLANNException (a
// std::runtime_error) and std::bad_alloc, which come back as Errors.
#ifndef MOTIONDB_SRC_PHASE_INDEX_FLANN_H_
#define MOTIONDB_SRC_PHASE_INDEX_FLANN_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/phase_index.h"
#include "phase_index_exact.h"

namespace motiondb::phase_index_detail {

struct FlannParams {
  IndexAlgorithm algorithm = IndexAlgorithm::kLinear;
  int trees = 0, branching = 0, iterations = 0, checks = 0;
};

// A FLANN k-d forest or k-means tree over rows the caller owns (flann::Matrix does not own memory):
// the rows it was built or loaded over must outlive it.
struct FlannIndex;
struct FlannIndexDeleter {
  void operator()(FlannIndex* index) const;
};
using FlannIndexPtr = std::unique_ptr<FlannIndex, FlannIndexDeleter>;

// Builds `p.algorithm` (kKdTree or kKMeans) over `points`. kInternal if FLANN fails.
Result<FlannIndexPtr> build_flann(const IndexMatrixView& points, const FlannParams& p,
                                  std::string_view where);

// FLANN's own serialization of `index`, written to memory (FLANN ignores fclose errors).
Result<std::string> serialize_flann(const FlannIndex& index, std::string_view where);

// Checks FLANN's own header at the start of `payload` (host layout) against the .mdbidx header:
// signature, element type, algorithm, rows and columns, block layout. kCorrupt on a mismatch.
Status check_flann_header(std::string_view payload, IndexAlgorithm algorithm, std::uint64_t rows,
                          std::uint32_t cols, std::string_view where);

// Parses `payload` from memory (read only) into an index over `points`. `payload` must already be
// validated (SHA-256 against the header, check_flann_header): FLANN aborts on bytes that do not
// fit.
Result<FlannIndexPtr> deserialize_flann(std::string_view payload, const IndexMatrixView& points,
                                        const FlannParams& p, std::string_view where);

// FLANN's candidates for each query, re-ranked by exact_distance and sorted by (distance, id).
Result<std::vector<std::vector<Hit>>> search_flann(const FlannIndex& index,
                                                   const IndexMatrixView& points,
                                                   const IndexMatrix& queries, std::size_t k,
                                                   int checks,
                                                   const std::vector<std::int64_t>& ids);

}  // namespace motiondb::phase_index_detail

#endif  // MOTIONDB_SRC_PHASE_INDEX_FLANN_H_
