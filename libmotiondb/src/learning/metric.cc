#include "motiondb/metric.h"

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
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

#include "learning_codec.h"
#include "learning_random.h"

namespace motiondb {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using learning_codec::ByteReader;
using learning_codec::ByteWriter;
using learning_codec::str;

constexpr char kMagic[8] = {'M', 'D', 'B', 'M', 'E', 'T', '\r', '\n'};
// magic, 6 x u32 (version, dim, max_iterations, iterations, flags, prior_ones),
// u64 seed, 3 x i64 (triplets, violated, misordered), 5 x f64 (c, tolerance, P, D, gap).
constexpr std::size_t kHeaderBytes = 8 + 6 * 4 + 8 + 3 * 8 + 5 * 8;
constexpr std::uint32_t kFlagConverged = 1u << 0;
constexpr std::uint32_t kMaxDimension = 1u << 24;
// Work is split into chunks of this many triplets; each chunk is summed in order and the chunk
// sums are added in order, so the result does not depend on the number of threads.
constexpr Index kChunk = 2048;
// A triplet counts as violated when a^T delta < 1 - kMarginSlack: support vectors sit on the
// margin a^T delta = 1 and must not be counted because of rounding.
constexpr double kMarginSlack = 1e-6;
// A duality gap below kGapFloor * max(1, P) is rounding: the solver counts it as converged.
constexpr double kGapFloor = 1e-12;
// A round of the solver sweeps its unsettled triplets again while a sweep raises the dual
// objective by at least this share of the round's starting duality gap.
constexpr double kSweepGain = 0.001;

// The triplets' delta vectors (Eq. 13), computed on demand from the transposed features, whose
// columns are the segments (contiguous in memory).
class DeltaSource {
  // delta_t = (r - g)^2 - (r - f)^2 = (f - g) (2r - f - g), element-wise, unevaluated (it holds
  // blocks of columns_, no temporaries). Defined first: the members below deduce its type.
  auto expression(Index t) const {
    const Triplet& triplet = triplets_[static_cast<std::size_t>(t)];
    const auto r = columns_.col(triplet.r);
    const auto f = columns_.col(triplet.f);
    const auto g = columns_.col(triplet.g);
    return (f - g).cwiseProduct(2.0 * r - f - g);
  }

 public:
  DeltaSource(const MatrixXd& features, const std::vector<Triplet>& triplets)
      : columns_(features.transpose()), triplets_(triplets) {}

  Index dimension() const { return columns_.rows(); }
  Index size() const { return static_cast<Index>(triplets_.size()); }

  void delta(Index t, VectorXd& out) const { out = expression(t); }

  // weights^T delta_t, the same sums as weights.dot(delta(t)) without storing delta_t.
  double dot(Index t, const VectorXd& weights) const { return weights.dot(expression(t)); }

  // sum += scale * delta_t, element by element as with a stored delta_t.
  template <class Out>
  void add_scaled(Index t, double scale, Out&& sum) const {
    sum += scale * expression(t);
  }

