#include "motiondb/model_selection.h"

#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <limits>
#include <list>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <utility>

#include "motiondb/finger_motion.h"
#include "motiondb/sha256.h"
#include "util/single_thread_scope.h"

namespace motiondb {
namespace {

std::vector<int> pick(const std::vector<int>& values, const std::vector<int>& rows) {
  std::vector<int> out;
  if (values.empty()) return out;
  out.reserve(rows.size());
  for (const int r : rows) out.push_back(values[static_cast<std::size_t>(r)]);
  return out;
}

Eigen::VectorXd prior_weights(Eigen::Index dimension, int prior_ones) {
  Eigen::VectorXd prior = Eigen::VectorXd::Zero(dimension);
  prior.head(std::min<Eigen::Index>(prior_ones, dimension)).setOnes();
  return prior;
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

}  // namespace

Result<std::vector<Triplet>> phase_triplets(const PhaseRows& in, const std::vector<int>& rows,
                                            const PhaseMetricSettings& settings, int targets) {
  const std::vector<int> labels = pick(in.labels, rows);
  const std::vector<int> partitions =
      settings.within_partitions ? pick(in.partitions, rows) : std::vector<int>{};
  if (settings.rule != TripletRule::kUniform) {
    const Eigen::MatrixXd subset = in.rows(rows, Eigen::all);
    // Neighbours are found in the prior's space: the coordinates of weight 1 (all of them under
    // the zero prior).
    const int ones = settings.metric.prior_ones;
    const Eigen::MatrixXd space = ones > 0 ? Eigen::MatrixXd(subset.leftCols(ones)) : subset;
    NeighbourTripletOptions options;
    options.targets = targets;
    options.impostors = settings.impostors;
    options.max_references = settings.max_references;
    options.seed = settings.uniform.seed;
    if (settings.rule == TripletRule::kFingerNeighbours) {
      return finger_neighbour_triplets(space, in.finger(rows, Eigen::all), pick(in.groups, rows),
                                       partitions, options);
    }
    return neighbour_triplets(space, labels, pick(in.groups, rows), partitions, options);
  }
  if (partitions.empty()) return labelled_triplets(labels, settings.uniform);
  // One share of the budget per partition, each with its own seed; a reference's pairs stay in
  // its partition because the other partitions' rows are unlabelled for it.
  const std::set<int> distinct(partitions.begin(), partitions.end());
  std::vector<Triplet> out;
  for (const int partition : distinct) {
    std::vector<int> own = labels;
    for (std::size_t i = 0; i < own.size(); ++i) {
      if (partitions[i] != partition) own[i] = -1;
    }
    TripletOptions share = settings.uniform;
    share.max_triplets = std::max<std::int64_t>(
        1, settings.uniform.max_triplets / static_cast<std::int64_t>(distinct.size()));
    share.seed = settings.uniform.seed * 2 + static_cast<std::uint64_t>(partition);
    MOTIONDB_TRY(const std::vector<Triplet> found, labelled_triplets(own, share));
    out.insert(out.end(), found.begin(), found.end());
  }
  return out;
}

std::vector<std::vector<int>> group_folds(const std::vector<int>& groups, int count, int folds) {
  std::map<int, std::vector<int>> rows_of_group;
  for (int r = 0; r < count; ++r) {
    rows_of_group[groups.empty() ? r : groups[static_cast<std::size_t>(r)]].push_back(r);
  }
  const int used = std::min<int>(folds, static_cast<int>(rows_of_group.size()));
  if (used < 2) return {};
  std::vector<std::vector<int>> out(static_cast<std::size_t>(used));
  int i = 0;
  for (const auto& [group, rows] : rows_of_group) {
    std::vector<int>& fold = out[static_cast<std::size_t>(i++ % used)];
    fold.insert(fold.end(), rows.begin(), rows.end());
  }
  for (std::vector<int>& fold : out) std::sort(fold.begin(), fold.end());
  return out;
}

std::int64_t nearest_label_correct(const PhaseRows& in, const std::vector<int>& train,
                                   const std::vector<int>& test, const Eigen::VectorXd& weights,
                                   bool within_partitions) {
  if (train.empty() || test.empty()) return 0;
  const Eigen::VectorXd scale = weights.cwiseSqrt();
  const Eigen::MatrixXd x = in.rows(train, Eigen::all) * scale.asDiagonal();
  const Eigen::MatrixXd q = in.rows(test, Eigen::all) * scale.asDiagonal();
  const Eigen::VectorXd x_norms = x.rowwise().squaredNorm();
  const Eigen::MatrixXd cross = q * x.transpose();
  std::int64_t correct = 0;
  for (std::size_t i = 0; i < test.size(); ++i) {
    const int row = test[i];
    const int label = in.labels[static_cast<std::size_t>(row)];
    if (label < 0) continue;
    double best = std::numeric_limits<double>::infinity();
    int best_label = -1;
    for (std::size_t j = 0; j < train.size(); ++j) {
      const int candidate = train[j];
      if (in.labels[static_cast<std::size_t>(candidate)] < 0) continue;
      if (within_partitions && !in.partitions.empty() &&
          in.partitions[static_cast<std::size_t>(candidate)] !=
              in.partitions[static_cast<std::size_t>(row)]) {
        continue;
      }
      // |q|^2 is the same for every candidate: only |x|^2 - 2 q.x decides.
      const double d = x_norms(static_cast<Eigen::Index>(j)) -
                       2.0 * cross(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
      if (d < best) {
        best = d;
        best_label = in.labels[static_cast<std::size_t>(candidate)];
      }
    }
    if (best_label == label) ++correct;
  }
  return correct;
}

namespace {

// The solver settings of the inner folds: a ranking of candidates needs weights within 25% (at
// most 100 rounds), not the final fit's tolerance, which the largest C values of the grid can take
// hundreds of rounds to certify.
MetricOptions selection_options(const PhaseMetricSettings& settings) {
  MetricOptions options = settings.metric;
  options.tolerance = std::max(options.tolerance, 0.25);
  options.max_iterations = std::min(options.max_iterations, 100);
  return options;
}

// Scores every (k, C) candidate on the inner folds; points in (k, c) order, c = 0 (the prior)
// first when the prior is not zero.
Result<std::vector<SelectionPoint>> score_candidates(const PhaseRows& in,
                                                     const std::vector<std::vector<int>>& folds,
                                                     const PhaseMetricSettings& settings) {
  const Eigen::Index dim = in.rows.cols();
  const Eigen::VectorXd prior = prior_weights(dim, settings.metric.prior_ones);
  const std::vector<int> ks =
      settings.rule != TripletRule::kUniform ? settings.k_grid : std::vector<int>{0};
  const bool finger = settings.rule == TripletRule::kFingerNeighbours;
  std::vector<double> cs;
  if (settings.metric.prior_ones > 0) cs.push_back(0.0);
  cs.insert(cs.end(), settings.c_grid.begin(), settings.c_grid.end());
  std::vector<SelectionPoint> points;
  for (const int k : ks) {
    for (const double c : cs) points.push_back({c, k, 0, 0});
  }
  const int rows = static_cast<int>(in.rows.rows());
  for (std::size_t f = 0; f < folds.size(); ++f) {
    const std::vector<int>& test = folds[f];
    std::vector<char> held(static_cast<std::size_t>(rows), 0);
    for (const int r : test) held[static_cast<std::size_t>(r)] = 1;
    std::vector<int> train;
    for (int r = 0; r < rows; ++r) {
      if (!held[static_cast<std::size_t>(r)]) train.push_back(r);
    }
    std::int64_t scored = 0;
    for (const int r : test) scored += in.labels[static_cast<std::size_t>(r)] >= 0 ? 1 : 0;
    const Eigen::MatrixXd train_rows = in.rows(train, Eigen::all);
    for (std::size_t ki = 0; ki < ks.size(); ++ki) {
      MOTIONDB_TRY(const std::vector<Triplet> triplets,
                   phase_triplets(in, train, settings, std::max(1, ks[ki])));
      std::vector<MetricWeights> path;
      if (!triplets.empty()) {
        MOTIONDB_TRY(path, learn_metric_path(train_rows, triplets, selection_options(settings),
                                             settings.c_grid));
      }
      for (std::size_t ci = 0; ci < cs.size(); ++ci) {
        const double c = cs[ci];
        Eigen::VectorXd weights = prior;
        if (c > 0.0 && !path.empty()) {
          weights = path[ci - (settings.metric.prior_ones > 0 ? 1 : 0)].weights;
        }
        SelectionPoint& point = points[ki * cs.size() + ci];
        if (finger) {
          const auto [loss, count] = nearest_finger_loss(in.rows, in.finger, in.partitions, train,
                                                         test, weights, settings.within_partitions);
          point.finger_loss += loss;
          point.finger_count += count;
        } else {
          point.correct +=
              nearest_label_correct(in, train, test, weights, settings.within_partitions);
          point.count += scored;
        }
      }
    }
  }
  return points;
}

// --- The selection cache ------------------------------------------------------------------
// score_candidates is a deterministic function of the rows it scores on, their labels, groups,
// partitions and finger rows, and the settings it reads. `motiondb evaluate` runs the identical
// selection twice per outer fold and phase: `full` scores on its first 133 columns, which are
// `no-rbm`'s rows (the same standardized inputs of the same training rows), with the same
// triplets, seeds and grid. The digest of all of that names a result; equal digests reuse it.

template <class T>
void hash_value(Sha256* hash, const T& value) {
  hash->update(&value, sizeof value);
}

void hash_ints(Sha256* hash, const std::vector<int>& values) {
  hash_value(hash, values.size());
  if (!values.empty()) hash->update(values.data(), values.size() * sizeof(int));
}

void hash_matrix(Sha256* hash, const Eigen::MatrixXd& m) {
  hash_value(hash, m.rows());
  hash_value(hash, m.cols());
  if (m.size() > 0) hash->update(m.data(), static_cast<std::size_t>(m.size()) * sizeof(double));
}

Sha256Digest selection_key(const PhaseRows& in, const PhaseMetricSettings& s) {
  Sha256 hash;
  hash.update(std::string_view("motiondb selection v1"));
  hash_matrix(&hash, in.rows);
  hash_ints(&hash, in.labels);
  hash_ints(&hash, in.groups);
  hash_ints(&hash, in.partitions);
  hash_matrix(&hash, in.finger);
  hash_value(&hash, static_cast<int>(s.rule));
  hash_value(&hash, s.targets);
  hash_value(&hash, s.impostors);
  hash_value(&hash, s.uniform.max_triplets);
  hash_value(&hash, s.uniform.seed);
  hash_value(&hash, s.max_references);
  hash_value(&hash, static_cast<int>(s.within_partitions));
  hash_value(&hash, s.metric.c);
  hash_value(&hash, s.metric.prior_ones);
  hash_value(&hash, s.metric.tolerance);
  hash_value(&hash, s.metric.max_iterations);
  hash_value(&hash, s.metric.seed);
  hash_value(&hash, s.inner_folds);
  hash_value(&hash, s.c_grid.size());
  for (const double c : s.c_grid) hash_value(&hash, c);
  hash_ints(&hash, s.k_grid);
  return hash.finish();
}

// The most recent kSelectionCacheEntries results, newest first; shared by every thread. An entry
// is a few kB; `motiondb evaluate` of all configurations stores one per configuration, fold and
// phase (105 on bandai2, 7 folds), and no-rbm comes after full and paper.
constexpr std::size_t kSelectionCacheEntries = 1024;

struct SelectionCache {
  std::mutex mutex;
  std::list<std::pair<Sha256Digest, std::vector<SelectionPoint>>> entries;
  SelectionCacheStats stats;
};

SelectionCache& selection_cache() {
  static SelectionCache cache;
  return cache;
}

// score_candidates through the cache. Two threads asking for the same key at once both compute
// it (the result is the same); only one copy is kept.
Result<std::vector<SelectionPoint>> cached_scores(const PhaseRows& in,
                                                  const std::vector<std::vector<int>>& folds,
                                                  const PhaseMetricSettings& settings) {
  const Sha256Digest key = selection_key(in, settings);
  SelectionCache& cache = selection_cache();
  {
    std::lock_guard<std::mutex> lock(cache.mutex);
    for (auto it = cache.entries.begin(); it != cache.entries.end(); ++it) {
      if (it->first != key) continue;
      ++cache.stats.hits;
      cache.entries.splice(cache.entries.begin(), cache.entries, it);
      return cache.entries.front().second;
    }
    ++cache.stats.misses;
  }
  MOTIONDB_TRY(std::vector<SelectionPoint> points, score_candidates(in, folds, settings));
  std::lock_guard<std::mutex> lock(cache.mutex);
  for (const auto& entry : cache.entries) {
    if (entry.first == key) return points;
  }
  cache.entries.emplace_front(key, points);
  if (cache.entries.size() > kSelectionCacheEntries) cache.entries.pop_back();
  return points;
}

}  // namespace

SelectionCacheStats selection_cache_stats() {
  SelectionCache& cache = selection_cache();
  std::lock_guard<std::mutex> lock(cache.mutex);
  SelectionCacheStats stats = cache.stats;
  stats.entries = static_cast<std::int64_t>(cache.entries.size());
  return stats;
}

void clear_selection_cache() {
  SelectionCache& cache = selection_cache();
  std::lock_guard<std::mutex> lock(cache.mutex);
  cache.entries.clear();
  cache.stats = SelectionCacheStats();
}

Result<PhaseMetric> learn_phase_metric(const PhaseRows& in, const PhaseMetricSettings& settings) {
  // The solver's passes are small parallel regions; `motiondb evaluate` already runs its folds on
  // threads of their own (single_thread_scope.h). The results do not depend on the count.
  const SingleThreadScope single_thread;
  const auto n = static_cast<std::size_t>(in.rows.rows());
  if (in.labels.size() != n || (!in.groups.empty() && in.groups.size() != n) ||
      (!in.partitions.empty() && in.partitions.size() != n)) {
    return Error(ErrorCode::kInvalidInput, "learn_phase_metric",
                 "labels, groups and partitions must have one entry per row");
  }
  for (std::size_t i = 0; i < settings.c_grid.size(); ++i) {
    if (!(settings.c_grid[i] > 0.0) || (i > 0 && !(settings.c_grid[i] > settings.c_grid[i - 1]))) {
      return Error(ErrorCode::kInvalidInput, "learn_phase_metric",
                   "the C grid must be positive and strictly increasing");
    }
  }
  PhaseMetric out;
  double c = settings.metric.c;
  const bool finger = settings.rule == TripletRule::kFingerNeighbours;
  if (finger && in.finger.rows() != static_cast<Eigen::Index>(n)) {
    return Error(ErrorCode::kInvalidInput, "learn_phase_metric",
                 "finger-neighbour triplets need a finger descriptor row per row");
  }
  int k = settings.rule != TripletRule::kUniform ? settings.targets : 0;
  const std::vector<std::vector<int>> folds =
      settings.inner_folds > 0 ? group_folds(in.groups, static_cast<int>(n), settings.inner_folds)
                               : std::vector<std::vector<int>>{};
  const bool can_select = !folds.empty() && !settings.c_grid.empty() &&
                          (settings.rule == TripletRule::kUniform || !settings.k_grid.empty());
  if (can_select) {
    const auto columns = static_cast<Eigen::Index>(settings.selection_columns);
    if (columns > 0 && columns < in.rows.cols()) {
      PhaseRows narrow{in.rows.leftCols(columns), in.labels, in.groups, in.partitions, in.finger};
      PhaseMetricSettings narrow_settings = settings;
      narrow_settings.metric.prior_ones =
          std::min(settings.metric.prior_ones, static_cast<int>(columns));
      MOTIONDB_TRY(out.points, cached_scores(narrow, folds, narrow_settings));
    } else {
      MOTIONDB_TRY(out.points, cached_scores(in, folds, settings));
    }
    // Best held-out count; ties go to the earlier candidate: the smaller k, then the smaller C
    // (the prior itself first), the choice closest to no learning.
    const SelectionPoint* best = &out.points.front();
    for (const SelectionPoint& point : out.points) {
      const bool better = finger ? point.mean_finger_loss() < best->mean_finger_loss()
                                 : point.correct > best->correct;
      if (better) best = &point;
    }
    c = best->c;
    k = best->targets;
  }

  std::vector<int> all(n);
  for (std::size_t i = 0; i < n; ++i) all[i] = static_cast<int>(i);
  const Eigen::VectorXd prior = prior_weights(in.rows.cols(), settings.metric.prior_ones);
  if (c > 0.0) {
    MOTIONDB_TRY(const std::vector<Triplet> triplets,
                 phase_triplets(in, all, settings, std::max(1, k)));
    MetricOptions options = settings.metric;
    options.c = c;
    MOTIONDB_TRY(out.metric, learn_metric(in.rows, triplets, options));
  } else {
    // The prior won: a = a0, nothing to solve.
    out.metric.weights = prior;
    out.metric.options = settings.metric;
    out.metric.report.converged = true;
  }
  out.metric.targets = k;
  if (can_select) {
    const SelectionPoint* chosen = nullptr;
    const SelectionPoint* at_prior = nullptr;
    for (const SelectionPoint& point : out.points) {
      if (point.c == c && point.targets == k && chosen == nullptr) chosen = &point;
      if (point.c == 0.0 && at_prior == nullptr) at_prior = &point;
    }
    std::ostringstream line;
    line << "inner-cv " << folds.size() << " folds over " << out.points.size() << " candidates";
    if (settings.selection_columns > 0 && settings.selection_columns < in.rows.cols()) {
      line << " (on the first " << settings.selection_columns << " columns)";
    }
    line << ": C=" << (c > 0.0 ? number(c) : std::string("0 (prior)"));
    if (settings.rule != TripletRule::kUniform) line << " k=" << k;
    if (finger) {
      if (chosen != nullptr) line << " finger loss " << number(chosen->mean_finger_loss());
      if (at_prior != nullptr) line << " (prior " << number(at_prior->mean_finger_loss()) << ")";
    } else {
      if (chosen != nullptr) line << " accuracy " << number(chosen->accuracy());
      if (at_prior != nullptr) line << " (prior " << number(at_prior->accuracy()) << ")";
    }
    out.metric.selection = line.str();
  }
  return out;
}

}  // namespace motiondb
