// PhaseIndex::build and the measured choice of search structure (doc/index_format.md, "Choosing
// the algorithm").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <utility>

#include "motiondb/phase_index.h"
#include "phase_index_exact.h"
#include "phase_index_flann.h"
#include "phase_index_format.h"
#include "phase_index_impl.h"

namespace motiondb {
namespace {

using phase_index_detail::build_flann;
using phase_index_detail::derive_build_id;
using phase_index_detail::digest_of;
using phase_index_detail::ExactScanner;
using phase_index_detail::FlannParams;
using phase_index_detail::Hit;
using phase_index_detail::ids_digest;
using phase_index_detail::points_digest;
using phase_index_detail::search_flann;
using phase_index_detail::serialize_flann;
using phase_index_detail::view_of;

constexpr int kTuningK = 10;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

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
  scanner.init(view_of(h.base));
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
    MOTIONDB_TRY(auto index, build_flann(view_of(h.base), candidate, where));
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
        auto r = search_flann(*index, view_of(h.base), h.queries, k, checks, h.base_ids);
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
    im->owned_points = points;
    im->points_data = im->owned_points.data();
    im->ids = std::move(segment_ids);

    const IndexAlgorithm requested = options.algorithm;
    FlannParams kd{IndexAlgorithm::kKdTree, options.kdtree_trees, 0, 0, options.search_checks};
    FlannParams km{IndexAlgorithm::kKMeans, 0, options.kmeans_branching, options.kmeans_iterations,
                   options.search_checks};
    Choice choice;
    if (requested == IndexAlgorithm::kAuto && points.rows() >= options.exact_below) {
      const std::vector<FlannParams> both = {kd, km};
      MOTIONDB_TRY(choice, choose_structure(im->owned_points, im->ids, both, true, options,
                                            &im->trials, where));
    } else if (requested == IndexAlgorithm::kKdTree || requested == IndexAlgorithm::kKMeans) {
      const std::vector<FlannParams> one = {requested == IndexAlgorithm::kKdTree ? kd : km};
      MOTIONDB_TRY(choice, choose_structure(im->owned_points, im->ids, one, false, options,
                                            &im->trials, where));
    }

    IndexHeaderInfo& info = im->info;
    info.identity = identity;
    info.feature_dim = static_cast<std::uint32_t>(points.cols());
    info.num_points = static_cast<std::uint64_t>(points.rows());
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
    info.points_sha256 = points_digest(im->points());

    if (info.algorithm != IndexAlgorithm::kLinear) {
      MOTIONDB_TRY(im->flann, build_flann(im->points(), im->flann_params(), where));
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

}  // namespace motiondb
