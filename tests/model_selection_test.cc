// The learning beyond the paper: the Euclidean prior and warm-started C paths of the metric
// solver, target-neighbour triplets, the inner cross-validation of model_selection.h, and the
// model spec settings that drive them.
#include "motiondb/model_selection.h"

#include <Eigen/Core>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "motiondb/finger_motion.h"
#include "motiondb/metric.h"
#include "motiondb/model.h"
#include "test_util.h"

namespace {

using Catch::Matchers::Contains;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using motiondb::ErrorCode;
using motiondb::MetricOptions;
using motiondb::Triplet;

// Two classes that differ in column 0 only; `noise` more columns of pure noise with a large
// spread, so plain Euclidean distance is dominated by them. Rows alternate between four groups.
motiondb::PhaseRows noisy_classes(int rows, int noise, double noise_scale, std::uint32_t seed) {
  motiondb::PhaseRows in;
  in.rows = motiondb::test::normal_matrix(rows, 1 + noise, seed);
  in.rows.rightCols(noise) *= noise_scale;
  for (int r = 0; r < rows; ++r) {
    const int label = r % 2;
    in.rows(r, 0) = 0.3 * in.rows(r, 0) + (label == 0 ? -1.0 : 1.0);
    in.labels.push_back(label);
    in.groups.push_back((r / 2) % 4);
  }
  return in;
}

}  // namespace

