// model.h: the feature scaling of the pipeline (standardize, clip), its spec key and its defaults.
// The end-to-end training and storage of models is in pipeline_test.cc.
#include "motiondb/model.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "test_util.h"

namespace motiondb {
namespace {

// Two labels in two phases; feature 0 separates the labels, row 0 is an outlier in feature 1.
TrainingSet outlier_set() {
  TrainingSet data;
  data.label_names = {"a", "b"};
  const int rows = 40;
  data.features.resize(rows, 3);
  for (int r = 0; r < rows; ++r) {
    const int label = r % 2;
    data.features.row(r) << label * 2.0 + 0.1 * std::sin(r), std::cos(r * 0.7), 0.05 * r;
    data.labels.push_back(label);
    data.phases.push_back(r < 20 ? Phase::kP1 : Phase::kP2);
  }
  data.features(0, 1) = 1000.0;  // |z| about 6 after standardization
  return data;
}

ModelSpec tiny_spec(bool rbm, double clip) {
  ModelSpec spec = test::simple_spec();
  spec.use_rbm = rbm;
  spec.feature_clip = clip;
  spec.rbm.hidden = 8;
  spec.rbm.epochs = 3;
  spec.triplets.max_triplets = 500;
  return spec;
}

TEST_CASE("Model::transform clips standardized features at feature_clip", "[model]") {
  const TrainingSet data = outlier_set();
  const Result<Model> clipped = Model::train(data, tiny_spec(false, 2.0));
  const Result<Model> plain = Model::train(data, tiny_spec(false, 0.0));
  REQUIRE(clipped.ok());
  REQUIRE(plain.ok());
  const Eigen::MatrixXd z = plain.value().transform(data.features).value();
  const Eigen::MatrixXd zc = clipped.value().transform(data.features).value();
  // Without clipping: the plain standardization, and the outlier stays far out.
  const double expected =
      (data.features(0, 1) - plain.value().mean()[1]) / plain.value().stddev()[1];
  CHECK(z(0, 1) == Approx(expected));
  CHECK(z(0, 1) > 2.0);
  // With clipping: every entry in [-2, 2], equal to the plain value where that is inside.
  CHECK(zc.maxCoeff() <= 2.0);
  CHECK(zc.minCoeff() >= -2.0);
  CHECK(zc(0, 1) == 2.0);
  for (Eigen::Index r = 0; r < z.rows(); ++r) {
    for (Eigen::Index c = 0; c < z.cols(); ++c) {
      if (std::abs(z(r, c)) <= 2.0) CHECK(zc(r, c) == Approx(z(r, c)));
    }
  }
  // The statistics are those of the raw features either way.
  CHECK(clipped.value().mean().isApprox(plain.value().mean()));
}

TEST_CASE("Model with an RBM feeds it the clipped features", "[model]") {
  TrainingSet data = outlier_set();
  const Result<Model> model = Model::train(data, tiny_spec(true, 2.0));
  REQUIRE(model.ok());
  REQUIRE(model.value().rbm().has_value());
  // Raising the outlier further changes nothing once it is clipped.
  Eigen::MatrixXd more = data.features;
  more(0, 1) = 1e6;
  const Eigen::MatrixXd h = model.value().transform(data.features).value();
  const Eigen::MatrixXd h_more = model.value().transform(more).value();
  CHECK(h.row(0).isApprox(h_more.row(0)));
  // Without clipping, the RBM sees the outlier.
  const Result<Model> unclipped = Model::train(data, tiny_spec(true, 0.0));
  REQUIRE(unclipped.ok());
  const Eigen::MatrixXd u = unclipped.value().transform(data.features).value();
  const Eigen::MatrixXd u_more = unclipped.value().transform(more).value();
  CHECK_FALSE(u.row(0).isApprox(u_more.row(0)));
}

TEST_CASE("feature_clip round-trips and old specs without it do not clip", "[model]") {
  ModelSpec spec;
  CHECK(spec.feature_clip == 3.0);  // the pipeline default
  spec.feature_clip = 2.5;
  const Result<ModelSpec> parsed = ModelSpec::parse(spec.to_string());
  REQUIRE(parsed.ok());
  CHECK(parsed.value().feature_clip == 2.5);
  // A spec stored before the key existed: its model standardized without clipping.
  const Result<ModelSpec> old = ModelSpec::parse("feature_set=paper69;use_rbm=1;hidden=750");
  REQUIRE(old.ok());
  CHECK(old.value().feature_clip == 0.0);
  CHECK_FALSE(ModelSpec::parse("feature_clip=-1").ok());
  ModelSpec bad = tiny_spec(false, -1.0);
  CHECK_FALSE(Model::train(outlier_set(), bad).ok());
}

TEST_CASE("rbm_training_rows: every row up to rbm_max_rows, beyond it a seeded sample", "[model]") {
  ModelSpec spec = test::simple_spec();
  spec.rbm_max_rows = 100;
  const auto all = Model::rbm_training_rows(80, spec);
  REQUIRE(all.size() == 80);
  for (size_t i = 0; i < all.size(); ++i) CHECK(all[i] == static_cast<Eigen::Index>(i));
  spec.rbm_max_rows = 0;  // no limit
  CHECK(Model::rbm_training_rows(5000, spec).size() == 5000);

  spec.rbm_max_rows = 200;
  const auto sample = Model::rbm_training_rows(2000, spec);
  REQUIRE(sample.size() == 200);
  CHECK(std::is_sorted(sample.begin(), sample.end()));
  CHECK(std::adjacent_find(sample.begin(), sample.end()) == sample.end());
  CHECK(sample.front() >= 0);
  CHECK(sample.back() < 2000);
  CHECK(Model::rbm_training_rows(2000, spec) == sample);  // deterministic
  // Uniform: each quarter of the rows holds about a quarter of the sample (binomial sd 6.1).
  for (int quarter = 0; quarter < 4; ++quarter) {
    const auto in_quarter = std::count_if(sample.begin(), sample.end(),
                                          [&](Eigen::Index r) { return r / 500 == quarter; });
    CHECK(in_quarter > 25);
    CHECK(in_quarter < 75);
  }
  ModelSpec other = spec;
  other.rbm.seed = 2;
  CHECK(Model::rbm_training_rows(2000, other) != sample);
}

TEST_CASE("Model::train trains the RBM on rbm_training_rows only", "[model]") {
  const TrainingSet data = outlier_set();  // 40 rows
  ModelSpec spec = tiny_spec(true, 0.0);   // no clipping: the RBM sees the raw rows
  spec.rbm_max_rows = 0;
  const Result<Model> every = Model::train(data, spec);
  spec.rbm_max_rows = 40;
  const Result<Model> at_limit = Model::train(data, spec);
  REQUIRE(every.ok());
  REQUIRE(at_limit.ok());
  CHECK(every.value().rbm()->parameters().weights == at_limit.value().rbm()->parameters().weights);

  spec.rbm_max_rows = 12;
  const Result<Model> sampled = Model::train(data, spec);
  REQUIRE(sampled.ok());
  const auto rows = Model::rbm_training_rows(40, spec);
  REQUIRE(rows.size() == 12);
  const Eigen::MatrixXd sample = data.features(rows, Eigen::all);
  const Result<Rbm> direct = Rbm::train(sample, spec.rbm);
  REQUIRE(direct.ok());
  CHECK(sampled.value().rbm()->parameters().weights == direct.value().parameters().weights);
  CHECK_FALSE(sampled.value().rbm()->parameters().weights ==
              every.value().rbm()->parameters().weights);
  // The standardization still sees every row.
  CHECK(sampled.value().mean().isApprox(every.value().mean()));
}

TEST_CASE("Model::train's metric equals learn_metric on the whole transformed phase", "[model]") {
  // The model transforms only the rows its triplets use; the weights must be those of the
  // straightforward computation over every row of the phase.
  TrainingSet data = outlier_set();
  for (const int r : {1, 4, 21, 24}) data.labels[r] = -1;  // unlabelled: in no triplet
  ModelSpec spec = tiny_spec(true, 2.0);
  spec.triplets.max_triplets = 30;  // a subsample
  const Result<Model> model = Model::train(data, spec);
  REQUIRE(model.ok());
  for (const Phase phase : {Phase::kP1, Phase::kP2}) {
    std::vector<Eigen::Index> rows;
    std::vector<int> labels;
    for (Eigen::Index r = 0; r < data.features.rows(); ++r) {
      if (data.phases[static_cast<size_t>(r)] != phase) continue;
      rows.push_back(r);
      labels.push_back(data.labels[static_cast<size_t>(r)]);
    }
    const Eigen::MatrixXd transformed =
        model.value().transform(data.features(rows, Eigen::all)).value();
    const std::vector<Triplet> triplets = labelled_triplets(labels, spec.triplets).value();
    std::vector<bool> used(rows.size(), false);
    for (const Triplet& t : triplets) used[t.r] = used[t.f] = used[t.g] = true;
    CHECK(std::count(used.begin(), used.end(), false) > 0);
    const Result<MetricWeights> expected = learn_metric(transformed, triplets, spec.metric);
    REQUIRE(expected.ok());
    REQUIRE(model.value().has_metric(phase));
    CHECK(model.value().metrics().at(phase).weights.isApprox(expected.value().weights, 1e-12));
    CHECK(model.value().metrics().at(phase).report.iterations ==
          expected.value().report.iterations);
  }
}

TEST_CASE("rbm_max_rows round-trips and old specs without it train on every row", "[model]") {
  ModelSpec spec;
  CHECK(spec.rbm_max_rows == 50000);
  spec.rbm_max_rows = 1234;
  const Result<ModelSpec> parsed = ModelSpec::parse(spec.to_string());
  REQUIRE(parsed.ok());
  CHECK(parsed.value().rbm_max_rows == 1234);
  const Result<ModelSpec> old = ModelSpec::parse("feature_set=paper69;use_rbm=1;hidden=750");
  REQUIRE(old.ok());
  CHECK(old.value().rbm_max_rows == 0);
  CHECK_FALSE(ModelSpec::parse("rbm_max_rows=-5").ok());
  ModelSpec bad = tiny_spec(true, 3.0);
  bad.rbm_max_rows = -1;
  CHECK_FALSE(Model::train(outlier_set(), bad).ok());
}

TEST_CASE("pipeline defaults: RBM learning rates and triplet budget", "[model]") {
  const RbmOptions rbm = pipeline_rbm_options();
  CHECK(rbm.weight_learning_rate == 0.005);
  CHECK(rbm.bias_learning_rate == 0.01);
  CHECK(rbm.hidden == RbmOptions{}.hidden);
  CHECK(pipeline_triplet_options().max_triplets == 20000);
  const ModelSpec spec;
  CHECK(spec.rbm.weight_learning_rate == rbm.weight_learning_rate);
  CHECK(spec.metric.tolerance == MetricOptions{}.tolerance);
}

TEST_CASE("ModelSpec round-trips through text", "[model]") {
  ModelSpec spec = test::quick_spec();
  spec.use_rbm = false;
  spec.metric.c = 0.25;
  spec.scheme = Scheme::kTwoPhase;
  const Result<ModelSpec> parsed = ModelSpec::parse(spec.to_string());
  REQUIRE(parsed.ok());
  CHECK(parsed.value().to_string() == spec.to_string());
  CHECK_FALSE(ModelSpec::parse("hidden=abc").ok());
  CHECK_FALSE(ModelSpec::parse("colour=3").ok());
  CHECK(parse_feature_set("jorg_wrist").value() == FeatureSet::kJorgWrist);
  CHECK_FALSE(parse_feature_set("x").ok());
}

TEST_CASE("Model::train: standardization, RBM, a metric per phase, embed", "[model]") {
  TrainingSet data;
  data.label_names = {"a", "b"};
  const int rows = 60;
  data.features.resize(rows, 4);
  for (int r = 0; r < rows; ++r) {
    const int label = r % 2;
    data.features.row(r) << label * 3.0 + 0.1 * std::sin(r), std::cos(r * 1.3), 5.0, r * 0.01;
    data.labels.push_back(label);
    data.phases.push_back(r < 40 ? Phase::kP1 : Phase::kP2);
  }
  for (bool rbm : {false, true}) {
    ModelSpec spec = test::quick_spec();
    spec.use_rbm = rbm;
    const Result<Model> model = Model::train(data, spec);
    REQUIRE(model.ok());
    CHECK(model.value().has_metric(Phase::kP1));
    CHECK(model.value().has_metric(Phase::kP2));
    CHECK_FALSE(model.value().has_metric(Phase::kP3));
    CHECK(model.value().output_dimension() == (rbm ? 16 : 4));
    const Result<Eigen::MatrixXd> embedded = model.value().embed(data.features, Phase::kP1);
    REQUIRE(embedded.ok());
    CHECK(embedded.value().cols() == model.value().output_dimension());
    CHECK_FALSE(model.value().embed(data.features, Phase::kP3).ok());
    CHECK_FALSE(model.value().transform(Eigen::MatrixXd::Zero(2, 3)).ok());
    if (!rbm) {
      // The constant column is standardized with stddev 1, not divided by zero.
      CHECK(model.value().stddev()[2] == 1.0);
      // The weight goes to the informative first feature.
      const Eigen::VectorXd& a = model.value().metrics().at(Phase::kP1).weights;
      CHECK(a[0] >= a.maxCoeff() - 1e-12);
    }
  }
  TrainingSet empty;
  CHECK_FALSE(Model::train(empty, test::quick_spec()).ok());
  // The hash follows the content: an equal copy hashes the same, each field changes it.
  const TrainingSet copy = data;
  CHECK(copy.sha256() == data.sha256());
  CHECK(data.sha256().size() == 64);
  TrainingSet other = data;
  other.labels[0] = 1;
  CHECK(other.sha256() != data.sha256());
  other = data;
  other.features(7, 2) += 1e-9;
  CHECK(other.sha256() != data.sha256());
  other = data;
  other.phases[0] = Phase::kP3;
  CHECK(other.sha256() != data.sha256());
}

}  // namespace
}  // namespace motiondb
