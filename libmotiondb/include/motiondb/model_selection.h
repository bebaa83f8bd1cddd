// The metric of one phase, with its hyperparameters chosen on the training rows alone: triplets
// (uniform label pairs, or target neighbours and impostors), C of Eq. 14 and the number k of
// target neighbours by cross-validation over groups of rows (takes, or styles), each candidate
// scored by the 1-nearest-neighbour gesture accuracy on the held-out groups (or, for
// finger-neighbour triplets, by the finger error of the nearest neighbour). doc/learning.md
// ("Choosing C and k") is the normative description.
//
// Data flow: Model::train (standardized, RBM-transformed rows of a phase) -> learn_phase_metric
// -> MetricWeights (with the chosen C, k and a one-line account) -> Model.
#ifndef MOTIONDB_MODEL_SELECTION_H_
#define MOTIONDB_MODEL_SELECTION_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/metric.h"
#include "motiondb/model.h"

namespace motiondb {

// The rows of one phase in the space the metric weighs.
struct PhaseRows {
  Eigen::MatrixXd rows;
  std::vector<int> labels;      // per row; < 0: unlabelled (in no triplet, not scored)
  std::vector<int> groups;      // per row, or empty: every row its own group
  std::vector<int> partitions;  // per row, or empty: one partition (see PhaseMetricSettings)
  // kFingerNeighbours: per row the finger descriptor (NaN row: none); candidates are then scored
  // by the finger distance of each held-out row's nearest training row (nearest_finger_loss).
  Eigen::MatrixXd finger;
};

struct PhaseMetricSettings {
  TripletRule rule = TripletRule::kNeighbours;
  int targets = 3;  // k, when inner_folds == 0
  int impostors = 10;
  TripletOptions uniform;  // kUniform: budget and seed of labelled_triplets
  // kNeighbours: bound on the references (NeighbourTripletOptions::max_references); its seed is
  // uniform.seed.
  std::int64_t max_references = 20000;
  // Triplets and the nearest-neighbour scoring stay within one partition (the hand).
  bool within_partitions = false;
  MetricOptions metric;  // c is used when inner_folds == 0; prior_ones always
  int inner_folds = 0;   // 0: no selection
  // > 0: the inner folds score candidates on the first `selection_columns` columns only (the
  // standardized inputs, when RBM hidden units follow them), and the final fit weighs every
  // column with the chosen C and k: choosing on 883 columns costs 7x as much and the hidden
  // units' prior weight is 0 anyway.
  int selection_columns = 0;
  std::vector<double> c_grid;  // strictly increasing, > 0
  std::vector<int> k_grid;     // kNeighbours only
};

// One candidate of the selection with its held-out score. c == 0 is the prior itself (a = a0,
// no learning), a candidate whenever the prior is not zero.
struct SelectionPoint {
  double c = 0;
  int targets = 0;
  std::int64_t correct = 0;
  std::int64_t count = 0;
  // kFingerNeighbours: summed finger distance of the held-out rows' nearest rows, and their count
  double finger_loss = 0;
  std::int64_t finger_count = 0;
  double accuracy() const {
    return count == 0 ? 0.0 : static_cast<double>(correct) / static_cast<double>(count);
  }
  double mean_finger_loss() const {
    return finger_count == 0 ? 0.0 : finger_loss / static_cast<double>(finger_count);
  }
};

struct PhaseMetric {
  MetricWeights metric;                // weights, report; targets and selection filled in
  std::vector<SelectionPoint> points;  // every candidate, in (k, c) order; empty without selection
};

// Triplets of the rule over `rows` (indices into in.rows, ascending); the triplet indices count
// positions in `rows`. kInvalidInput for bad settings.
Result<std::vector<Triplet>> phase_triplets(const PhaseRows& in, const std::vector<int>& rows,
                                            const PhaseMetricSettings& settings, int targets);

// The inner folds: distinct groups in ascending order dealt round-robin into min(folds, groups)
// folds; each fold lists its rows ascending. Rows are 0..count-1; groups empty means one group
// per row. Fewer than two groups: no folds.
std::vector<std::vector<int>> group_folds(const std::vector<int>& groups, int count, int folds);

// Held-out rows of `test` whose nearest row of `train` (squared Euclidean distance of the rows
// scaled by sqrt(weights), same partition when within_partitions; ties to the smaller row) has
// their label.
std::int64_t nearest_label_correct(const PhaseRows& in, const std::vector<int>& train,
                                   const std::vector<int>& test, const Eigen::VectorXd& weights,
                                   bool within_partitions);

// learn_phase_metric keeps the candidates' scores of its last 1024 selections, shared by all
// threads and keyed by a SHA-256 of everything the selection reads (the rows it scores on, labels,
// groups, partitions, finger rows and the settings), and reuses them for an equal key: `motiondb
// evaluate` selects identically for `full` (on its first, input, columns) and `no-rbm` in every
// fold. The result is the same as recomputing. The counters are for tests and benches.
struct SelectionCacheStats {
  std::int64_t hits = 0;
  std::int64_t misses = 0;
  std::int64_t entries = 0;
};
SelectionCacheStats selection_cache_stats();
// Empties the cache and zeroes the counters.
void clear_selection_cache();

// Selects (when settings.inner_folds > 0 and the rows have at least two groups with labels) and
// learns the phase's metric on every row. Deterministic. Errors of the triplet rule or the solver
// are passed on. Runs on the calling thread alone (its OpenMP thread count is 1 meanwhile).
Result<PhaseMetric> learn_phase_metric(const PhaseRows& in, const PhaseMetricSettings& settings);

}  // namespace motiondb

#endif  // MOTIONDB_MODEL_SELECTION_H_
