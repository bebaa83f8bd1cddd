// Per-phase metric learning (Mousas & Anagnostopoulos 2017, Sect. 4.2-4.4, Eq. 10-14, after
// Schultz & Joachims 2003): a weighted Euclidean distance
//   d_a(x, y) = sqrt(sum_i a_i (x_i - y_i)^2),  a_i >= 0                        (Eq. 10)
// whose weights come from relative comparisons (triplets): for a reference segment r, a segment f
// of the same gesture should be nearer than a segment g of another gesture (Eq. 11). With
//   delta_i = (r_i - g_i)^2 - (r_i - f_i)^2                                       (Eq. 13)
// the weights solve the SVM
//   min_a 1/2 ||a - a0||^2 + C sum_t max(0, 1 - a^T delta_t)   subject to a >= 0  (Eq. 14)
// with a0 = 0 (the paper) or a0 = 1 on the leading prior_ones coordinates (the Euclidean prior)
// by dual coordinate ascent with an exact duality gap as stopping rule. doc/learning.md
// describes the solver, the triplet sampling rule and the serialized layout (normative).
//
// Data flow: store (features of one phase, after the RBM transform) -> labelled_triplets (or
// triplets from another source) -> learn_metric -> serialize_metric -> store (metric.weights);
// index: scale_by_metric gives rows whose plain Euclidean distance is d_a.
#ifndef MOTIONDB_METRIC_H_
#define MOTIONDB_METRIC_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"

