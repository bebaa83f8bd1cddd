// The exact scan behind kLinear indices and the tuning of approximate ones.
#include "phase_index_exact.h"

#include <algorithm>
#include <limits>

namespace motiondb::phase_index_detail {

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
void ExactScanner::init(const IndexMatrixView& points) {
  data_ = points.data();
  rows_ = points.rows();
  cols_ = points.cols();
  const auto n = points.rows();
  const auto d = points.cols();
  Eigen::RowVectorXd mean = Eigen::RowVectorXd::Zero(d);
  for (Eigen::Index r = 0; r < n; ++r) mean += points.row(r).cast<double>();
  mean /= static_cast<double>(std::max<Eigen::Index>(n, 1));
  mean_ = mean.cast<float>();
  const Eigen::RowVectorXd mean_f = mean_.cast<double>();
  mean_length_ = mean_f.norm();
  norms_.resize(n);
  max_norm_ = 0;
  max_length_ = 0;
  for (Eigen::Index r = 0; r < n; ++r) {
    const Eigen::RowVectorXd x = points.row(r).cast<double>();
    norms_[r] = static_cast<float>((x - mean_f).squaredNorm());
    max_norm_ = std::max(max_norm_, double{norms_[r]});
    max_length_ = std::max(max_length_, x.norm());
  }
}

namespace {

// Every row of x for every query, ranked by exact_distance (k at least the number of rows).
std::vector<std::vector<Hit>> rank_every_row(const IndexMatrixView& x, const IndexMatrix& queries,
                                             std::size_t k, const std::vector<std::int64_t>& ids) {
  const Eigen::Index n = x.rows();
  const int dim = static_cast<int>(x.cols());
  std::vector<std::vector<Hit>> out(static_cast<std::size_t>(queries.rows()));
  for (Eigen::Index j = 0; j < queries.rows(); ++j) {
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

}  // namespace

std::vector<std::vector<Hit>> ExactScanner::search(const IndexMatrix& queries, std::size_t k,
                                                   const std::vector<std::int64_t>& ids) const {
  const IndexMatrixView x(data_, rows_, cols_);
  const Eigen::Index n = x.rows();
  const int dim = static_cast<int>(x.cols());
  const Eigen::Index m = queries.rows();
  std::vector<std::vector<Hit>> out(static_cast<std::size_t>(m));
  if (k == 0 || n == 0) return out;
  if (k >= static_cast<std::size_t>(n)) return rank_every_row(x, queries, k, ids);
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
    c.erase(
        std::remove_if(c.begin(), c.end(), [lim](const Candidate& a) { return a.estimate > lim; }),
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
      gram.topLeftCorner(rr, b).noalias() = x.middleRows(r0, rr) * centered.topRows(b).transpose();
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

}  // namespace motiondb::phase_index_detail