 private:
  MatrixXd columns_;
  const std::vector<Triplet>& triplets_;
};

// margin[t] = a^T delta_t for every triplet t, in parallel over fixed chunks.
void compute_margins(const DeltaSource& source, const VectorXd& a, std::vector<double>& margin) {
  const Index count = source.size();
  margin.resize(static_cast<std::size_t>(count));
  const Index chunks = (count + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(dynamic, 1) if (chunks > 1)
  for (Index chunk = 0; chunk < chunks; ++chunk) {
    const Index end = std::min(count, (chunk + 1) * kChunk);
    for (Index t = chunk * kChunk; t < end; ++t) {
      margin[static_cast<std::size_t>(t)] = source.dot(t, a);
    }
  }
}

// w = sum_t alpha_t delta_t, recomputed from scratch (the coordinate steps accumulate it
// incrementally, which drifts by rounding).
VectorXd weighted_delta_sum(const DeltaSource& source, const std::vector<double>& alpha) {
  const Index count = source.size();
  const Index chunks = (count + kChunk - 1) / kChunk;
  MatrixXd partial = MatrixXd::Zero(source.dimension(), chunks);
#pragma omp parallel for schedule(dynamic, 1) if (chunks > 1)
  for (Index chunk = 0; chunk < chunks; ++chunk) {
    const Index end = std::min(count, (chunk + 1) * kChunk);
    for (Index t = chunk * kChunk; t < end; ++t) {
      const double a = alpha[static_cast<std::size_t>(t)];
      if (a == 0.0) continue;
      source.add_scaled(t, a, partial.col(chunk));
    }
  }
  VectorXd sum = VectorXd::Zero(source.dimension());
  for (Index chunk = 0; chunk < chunks; ++chunk) sum += partial.col(chunk);
  return sum;
}

struct Evaluation {
  double primal = 0.0;
  std::int64_t violated = 0, misordered = 0;
};

// The primal objective of a and its triplet counts; margin[t] = a^T delta_t.
Evaluation evaluate_primal(const DeltaSource& source, const VectorXd& a, const VectorXd& prior,
                           double c, std::vector<double>& margin) {
  compute_margins(source, a, margin);
  Evaluation out;
  double hinge = 0.0;
  for (const double m : margin) {
    if (m < 1.0) hinge += 1.0 - m;
    if (m < 1.0 - kMarginSlack) ++out.violated;
    if (m <= 0.0) ++out.misordered;
  }
  out.primal = 0.5 * (a - prior).squaredNorm() + c * hinge;
  return out;
}

// sqrt(2 gap) / ||a||: bounds ||a - a*|| / ||a|| (P is 1-strongly convex and D <= P* <= P).
double weight_error_bound(const VectorXd& a, double gap) {
  if (!(gap > 0.0)) return 0.0;
  const double norm = a.norm();
  if (!(norm > 0.0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(2.0 * gap) / norm;
}

// The stopping rule of MetricOptions::tolerance.
bool gap_converged(const VectorXd& a, double primal, double gap, double tolerance) {
  if (gap <= kGapFloor * std::max(1.0, primal)) return true;
  return weight_error_bound(a, gap) <= tolerance;
}

// D(alpha) = sum_t alpha_t - 1/2 ||a||^2 + 1/2 ||a0||^2 with a = max(0, a0 + w).
double dual_objective(const VectorXd& a, const VectorXd& prior, const std::vector<double>& alpha) {
  double alpha_sum = 0.0;
  for (const double x : alpha) alpha_sum += x;
  return alpha_sum - 0.5 * a.squaredNorm() + 0.5 * prior.squaredNorm();
}

// The exact maximiser of the dual along coordinate t, returned as the step s for alpha_t:
//   phi(s) = s - 1/2 ||max(0, w + s delta)||^2,   s in [-alpha_t, C - alpha_t].
// phi is concave and piecewise quadratic: phi'(s) = 1 - delta . max(0, w + s delta) falls with
// slope -h, h = sum of delta_i^2 over the coordinates with w_i + s delta_i > 0, and h changes
// only where a coordinate crosses 0 (s = -w_i / delta_i). Walking these breakpoints in the
// direction of ascent gives the root of phi' (or the bound) exactly, also where h = 0 and a
// fixed-curvature step would crawl. O(dim log dim) per step at worst.
double coordinate_step(const VectorXd& w, const VectorXd& a, const VectorXd& delta, double alpha_t,
                       double c, std::vector<std::pair<double, Index>>& breakpoints) {
  const double gradient = 1.0 - a.dot(delta);  // dD/dalpha_t at s = 0
  if (gradient == 0.0) return 0.0;
  const double sign = gradient > 0.0 ? 1.0 : -1.0;
  const double bound = gradient > 0.0 ? c - alpha_t : alpha_t;  // distance u to the box edge
  if (!(bound > 0.0)) return 0.0;
  // Along u >= 0 (s = sign * u): g(u) = sign * phi'(s), g(0) = |gradient|, dg/du = -h.
  double h = 0.0;
  breakpoints.clear();
  for (Index i = 0; i < w.size(); ++i) {
    const double d = sign * delta(i);
    if (d == 0.0) continue;
    if (w(i) > 0.0 || (w(i) == 0.0 && d > 0.0)) h += d * d;  // positive just after u = 0
    if ((w(i) < 0.0 && d > 0.0) || (w(i) > 0.0 && d < 0.0)) {
      const double u = -w(i) / d;
      if (u < bound) breakpoints.emplace_back(u, i);
    }
  }
  // Breakpoints are taken in ascending order from a min-heap: most steps end before the first
  // few, so heapifying (linear) instead of sorting them all saves the O(m log m) sort while
  // visiting exactly the order std::sort would give (the pairs are distinct).
  const auto later = [](const std::pair<double, Index>& x, const std::pair<double, Index>& y) {
    return y < x;
  };
  std::make_heap(breakpoints.begin(), breakpoints.end(), later);
  double u = 0.0;
  double g = std::abs(gradient);
  for (auto end = breakpoints.end(); end != breakpoints.begin(); --end) {
    const double at = breakpoints.front().first;
    if (h > 0.0 && u + g / h <= at) return sign * (u + g / h);
    const Index i = breakpoints.front().second;
    std::pop_heap(breakpoints.begin(), end, later);
    g -= h * (at - u);
    if (g <= 0.0) return sign * at;  // rounding: the root is at this breakpoint
    u = at;
    const double d = sign * delta(i);
    h = d > 0.0 ? h + d * d : std::max(0.0, h - d * d);  // entering or leaving
  }
  if (h > 0.0 && u + g / h < bound) return sign * (u + g / h);
  return sign * bound;
}

std::string check_options(const MetricOptions& options) {
  if (!(std::isfinite(options.c) && options.c > 0.0)) {
    return "c must be finite and > 0, got " + str(options.c);
  }
  if (!(std::isfinite(options.tolerance) && options.tolerance > 0.0)) {
    return "tolerance must be finite and > 0, got " + str(options.tolerance);
  }
  if (options.max_iterations < 1) {
    return "max_iterations must be >= 1, got " + std::to_string(options.max_iterations);
  }
  if (options.prior_ones < 0) {
    return "prior_ones must be >= 0, got " + std::to_string(options.prior_ones);
  }
  return {};
}

}  // namespace

namespace {

Status check_metric_inputs(const MatrixXd& features, const std::vector<Triplet>& triplets,
                           const MetricOptions& options, const std::string& where) {
  if (const std::string problem = check_options(options); !problem.empty()) {
    return Error(ErrorCode::kInvalidInput, where, problem);
  }
  if (!features.allFinite()) {
    return Error(ErrorCode::kInvalidInput, where, "features contain NaN or infinity");
  }
  if (features.cols() > static_cast<Index>(kMaxDimension)) {
    return Error(ErrorCode::kLimitExceeded, where,
                 std::to_string(features.cols()) + " features exceed the limit of " +
                     std::to_string(kMaxDimension));
  }
  if (options.prior_ones > features.cols()) {
    return Error(ErrorCode::kInvalidInput, where,
                 "prior_ones " + std::to_string(options.prior_ones) + " exceeds the " +
                     std::to_string(features.cols()) + " features");
  }
  const Index rows = features.rows();
  for (std::size_t t = 0; t < triplets.size(); ++t) {
    const Triplet& x = triplets[t];
    if (x.r < 0 || x.f < 0 || x.g < 0 || x.r >= rows || x.f >= rows || x.g >= rows) {
      return Error(ErrorCode::kInvalidInput, where,
                   "triplet " + std::to_string(t) + " (" + std::to_string(x.r) + ", " +
                       std::to_string(x.f) + ", " + std::to_string(x.g) +
                       ") refers to a row outside [0, " + std::to_string(rows) + ")");
    }
  }
  return {};
}

// Dual coordinate ascent for one C, starting from alpha (feasible for this C: every entry in
// [0, C]); alpha holds the final dual point on return.
MetricWeights solve(const DeltaSource& source, const MetricOptions& options,
                    std::vector<double>& alpha) {
  MetricWeights out;
  out.options = options;
  const Index dim = source.dimension();
  const Index count = source.size();
  const double c = options.c;
  out.report.triplets = static_cast<std::int64_t>(count);
  VectorXd prior = VectorXd::Zero(dim);
  prior.head(options.prior_ones).setOnes();

  VectorXd w = prior + weighted_delta_sum(source, alpha);  // a0 + sum_t alpha_t delta_t
  VectorXd a = w.cwiseMax(0.0);                            // the primal weights for these alphas
  std::mt19937_64 rng(options.seed);
  VectorXd delta(dim);
  std::vector<std::pair<double, Index>> breakpoints;
  // The best primal point seen: the dual iterates' a = max(0, a0 + w) need not improve P
  // monotonically, and any a >= 0 with the current dual value bounds the gap.
  std::vector<double> margin;
  Evaluation best = evaluate_primal(source, a, prior, c, margin);
  VectorXd best_a = a;
  double dual = dual_objective(a, prior, alpha);
  for (int iteration = 1; iteration <= options.max_iterations && count > 0; ++iteration) {
    // Shrinking: a triplet with alpha_t = 0 whose margin already exceeded 1 at the last
    // evaluation has a negative dual gradient there and would stay at 0; skip it this pass. The
    // next evaluation sees every triplet again, so a skipped one that became violated returns.
    std::vector<Index> active;
    active.reserve(static_cast<std::size_t>(count));
    for (Index t = 0; t < count; ++t) {
      const auto i = static_cast<std::size_t>(t);
      const bool settled =
          (alpha[i] == 0.0 && margin[i] > 1.0) || (alpha[i] == c && margin[i] < 1.0);
      if (!settled) active.push_back(t);
    }
    // One sweep over the unsettled triplets, then more while they are few: a sweep over them
    // costs |active| steps, the evaluation below about `count`, so sweeps up to that budget at
    // most double a round's cost. Large C leaves a few hundred of thousands of triplets
    // unsettled, and those need many sweeps; with most triplets unsettled a round is one sweep.
    Index budget = count;
    double dual_before = dual;
    double alpha_sum = 0.0;
    for (const double x : alpha) alpha_sum += x;
    for (;;) {
      learning_random::shuffle(active, rng);
      bool moved = false;
      for (const Index t : active) {
        source.delta(t, delta);
        double& alpha_t = alpha[static_cast<std::size_t>(t)];
        const double step = coordinate_step(w, a, delta, alpha_t, c, breakpoints);
        if (step == 0.0) continue;
        const double before = alpha_t;
        alpha_t += step;
        if (alpha_t < 0.0) alpha_t = 0.0;  // rounding; the step was clipped to [0, C]
        if (alpha_t > c) alpha_t = c;
        alpha_sum += alpha_t - before;
        moved = true;
        for (Index i = 0; i < dim; ++i) {  // w += step delta, a = max(0, w), in one pass
          w(i) += step * delta(i);
          a(i) = std::max(w(i), 0.0);
        }
      }
      budget -= static_cast<Index>(active.size());
      if (!moved || budget < static_cast<Index>(active.size())) break;
      // Stop sweeping once a sweep gains less than kSweepGain of the round's starting gap.
      const double dual_now = alpha_sum - 0.5 * a.squaredNorm() + 0.5 * prior.squaredNorm();
      if (dual_now - dual_before < kSweepGain * (best.primal - dual)) break;
      dual_before = dual_now;
    }
    w = prior + weighted_delta_sum(source, alpha);
    a = w.cwiseMax(0.0);
    const Evaluation current = evaluate_primal(source, a, prior, c, margin);
    dual = dual_objective(a, prior, alpha);
    if (current.primal < best.primal) {
      best = current;
      best_a = a;
    }
    out.report.iterations = iteration;
    if (gap_converged(best_a, best.primal, best.primal - dual, options.tolerance)) {
      out.report.converged = true;
      break;
    }
  }
  if (count == 0) out.report.converged = true;
  out.weights = best_a;
  out.report.objective = best.primal;
  out.report.dual_objective = dual;
  out.report.duality_gap = std::max(0.0, best.primal - dual);
  out.report.weight_error_bound = weight_error_bound(best_a, out.report.duality_gap);
  out.report.violated = best.violated;
  out.report.misordered = best.misordered;
  return out;
}

}  // namespace

Result<MetricWeights> learn_metric(const MatrixXd& features, const std::vector<Triplet>& triplets,
                                   const MetricOptions& options) {
  MOTIONDB_TRY_STATUS(check_metric_inputs(features, triplets, options, "learn_metric"));
  const DeltaSource source(features, triplets);
  std::vector<double> alpha(triplets.size(), 0.0);
  return solve(source, options, alpha);
}

Result<std::vector<MetricWeights>> learn_metric_path(const MatrixXd& features,
                                                     const std::vector<Triplet>& triplets,
                                                     const MetricOptions& options,
                                                     const std::vector<double>& c_values) {
  const std::string where = "learn_metric_path";
  for (std::size_t i = 0; i < c_values.size(); ++i) {
    if (i > 0 && !(c_values[i] > c_values[i - 1])) {
      return Error(ErrorCode::kInvalidInput, where, "C values must be strictly increasing");
    }
  }
  std::vector<MetricWeights> out;
  if (c_values.empty()) return out;
  MetricOptions first = options;
  first.c = c_values.front();
  MOTIONDB_TRY_STATUS(check_metric_inputs(features, triplets, first, where));
  const DeltaSource source(features, triplets);
  // The box [0, C]^T only grows along the path, so each solution is a feasible start for the next.
  std::vector<double> alpha(triplets.size(), 0.0);
  for (const double c : c_values) {
    MetricOptions at = options;
    at.c = c;
    if (const std::string problem = check_options(at); !problem.empty()) {
      return Error(ErrorCode::kInvalidInput, where, problem);
    }
    out.push_back(solve(source, at, alpha));
  }
  return out;
}

double weighted_distance(const VectorXd& weights, const VectorXd& x, const VectorXd& y) {
  if (x.size() != weights.size() || y.size() != weights.size()) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return std::sqrt(weights.dot((x - y).cwiseAbs2()));
}

Result<MatrixXd> scale_by_metric(const VectorXd& weights, const MatrixXd& rows) {
  if (rows.cols() != weights.size()) {
    return Error(ErrorCode::kInvalidInput, "scale_by_metric",
                 "rows have " + std::to_string(rows.cols()) + " columns, the metric has " +
                     std::to_string(weights.size()) + " weights");
  }
  if (!weights.allFinite() || (weights.array() < 0.0).any()) {
    return Error(ErrorCode::kInvalidInput, "scale_by_metric",
                 "metric weights must be finite and >= 0");
  }
  MatrixXd scaled = rows * weights.cwiseSqrt().asDiagonal();
  return scaled;
}

std::string serialize_metric(const MetricWeights& metric) {
  const MetricReport& report = metric.report;
  ByteWriter out;
  out.bytes(std::string_view(kMagic, sizeof kMagic));
  out.u32(kMetricFormatVersion);
  out.u32(static_cast<std::uint32_t>(metric.weights.size()));
  out.u32(static_cast<std::uint32_t>(metric.options.max_iterations));
  out.u32(static_cast<std::uint32_t>(report.iterations));
  out.u32(report.converged ? kFlagConverged : 0u);
  out.u32(static_cast<std::uint32_t>(metric.options.prior_ones));
  out.u64(metric.options.seed);
  out.i64(report.triplets);
  out.i64(report.violated);
  out.i64(report.misordered);
  out.f64(metric.options.c);
  out.f64(metric.options.tolerance);
  out.f64(report.objective);
  out.f64(report.dual_objective);
  out.f64(report.duality_gap);
  assert(out.size() == kHeaderBytes);
  for (Index i = 0; i < metric.weights.size(); ++i) out.f64(metric.weights(i));
  return out.finish_with_digest();
}

Result<MetricWeights> deserialize_metric(std::string_view bytes, std::string_view where_view) {
  const learning_codec::BlobChecks check(bytes, where_view, "metric", "a metric");
  auto corrupt = [&check](const std::string& what) { return check.corrupt(what); };
  MOTIONDB_TRY(ByteReader in,
               check.header_reader(std::string_view(kMagic, sizeof kMagic), kHeaderBytes));
  std::uint32_t version = 0, dim = 0, max_iterations = 0, iterations = 0, flags = 0, prior_ones = 0;
  MetricWeights metric;
  MetricReport& report = metric.report;
  (void)(in.u32(&version) && in.u32(&dim) && in.u32(&max_iterations) && in.u32(&iterations) &&
         in.u32(&flags) && in.u32(&prior_ones) && in.u64(&metric.options.seed) &&
         in.i64(&report.triplets) && in.i64(&report.violated) && in.i64(&report.misordered) &&
         in.f64(&metric.options.c) && in.f64(&metric.options.tolerance) &&
         in.f64(&report.objective) && in.f64(&report.dual_objective) &&
         in.f64(&report.duality_gap));
  if (version != kMetricFormatVersion) {
    return check.unsupported_version(version, kMetricFormatVersion);
  }
  if (dim > kMaxDimension) return corrupt("dimension " + std::to_string(dim) + " out of range");
  const std::uint64_t expected = kHeaderBytes + 8ull * dim + learning_codec::kDigestBytes;
  if (auto problem = check.declared_size(expected)) return *problem;
  if ((flags & ~kFlagConverged) != 0) return corrupt("unknown flags");
  if (prior_ones > dim) return corrupt("prior_ones " + std::to_string(prior_ones) + " > dimension");
  metric.options.prior_ones = static_cast<int>(prior_ones);
  if (max_iterations > static_cast<std::uint32_t>(std::numeric_limits<int>::max()) ||
      iterations > max_iterations) {
    return corrupt("iteration counts out of range");
  }
  metric.options.max_iterations = static_cast<int>(max_iterations);
  report.iterations = static_cast<int>(iterations);
  report.converged = (flags & kFlagConverged) != 0;
  if (const std::string problem = check_options(metric.options); !problem.empty()) {
    return corrupt("options: " + problem);
  }
  if (report.triplets < 0 || report.violated < 0 || report.violated > report.triplets ||
      report.misordered < 0 || report.misordered > report.violated) {
    return corrupt("triplet counts out of range");
  }
  metric.weights.resize(dim);
  for (Index i = 0; i < Index{dim}; ++i) (void)in.f64(&metric.weights(i));
  if (!metric.weights.allFinite() || (metric.weights.array() < 0.0).any()) {
    return corrupt("weights must be finite and >= 0");
  }
  if (!(std::isfinite(report.duality_gap) && report.duality_gap >= 0.0)) {
    return corrupt("duality gap must be finite and >= 0");
  }
  report.weight_error_bound = weight_error_bound(metric.weights, report.duality_gap);
  return metric;
}

}  // namespace motiondb
