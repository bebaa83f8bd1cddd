#include "motiondb/metric.h"

#include <Eigen/Core>
#include <Eigen/QR>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/features.h"
#include "motiondb/hand_rig.h"
#include "motiondb/rbm.h"
#include "motiondb/segmentation.h"
#include "motiondb/sha256.h"
#include "test_util.h"

namespace {

using Catch::Matchers::Contains;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using motiondb::ErrorCode;
using motiondb::MetricOptions;
using motiondb::MetricWeights;
using motiondb::Triplet;
using motiondb::TripletOptions;

// Eq. 13 literally.
VectorXd paper_delta(const MatrixXd& x, const Triplet& t) {
  VectorXd d(x.cols());
  for (int i = 0; i < x.cols(); ++i) {
    d(i) = std::pow(x(t.r, i) - x(t.g, i), 2) - std::pow(x(t.r, i) - x(t.f, i), 2);
  }
  return d;
}

// Eq. 14 with the optimal slacks.
double primal(const VectorXd& a, const std::vector<VectorXd>& deltas, double c) {
  double loss = 0.0;
  for (const VectorXd& d : deltas) loss += std::max(0.0, 1.0 - a.dot(d));
  return 0.5 * a.squaredNorm() + c * loss;
}

// Exact minimum of Eq. 14 by enumerating active sets: every set of weights pinned at 0 and every
// assignment of each triplet to {margin inactive, margin tight (a.delta = 1), hinge active}. For
// each, the equality-constrained QP min 1/2|a_F|^2 - C sum_active delta_F . a_F s.t. a_F.delta_e
// = 1 has the closed form a_F = c + A^T lambda; the optimum is one of the feasible candidates.
double brute_force_minimum(const std::vector<VectorXd>& deltas, int dims, double c) {
  const int count = static_cast<int>(deltas.size());
  double best = primal(VectorXd::Zero(dims), deltas, c);
  int assignments = 1;
  for (int t = 0; t < count; ++t) assignments *= 3;
  for (int zero_mask = 0; zero_mask < (1 << dims); ++zero_mask) {
    std::vector<int> free_dims;
    for (int i = 0; i < dims; ++i) {
      if (!(zero_mask & (1 << i))) free_dims.push_back(i);
    }
    const int nf = static_cast<int>(free_dims.size());
    if (nf == 0) continue;
    for (int code = 0; code < assignments; ++code) {
      VectorXd linear = VectorXd::Zero(nf);
      std::vector<int> tight;
      int rest = code;
      for (int t = 0; t < count; ++t, rest /= 3) {
        if (rest % 3 == 1) tight.push_back(t);
        if (rest % 3 == 2) {
          for (int k = 0; k < nf; ++k)
            linear(k) += c * deltas[static_cast<std::size_t>(t)](free_dims[k]);
        }
      }
      VectorXd a_free = linear;
      if (!tight.empty()) {
        MatrixXd A(static_cast<int>(tight.size()), nf);
        for (int e = 0; e < A.rows(); ++e) {
          for (int k = 0; k < nf; ++k)
            A(e, k) = deltas[static_cast<std::size_t>(tight[e])](free_dims[k]);
        }
        const VectorXd rhs = VectorXd::Ones(A.rows()) - A * linear;
        const VectorXd lambda = (A * A.transpose()).completeOrthogonalDecomposition().solve(rhs);
        a_free = linear + A.transpose() * lambda;
        if ((A * a_free - VectorXd::Ones(A.rows())).norm() > 1e-9) continue;
      }
      if ((a_free.array() < -1e-12).any()) continue;
      VectorXd a = VectorXd::Zero(dims);
      for (int k = 0; k < nf; ++k) a(free_dims[k]) = std::max(0.0, a_free(k));
      best = std::min(best, primal(a, deltas, c));
    }
  }
  return best;
}

std::vector<Triplet> random_triplets(int rows, int count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, rows - 1);
  std::vector<Triplet> out;
  while (static_cast<int>(out.size()) < count) {
    const Triplet t{pick(rng), pick(rng), pick(rng)};
    if (t.r != t.f && t.r != t.g && t.f != t.g) out.push_back(t);
  }
  return out;
}

