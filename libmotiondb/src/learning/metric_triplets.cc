// Triplets for metric learning (metric.h): from labels (every reference, positive and negative of
// the paper's Eq. 13, sampled to a budget) and from neighbours in a space (target neighbours and
// impostors, LMNN style).
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <tuple>
#include <unordered_set>
#include <utility>
#include <vector>

#include "learning_random.h"
#include "motiondb/metric.h"

namespace motiondb {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// m distinct integers drawn uniformly from [0, k), ascending (Floyd's algorithm).
std::vector<std::int64_t> sample_distinct(std::int64_t k, std::int64_t m, std::mt19937_64& rng) {
  std::vector<std::int64_t> chosen;
  if (m >= k) {
    chosen.resize(static_cast<std::size_t>(k));
    std::iota(chosen.begin(), chosen.end(), std::int64_t{0});
    return chosen;
  }
  std::unordered_set<std::int64_t> set;
  set.reserve(static_cast<std::size_t>(m) * 2);
  for (std::int64_t j = k - m; j < k; ++j) {
    const auto t = static_cast<std::int64_t>(
        learning_random::uniform_below(rng, static_cast<std::uint64_t>(j) + 1));
    if (!set.insert(t).second) set.insert(j);
  }
  chosen.assign(set.begin(), set.end());
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

// Shares budget among references with the given capacities (pairs available): a reference whose
// capacity is below the even share keeps all its pairs, the rest is shared evenly among the others,
// a remainder of one extra each going to the earliest. Capacities are in reference order.
std::vector<std::int64_t> share_quotas(const std::vector<std::int64_t>& capacity,
                                       std::int64_t budget) {
  const std::size_t count = capacity.size();
  std::vector<std::size_t> by_capacity(count);
  std::iota(by_capacity.begin(), by_capacity.end(), std::size_t{0});
  std::stable_sort(by_capacity.begin(), by_capacity.end(),
                   [&](std::size_t x, std::size_t y) { return capacity[x] < capacity[y]; });
  std::vector<std::int64_t> quota(count, 0);
  std::vector<bool> full(count, false);
  std::int64_t left = budget;
  std::int64_t open = static_cast<std::int64_t>(count);
  for (const std::size_t i : by_capacity) {
    if (capacity[i] > left / open) break;
    quota[i] = capacity[i];
    full[i] = true;
    left -= capacity[i];
    --open;
    if (open == 0) return quota;
  }
  const std::int64_t share = left / open;
  std::int64_t extra = left % open;
  for (std::size_t i = 0; i < count; ++i) {
    if (full[i]) continue;
    quota[i] = share + (extra > 0 ? 1 : 0);
    if (extra > 0) --extra;
  }
  return quota;
}

std::int64_t saturating_add(std::int64_t x, std::int64_t y) {
  return x > std::numeric_limits<std::int64_t>::max() - y ? std::numeric_limits<std::int64_t>::max()
                                                          : x + y;
}

}  // namespace

Result<std::vector<Triplet>> labelled_triplets(const std::vector<int>& labels,
                                               const TripletOptions& options) {
  const std::string where = "labelled_triplets";
  if (options.max_triplets < 1) {
    return Error(ErrorCode::kInvalidInput, where,
                 "max_triplets must be >= 1, got " + std::to_string(options.max_triplets));
  }
  if (labels.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return Error(ErrorCode::kInvalidInput, where,
                 std::to_string(labels.size()) + " rows exceed INT32_MAX");
  }
  const int rows = static_cast<int>(labels.size());
  std::map<int, std::vector<int>> groups;  // label -> rows, ascending
  std::int64_t labelled = 0;
  for (int row = 0; row < rows; ++row) {
    if (labels[static_cast<std::size_t>(row)] < 0) continue;
    groups[labels[static_cast<std::size_t>(row)]].push_back(row);
    ++labelled;
  }

  // References in row order with their pair counts |F_r| |G_r|.
  std::vector<int> references;
  std::vector<std::int64_t> capacity;
  std::int64_t total = 0;
  for (int row = 0; row < rows; ++row) {
    const int label = labels[static_cast<std::size_t>(row)];
    if (label < 0) continue;
    const auto same = static_cast<std::int64_t>(groups[label].size());
    const std::int64_t pairs = (same - 1) * (labelled - same);
    if (pairs == 0) continue;
    references.push_back(row);
    capacity.push_back(pairs);
    total = saturating_add(total, pairs);
  }
  std::vector<std::int64_t> quota = capacity;
  if (total > options.max_triplets) quota = share_quotas(capacity, options.max_triplets);

  std::vector<Triplet> triplets;
  triplets.reserve(static_cast<std::size_t>(std::min(total, options.max_triplets)));
  std::mt19937_64 rng(options.seed);
  std::vector<int> others;
  int others_label = -1;
  for (std::size_t i = 0; i < references.size(); ++i) {
    const int r = references[i];
    const int label = labels[static_cast<std::size_t>(r)];
    if (label != others_label) {  // G_r: every labelled row of another gesture, ascending
      others.clear();
      for (int row = 0; row < rows; ++row) {
        const int other = labels[static_cast<std::size_t>(row)];
        if (other >= 0 && other != label) others.push_back(row);
      }
      others_label = label;
    }
    // F_r is r's group without r: its k-th member is group[k], or group[k + 1] from r's place on
    // (not materialized: with a quota of a triplet or two per reference, a store of a million
    // segments would otherwise copy every group once per member).
    const std::vector<int>& group = groups[label];
    const auto r_place =
        static_cast<std::int64_t>(std::lower_bound(group.begin(), group.end(), r) - group.begin());
    const auto g_count = static_cast<std::int64_t>(others.size());
    for (const std::int64_t k : sample_distinct(capacity[i], quota[i], rng)) {
      const std::int64_t f_place = k / g_count;
      triplets.push_back(
          {r, group[static_cast<std::size_t>(f_place < r_place ? f_place : f_place + 1)],
           others[static_cast<std::size_t>(k % g_count)]});
    }
  }
  return triplets;
}

namespace {

// Squared Euclidean distances from the rows `from` of x to every row of x, one row of the result
// per member of `from`.
MatrixXd squared_distances(const MatrixXd& x, const VectorXd& norms, const std::vector<int>& from) {
  MatrixXd block(static_cast<Index>(from.size()), x.cols());
  for (std::size_t i = 0; i < from.size(); ++i) block.row(static_cast<Index>(i)) = x.row(from[i]);
  MatrixXd d = -2.0 * block * x.transpose();
  for (std::size_t i = 0; i < from.size(); ++i) {
    d.row(static_cast<Index>(i)).array() += norms(from[i]);
  }
  d.rowwise() += norms.transpose();
  return d;
}

// The `count` candidates with the smallest distance (ties: the smaller row), ascending by row.
std::vector<int> nearest_of(const std::vector<std::pair<double, int>>& candidates, int count) {
  std::vector<std::pair<double, int>> sorted = candidates;
  const auto keep = std::min<std::size_t>(sorted.size(), static_cast<std::size_t>(count));
  std::partial_sort(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(keep),
                    sorted.end());
  std::vector<int> out;
  out.reserve(keep);
  for (std::size_t i = 0; i < keep; ++i) out.push_back(sorted[i].second);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

Result<std::vector<Triplet>> neighbour_triplets(const MatrixXd& space,
                                                const std::vector<int>& labels,
                                                const std::vector<int>& groups,
                                                const std::vector<int>& partitions,
                                                const NeighbourTripletOptions& options) {
  const std::string where = "neighbour_triplets";
  const auto n = static_cast<std::size_t>(space.rows());
  if (labels.size() != n || (!groups.empty() && groups.size() != n) ||
      (!partitions.empty() && partitions.size() != n)) {
    return Error(ErrorCode::kInvalidInput, where,
                 "labels, groups and partitions must have one entry per row");
  }
  if (options.targets < 1 || options.impostors < 1) {
    return Error(ErrorCode::kInvalidInput, where, "targets and impostors must be >= 1");
  }
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return Error(ErrorCode::kInvalidInput, where, std::to_string(n) + " rows exceed INT32_MAX");
  }
  if (!space.allFinite()) {
    return Error(ErrorCode::kInvalidInput, where, "the space contains NaN or infinity");
  }
  auto group = [&](int r) { return groups.empty() ? r : groups[static_cast<std::size_t>(r)]; };
  auto partition = [&](int r) {
    return partitions.empty() ? 0 : partitions[static_cast<std::size_t>(r)];
  };
  std::vector<int> references;
  for (int r = 0; r < static_cast<int>(n); ++r) {
    if (labels[static_cast<std::size_t>(r)] >= 0) references.push_back(r);
  }
  if (options.max_references > 0 &&
      static_cast<std::int64_t>(references.size()) > options.max_references) {
    std::mt19937_64 rng(options.seed);
    std::vector<int> sampled;
    for (const std::int64_t i : sample_distinct(static_cast<std::int64_t>(references.size()),
                                                options.max_references, rng)) {
      sampled.push_back(references[static_cast<std::size_t>(i)]);
    }
    references = std::move(sampled);
  }
  const VectorXd norms = space.rowwise().squaredNorm();
  std::vector<Triplet> out;
  constexpr std::size_t kBlock = 256;
  std::vector<std::pair<double, int>> same, other;
  for (std::size_t begin = 0; begin < references.size(); begin += kBlock) {
    const std::vector<int> block(references.begin() + static_cast<std::ptrdiff_t>(begin),
                                 references.begin() + static_cast<std::ptrdiff_t>(std::min(
                                                          references.size(), begin + kBlock)));
    const MatrixXd d = squared_distances(space, norms, block);
    for (std::size_t i = 0; i < block.size(); ++i) {
      const int r = block[i];
      const int label = labels[static_cast<std::size_t>(r)];
      same.clear();
      other.clear();
      for (int j = 0; j < static_cast<int>(n); ++j) {
        const int other_label = labels[static_cast<std::size_t>(j)];
        if (j == r || other_label < 0 || partition(j) != partition(r)) continue;
        const double distance = d(static_cast<Index>(i), j);
        if (other_label == label) {
          if (group(j) != group(r)) same.emplace_back(distance, j);
        } else {
          other.emplace_back(distance, j);
        }
      }
      const std::vector<int> targets = nearest_of(same, options.targets);
      const std::vector<int> impostors = nearest_of(other, options.impostors);
      for (const int f : targets) {
        for (const int g : impostors) out.push_back({r, f, g});
      }
    }
  }
  std::sort(out.begin(), out.end(), [](const Triplet& x, const Triplet& y) {
    return std::tie(x.r, x.f, x.g) < std::tie(y.r, y.f, y.g);
  });
  return out;
}

}  // namespace motiondb
