// model.h: the feature scaling of the pipeline (standardize, clip), its spec key and its defaults.
// The end-to-end training and storage of models is in pipeline_test.cc.
#include "motiondb/model.h"

#include <catch2/catch.hpp>
#include <cmath>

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
  ModelSpec spec;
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

}  // namespace
}  // namespace motiondb