namespace motiondb {

// One relative comparison: row f should be nearer to row r than row g is. Indices are rows of the
// feature matrix given to learn_metric.
struct Triplet {
  int r = 0, f = 0, g = 0;
  friend bool operator==(const Triplet& x, const Triplet& y) {
    return x.r == y.r && x.f == y.f && x.g == y.g;
  }
};

struct TripletOptions {
  // Upper bound on the number of triplets returned (the full set has sum_r |F_r| |G_r| members).
  std::int64_t max_triplets = 200000;
  std::uint64_t seed = 1;  // seeds the subsampling; unused when the full set fits
};

// Triplets from gesture labels, one label per row of one phase's feature matrix (paper Sect. 4.3):
// for every reference row r, F_r = the other rows with r's label, G_r = the rows with another
// label; rows with a negative label are unlabelled and take part in no triplet. If the full set
// fits in max_triplets it is returned whole, ordered by (r, f, g). Otherwise each reference r gets
// a quota m_r (max_triplets shared as evenly as possible among the references, a reference with
// fewer than its share of pairs keeping all of them and leaving the rest to the others) and
// m_r distinct pairs (f, g) drawn uniformly without replacement from F_r x G_r; output ordered
// by (r, f, g). Deterministic for a given seed. kInvalidInput if max_triplets < 1 or there are
// more than INT32_MAX rows.
Result<std::vector<Triplet>> labelled_triplets(const std::vector<int>& labels,
                                               const TripletOptions& options);

// Target-neighbour triplets (after Weinberger & Saul's LMNN): for every labelled reference r,
// f runs over the `targets` nearest rows with r's label from another group than r's (another take
// or style: a neighbour from r's own take teaches nothing that generalizes), g over the
// `impostors` nearest rows with another label; all targets x impostors pairs. Every row of a
// triplet lies in r's partition (the hand, for same-hand matching). "Nearest" is the squared
// Euclidean distance between rows of `space` (the space the prior weights describe). Rows with a
// negative label take part in no triplet. Ordered by (r, f, g); deterministic.
struct NeighbourTripletOptions {
  int targets = 3;
  int impostors = 10;
  // At most this many references, a seeded uniform sample (0: every labelled row). The search is
  // O(references x rows x dimension).
  std::int64_t max_references = 20000;
  std::uint64_t seed = 1;
};
// groups and partitions may be empty (every row its own group; one partition). kInvalidInput for
// size mismatches, non-finite rows or targets/impostors < 1.
Result<std::vector<Triplet>> neighbour_triplets(const Eigen::MatrixXd& space,
                                                const std::vector<int>& labels,
                                                const std::vector<int>& groups,
                                                const std::vector<int>& partitions,
                                                const NeighbourTripletOptions& options);

struct MetricOptions {
  double c = 1.0;  // C of Eq. 14: weight of the summed hinge losses against 1/2 ||a - a0||^2
  // The prior a0 of the regularizer 1/2 ||a - a0||^2: a0_i = 1 for i < prior_ones, 0 after.
  // 0 is the paper's 1/2 ||a||^2 (C -> 0 gives a = 0); prior_ones = dimension is the Euclidean
  // prior (C -> 0 gives plain Euclidean distance, and the weights stay dense).
  int prior_ones = 0;
  // Stop when the weights are certified within `tolerance` of the optimum, relative to their
  // size: sqrt(2 (P(a) - D(alpha))) <= tolerance * ||a||. P is 1-strongly convex, so
  // 1/2 ||a - a*||^2 <= P(a) - P* <= P(a) - D(alpha) (the duality gap): the rule bounds
  // ||a - a*|| / ||a|| by `tolerance`. (A gap relative to P, the rule before, says little about
  // the weights when P is dominated by the hinge losses of triplets no weights can satisfy: P3
  // of the default set stopped after 2 passes with a gap of 8e-4 P but a weight error bound of
  // 38% of ||a||.) A gap below 1e-12 max(1, P), the rounding floor, also counts as converged.
  double tolerance = 0.05;
  // Rounds: each sweeps the triplets the last evaluation left unsettled (more than once while
  // they are few: doc/learning.md, "Sweeps within a round") and ends in one evaluation of every
  // triplet, after which the gap is checked.
  int max_iterations = 1000;
  std::uint64_t seed = 1;  // seeds the order in which each pass visits the triplets
};

struct MetricReport {
  double objective = 0.0;  // primal P(a) = 1/2 ||a - a0||^2 + C sum_t max(0, 1 - a^T delta_t)
  // D(alpha) = sum_t alpha_t - 1/2 ||a||^2 + 1/2 ||a0||^2; D <= optimum <= P
  double dual_objective = 0.0;
  double duality_gap = 0.0;  // P - D, >= 0
  int iterations = 0;        // rounds run (MetricOptions::max_iterations)
  std::int64_t triplets = 0;
  std::int64_t violated = 0;    // triplets with a^T delta < 1 - 1e-6 (margin not met, slack > 0)
  std::int64_t misordered = 0;  // triplets with a^T delta <= 0 (g at least as near as f)
  // Certified relative weight error sqrt(2 gap) / ||a|| >= ||a - a*|| / ||a|| (0 if the gap is 0,
  // infinity if a = 0 and the gap is not). Not serialized: recomputed from the weights and gap.
  double weight_error_bound = 0.0;
  // true: stopped because weight_error_bound met the tolerance (or the gap reached the rounding
  // floor); false: max_iterations ran out first.
  bool converged = false;
};

struct MetricWeights {
  Eigen::VectorXd weights;  // a, one per feature, every entry >= 0 and finite
  MetricReport report;
  MetricOptions options;  // what produced them
  // Not in the blob (the store's metric table keeps them): k of the target-neighbour triplets
  // (0: other triplets) and, when C and k were chosen by inner cross-validation, one line saying
  // how ("" otherwise).
  int targets = 0;
  std::string selection;
};

// Solves Eq. 14 for the rows of features (rows = segments of one phase, cols = features) and the
// given triplets. Memory: the features (copied once, transposed) plus ~36 bytes per triplet; delta
// vectors are computed on the fly, never stored. An empty triplet list gives a = 0 (converged).
// Deterministic for the same inputs and options.seed, whatever the thread count. kInvalidInput
// for non-finite features, a triplet index outside [0, rows), or bad options.
Result<MetricWeights> learn_metric(const Eigen::MatrixXd& features,
                                   const std::vector<Triplet>& triplets,
                                   const MetricOptions& options);

// learn_metric for each of the strictly increasing c_values, each solve warm-started from the
// previous one's dual point (the feasible box [0, C] only grows): what a C grid costs is little
// more than its largest C. options.c is ignored. kInvalidInput as learn_metric, or for C values
// that do not increase.
Result<std::vector<MetricWeights>> learn_metric_path(const Eigen::MatrixXd& features,
                                                     const std::vector<Triplet>& triplets,
                                                     const MetricOptions& options,
                                                     const std::vector<double>& c_values);

// d_a(x, y) of Eq. 10. The three vectors must have the same size; otherwise returns NaN.
double weighted_distance(const Eigen::VectorXd& weights, const Eigen::VectorXd& x,
                         const Eigen::VectorXd& y);

// Rows scaled column-wise by sqrt(a), so that the Euclidean distance of two scaled rows equals
// d_a of the originals (what a phase index stores). kInvalidInput if rows.cols() != a.size() or
// a has a negative or non-finite entry.
Result<Eigen::MatrixXd> scale_by_metric(const Eigen::VectorXd& weights,
                                        const Eigen::MatrixXd& rows);

// Versioned little-endian blob (doc/learning.md): magic "MDBMET\r\n", version, dimension, options,
// report, weights, SHA-256 of all preceding bytes.
std::string serialize_metric(const MetricWeights& metric);
// Parses serialize_metric()'s output; every count is bounded by the blob size before allocating.
// kCorrupt naming `where` for a wrong magic, truncation, trailing bytes, a digest mismatch or bad
// values (negative or non-finite weights), kUnsupported for another format version.
Result<MetricWeights> deserialize_metric(std::string_view bytes, std::string_view where);

constexpr std::uint32_t kMetricFormatVersion = 1;

}  // namespace motiondb

#endif  // MOTIONDB_METRIC_H_