TEST_CASE("learn_metric with the Euclidean prior solves 1/2 (a - 1)^2 + C hinge", "[metric]") {
  // One triplet in one dimension: delta = (r - g)^2 - (r - f)^2 = 0.25 - 0 = 0.25 ... use r = 0,
  // f = 0, g = 0.5*sqrt(2) so that delta = 0.5; the margin needs a >= 2.
  MatrixXd x(3, 1);
  x << 0.0, 0.0, std::sqrt(0.5);
  const std::vector<Triplet> triplets = {{0, 1, 2}};
  MetricOptions options;
  options.c = 1.0;
  options.tolerance = 1e-9;
  options.prior_ones = 1;
  auto prior = motiondb::learn_metric(x, triplets, options);
  REQUIRE(prior.ok());
  // min (a - 1)^2 / 2 + (1 - a / 2): a = 1 + C / 2 = 1.5 (below the margin's 2).
  CHECK(prior.value().weights(0) == Approx(1.5).margin(1e-6));
  CHECK(prior.value().report.objective == Approx(0.5 * 0.25 + 0.25).margin(1e-6));
  CHECK(prior.value().report.dual_objective <= prior.value().report.objective + 1e-12);
  options.prior_ones = 0;  // the paper's 1/2 a^2: a = C / 2
  auto zero = motiondb::learn_metric(x, triplets, options);
  REQUIRE(zero.ok());
  CHECK(zero.value().weights(0) == Approx(0.5).margin(1e-6));
  options.prior_ones = 2;
  auto too_many = motiondb::learn_metric(x, triplets, options);
  REQUIRE_FALSE(too_many.ok());
  CHECK(too_many.error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("the Euclidean prior keeps the weights dense and near 1 at small C", "[metric]") {
  const motiondb::PhaseRows in = noisy_classes(60, 4, 1.0, 3);
  std::vector<int> all(60);
  for (int i = 0; i < 60; ++i) all[static_cast<size_t>(i)] = i;
  motiondb::PhaseMetricSettings settings;
  settings.metric.prior_ones = 5;
  auto triplets = motiondb::phase_triplets(in, all, settings, 3);
  REQUIRE(triplets.ok());
  REQUIRE_FALSE(triplets.value().empty());
  MetricOptions options;
  options.prior_ones = 5;
  options.tolerance = 1e-6;
  options.c = 1e-6;
  auto small = motiondb::learn_metric(in.rows, triplets.value(), options);
  REQUIRE(small.ok());
  CHECK((small.value().weights.array() - 1.0).abs().maxCoeff() < 1e-3);
  options.c = 1.0;
  auto large = motiondb::learn_metric(in.rows, triplets.value(), options);
  REQUIRE(large.ok());
  // The informative column gains weight relative to the noise columns.
  const VectorXd& a = large.value().weights;
  CHECK(a(0) > a.tail(4).maxCoeff());
}

TEST_CASE("learn_metric_path matches separate solves and refuses a non-increasing grid",
          "[metric]") {
  const MatrixXd x = motiondb::test::normal_matrix(30, 4, 11);
  std::vector<Triplet> triplets;
  for (int r = 0; r + 2 < 30; r += 3) triplets.push_back({r, r + 1, r + 2});
  MetricOptions options;
  options.prior_ones = 4;
  options.tolerance = 1e-6;
  const std::vector<double> grid = {1e-3, 1e-2, 1e-1, 1.0};
  auto path = motiondb::learn_metric_path(x, triplets, options, grid);
  REQUIRE(path.ok());
  REQUIRE(path.value().size() == grid.size());
  for (size_t i = 0; i < grid.size(); ++i) {
    MetricOptions one = options;
    one.c = grid[i];
    auto alone = motiondb::learn_metric(x, triplets, one);
    REQUIRE(alone.ok());
    CHECK(path.value()[i].options.c == grid[i]);
    CHECK((path.value()[i].weights - alone.value().weights).norm() <=
          1e-4 * std::max(1.0, alone.value().weights.norm()));
  }
  auto bad = motiondb::learn_metric_path(x, triplets, options, {1e-2, 1e-3});
  REQUIRE_FALSE(bad.ok());
  CHECK_THAT(bad.error().what(), Contains("increasing"));
  auto empty = motiondb::learn_metric_path(x, triplets, options, {});
  REQUIRE(empty.ok());
  CHECK(empty.value().empty());
}

TEST_CASE("metric blobs keep prior_ones and refuse one beyond the dimension", "[metric]") {
  motiondb::MetricWeights metric;
  metric.weights = VectorXd::Ones(3);
  metric.options.prior_ones = 2;
  const std::string blob = motiondb::serialize_metric(metric);
  auto back = motiondb::deserialize_metric(blob, "test");
  REQUIRE(back.ok());
  CHECK(back.value().options.prior_ones == 2);
  metric.options.prior_ones = 4;
  auto bad = motiondb::deserialize_metric(motiondb::serialize_metric(metric), "test");
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code() == ErrorCode::kCorrupt);
  CHECK_THAT(bad.error().what(), Contains("prior_ones"));
}

TEST_CASE("neighbour_triplets pairs the nearest same-label rows of other groups with impostors",
          "[metric]") {
  // One dimension: rows at 0, 1, 2, 3, 10, 11 with labels a a a b a b; groups 0 0 1 1 2 2.
  MatrixXd x(6, 1);
  x << 0, 1, 2, 3, 10, 11;
  const std::vector<int> labels = {0, 0, 0, 1, 0, 1};
  const std::vector<int> groups = {0, 0, 1, 1, 2, 2};
  motiondb::NeighbourTripletOptions options;
  options.targets = 1;
  options.impostors = 1;
  auto triplets = motiondb::neighbour_triplets(x, labels, groups, {}, options);
  REQUIRE(triplets.ok());
  std::set<std::tuple<int, int, int>> found;
  for (const Triplet& t : triplets.value()) found.insert({t.r, t.f, t.g});
  // Row 0: its nearest same-label row of another group is row 2 (row 1 shares its group); its
  // nearest other-label row is row 3.
  CHECK(found.count({0, 2, 3}) == 1);
  CHECK(found.count({0, 1, 3}) == 0);
  // Row 3 (label b): the only other b is row 5 (group 2); nearest impostor row 2.
  CHECK(found.count({3, 5, 2}) == 1);
  for (const Triplet& t : triplets.value()) {
    CHECK(groups[static_cast<size_t>(t.f)] != groups[static_cast<size_t>(t.r)]);
    CHECK(labels[static_cast<size_t>(t.f)] == labels[static_cast<size_t>(t.r)]);
    CHECK(labels[static_cast<size_t>(t.g)] != labels[static_cast<size_t>(t.r)]);
  }
  CHECK(triplets.value().size() == 6);  // every row has one target and one impostor

  // Partitions: rows 0-2 in one, 3-5 in the other; no triplet crosses.
  const std::vector<int> partitions = {0, 0, 0, 1, 1, 1};
  options.targets = 3;
  options.impostors = 3;
  auto split = motiondb::neighbour_triplets(x, labels, groups, partitions, options);
  REQUIRE(split.ok());
  for (const Triplet& t : split.value()) {
    const int p = partitions[static_cast<size_t>(t.r)];
    CHECK(partitions[static_cast<size_t>(t.f)] == p);
    CHECK(partitions[static_cast<size_t>(t.g)] == p);
  }
  CHECK(std::is_sorted(split.value().begin(), split.value().end(),
                       [](const Triplet& a, const Triplet& b) {
                         return std::tie(a.r, a.f, a.g) < std::tie(b.r, b.f, b.g);
                       }));

  auto bad = motiondb::neighbour_triplets(x, {0, 1}, groups, {}, options);
  REQUIRE_FALSE(bad.ok());
  options.targets = 0;
  CHECK_FALSE(motiondb::neighbour_triplets(x, labels, groups, {}, options).ok());
}

TEST_CASE("group_folds deals whole groups round-robin", "[model]") {
  const std::vector<int> groups = {5, 5, 1, 7, 1, 9};
  const auto folds = motiondb::group_folds(groups, 6, 2);
  REQUIRE(folds.size() == 2);
  // Groups in order 1, 5, 7, 9 -> folds {1, 7} and {5, 9}.
  CHECK(folds[0] == std::vector<int>{2, 3, 4});
  CHECK(folds[1] == std::vector<int>{0, 1, 5});
  CHECK(motiondb::group_folds({3, 3, 3}, 3, 3).empty());  // one group: nothing to hold out
  CHECK(motiondb::group_folds({}, 4, 3).size() == 3);     // every row its own group
}

TEST_CASE("nearest_label_correct scores 1-NN under the weights, within partitions", "[model]") {
  motiondb::PhaseRows in;
  in.rows.resize(4, 2);
  // Column 0 carries the label, column 1 misleads.
  in.rows << 0.0, 0.0,  //
      1.0, 5.0,         //
      0.1, 5.0,         //
      0.9, 0.0;
  in.labels = {0, 1, 0, 1};
  in.partitions = {0, 0, 1, 1};
  const std::vector<int> train = {0, 1};
  const std::vector<int> test = {2, 3};
  VectorXd equal = VectorXd::Ones(2);
  VectorXd informative(2);
  informative << 1.0, 0.0;
  CHECK(motiondb::nearest_label_correct(in, train, test, equal, false) == 0);
  CHECK(motiondb::nearest_label_correct(in, train, test, informative, false) == 2);
  // Within partitions the test rows (partition 1) have no candidate: nothing correct.
  CHECK(motiondb::nearest_label_correct(in, train, test, informative, true) == 0);
}

TEST_CASE("learn_phase_metric chooses C on held-out groups and beats the prior on noise",
          "[model]") {
  const motiondb::PhaseRows in = noisy_classes(160, 6, 3.0, 21);
  motiondb::PhaseMetricSettings settings;
  settings.metric.prior_ones = 7;
  settings.inner_folds = 4;
  settings.c_grid = {1e-4, 1e-2, 1.0};
  settings.k_grid = {1, 3};
  auto learned = motiondb::learn_phase_metric(in, settings);
  REQUIRE(learned.ok());
  const motiondb::PhaseMetric& out = learned.value();
  REQUIRE(out.points.size() == 2 * 4);  // k x (prior + 3 C)
  const motiondb::SelectionPoint& prior = out.points.front();
  CHECK(prior.c == 0.0);
  const auto best =
      std::max_element(out.points.begin(), out.points.end(),
                       [](const auto& a, const auto& b) { return a.correct < b.correct; });
  CHECK(best->correct > prior.correct);
  CHECK(out.metric.options.c == best->c);
  CHECK(out.metric.targets == best->targets);
  CHECK_THAT(out.metric.selection, Contains("inner-cv 4 folds"));
  CHECK(out.metric.weights(0) > out.metric.weights.tail(6).maxCoeff());
  for (const auto& point : out.points) CHECK(point.count == 160);

  // Deterministic.
  auto again = motiondb::learn_phase_metric(in, settings);
  REQUIRE(again.ok());
  CHECK(again.value().metric.weights == out.metric.weights);

  // Without groups to hold out there is no selection: C and k as given.
  motiondb::PhaseRows one_group = in;
  std::fill(one_group.groups.begin(), one_group.groups.end(), 0);
  settings.metric.c = 0.5;
  settings.targets = 2;
  auto fixed = motiondb::learn_phase_metric(one_group, settings);
  REQUIRE(fixed.ok());
  CHECK(fixed.value().points.empty());
  CHECK(fixed.value().metric.options.c == 0.5);
  CHECK(fixed.value().metric.selection.empty());

  settings.c_grid = {1.0, 0.1};
  CHECK_FALSE(motiondb::learn_phase_metric(in, settings).ok());
}

TEST_CASE("learn_phase_metric reuses an identical selection, full's columns and no-rbm's alike",
          "[model]") {
  const motiondb::PhaseRows in = noisy_classes(120, 5, 3.0, 33);
  motiondb::PhaseMetricSettings settings;
  settings.metric.prior_ones = 6;
  settings.inner_folds = 3;
  settings.c_grid = {1e-4, 1e-2, 1.0};
  settings.k_grid = {1, 3};
  motiondb::clear_selection_cache();
  const auto first = motiondb::learn_phase_metric(in, settings);
  REQUIRE(first.ok());
  CHECK(motiondb::selection_cache_stats().misses == 1);
  CHECK(motiondb::selection_cache_stats().hits == 0);
  CHECK(motiondb::selection_cache_stats().entries == 1);

  // `full`: the same rows followed by more columns (hidden units) of prior weight 0, selected on
  // the first six: the same selection, from the cache.
  motiondb::PhaseRows wide = in;
  wide.rows.resize(in.rows.rows(), in.rows.cols() + 4);
  wide.rows << in.rows, motiondb::test::normal_matrix(static_cast<int>(in.rows.rows()), 4, 5);
  motiondb::PhaseMetricSettings wide_settings = settings;
  wide_settings.selection_columns = 6;
  const auto with_hidden = motiondb::learn_phase_metric(wide, wide_settings);
  REQUIRE(with_hidden.ok());
  CHECK(motiondb::selection_cache_stats().hits == 1);
  REQUIRE(with_hidden.value().points.size() == first.value().points.size());
  for (std::size_t i = 0; i < first.value().points.size(); ++i) {
    CHECK(with_hidden.value().points[i].c == first.value().points[i].c);
    CHECK(with_hidden.value().points[i].targets == first.value().points[i].targets);
    CHECK(with_hidden.value().points[i].correct == first.value().points[i].correct);
  }
  CHECK(with_hidden.value().metric.weights.size() == 10);

  // The cached scores are the computed ones: recomputed after clearing, the same metric.
  motiondb::clear_selection_cache();
  CHECK(motiondb::selection_cache_stats().entries == 0);
  const auto recomputed = motiondb::learn_phase_metric(wide, wide_settings);
  REQUIRE(recomputed.ok());
  CHECK(motiondb::selection_cache_stats().misses == 1);
  CHECK(recomputed.value().metric.weights == with_hidden.value().metric.weights);
  CHECK(recomputed.value().metric.selection == with_hidden.value().metric.selection);

  // Any difference in what the selection reads is another key: one changed label, another seed.
  motiondb::PhaseRows relabelled = in;
  relabelled.labels[7] = 1 - relabelled.labels[7];
  REQUIRE(motiondb::learn_phase_metric(relabelled, settings).ok());
  motiondb::PhaseMetricSettings reseeded = settings;
  reseeded.metric.seed = 9;
  REQUIRE(motiondb::learn_phase_metric(in, reseeded).ok());
  CHECK(motiondb::selection_cache_stats().misses == 3);
  CHECK(motiondb::selection_cache_stats().hits == 0);
}

TEST_CASE("learn_phase_metric keeps the prior where learning does not help", "[model]") {
  // Labels carried equally by every column: the Euclidean prior is already right, and ties go
  // to the prior.
  motiondb::PhaseRows in;
  in.rows.resize(40, 3);
  for (int r = 0; r < 40; ++r) {
    const double v = r % 2 == 0 ? 0.0 : 10.0;
    in.rows.row(r) << v, v, v;
    in.labels.push_back(r % 2);
    in.groups.push_back(r % 5);
  }
  motiondb::PhaseMetricSettings settings;
  settings.metric.prior_ones = 3;
  settings.inner_folds = 5;
  settings.c_grid = {1e-3, 1e-1};
  settings.k_grid = {1};
  auto learned = motiondb::learn_phase_metric(in, settings);
  REQUIRE(learned.ok());
  CHECK(learned.value().points.front().accuracy() == 1.0);
  CHECK(learned.value().metric.weights == VectorXd::Ones(3));
  CHECK(learned.value().metric.report.triplets == 0);
  CHECK_THAT(learned.value().metric.selection, Contains("C=0 (prior)"));
}

TEST_CASE("uniform phase_triplets keep each partition's triplets inside it", "[model]") {
  motiondb::PhaseRows in;
  in.rows = motiondb::test::normal_matrix(12, 2, 5);
  in.labels = {0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1};
  in.partitions = {0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1};
  motiondb::PhaseMetricSettings settings;
  settings.rule = motiondb::TripletRule::kUniform;
  settings.within_partitions = true;
  settings.uniform.max_triplets = 1000;
  std::vector<int> all(12);
  for (int i = 0; i < 12; ++i) all[static_cast<size_t>(i)] = i;
  auto triplets = motiondb::phase_triplets(in, all, settings, 0);
  REQUIRE(triplets.ok());
  // Per partition: 6 references x 2 same x 3 other = 36.
  CHECK(triplets.value().size() == 72);
  for (const Triplet& t : triplets.value()) {
    const int p = in.partitions[static_cast<size_t>(t.r)];
    CHECK(in.partitions[static_cast<size_t>(t.f)] == p);
    CHECK(in.partitions[static_cast<size_t>(t.g)] == p);
  }
  settings.within_partitions = false;
  auto mixed = motiondb::phase_triplets(in, all, settings, 0);
  REQUIRE(mixed.ok());
  CHECK(mixed.value().size() == 12 * 5 * 6);
}

TEST_CASE("model specs carry the new settings, and old specs parse as the paper's pipeline",
          "[model]") {
  const motiondb::ModelSpec spec;
  CHECK(spec.feature_set == motiondb::FeatureSet::kExtended);
  CHECK(spec.triplet_rule == motiondb::TripletRule::kNeighbours);
  CHECK(spec.prior == motiondb::WeightPrior::kEuclidean);
  CHECK(spec.rbm_inputs);
  CHECK(spec.same_hand);
  CHECK(spec.inner_folds == 3);
  auto back = motiondb::ModelSpec::parse(spec.to_string());
  REQUIRE(back.ok());
  CHECK(back.value().to_string() == spec.to_string());
  CHECK(back.value().c_grid == spec.c_grid);
  CHECK(back.value().k_grid == spec.k_grid);

  // A spec written before the settings existed.
  auto old = motiondb::ModelSpec::parse("feature_set=paper69;use_rbm=1;c=1");
  REQUIRE(old.ok());
  CHECK(old.value().triplet_rule == motiondb::TripletRule::kUniform);
  CHECK(old.value().prior == motiondb::WeightPrior::kZero);
  CHECK_FALSE(old.value().rbm_inputs);
  CHECK_FALSE(old.value().same_hand);
  CHECK(old.value().inner_folds == 0);
  CHECK(old.value().metric_max_rows == 0);

  const motiondb::ModelSpec paper = motiondb::test::paper_spec();
  CHECK(paper.feature_set == motiondb::FeatureSet::kPaper69);
  CHECK(paper.triplet_rule == motiondb::TripletRule::kUniform);
  CHECK(paper.prior == motiondb::WeightPrior::kZero);
  CHECK(paper.use_rbm);
  CHECK(paper.rbm_inputs);

  for (const char* bad : {"c_grid=0.1,0.01", "k_grid=0", "inner_folds=1", "targets=0", "prior=one",
                          "triplet_rule=random", "k_grid=1.5", "feature_set=everything"}) {
    INFO(bad);
    CHECK_FALSE(motiondb::ModelSpec::parse(bad).ok());
  }
  CHECK(motiondb::feature_set_dimension(motiondb::FeatureSet::kExtended) == 133);
  CHECK(motiondb::feature_set_dimension(motiondb::FeatureSet::kPaper69Context) == 106);
  auto named = motiondb::parse_feature_set("paper69+context+wrist_pose");
  REQUIRE(named.ok());
  CHECK(named.value() == motiondb::FeatureSet::kExtended);
}

TEST_CASE("feature_row appends the stored families the set names", "[model]") {
  motiondb::FeatureVector features = motiondb::FeatureVector::Constant(1.0);
  motiondb::ExtraFeatureVector extra;
  for (int i = 0; i < motiondb::kNumExtraFeatures; ++i) extra(i) = 100 + i;
  auto paper = motiondb::feature_row(motiondb::FeatureSet::kPaper69, features, std::nullopt);
  REQUIRE(paper.ok());
  CHECK(paper.value().size() == 69);
  auto context = motiondb::feature_row(motiondb::FeatureSet::kPaper69Context, features, extra);
  REQUIRE(context.ok());
  CHECK(context.value().size() == 69 + 37);
  CHECK(context.value()(69) == 100);
  CHECK(context.value()(105) == 136);
  auto all = motiondb::feature_row(motiondb::FeatureSet::kExtended, features, extra);
  REQUIRE(all.ok());
  CHECK(all.value()(132) == 163);
  auto missing = motiondb::feature_row(motiondb::FeatureSet::kExtended, features, std::nullopt);
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK_THAT(missing.error().what(), Contains("motiondb segment"));
  CHECK_FALSE(motiondb::feature_row(motiondb::FeatureSet::kJorgWrist, features, extra).ok());
}

TEST_CASE("a model with rbm_inputs weighs the standardized inputs next to the hidden units",
          "[model]") {
  motiondb::TrainingSet data;
  data.features = motiondb::test::normal_matrix(80, 5, 9);
  for (int r = 0; r < 80; ++r) {
    data.phases.push_back(motiondb::Phase::kP1);
    data.labels.push_back(r % 2);
    data.groups.push_back(r % 4);
    data.partitions.push_back(r % 2 == 0 ? 0 : (r / 2) % 2);
    data.features(r, 0) += r % 2 == 0 ? -2.0 : 2.0;
  }
  data.label_names = {"a", "b"};
  motiondb::ModelSpec spec;
  spec.feature_set = motiondb::FeatureSet::kPaper69;  // the name only; the rows are what counts
  spec.rbm.hidden = 6;
  spec.rbm.epochs = 3;
  spec.c_grid = {1e-3, 1e-1};
  spec.k_grid = {1, 2};
  auto model = motiondb::Model::train(data, spec);
  REQUIRE(model.ok());
  CHECK(model.value().output_dimension() == 5 + 6);
  CHECK(model.value().prior_ones() == 5);
  auto transformed = model.value().transform(data.features.topRows(3));
  REQUIRE(transformed.ok());
  const MatrixXd z =
      ((data.features.topRows(3).rowwise() - model.value().mean().transpose()).array().rowwise() /
       model.value().stddev().transpose().array())
          .matrix()
          .cwiseMax(-spec.feature_clip)
          .cwiseMin(spec.feature_clip);
  CHECK((transformed.value().leftCols(5) - z).norm() < 1e-12);
  REQUIRE(model.value().has_metric(motiondb::Phase::kP1));
  const motiondb::MetricWeights& metric = model.value().metrics().at(motiondb::Phase::kP1);
  CHECK(metric.options.prior_ones == 5);
  CHECK_THAT(metric.selection, Contains("inner-cv"));
  // The candidates were scored on the 5 standardized inputs; the final fit weighs all 11.
  CHECK_THAT(metric.selection, Contains("on the first 5 columns"));
  CHECK(metric.weights.size() == 11);

  // Bad groups are refused.
  data.groups.pop_back();
  CHECK_FALSE(motiondb::Model::train(data, spec).ok());
}

// ---------------------------------------------------------------------------------------------
// The finger objective (issue 13): targets in finger space, impostors the arm space ranks first.

namespace {

// Arm column 0 predicts the fingers (finger descriptor = 2 * column 0); `noise` more arm
// columns of large pure noise. Rows alternate between four groups and two hands.
motiondb::PhaseRows finger_rows(int rows, int noise, std::uint32_t seed) {
  motiondb::PhaseRows in;
  in.rows = motiondb::test::normal_matrix(rows, 1 + noise, seed);
  in.rows.rightCols(noise) *= 3.0;
  in.finger.resize(rows, 2);
  for (int r = 0; r < rows; ++r) {
    in.finger(r, 0) = 2.0 * in.rows(r, 0);
    in.finger(r, 1) = 0.0;
    in.labels.push_back(-1);
    in.groups.push_back(r % 4);
    in.partitions.push_back((r / 4) % 2);
  }
  return in;
}

}  // namespace

TEST_CASE("finger_neighbour_triplets: targets nearest in finger space, impostors ranked above",
          "[model]") {
  // Row 0 is the reference. Arm space (1-D): rows 1..4 at 1, 2, 3, 4. Finger space: row 3 and
  // row 4 are nearest, rows 1 and 2 far. With 2 targets (3, 4) the arm space ranks 1 and 2 above
  // both: triplets (0, 3, 1), (0, 3, 2), (0, 4, 1), (0, 4, 2) for reference 0.
  MatrixXd space(5, 1);
  space << 0, 1, 2, 3, 4;
  MatrixXd finger(5, 1);
  finger << 0, 9, 8, 1, 2;
  motiondb::NeighbourTripletOptions options;
  options.targets = 2;
  options.impostors = 4;
  const std::vector<int> groups = {0, 1, 2, 3, 4};
  auto triplets = motiondb::finger_neighbour_triplets(space, finger, groups, {}, options);
  REQUIRE(triplets.ok());
  std::vector<Triplet> of_zero;
  for (const Triplet& t : triplets.value()) {
    if (t.r == 0) of_zero.push_back(t);
  }
  REQUIRE(of_zero.size() == 4);
  CHECK(of_zero[0].f == 3);
  CHECK(of_zero[0].g == 1);
  CHECK(of_zero[1].f == 3);
  CHECK(of_zero[1].g == 2);
  CHECK(of_zero[2].f == 4);
  CHECK(of_zero[3].g == 2);
  for (const Triplet& t : triplets.value()) {
    CHECK(std::abs(finger(t.r, 0) - finger(t.f, 0)) < std::abs(finger(t.r, 0) - finger(t.g, 0)));
    CHECK(std::abs(space(t.r, 0) - space(t.g, 0)) < std::abs(space(t.r, 0) - space(t.f, 0)));
  }

  // Same group: no pairs; a NaN descriptor: in no triplet; other partitions: never mixed.
  auto none = motiondb::finger_neighbour_triplets(space, finger, {0, 0, 0, 0, 0}, {}, options);
  REQUIRE(none.ok());
  CHECK(none.value().empty());
  MatrixXd gap = finger;
  gap(3, 0) = std::nan("");
  auto without = motiondb::finger_neighbour_triplets(space, gap, groups, {}, options);
  REQUIRE(without.ok());
  for (const Triplet& t : without.value()) {
    CHECK(t.r != 3);
    CHECK(t.f != 3);
    CHECK(t.g != 3);
  }
  const std::vector<int> hands = {0, 0, 1, 0, 1};
  auto split = motiondb::finger_neighbour_triplets(space, finger, groups, hands, options);
  REQUIRE(split.ok());
  for (const Triplet& t : split.value()) {
    CHECK(hands[t.r] == hands[t.f]);
    CHECK(hands[t.r] == hands[t.g]);
  }
  CHECK_FALSE(
      motiondb::finger_neighbour_triplets(space, finger.topRows(4), groups, {}, options).ok());
  options.targets = 0;
  CHECK_FALSE(motiondb::finger_neighbour_triplets(space, finger, groups, {}, options).ok());
}

TEST_CASE("nearest_finger_loss is the finger distance of each row's nearest training row",
          "[model]") {
  MatrixXd rows(3, 2);
  rows << 0, 0, 1, 10, 3, 0;
  MatrixXd finger(3, 1);
  finger << 0, 5, 7;
  // Row 0 against rows 1 and 2: Euclidean picks row 2 (distance 9 < 101), finger loss 7; with
  // weight 0 on column 1, row 1 (1 < 9), loss 5.
  auto [euclidean, count] =
      motiondb::nearest_finger_loss(rows, finger, {}, {1, 2}, {0}, VectorXd::Ones(2), false);
  CHECK(count == 1);
  CHECK(euclidean == Approx(7.0));
  auto [weighted, scored] =
      motiondb::nearest_finger_loss(rows, finger, {}, {1, 2}, {0}, VectorXd::Unit(2, 0), false);
  CHECK(scored == 1);
  CHECK(weighted == Approx(5.0));
  // Within partitions, only row 1 shares row 0's.
  auto [own, one] =
      motiondb::nearest_finger_loss(rows, finger, {0, 0, 1}, {1, 2}, {0}, VectorXd::Ones(2), true);
  CHECK(one == 1);
  CHECK(own == Approx(5.0));
}

TEST_CASE("learn_phase_metric with finger-neighbour triplets lowers the held-out finger loss",
          "[model]") {
  const motiondb::PhaseRows in = finger_rows(160, 6, 31);
  motiondb::PhaseMetricSettings settings;
  settings.rule = motiondb::TripletRule::kFingerNeighbours;
  settings.metric.prior_ones = 7;
  settings.inner_folds = 4;
  settings.within_partitions = true;
  settings.c_grid = {1e-3, 1e-1, 1.0};
  settings.k_grid = {1, 3};
  auto learned = motiondb::learn_phase_metric(in, settings);
  REQUIRE(learned.ok());
  const motiondb::PhaseMetric& out = learned.value();
  REQUIRE(out.points.size() == 2 * 4);
  const motiondb::SelectionPoint& prior = out.points.front();
  CHECK(prior.c == 0.0);
  CHECK(prior.count == 0);  // scored on fingers, not labels
  CHECK(prior.finger_count == 160);
  const auto best = std::min_element(
      out.points.begin(), out.points.end(),
      [](const auto& a, const auto& b) { return a.mean_finger_loss() < b.mean_finger_loss(); });
  CHECK(best->mean_finger_loss() < 0.8 * prior.mean_finger_loss());
  CHECK(out.metric.options.c == best->c);
  CHECK_THAT(out.metric.selection, Contains("finger loss"));
  CHECK(out.metric.weights(0) > out.metric.weights.tail(6).maxCoeff());

  motiondb::PhaseRows missing = in;
  missing.finger.resize(0, 0);
  CHECK_FALSE(motiondb::learn_phase_metric(missing, settings).ok());
}

TEST_CASE("triplet rule names parse back, finger-neighbours included", "[model]") {
  for (const auto rule : {motiondb::TripletRule::kUniform, motiondb::TripletRule::kNeighbours,
                          motiondb::TripletRule::kFingerNeighbours}) {
    auto parsed = motiondb::parse_triplet_rule(motiondb::triplet_rule_name(rule));
    REQUIRE(parsed.ok());
    CHECK(parsed.value() == rule);
  }
  CHECK(std::string(motiondb::triplet_rule_name(motiondb::TripletRule::kFingerNeighbours)) ==
        "finger-neighbours");
  CHECK_FALSE(motiondb::parse_triplet_rule("fingers").ok());
}