// Classes differ only in features 0 and 1 (centres on a square of side 4, spread 0.3); the
// other features are noise (standard deviation 2) shared by all classes.
struct Labelled {
  MatrixXd features;
  std::vector<int> labels;
};
Labelled two_informative_features(int rows, int dims, std::uint32_t seed) {
  Labelled out;
  out.features = 2.0 * motiondb::test::normal_matrix(rows, dims, seed);
  for (int r = 0; r < rows; ++r) {
    const int label = r % 4;
    out.labels.push_back(label);
    out.features(r, 0) = 0.15 * out.features(r, 0) + (label & 1 ? 2.0 : -2.0);
    out.features(r, 1) = 0.15 * out.features(r, 1) + (label & 2 ? 2.0 : -2.0);
  }
  return out;
}

std::string redigest(std::string blob) {
  const std::string body = blob.substr(0, blob.size() - 32);
  const motiondb::Sha256Digest digest = motiondb::sha256(body);
  return body + std::string(reinterpret_cast<const char*>(digest.data()), digest.size());
}

bool triplet_less(const Triplet& x, const Triplet& y) {
  return std::tie(x.r, x.f, x.g) < std::tie(y.r, y.f, y.g);
}

}  // namespace

TEST_CASE("weighted_distance is Eq. 10", "[metric]") {
  const VectorXd a = Eigen::Vector3d(0.5, 0.0, 2.0);
  const VectorXd x = Eigen::Vector3d(1.0, 5.0, -1.0);
  const VectorXd y = Eigen::Vector3d(3.0, -7.0, 0.5);
  CHECK(motiondb::weighted_distance(a, x, y) ==
        Approx(std::sqrt(0.5 * 4.0 + 0.0 * 144.0 + 2.0 * 2.25)));
  CHECK(motiondb::weighted_distance(a, x, x) == 0.0);
  CHECK(std::isnan(motiondb::weighted_distance(a, x, Eigen::Vector2d(1.0, 2.0))));
}

