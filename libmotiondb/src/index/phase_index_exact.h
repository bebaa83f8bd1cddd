// Private to libmotiondb: the one distance every PhaseIndex result carries, the (distance, id)
// ranking, and the exact scan that kLinear indices (and the tuning of approximate ones) use.
#ifndef MOTIONDB_SRC_PHASE_INDEX_EXACT_H_
#define MOTIONDB_SRC_PHASE_INDEX_EXACT_H_

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "motiondb/phase_index.h"

namespace motiondb::phase_index_detail {

// float(sqrt(Σ_i (double(x_i) − double(q_i))²)), summed in order i = 0..dim-1 (phase_index.h).
inline float exact_distance(const float* x, const float* q, int dim) {
  double sum = 0;
  for (int i = 0; i < dim; ++i) {
    const double t = static_cast<double>(x[i]) - static_cast<double>(q[i]);
    sum += t * t;
  }
  return static_cast<float>(std::sqrt(sum));
}

// A view of all of `m`'s rows.
inline IndexMatrixView view_of(const IndexMatrix& m) {
  return IndexMatrixView(m.data(), m.rows(), m.cols());
}

struct Hit {
  float distance;
  std::uint32_t row;
};

// Sorts by (distance, segment id) and keeps the first k.
void rank_hits(std::vector<Hit>* hits, const std::vector<std::int64_t>& ids, std::size_t k);

// A full scan with exact_distance, computed faster (see phase_index_exact.cc for the bound that
// makes it identical). The rows `points` passed to init() views must outlive the scanner.
class ExactScanner {
 public:
  void init(const IndexMatrixView& points);

  // queries: m rows, contiguous row-major, dim columns. Returns, per query, the k best rows.
  std::vector<std::vector<Hit>> search(const IndexMatrix& queries, std::size_t k,
                                       const std::vector<std::int64_t>& ids) const;

 private:
  const float* data_ = nullptr;
  Eigen::Index rows_ = 0;
  Eigen::Index cols_ = 0;
  Eigen::RowVectorXf mean_;
  Eigen::VectorXf norms_;   // ‖x−μ‖² per row
  double max_norm_ = 0;     // max ‖x−μ‖²
  double max_length_ = 0;   // max ‖x‖
  double mean_length_ = 0;  // ‖μ‖
};

}  // namespace motiondb::phase_index_detail

#endif  // MOTIONDB_SRC_PHASE_INDEX_EXACT_H_