TEST_CASE("scale_by_metric turns d_a into the Euclidean distance", "[metric]") {
  const MatrixXd rows = motiondb::test::normal_matrix(5, 4, 1);
  const VectorXd a = Eigen::Vector4d(0.25, 0.0, 3.0, 1.0);
  auto scaled = motiondb::scale_by_metric(a, rows);
  REQUIRE(scaled.ok());
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const double euclid = (scaled.value().row(i) - scaled.value().row(j)).norm();
      CHECK(euclid ==
            Approx(motiondb::weighted_distance(a, rows.row(i).transpose(), rows.row(j).transpose()))
                .margin(1e-12));
    }
  }
  auto wrong = motiondb::scale_by_metric(Eigen::Vector3d(1, 1, 1), rows);
  REQUIRE_FALSE(wrong.ok());
  CHECK(wrong.error().code() == ErrorCode::kInvalidInput);
  auto negative = motiondb::scale_by_metric(Eigen::Vector4d(1, -1, 1, 1), rows);
  REQUIRE_FALSE(negative.ok());
  CHECK(negative.error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("labelled_triplets returns the full set when it fits", "[metric]") {
  const std::vector<int> labels = {0, 1, 0, 2, -1, 1, 0, 2};
  auto triplets = motiondb::labelled_triplets(labels, TripletOptions{});
  REQUIRE(triplets.ok());
  std::vector<Triplet> expected;  // by definition, in (r, f, g) order
  for (int r = 0; r < 8; ++r) {
    for (int f = 0; f < 8; ++f) {
      for (int g = 0; g < 8; ++g) {
        if (labels[r] < 0 || f == r || labels[f] != labels[r] || labels[g] < 0 ||
            labels[g] == labels[r]) {
          continue;
        }
        expected.push_back({r, f, g});
      }
    }
  }
  // sum over r of |F_r| |G_r|: label 0 (3 rows): 3 * 2 * 4, label 1: 2 * 1 * 5, label 2: 2 * 1 * 5.
  REQUIRE(expected.size() == 44);
  CHECK(triplets.value() == expected);
}

TEST_CASE("labelled_triplets subsamples evenly, without repeats, reproducibly", "[metric]") {
  std::vector<int> labels;
  for (int r = 0; r < 60; ++r) labels.push_back(r % 4);
  labels[59] = -1;
  TripletOptions options;
  options.max_triplets = 1000;
  auto triplets = motiondb::labelled_triplets(labels, options);
  REQUIRE(triplets.ok());
  const std::vector<Triplet>& t = triplets.value();
  REQUIRE(t.size() == 1000);
  CHECK(std::is_sorted(t.begin(), t.end(), triplet_less));
  CHECK(std::adjacent_find(t.begin(), t.end()) == t.end());  // sorted + no equal neighbours
  std::map<int, int> per_reference;
  for (const Triplet& x : t) {
    CHECK(labels[x.r] >= 0);
    CHECK(x.f != x.r);
    CHECK(labels[x.f] == labels[x.r]);
    CHECK(labels[x.g] >= 0);
    CHECK(labels[x.g] != labels[x.r]);
    ++per_reference[x.r];
  }
  CHECK(per_reference.size() == 59);  // every labelled row is a reference
  for (const auto& [r, n] : per_reference) {
    INFO("reference " << r);
    CHECK((n == 1000 / 59 || n == 1000 / 59 + 1));
  }
  auto again = motiondb::labelled_triplets(labels, options);
  CHECK(again.value() == t);
  options.seed = 99;
  auto other = motiondb::labelled_triplets(labels, options);
  CHECK(other.value().size() == 1000);
  CHECK(other.value() != t);
}

TEST_CASE("labelled_triplets gives small references all their pairs and shares the rest",
          "[metric]") {
  // Label 0 has 2 rows (1 x 9 pairs each), label 1 has 9 rows (8 x 2 = 16 pairs each).
  std::vector<int> labels = {0, 0};
  for (int i = 0; i < 9; ++i) labels.push_back(1);
  TripletOptions options;
  options.max_triplets = 2 * 9 + 9 * 10;  // 18 + 90 of the 162 possible
  auto triplets = motiondb::labelled_triplets(labels, options);
  REQUIRE(triplets.ok());
  std::map<int, int> per_reference;
  for (const Triplet& x : triplets.value()) ++per_reference[x.r];
  CHECK(per_reference[0] == 9);
  CHECK(per_reference[1] == 9);
  for (int r = 2; r < 11; ++r) CHECK(per_reference[r] == 10);
}

TEST_CASE("labelled_triplets edge cases", "[metric]") {
  CHECK(motiondb::labelled_triplets({}, TripletOptions{}).value().empty());
  CHECK(motiondb::labelled_triplets({3, 3, 3}, TripletOptions{}).value().empty());  // one gesture
  CHECK(motiondb::labelled_triplets({0, 1, 2}, TripletOptions{}).value().empty());  // no pairs
  TripletOptions bad;
  bad.max_triplets = 0;
  auto r = motiondb::labelled_triplets({0, 0, 1}, bad);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("learn_metric puts the weight on the two informative features", "[metric]") {
  const Labelled data = two_informative_features(40, 20, 3);
  auto triplets = motiondb::labelled_triplets(data.labels, TripletOptions{});
  REQUIRE(triplets.ok());
  auto metric = motiondb::learn_metric(data.features, triplets.value(), MetricOptions{});
  REQUIRE(metric.ok());
  const VectorXd& a = metric.value().weights;
  INFO("weights " << a.transpose());
  INFO("iterations " << metric.value().report.iterations);
  CHECK(metric.value().report.converged);
  CHECK(a.head(2).sum() > 0.9 * a.sum());
  CHECK(a.tail(18).maxCoeff() < 0.1 * a.head(2).minCoeff());
  CHECK(metric.value().report.misordered < metric.value().report.triplets / 100);
  // Leave-one-out nearest neighbour: the learned weights classify (almost) every row, plain
  // Euclidean distance, swamped by the 18 noise features, does much worse.
  auto loo_accuracy = [&](const VectorXd& weights) {
    int correct = 0;
    for (int r = 0; r < 40; ++r) {
      int best = -1;
      double best_distance = 0.0;
      for (int s = 0; s < 40; ++s) {
        if (s == r) continue;
        const double d = motiondb::weighted_distance(weights, data.features.row(r).transpose(),
                                                     data.features.row(s).transpose());
        if (best < 0 || d < best_distance) {
          best = s;
          best_distance = d;
        }
      }
      correct += data.labels[best] == data.labels[r];
    }
    return correct / 40.0;
  };
  const double learned = loo_accuracy(a);
  const double plain = loo_accuracy(VectorXd::Ones(20));
  INFO("learned " << learned << " plain " << plain);
  CHECK(learned >= 0.95);
  CHECK(plain < 0.8);
}

TEST_CASE("learn_metric weights are non-negative and the duality gap is honest",
          "[metric][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 21u));
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  const int dims = 1 + static_cast<int>(rng() % 8);
  const int rows = 5 + static_cast<int>(rng() % 20);
  const MatrixXd x = motiondb::test::normal_matrix(rows, dims, seed);
  const std::vector<Triplet> triplets =
      random_triplets(rows, 10 + static_cast<int>(rng() % 200), seed);
  MetricOptions options;
  options.c = std::pow(10.0, static_cast<double>(rng() % 5) - 2.0);
  options.seed = seed;
  auto metric = motiondb::learn_metric(x, triplets, options);
  REQUIRE(metric.ok());
  const VectorXd& a = metric.value().weights;
  const auto& report = metric.value().report;
  REQUIRE(a.size() == dims);
  CHECK((a.array() >= 0.0).all());
  std::vector<VectorXd> deltas;
  for (const Triplet& t : triplets) deltas.push_back(paper_delta(x, t));
  CHECK(report.objective == Approx(primal(a, deltas, options.c)).epsilon(1e-9));
  CHECK(report.dual_objective <= report.objective + 1e-9);
  CHECK(report.duality_gap == Approx(report.objective - report.dual_objective).margin(1e-9));
  std::int64_t violated = 0, misordered = 0;
  for (const VectorXd& d : deltas) {
    violated += a.dot(d) < 1.0 - 1e-6;
    misordered += a.dot(d) <= 0.0;
  }
  CHECK(report.violated == violated);
  CHECK(report.misordered == misordered);
  CHECK(report.triplets == static_cast<std::int64_t>(triplets.size()));
  const double norm = a.norm();
  if (report.duality_gap > 0.0 && norm > 0.0) {
    CHECK(report.weight_error_bound == Approx(std::sqrt(2.0 * report.duality_gap) / norm));
  }
  if (report.converged) {
    CHECK((report.weight_error_bound <= options.tolerance ||
           report.duality_gap <= 1e-12 * std::max(1.0, report.objective)));
  }
}

namespace {

struct LabelledProblem {
  MatrixXd x;
  std::vector<Triplet> triplets;
};

// Three classes of `rows` normal rows (r % 3), the first feature shifted by `shift` x class:
// overlapping classes, so many triplets stay violated; labelled_triplets of them.
LabelledProblem three_shifted_classes(int rows, int dims, std::uint32_t matrix_seed, double shift,
                                      std::int64_t max_triplets, std::uint32_t seed) {
  LabelledProblem problem{motiondb::test::normal_matrix(rows, dims, matrix_seed), {}};
  std::vector<int> labels;
  for (int r = 0; r < rows; ++r) labels.push_back(r % 3);
  for (int r = 0; r < rows; ++r) problem.x(r, 0) += shift * labels[static_cast<std::size_t>(r)];
  TripletOptions sampling;
  sampling.max_triplets = max_triplets;
  sampling.seed = seed;
  problem.triplets = motiondb::labelled_triplets(labels, sampling).value();
  return problem;
}

}  // namespace

TEST_CASE("learn_metric's stopping rule certifies the weights too", "[metric]") {
  // Overlapping classes: most triplets stay violated, so the hinge losses dominate P and a gap
  // small against P can still leave the weights far from the optimum. The rule bounds
  // ||a - a*|| <= tolerance ||a||; check it against a tightly solved reference.
  const std::uint32_t seed = GENERATE(range(1u, 6u));
  INFO("seed " << seed);
  const auto [x, triplets] = three_shifted_classes(30, 6, 500 + seed, 2.0, 600, seed);
  MetricOptions loose;
  loose.c = 0.1;
  loose.tolerance = 0.05;
  loose.seed = seed;
  // The reference need not converge: its own certified bound enters the check below.
  MetricOptions tight = loose;
  tight.tolerance = 1e-4;
  tight.max_iterations = 2000;
  auto rough = motiondb::learn_metric(x, triplets, loose);
  auto exact = motiondb::learn_metric(x, triplets, tight);
  REQUIRE(rough.ok());
  REQUIRE(exact.ok());
  INFO("rough: " << rough.value().report.iterations << " passes, gap "
                 << rough.value().report.duality_gap << ", P " << rough.value().report.objective
                 << ", bound " << rough.value().report.weight_error_bound);
  REQUIRE(rough.value().report.converged);
  REQUIRE(std::isfinite(exact.value().report.weight_error_bound));
  const VectorXd& a = rough.value().weights;
  const VectorXd& reference = exact.value().weights;
  const double error = (a - reference).norm();
  INFO("error " << error << ", |a| " << a.norm() << ", bound "
                << rough.value().report.weight_error_bound << ", violated "
                << rough.value().report.violated << " of " << triplets.size());
  CHECK(rough.value().report.violated > static_cast<std::int64_t>(triplets.size()) / 4);
  CHECK(error <= rough.value().report.weight_error_bound * a.norm() +
                     exact.value().report.weight_error_bound * reference.norm() + 1e-9);
  CHECK(rough.value().report.weight_error_bound <= 0.05);
}

TEST_CASE("learn_metric reaches the exact minimum of tiny problems", "[metric]") {
  const std::uint32_t seed = GENERATE(range(1u, 13u));
  INFO("seed " << seed);
  const int dims = 2 + static_cast<int>(seed % 2);
  const int count = dims == 2 ? 5 : 6;
  const MatrixXd x = motiondb::test::normal_matrix(6, dims, 100 + seed);
  const std::vector<Triplet> triplets = random_triplets(6, count, 200 + seed);
  MetricOptions options;
  options.c = seed % 3 == 0 ? 10.0 : (seed % 3 == 1 ? 1.0 : 0.1);
  options.tolerance = 1e-10;
  options.max_iterations = 200000;
  auto metric = motiondb::learn_metric(x, triplets, options);
  REQUIRE(metric.ok());
  std::vector<VectorXd> deltas;
  for (const Triplet& t : triplets) deltas.push_back(paper_delta(x, t));
  const double exact = brute_force_minimum(deltas, dims, options.c);
  INFO("solver " << metric.value().report.objective << " exact " << exact << " weights "
                 << metric.value().weights.transpose());
  CHECK(metric.value().report.converged);
  CHECK(metric.value().report.objective == Approx(exact).margin(1e-4));
  CHECK(exact <= metric.value().report.objective + 1e-9);
}

TEST_CASE("learn_metric on easy, impossible and empty problems", "[metric]") {
  // Rows on a line with feature 0 growing fast: g is always far from r, f near: every margin
  // can be met, with small weights.
  MatrixXd x(6, 3);
  x << 0, 0.1, 0.2, 1, -0.1, 0.0, 10, 0.3, 0.1, 11, 0.0, -0.2, 30, 0.2, 0.0, 31, -0.3, 0.1;
  const std::vector<Triplet> easy = {{0, 1, 2}, {1, 0, 3}, {2, 3, 4},
                                     {3, 2, 0}, {4, 5, 0}, {5, 4, 2}};
  auto solved = motiondb::learn_metric(x, easy, MetricOptions{});
  REQUIRE(solved.ok());
  CHECK(solved.value().report.converged);
  CHECK(solved.value().report.violated == 0);
  CHECK(solved.value().report.objective < 0.01);

  // Swapping f and g makes every triplet wrong in every feature: the best is a = 0, P = C * T.
  std::vector<Triplet> impossible;
  for (const Triplet& t : easy) impossible.push_back({t.r, t.g, t.f});
  MatrixXd line = x;
  line.col(1) = line.col(0) * 0.5;  // make every coordinate agree
  line.col(2) = line.col(0) * 2.0;
  MetricOptions options;
  options.c = 2.0;
  auto hopeless = motiondb::learn_metric(line, impossible, options);
  REQUIRE(hopeless.ok());
  CHECK(hopeless.value().weights.isZero());
  CHECK(hopeless.value().report.objective == Approx(2.0 * 6));
  CHECK(hopeless.value().report.violated == 6);
  CHECK(hopeless.value().report.misordered == 6);
  CHECK(hopeless.value().report.converged);

  auto empty = motiondb::learn_metric(x, {}, MetricOptions{});
  REQUIRE(empty.ok());
  CHECK(empty.value().weights.size() == 3);
  CHECK(empty.value().weights.isZero());
  CHECK(empty.value().report.converged);
  CHECK(empty.value().report.iterations == 0);

  // f == g: delta = 0, no weights can help; alpha goes to C, the slack stays 1.
  auto degenerate = motiondb::learn_metric(x, {{0, 1, 1}}, MetricOptions{});
  REQUIRE(degenerate.ok());
  CHECK(degenerate.value().report.objective == Approx(1.0));
  CHECK(degenerate.value().report.converged);
}

TEST_CASE("learn_metric sweeps the few unsettled triplets of a round again", "[metric]") {
  // Overlapping classes, 40 dimensions, Euclidean prior: after a few rounds only the support
  // vectors on the margin are unsettled. With one pass over them per round (and one evaluation
  // of every triplet) the first seed took 614 rounds; sweeping them again within a round
  // (doc/learning.md) certifies the same tolerance in 21-30 for these seeds.
  const std::uint32_t seed = GENERATE(range(1u, 4u));
  INFO("seed " << seed);
  const auto [x, triplets] = three_shifted_classes(90, 40, 700 + seed, 1.5, 6000, seed);
  MetricOptions options;
  options.c = 0.01;
  options.prior_ones = 40;
  options.seed = seed;
  auto metric = motiondb::learn_metric(x, triplets, options);
  REQUIRE(metric.ok());
  const motiondb::MetricReport& report = metric.value().report;
  INFO("rounds " << report.iterations << ", bound " << report.weight_error_bound << ", violated "
                 << report.violated << " of " << triplets.size());
  CHECK(report.converged);
  CHECK(report.weight_error_bound <= options.tolerance);
  CHECK(report.iterations <= 60);
}

TEST_CASE("learn_metric says when it ran out of iterations", "[metric]") {
  const Labelled data = two_informative_features(40, 10, 5);
  auto triplets = motiondb::labelled_triplets(data.labels, TripletOptions{});
  MetricOptions options;
  options.tolerance = 1e-12;
  options.max_iterations = 1;
  auto metric = motiondb::learn_metric(data.features, triplets.value(), options);
  REQUIRE(metric.ok());
  CHECK_FALSE(metric.value().report.converged);
  CHECK(metric.value().report.iterations == 1);
  CHECK(metric.value().report.duality_gap > 0.0);
}

TEST_CASE("learn_metric is deterministic", "[metric]") {
  const Labelled data = two_informative_features(40, 10, 6);
  auto triplets = motiondb::labelled_triplets(data.labels, TripletOptions{});
  MetricOptions options;
  options.max_iterations = 30;  // more than 2048 triplets: the parallel chunked passes run
  auto first = motiondb::learn_metric(data.features, triplets.value(), options);
  auto second = motiondb::learn_metric(data.features, triplets.value(), options);
  REQUIRE(first.ok());
  REQUIRE(triplets.value().size() > 2048);
  CHECK(first.value().weights == second.value().weights);
  CHECK(motiondb::serialize_metric(first.value()) == motiondb::serialize_metric(second.value()));
}

TEST_CASE("learn_metric refuses bad input", "[metric]") {
  const MatrixXd x = motiondb::test::normal_matrix(4, 2, 9);
  auto out_of_range = motiondb::learn_metric(x, {{0, 1, 2}, {0, 4, 1}}, MetricOptions{});
  REQUIRE_FALSE(out_of_range.ok());
  CHECK(out_of_range.error().code() == ErrorCode::kInvalidInput);
  CHECK_THAT(out_of_range.error().what(), Contains("triplet 1 (0, 4, 1)"));
  auto negative = motiondb::learn_metric(x, {{-1, 1, 2}}, MetricOptions{});
  CHECK_FALSE(negative.ok());
  MatrixXd nan = x;
  nan(1, 1) = std::nan("");
  auto with_nan = motiondb::learn_metric(nan, {{0, 1, 2}}, MetricOptions{});
  REQUIRE_FALSE(with_nan.ok());
  CHECK_THAT(with_nan.error().what(), Contains("NaN"));
  MetricOptions bad;
  bad.c = 0.0;
  CHECK_FALSE(motiondb::learn_metric(x, {{0, 1, 2}}, bad).ok());
  bad = MetricOptions{};
  bad.tolerance = -1.0;
  CHECK_FALSE(motiondb::learn_metric(x, {{0, 1, 2}}, bad).ok());
  bad = MetricOptions{};
  bad.max_iterations = 0;
  CHECK_FALSE(motiondb::learn_metric(x, {{0, 1, 2}}, bad).ok());
}

TEST_CASE("metric weights serialize and deserialize exactly", "[metric]") {
  const Labelled data = two_informative_features(24, 5, 7);
  auto triplets = motiondb::labelled_triplets(data.labels, TripletOptions{});
  MetricOptions options;
  options.c = 0.5;
  options.seed = 1234567890123ull;
  auto metric = motiondb::learn_metric(data.features, triplets.value(), options);
  REQUIRE(metric.ok());
  const std::string blob = motiondb::serialize_metric(metric.value());
  CHECK(blob.size() == 104 + 8 * 5 + 32);
  auto back = motiondb::deserialize_metric(blob, "metric 2/P3");
  REQUIRE(back.ok());
  const MetricWeights& m = back.value();
  CHECK(m.weights == metric.value().weights);
  CHECK(m.options.c == 0.5);
  CHECK(m.options.seed == options.seed);
  CHECK(m.report.objective == metric.value().report.objective);
  CHECK(m.report.iterations == metric.value().report.iterations);
  CHECK(m.report.converged == metric.value().report.converged);
  CHECK(m.report.triplets == metric.value().report.triplets);
  CHECK(m.report.violated == metric.value().report.violated);
  CHECK(m.report.weight_error_bound == metric.value().report.weight_error_bound);
  CHECK(motiondb::serialize_metric(m) == blob);

  for (std::size_t size = 0; size < blob.size(); ++size) {
    INFO("truncated to " << size);
    auto r = motiondb::deserialize_metric(std::string_view(blob).substr(0, size), "metric 2/P3");
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().code() == ErrorCode::kCorrupt);
    CHECK(r.error().where() == "metric 2/P3");
  }
  std::string magic = blob;
  magic[3] = 'R';
  auto bad_magic = motiondb::deserialize_metric(magic, "metric 2/P3");
  REQUIRE_FALSE(bad_magic.ok());
  CHECK(bad_magic.error().code() == ErrorCode::kCorrupt);
  CHECK_THAT(bad_magic.error().what(), Contains("bad magic"));
  std::string flipped = blob;
  flipped[110] = static_cast<char>(flipped[110] ^ 1);
  auto digest = motiondb::deserialize_metric(flipped, "metric 2/P3");
  REQUIRE_FALSE(digest.ok());
  CHECK_THAT(digest.error().what(), Contains("digest"));
  // A negative weight with a valid digest (sign bit of weight 0) is refused too.
  std::string negative = blob;
  negative[104 + 7] = static_cast<char>(negative[104 + 7] | 0x80);
  REQUIRE(metric.value().weights(0) > 0.0);  // else the flip would give -0.0, which is >= 0
  auto negative_weight = motiondb::deserialize_metric(redigest(negative), "metric 2/P3");
  REQUIRE_FALSE(negative_weight.ok());
  CHECK(negative_weight.error().code() == ErrorCode::kCorrupt);
  std::string v9 = blob;
  v9[8] = 9;
  auto unsupported = motiondb::deserialize_metric(redigest(v9), "metric 2/P3");
  REQUIRE_FALSE(unsupported.ok());
  CHECK(unsupported.error().code() == ErrorCode::kUnsupported);
}

TEST_CASE("Bandai dataset-1: RBM features and a learned metric per phase",
          "[metric][rbm][realdata]") {
  // Five-phase segments of both hands of every take, labelled by the gesture in the file name
  // (dataset-1_<gesture>_<style>_NNN.bvh).
  std::vector<Eigen::VectorXd> rows;
  std::vector<int> labels;
  std::vector<motiondb::Phase> phases;
  std::map<std::string, int> gesture_ids;
  for (const auto& entry :
       std::filesystem::directory_iterator(motiondb::test::data_dir() / "bandai1_gestures")) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".bvh") continue;
    const std::size_t first = name.find('_'), second = name.find('_', first + 1);
    const std::string gesture = name.substr(first + 1, second - first - 1);
    auto motion = motiondb::read_bvh(entry.path());
    REQUIRE(motion.ok());
    auto rig = motiondb::find_hand_rig(motion.value().skeleton);
    REQUIRE(rig.ok());
    auto described =
        motiondb::describe_take(motion.value(), rig.value(), motiondb::SegmentationOptions{});
    REQUIRE(described.ok());
    const int id = gesture_ids.emplace(gesture, static_cast<int>(gesture_ids.size())).first->second;
    for (const motiondb::DescribedSegment& s : described.value()) {
      if (s.scheme != motiondb::Scheme::kFivePhase) continue;
      rows.push_back(s.features);
      labels.push_back(id);
      phases.push_back(s.segment.phase);
    }
  }
  REQUIRE(gesture_ids.size() >= 5);
  MatrixXd features(static_cast<int>(rows.size()), motiondb::kNumFeatures);
  for (std::size_t r = 0; r < rows.size(); ++r)
    features.row(static_cast<int>(r)) = rows[r].transpose();

  motiondb::RbmOptions rbm_options;  // defaults: 750 hidden, lr1 0.01
  rbm_options.epochs = 5;
  auto rbm = motiondb::Rbm::train(features, rbm_options);
  REQUIRE(rbm.ok());
  const std::vector<double>& errors = rbm.value().reconstruction_errors();
  INFO("reconstruction errors " << errors.front() << " -> " << errors.back());
  CHECK(errors.back() < errors.front());
  auto hidden = rbm.value().transform(features);
  REQUIRE(hidden.ok());

  for (const motiondb::Phase phase : {motiondb::Phase::kP1, motiondb::Phase::kP3}) {
    INFO("phase " << motiondb::phase_name(phase));
    std::vector<int> rows_of_phase, phase_labels;
    for (std::size_t r = 0; r < phases.size(); ++r) {
      if (phases[r] != phase) continue;
      rows_of_phase.push_back(static_cast<int>(r));
      phase_labels.push_back(labels[r]);
    }
    REQUIRE(rows_of_phase.size() >= 20);
    MatrixXd x(static_cast<int>(rows_of_phase.size()), hidden.value().cols());
    for (std::size_t k = 0; k < rows_of_phase.size(); ++k) {
      x.row(static_cast<int>(k)) = hidden.value().row(rows_of_phase[k]);
    }
    auto triplets = motiondb::labelled_triplets(phase_labels, TripletOptions{});
    REQUIRE(triplets.ok());
    auto metric = motiondb::learn_metric(x, triplets.value(), MetricOptions{});
    REQUIRE(metric.ok());
    const auto& report = metric.value().report;
    INFO("iterations " << report.iterations << ", gap " << report.duality_gap << " of "
                       << report.objective << ", violated " << report.violated << " of "
                       << report.triplets);
    CHECK(report.converged);
    CHECK((metric.value().weights.array() >= 0.0).all());
    // The learned metric orders more triplets correctly than the plain Euclidean one.
    std::int64_t plain_misordered = 0;
    for (const Triplet& t : triplets.value()) {
      plain_misordered +=
          (x.row(t.r) - x.row(t.f)).squaredNorm() >= (x.row(t.r) - x.row(t.g)).squaredNorm();
    }
    CHECK(report.misordered < plain_misordered);
  }
}
