#include "motiondb/eval/evaluation.h"

#include <Eigen/Core>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "motiondb/analysis.h"
#include "motiondb/eval/evaluation_run.h"
#include "motiondb/eval/generator.h"
#include "motiondb/hand_rig.h"
#include "motiondb/import.h"
#include "motiondb/labels.h"
#include "motiondb/sha256.h"
#include "motiondb/store.h"
#include "test_util.h"

namespace {

using Catch::Matchers::Contains;
using motiondb::ConfigurationResult;
using motiondb::EvaluationData;
using motiondb::EvaluationOptions;
using motiondb::FeatureSet;
using motiondb::ModelSpec;
using motiondb::Phase;
using motiondb::Protocol;
using motiondb::Scheme;

// ---- synthetic data ----------------------------------------------------------------------------

// `gestures` gestures x `takes_per_gesture` takes x `segments_per_take` segments, phases cycling
// through P1..P3. Each row: its gesture's centre (well apart) + noise of `noise` in `dims`
// dimensions. shuffle_labels: every take gets a random label instead (features still follow the
// original gesture, so they carry no information about the label).
EvaluationData synthetic(int gestures, int takes_per_gesture, int segments_per_take, int dims,
                         double noise, std::uint32_t seed, bool shuffle_labels = false) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::VectorXd> centres;
  for (int g = 0; g < gestures; ++g) {
    Eigen::VectorXd centre = Eigen::VectorXd::Zero(dims);
    for (int d = 0; d < dims; ++d) centre[d] = 10.0 * normal(rng);
    centres.push_back(centre);
  }
  EvaluationData data;
  for (int g = 0; g < gestures; ++g) data.label_names.push_back("gesture" + std::to_string(g));
  std::vector<Eigen::VectorXd> rows;
  std::int64_t segment_id = 100;
  std::int64_t take_id = 1;
  for (int g = 0; g < gestures; ++g) {
    for (int t = 0; t < takes_per_gesture; ++t, ++take_id) {
      const int label =
          shuffle_labels ? static_cast<int>(rng() % static_cast<unsigned>(gestures)) : g;
      for (int s = 0; s < segments_per_take; ++s) {
        Eigen::VectorXd row = centres[static_cast<size_t>(g)];
        for (int d = 0; d < dims; ++d) row[d] += noise * normal(rng);
        rows.push_back(row);
        data.segment_ids.push_back(segment_id);
        segment_id += 1 + static_cast<std::int64_t>(rng() % 3);
        data.take_ids.push_back(take_id);
        data.phases.push_back(static_cast<Phase>(1 + s % 3));
        data.hands.push_back(motiondb::Side::kRight);
        data.labels.push_back(label);
      }
    }
  }
  data.features.resize(static_cast<Eigen::Index>(rows.size()), dims);
  for (size_t r = 0; r < rows.size(); ++r) {
    data.features.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
  }
  return data;
}

// Every row of data twice, within its own take (fresh segment ids, same label).
EvaluationData duplicated(const EvaluationData& data) {
  EvaluationData out;
  out.label_names = data.label_names;
  out.features.resize(2 * data.features.rows(), data.features.cols());
  for (int r = 0; r < data.rows(); ++r) {
    for (int copy = 0; copy < 2; ++copy) {
      const int row = 2 * r + copy;
      out.features.row(row) = data.features.row(r);
      out.segment_ids.push_back(row + 1);
      out.take_ids.push_back(data.take_ids[static_cast<size_t>(r)]);
      out.phases.push_back(data.phases[static_cast<size_t>(r)]);
      out.hands.push_back(data.hands[static_cast<size_t>(r)]);
      out.labels.push_back(data.labels[static_cast<size_t>(r)]);
    }
  }
  return out;
}

// Training settings small enough for unit tests.
ModelSpec small_spec(bool rbm, bool weights) {
  ModelSpec spec = motiondb::test::simple_spec();
  spec.use_rbm = rbm;
  spec.learn_weights = weights;
  spec.rbm.hidden = 24;
  spec.rbm.epochs = 8;
  spec.triplets.max_triplets = 2000;
  spec.metric.max_iterations = 200;
  return spec;
}

ConfigurationResult evaluate(const EvaluationData& data, const ModelSpec& spec, Protocol protocol,
                             int threads = 2, int folds = 0) {
  EvaluationOptions options;
  options.protocol = protocol;
  options.threads = threads;
  options.folds = folds;
  auto result = motiondb::evaluate_configuration(data, "test", spec, options);
  INFO((result.ok() ? std::string() : result.error().to_string()));
  REQUIRE(result.ok());
  return result.value();
}

ConfigurationResult without_timing(ConfigurationResult result) {
  result.wall_seconds = result.train_seconds_sum = result.train_seconds_max = 0;
  result.train_cpu_seconds_sum = 0;
  return result;
}

}  // namespace

TEST_CASE("protocol and grid axis names round-trip", "[evaluation]") {
  for (Protocol p : {Protocol::kLeaveOneTakeOut, Protocol::kLeaveOneOut, Protocol::kTakeFolds}) {
    REQUIRE(motiondb::parse_protocol(motiondb::protocol_name(p)).ok());
    CHECK(motiondb::parse_protocol(motiondb::protocol_name(p)).value() == p);
  }
  CHECK_FALSE(motiondb::parse_protocol("jackknife").ok());
  for (auto axis : {motiondb::GridAxis::kHidden, motiondb::GridAxis::kWeightLearningRate,
                    motiondb::GridAxis::kBiasLearningRate, motiondb::GridAxis::kMomentum,
                    motiondb::GridAxis::kWeightCost}) {
    REQUIRE(motiondb::parse_grid_axis(motiondb::grid_axis_name(axis)).ok());
    CHECK(motiondb::parse_grid_axis(motiondb::grid_axis_name(axis)).value() == axis);
    CHECK_FALSE(motiondb::paper_grid_values(axis).empty());
  }
  CHECK_FALSE(motiondb::parse_grid_axis("dropout").ok());
  const std::vector<double> hidden = motiondb::paper_grid_values(motiondb::GridAxis::kHidden);
  CHECK(hidden == std::vector<double>{50, 100, 250, 500, 750, 1000, 1500, 2000});
}

TEST_CASE("EvaluationData::validate rejects inconsistent data", "[evaluation]") {
  const EvaluationData good = synthetic(2, 2, 3, 4, 0.1, 1);
  CHECK(good.validate().ok());
  CHECK(good.takes() == 4);
  EvaluationData bad = good;
  bad.labels.pop_back();
  CHECK_FALSE(bad.validate().ok());
  bad = good;
  bad.labels[0] = 2;
  CHECK_THAT(bad.validate().error().to_string(), Contains("no valid label"));
  bad = good;
  bad.hands.clear();
  CHECK_THAT(bad.validate().error().to_string(), Contains("one entry per row"));
  bad = good;
  bad.segment_ids[1] = bad.segment_ids[0];
  CHECK_THAT(bad.validate().error().to_string(), Contains("strictly increasing"));
  bad = good;
  bad.features(0, 0) = std::nan("");
  CHECK_FALSE(bad.validate().ok());
  CHECK_FALSE(EvaluationData{}.validate().ok());
}

TEST_CASE("EvaluationData::sha256 follows the content", "[evaluation]") {
  const EvaluationData data = synthetic(2, 2, 3, 4, 0.1, 1);
  CHECK(data.sha256().size() == 64);
  CHECK(data.sha256() == synthetic(2, 2, 3, 4, 0.1, 1).sha256());
  EvaluationData changed = data;
  changed.labels[0] = 1;
  CHECK(changed.sha256() != data.sha256());
  changed = data;
  changed.features(2, 1) += 1e-9;
  CHECK(changed.sha256() != data.sha256());
}

TEST_CASE("make_folds: every row once, and loto and kfold never split a take", "[evaluation]") {
  const EvaluationData data = synthetic(3, 5, 4, 3, 0.1, 2);
  auto check_partition = [&](const std::vector<std::vector<int>>& folds) {
    std::vector<int> seen;
    for (const auto& fold : folds) seen.insert(seen.end(), fold.begin(), fold.end());
    std::sort(seen.begin(), seen.end());
    std::vector<int> all(static_cast<size_t>(data.rows()));
    for (int r = 0; r < data.rows(); ++r) all[static_cast<size_t>(r)] = r;
    CHECK(seen == all);
  };
  auto takes_of = [&](const std::vector<int>& fold) {
    std::set<std::int64_t> takes;
    for (int r : fold) takes.insert(data.take_ids[static_cast<size_t>(r)]);
    return takes;
  };

  const auto loo = motiondb::make_folds(data, Protocol::kLeaveOneOut).value();
  CHECK(loo.size() == static_cast<size_t>(data.rows()));
  check_partition(loo);

  const auto loto = motiondb::make_folds(data, Protocol::kLeaveOneTakeOut).value();
  CHECK(loto.size() == 15);
  check_partition(loto);
  for (const auto& fold : loto) CHECK(takes_of(fold).size() == 1);

  const auto kfold = motiondb::make_folds(data, Protocol::kTakeFolds, 5).value();
  REQUIRE(kfold.size() == 5);
  check_partition(kfold);
  std::map<std::int64_t, int> fold_of_take;
  for (size_t f = 0; f < kfold.size(); ++f) {
    CHECK(takes_of(kfold[f]).size() == 3);  // 15 takes dealt into 5 folds
    std::set<int> labels;
    for (int r : kfold[f]) labels.insert(data.labels[static_cast<size_t>(r)]);
    CHECK(labels.size() == 3);  // stratified: one take of each gesture
    for (std::int64_t take : takes_of(kfold[f])) {
      CHECK(fold_of_take.count(take) == 0);
      fold_of_take[take] = static_cast<int>(f);
    }
  }
  CHECK_FALSE(motiondb::make_folds(data, Protocol::kTakeFolds, 1).ok());
  CHECK_FALSE(motiondb::make_folds(data, Protocol::kTakeFolds, 16).ok());
}

TEST_CASE("separable gestures are estimated perfectly by every configuration", "[evaluation]") {
  const EvaluationData data = synthetic(4, 4, 6, 6, 0.2, 3);
  for (const auto& [rbm, weights] :
       {std::pair{false, false}, std::pair{false, true}, std::pair{true, true}}) {
    INFO("rbm " << rbm << " weights " << weights);
    const ConfigurationResult result =
        evaluate(data, small_spec(rbm, weights), Protocol::kLeaveOneTakeOut);
    CHECK(result.segments.count == data.rows());
    CHECK(result.segments.accuracy() == 1.0);
    CHECK(result.takes.count == 16);
    CHECK(result.takes.accuracy() == 1.0);
    CHECK(result.unestimated == 0);
    for (const auto& tally : result.per_gesture) CHECK(tally.accuracy() == 1.0);
  }
}

TEST_CASE("random labels are estimated at about chance level", "[evaluation]") {
  // 4 labels, 480 segments: chance is 0.25 with a standard deviation of about 0.02.
  const EvaluationData data = synthetic(4, 20, 6, 5, 1.0, 4, /*shuffle_labels=*/true);
  for (const bool weights : {false, true}) {
    const ConfigurationResult result =
        evaluate(data, small_spec(false, weights), Protocol::kLeaveOneTakeOut);
    INFO("weights " << weights << " accuracy " << result.segments.accuracy());
    CHECK(result.segments.accuracy() > 0.25 - 0.1);
    CHECK(result.segments.accuracy() < 0.25 + 0.1);
  }
}

TEST_CASE("loto never trains on the held-out take, loo does", "[evaluation]") {
  // Random labels per take, each segment duplicated within its take: a segment's copy is at
  // distance 0. loo keeps the copy in training (accuracy 1); loto holds it out with the take.
  const EvaluationData data = duplicated(synthetic(4, 10, 4, 5, 1.0, 5, /*shuffle_labels=*/true));
  for (const bool rbm : {false, true}) {
    INFO("rbm " << rbm);
    const ModelSpec spec = small_spec(rbm, rbm);
    const ConfigurationResult loo = evaluate(data, spec, Protocol::kLeaveOneOut);
    CHECK(loo.segments.accuracy() == 1.0);
    const ConfigurationResult loto = evaluate(data, spec, Protocol::kLeaveOneTakeOut);
    CHECK(loto.segments.accuracy() < 0.5);
    for (int r = 0; r < data.rows(); ++r) {
      const std::int64_t neighbour = loto.neighbour[static_cast<size_t>(r)];
      const auto it = std::find(data.segment_ids.begin(), data.segment_ids.end(), neighbour);
      REQUIRE(it != data.segment_ids.end());
      const auto n = static_cast<size_t>(it - data.segment_ids.begin());
      CHECK(data.take_ids[n] != data.take_ids[static_cast<size_t>(r)]);
      CHECK(data.phases[n] == data.phases[static_cast<size_t>(r)]);
    }
    const ConfigurationResult kfold = evaluate(data, spec, Protocol::kTakeFolds, 2, 4);
    CHECK(kfold.segments.accuracy() < 0.5);
  }
}

namespace {

// What on_train saw of one fold, copied out of the callback.
struct SeenFold {
  int fold = 0;
  std::vector<int> held_out, training_rows;
  motiondb::TrainingSet training;
  ModelSpec spec;
  std::optional<motiondb::Model> model;
};

std::vector<SeenFold> observe_folds(const EvaluationData& data, const ModelSpec& spec,
                                    EvaluationOptions options) {
  std::vector<SeenFold> seen;
  options.threads = 2;
  options.on_train = [&seen](const motiondb::FoldTraining& t) {
    seen.push_back({t.fold, t.held_out, t.training_rows, t.training, t.spec, t.model});
  };
  auto result = motiondb::evaluate_configuration(data, "leak", spec, options);
  INFO((result.ok() ? std::string() : result.error().to_string()));
  REQUIRE(result.ok());
  REQUIRE(static_cast<int>(seen.size()) == result.value().folds);
  std::sort(seen.begin(), seen.end(),
            [](const SeenFold& a, const SeenFold& b) { return a.fold < b.fold; });
  return seen;
}

bool same_matrix(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || (a - b).cwiseAbs().maxCoeff() <= 1e-9 * (1.0 + b.cwiseAbs().maxCoeff()));
}

// The checks of one fold: no held-out row (by index or by content) among the rows the training
// saw, the standardization is the mean of exactly the expected rows, triplets refer to training
// rows only, and a model the test trains itself on the expected rows (same spec and seeds) has the
// same standardization, RBM and metric weights: nothing else went into the fold's model.
void check_fold(const EvaluationData& data, const SeenFold& fold,
                const std::vector<int>& expected_held_out, bool retrain) {
  INFO("fold " << fold.fold);
  CHECK(fold.held_out == expected_held_out);
  std::vector<int> expected_training;
  for (int r = 0; r < data.rows(); ++r) {
    if (std::find(expected_held_out.begin(), expected_held_out.end(), r) ==
        expected_held_out.end()) {
      expected_training.push_back(r);
    }
  }
  CHECK(fold.training_rows == expected_training);
  // The training set's rows, by content: each is its data row, none is a held-out row.
  const Eigen::MatrixXd& seen = fold.training.features;
  REQUIRE(seen.rows() == static_cast<Eigen::Index>(expected_training.size()));
  int held_out_rows_seen = 0;
  for (Eigen::Index i = 0; i < seen.rows(); ++i) {
    for (int r : expected_held_out) held_out_rows_seen += seen.row(i) == data.features.row(r);
    CHECK(seen.row(i) == data.features.row(expected_training[static_cast<size_t>(i)]));
  }
  CHECK(held_out_rows_seen == 0);
  // Standardization: the mean over the expected training rows.
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(data.features.cols());
  for (int r : expected_training) mean += data.features.row(r).transpose();
  mean /= static_cast<double>(expected_training.size());
  REQUIRE(fold.model.has_value());
  CHECK(same_matrix(fold.model->mean(), mean));
  // RBM: the rows it trained on are training rows.
  for (Eigen::Index i : motiondb::Model::rbm_training_rows(seen.rows(), fold.spec)) {
    CHECK(i < static_cast<Eigen::Index>(expected_training.size()));
  }
  // Triplets chosen by the evaluation (match_hand) index the training rows of their phase.
  for (const auto& [phase, triplets] : fold.training.triplets) {
    std::vector<int> phase_rows;
    for (int r : expected_training) {
      if (data.phases[static_cast<size_t>(r)] == phase) phase_rows.push_back(r);
    }
    for (const motiondb::Triplet& t : triplets) {
      for (int local : {t.r, t.f, t.g}) {
        REQUIRE(local >= 0);
        REQUIRE(local < static_cast<int>(phase_rows.size()));
      }
      const auto hand = [&](int local) {
        return data.hands[static_cast<size_t>(phase_rows[static_cast<size_t>(local)])];
      };
      CHECK(hand(t.r) == hand(t.f));
      CHECK(hand(t.r) == hand(t.g));
    }
  }
  // The groups and hands that the inner folds and same-hand triplets use are the training rows'.
  REQUIRE(fold.training.groups.size() == expected_training.size());
  REQUIRE(fold.training.partitions.size() == expected_training.size());
  for (size_t i = 0; i < expected_training.size(); ++i) {
    const auto r = static_cast<size_t>(expected_training[i]);
    CHECK(fold.training.groups[i] == static_cast<int>(data.take_ids[r]));
    CHECK(fold.training.partitions[i] == static_cast<int>(data.hands[r]));
  }
  if (!retrain) return;
  motiondb::TrainingSet mine;
  mine.features =
      Eigen::MatrixXd(static_cast<Eigen::Index>(expected_training.size()), data.features.cols());
  for (size_t i = 0; i < expected_training.size(); ++i) {
    mine.features.row(static_cast<Eigen::Index>(i)) = data.features.row(expected_training[i]);
    mine.phases.push_back(data.phases[static_cast<size_t>(expected_training[i])]);
    mine.labels.push_back(data.labels[static_cast<size_t>(expected_training[i])]);
    // The groups (takes) and partitions (hands) of the expected rows, from the data itself.
    mine.groups.push_back(
        static_cast<int>(data.take_ids[static_cast<size_t>(expected_training[i])]));
    mine.partitions.push_back(
        static_cast<int>(data.hands[static_cast<size_t>(expected_training[i])]));
  }
  mine.label_names = data.label_names;
  mine.triplets = fold.training.triplets;  // checked above
  const auto model = motiondb::Model::train(mine, fold.spec);
  REQUIRE(model.ok());
  CHECK(same_matrix(model.value().mean(), fold.model->mean()));
  CHECK(same_matrix(model.value().stddev(), fold.model->stddev()));
  REQUIRE(model.value().rbm().has_value() == fold.model->rbm().has_value());
  if (model.value().rbm()) {
    CHECK(same_matrix(model.value().rbm()->parameters().weights,
                      fold.model->rbm()->parameters().weights));
    CHECK(same_matrix(model.value().rbm()->parameters().hidden_bias,
                      fold.model->rbm()->parameters().hidden_bias));
  }
  REQUIRE(model.value().metrics().size() == fold.model->metrics().size());
  for (const auto& [phase, metric] : model.value().metrics()) {
    REQUIRE(fold.model->has_metric(phase));
    CHECK(same_matrix(metric.weights, fold.model->metrics().at(phase).weights));
  }
}

}  // namespace

TEST_CASE("issue 16: no fold trains on a held-out row (standardization, RBM, triplets, metric)",
          "[evaluation]") {
  EvaluationData data = synthetic(3, 4, 6, 4, 1.0, 21);
  for (int r = 0; r < data.rows(); ++r) {
    data.hands[static_cast<size_t>(r)] =
        (r / 3) % 2 ? motiondb::Side::kLeft : motiondb::Side::kRight;
  }
  // The held-out rows of each protocol, from the take ids (not from make_folds).
  std::map<std::int64_t, std::vector<int>> rows_of_take;
  for (int r = 0; r < data.rows(); ++r) {
    rows_of_take[data.take_ids[static_cast<size_t>(r)]].push_back(r);
  }
  const ModelSpec spec = small_spec(true, true);
  for (const bool match_hand : {false, true}) {
    INFO("match_hand " << match_hand);
    EvaluationOptions options;
    options.match_hand = match_hand;
    options.protocol = Protocol::kLeaveOneTakeOut;
    const std::vector<SeenFold> loto = observe_folds(data, spec, options);
    REQUIRE(loto.size() == rows_of_take.size());
    size_t f = 0;
    for (const auto& [take, rows] : rows_of_take) check_fold(data, loto[f++], rows, true);

    options.protocol = Protocol::kTakeFolds;
    options.folds = 3;
    const std::vector<SeenFold> kfold = observe_folds(data, spec, options);
    REQUIRE(kfold.size() == 3);
    for (const SeenFold& fold : kfold) {
      // Whole takes: the held-out rows are the rows of the takes they touch.
      std::vector<int> expected;
      for (const auto& [take, rows] : rows_of_take) {
        if (std::find(fold.held_out.begin(), fold.held_out.end(), rows.front()) !=
            fold.held_out.end()) {
          expected.insert(expected.end(), rows.begin(), rows.end());
        }
      }
      std::sort(expected.begin(), expected.end());
      check_fold(data, fold, expected, true);
    }
  }
  EvaluationOptions loo;
  loo.protocol = Protocol::kLeaveOneOut;
  const std::vector<SeenFold> one = observe_folds(data, small_spec(false, true), loo);
  REQUIRE(static_cast<int>(one.size()) == data.rows());
  for (int r = 0; r < data.rows(); ++r) check_fold(data, one[static_cast<size_t>(r)], {r}, false);
}

TEST_CASE("results do not depend on the thread count", "[evaluation]") {
  const EvaluationData data = synthetic(3, 4, 5, 5, 2.0, 6);
  const ModelSpec spec = small_spec(true, true);
  const ConfigurationResult one =
      without_timing(evaluate(data, spec, Protocol::kLeaveOneTakeOut, 1));
  const ConfigurationResult three =
      without_timing(evaluate(data, spec, Protocol::kLeaveOneTakeOut, 3));
  CHECK(one.estimated == three.estimated);
  CHECK(one.neighbour == three.neighbour);
  CHECK(one.distance == three.distance);
  CHECK(motiondb::configuration_json(one) == motiondb::configuration_json(three));
  EvaluationOptions other_seed;
  other_seed.seed = 2;
  const auto reseeded = motiondb::evaluate_configuration(data, "test", spec, other_seed);
  REQUIRE(reseeded.ok());
  CHECK(reseeded.value().seed == 2);
  CHECK(reseeded.value().distance != one.distance);  // the fold seeds come from the seed
}

TEST_CASE("the confusion matrix adds up to the per-gesture counts", "[evaluation]") {
  const EvaluationData data = synthetic(3, 4, 5, 4, 6.0, 7);
  const ConfigurationResult result =
      evaluate(data, small_spec(false, false), Protocol::kLeaveOneTakeOut);
  REQUIRE(result.confusion.size() == 3);
  std::int64_t total = 0, diagonal = 0;
  for (size_t t = 0; t < 3; ++t) {
    REQUIRE(result.confusion[t].size() == 4);  // 3 gestures + unestimated
    std::int64_t row = 0;
    for (std::int64_t count : result.confusion[t]) row += count;
    CHECK(row == result.per_gesture[t].count);
    CHECK(result.confusion[t][t] == result.per_gesture[t].correct);
    total += row;
    diagonal += result.confusion[t][t];
  }
  CHECK(total == result.segments.count);
  CHECK(diagonal == result.segments.correct);
  std::int64_t phase_total = 0;
  for (const auto& [phase, tally] : result.per_phase) phase_total += tally.count;
  CHECK(phase_total == result.segments.count);
  CHECK(result.segments.accuracy() < 1.0);  // noisy enough for off-diagonal cells
}

TEST_CASE("a phase without training segments leaves its rows unestimated", "[evaluation]") {
  EvaluationData data = synthetic(2, 3, 3, 3, 0.1, 8);
  data.phases[0] = Phase::kP5;  // the only P5 row: no training segment of its phase
  const ConfigurationResult result =
      evaluate(data, small_spec(false, false), Protocol::kLeaveOneTakeOut);
  CHECK(result.estimated[0] == -1);
  CHECK(result.neighbour[0] == -1);
  CHECK(result.unestimated == 1);
  CHECK(result.confusion[static_cast<size_t>(data.labels[0])][2] == 1);
  CHECK(result.per_phase.at(Phase::kP5).count == 1);
  CHECK(result.per_phase.at(Phase::kP5).correct == 0);
}

// `takes` takes of two gestures (label = take % 2), one P2 segment per hand each, features from
// row(label, hand).
EvaluationData two_hand_takes(int takes, std::vector<std::string> gestures,
                              const std::function<Eigen::Vector3d(int, motiondb::Side)>& row) {
  EvaluationData data;
  data.label_names = std::move(gestures);
  std::vector<Eigen::Vector3d> rows;
  for (int take = 1; take <= takes; ++take) {
    const int label = take % 2;
    for (const motiondb::Side hand : {motiondb::Side::kLeft, motiondb::Side::kRight}) {
      rows.push_back(row(label, hand));
      data.segment_ids.push_back(static_cast<std::int64_t>(data.segment_ids.size()) + 1);
      data.take_ids.push_back(take);
      data.phases.push_back(Phase::kP2);
      data.hands.push_back(hand);
      data.labels.push_back(label);
    }
  }
  data.features.resize(static_cast<Eigen::Index>(rows.size()), 3);
  for (size_t r = 0; r < rows.size(); ++r) {
    data.features.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
  }
  return data;
}

TEST_CASE("match_hand searches only segments of the same hand", "[evaluation]") {
  // Gesture 0 moves the left hand like X and the right like Y; gesture 1 the other way round.
  // Across hands the two gestures look alike; per hand they differ.
  std::mt19937 rng(13);
  std::normal_distribution<double> noise(0.0, 0.3);
  const Eigen::Vector3d x(5, 0, 0), y(0, 5, 0);
  const EvaluationData data =
      two_hand_takes(12, {"left-x", "left-y"}, [&](int label, motiondb::Side hand) {
        const bool is_x = (hand == motiondb::Side::kLeft) == (label == 0);
        return Eigen::Vector3d((is_x ? x : y) +
                               Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
      });
  EvaluationOptions options;
  options.match_hand = true;
  const auto matched =
      motiondb::evaluate_configuration(data, "matched", small_spec(false, false), options);
  REQUIRE(matched.ok());
  CHECK(matched.value().match_hand);
  CHECK(matched.value().segments.accuracy() == 1.0);
  options.match_hand = false;
  const auto any = motiondb::evaluate_configuration(data, "any", small_spec(false, false), options);
  REQUIRE(any.ok());
  CHECK(any.value().segments.accuracy() < 0.8);
}

TEST_CASE("match_hand learns the metric from same-hand triplets", "[evaluation]") {
  // Feature 0 tells the gestures apart within a hand but is mirrored between the hands (left
  // gesture 0 = +2, right gesture 0 = -2), feature 1 is the hand (+-10), feature 2 noise. Triplets
  // that mix hands average feature 0's evidence to zero (and punish feature 1), so their SVM
  // weights are ~0 and the search is blind; same-hand triplets weight feature 0.
  std::mt19937 rng(29);
  std::normal_distribution<double> noise(0.0, 1.0);
  const EvaluationData data = two_hand_takes(16, {"g0", "g1"}, [&](int label, motiondb::Side hand) {
    const bool left = hand == motiondb::Side::kLeft;
    const double f0 = (left == (label == 0) ? 2.0 : -2.0) + 0.2 * noise(rng);
    const double f1 = (left ? 10.0 : -10.0) + 0.2 * noise(rng);
    return Eigen::Vector3d(f0, f1, noise(rng));
  });
  EvaluationOptions options;
  options.match_hand = true;
  const auto learned =
      motiondb::evaluate_configuration(data, "no-rbm", small_spec(false, true), options);
  REQUIRE(learned.ok());
  CHECK(learned.value().segments.accuracy() == 1.0);
}

TEST_CASE("take vote: majority of a take's estimates, ties alphabetical", "[evaluation]") {
  EvaluationData data;
  data.label_names = {"alpha", "beta", "gamma"};
  // take 1 (alpha): alpha, alpha, beta -> alpha. take 2 (beta): alpha, beta -> tie -> alpha.
  // take 3 (gamma): beta, alpha -> tie -> alpha. take 4 (beta): -1, beta -> beta.
  // take 5 (gamma): -1 only -> no vote.
  const std::vector<std::pair<std::int64_t, int>> rows = {{1, 0}, {1, 0}, {1, 0}, {2, 1}, {2, 1},
                                                          {3, 2}, {3, 2}, {4, 1}, {4, 1}, {5, 2}};
  const std::vector<int> estimated = {0, 0, 1, 0, 1, 1, 0, -1, 1, -1};
  for (size_t i = 0; i < rows.size(); ++i) {
    data.segment_ids.push_back(static_cast<std::int64_t>(i) + 1);
    data.take_ids.push_back(rows[i].first);
    data.labels.push_back(rows[i].second);
    data.phases.push_back(Phase::kP1);
    data.hands.push_back(motiondb::Side::kLeft);
  }
  data.features = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(rows.size()), 1);
  const auto votes = motiondb::take_votes(data, estimated);
  REQUIRE(votes.size() == 5);
  const std::vector<int> expected_label = {0, 1, 2, 1, 2};
  const std::vector<int> expected_vote = {0, 0, 0, 1, -1};
  for (size_t t = 0; t < 5; ++t) {
    INFO("take " << t + 1);
    CHECK(votes[t].take_id == static_cast<std::int64_t>(t) + 1);
    CHECK(votes[t].label == expected_label[t]);
    CHECK(votes[t].vote == expected_vote[t]);
  }
}

TEST_CASE("take vote accuracy beside segment accuracy", "[evaluation]") {
  // Noisy gestures: some segments are wrong, but most of each take's segments are right.
  const EvaluationData data = synthetic(3, 5, 9, 4, 5.0, 9);
  const ConfigurationResult result =
      evaluate(data, small_spec(false, false), Protocol::kLeaveOneTakeOut);
  // The vote counted here, without take_votes: per take, the most frequent estimate (ties to the
  // smaller label) against the take's own label (every row of a synthetic take has it).
  std::map<std::int64_t, std::map<int, int>> estimates_of_take;
  std::map<std::int64_t, int> label_of_take;
  for (int r = 0; r < data.rows(); ++r) {
    const auto i = static_cast<size_t>(r);
    ++estimates_of_take[data.take_ids[i]][result.estimated[i]];
    label_of_take[data.take_ids[i]] = data.labels[i];
  }
  std::int64_t correct = 0;
  for (const auto& [take, counts] : estimates_of_take) {
    int vote = -1, most = 0;
    for (const auto& [label, count] : counts) {  // increasing label: ties keep the smaller
      if (label >= 0 && count > most) {
        vote = label;
        most = count;
      }
    }
    correct += vote == label_of_take.at(take) ? 1 : 0;
  }
  CHECK(result.takes.count == static_cast<std::int64_t>(estimates_of_take.size()));
  CHECK(result.takes.correct == correct);
  CHECK(result.segments.accuracy() < 1.0);
  CHECK(result.takes.accuracy() > result.segments.accuracy());
}

TEST_CASE("evaluate_configuration rejects bad options and mismatched data", "[evaluation]") {
  const EvaluationData data = synthetic(2, 2, 3, 3, 0.1, 10);
  EvaluationOptions options;
  options.threads = 0;
  CHECK_FALSE(motiondb::evaluate_configuration(data, "x", small_spec(false, false), options).ok());
  options.threads = 1;
  ModelSpec jorg = small_spec(false, false);
  jorg.feature_set = FeatureSet::kJorgWrist;
  jorg.scheme = Scheme::kTwoPhase;
  CHECK_THAT(motiondb::evaluate_configuration(data, "x", jorg, options).error().to_string(),
             Contains("two_phase/jorg_wrist"));
  options.protocol = Protocol::kTakeFolds;
  options.folds = 9;
  CHECK_FALSE(motiondb::evaluate_configuration(data, "x", small_spec(false, false), options).ok());
}

TEST_CASE("standard configurations: the default, the paper's and the baselines", "[evaluation]") {
  ModelSpec base;
  base.rbm.hidden = 123;
  const auto configurations = motiondb::standard_configurations(base);
  REQUIRE(configurations.size() == 6);
  std::vector<std::string> names;
  for (const auto& configuration : configurations) names.push_back(configuration.name);
  CHECK(names == std::vector<std::string>{"full", "paper", "no-rbm", "jorg2012", "euclidean",
                                          "euclidean-extended"});
  // full is the base itself: what `motiondb index` trains by default.
  CHECK(configurations[0].spec.to_string() == base.to_string());
  const ModelSpec& paper = configurations[1].spec;
  CHECK(paper.feature_set == FeatureSet::kPaper69);
  CHECK(paper.use_rbm);
  CHECK(paper.rbm_inputs);
  CHECK(paper.learn_weights);
  CHECK(paper.triplet_rule == motiondb::TripletRule::kUniform);
  CHECK(paper.prior == motiondb::WeightPrior::kZero);
  CHECK(paper.inner_folds == base.inner_folds);
  CHECK(paper.rbm.hidden == 123);
  CHECK(configurations[2].spec.feature_set == base.feature_set);
  CHECK_FALSE(configurations[2].spec.use_rbm);
  CHECK(configurations[2].spec.learn_weights);
  CHECK(configurations[3].spec.feature_set == FeatureSet::kJorgWrist);
  CHECK(configurations[3].spec.scheme == Scheme::kTwoPhase);
  CHECK_FALSE(configurations[3].spec.use_rbm);
  CHECK_FALSE(configurations[3].spec.learn_weights);
  CHECK(configurations[4].spec.feature_set == FeatureSet::kPaper69);
  CHECK_FALSE(configurations[4].spec.learn_weights);
  CHECK(configurations[5].spec.feature_set == FeatureSet::kExtended);
  CHECK_FALSE(configurations[5].spec.use_rbm);
  CHECK_FALSE(configurations[5].spec.learn_weights);
  CHECK(motiondb::standard_configuration("no-rbm", base).value().name == "no-rbm");
  CHECK(motiondb::standard_configuration("paper", base).value().name == "paper");
  // The learned configurations keep the base's feature scaling; the equal-weight baselines
  // standardize without clipping.
  base.feature_clip = 2.5;
  const auto clipped = motiondb::standard_configurations(base);
  for (int i : {0, 1, 2}) CHECK(clipped[static_cast<size_t>(i)].spec.feature_clip == 2.5);
  for (int i : {3, 4, 5}) CHECK(clipped[static_cast<size_t>(i)].spec.feature_clip == 0.0);
  std::vector<motiondb::Configuration> diagnostics;
  for (const char* name :
       {"jorg-five-phase", "euclidean-two-phase", "euclidean-clipped", "paper-hidden-only"}) {
    diagnostics.push_back(motiondb::standard_configuration(name, base).value());
  }
  CHECK(diagnostics[0].spec.feature_set == FeatureSet::kJorgWrist);
  CHECK(diagnostics[0].spec.scheme == Scheme::kFivePhase);
  CHECK(diagnostics[1].spec.feature_set == FeatureSet::kPaper69);
  CHECK(diagnostics[1].spec.scheme == Scheme::kTwoPhase);
  CHECK(diagnostics[2].name == "euclidean-clipped");
  CHECK(diagnostics[2].spec.feature_clip == 2.5);
  CHECK_FALSE(diagnostics[2].spec.use_rbm);
  CHECK_FALSE(diagnostics[2].spec.learn_weights);
  CHECK(diagnostics[0].spec.feature_clip == 0.0);
  // The paper's pipeline with the metric on the hidden units alone: all of paper but rbm_inputs.
  CHECK(diagnostics[3].name == "paper-hidden-only");
  ModelSpec hidden_only = clipped[1].spec;
  hidden_only.rbm_inputs = false;
  // paper and its variant match either hand (evaluate's match_hand decides what a fold trains).
  CHECK_FALSE(hidden_only.same_hand);
  CHECK(diagnostics[3].spec.to_string() == hidden_only.to_string());
  CHECK(motiondb::standard_configuration("paper-hidden-only", base).ok());
  CHECK(motiondb::standard_configuration("jorg-five-phase", base).ok());
  CHECK_FALSE(motiondb::standard_configuration("best", base).ok());
}

TEST_CASE("grid: one result per value, settings applied", "[evaluation]") {
  CHECK(
      motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kHidden, 50).value().rbm.hidden ==
      50);
  CHECK(motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kMomentum, 0.25)
            .value()
            .rbm.momentum == 0.25);
  CHECK(motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kWeightCost, 0.001)
            .value()
            .rbm.weight_cost == 0.001);
  CHECK(motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kWeightLearningRate, 0.5)
            .value()
            .rbm.weight_learning_rate == 0.5);
  CHECK(motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kBiasLearningRate, 0.02)
            .value()
            .rbm.bias_learning_rate == 0.02);
  CHECK_FALSE(motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kHidden, 2.5).ok());
  CHECK_FALSE(motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kMomentum, 1.0).ok());
  CHECK_FALSE(motiondb::with_grid_value(ModelSpec{}, motiondb::GridAxis::kWeightCost, -1).ok());

  const EvaluationData data = synthetic(3, 3, 4, 4, 0.5, 11);
  const motiondb::Configuration full{"full", small_spec(true, true)};
  EvaluationOptions options;
  options.threads = 2;
  const auto grid = motiondb::run_grid(data, full, motiondb::GridAxis::kHidden, {4, 16}, options);
  REQUIRE(grid.ok());
  REQUIRE(grid.value().results.size() == 2);
  CHECK(grid.value().results[0].name == "full/hidden=4");
  CHECK(grid.value().results[0].spec.rbm.hidden == 4);
  CHECK(grid.value().results[1].spec.rbm.hidden == 16);
  const std::string svg = motiondb::grid_svg(grid.value(), {{"no-rbm", 0.5}}, "grid");
  CHECK(svg.rfind("<svg", 0) == 0);
  size_t circles = 0;
  for (size_t at = svg.find("<circle"); at != std::string::npos; at = svg.find("<circle", at + 1)) {
    ++circles;
  }
  CHECK(circles == 4);  // 2 values x (segments, take vote)
  CHECK_THAT(svg, Contains("class=\"reference\" data-rate=\"0.5\""));
  CHECK_THAT(motiondb::grid_text(grid.value()), Contains("hidden"));
  const motiondb::Configuration euclidean{"euclidean", small_spec(false, false)};
  CHECK_FALSE(motiondb::run_grid(data, euclidean, motiondb::GridAxis::kHidden, {4}, options).ok());
}

TEST_CASE("reports: JSON parses and carries the numbers, text and SVG show them", "[evaluation]") {
  EvaluationData data = synthetic(3, 3, 4, 4, 4.0, 12);
  data.label_names[2] = "quote\"back\\slash";  // must be escaped
  const ConfigurationResult a = evaluate(data, small_spec(false, true), Protocol::kLeaveOneTakeOut);
  ConfigurationResult b = evaluate(data, small_spec(false, false), Protocol::kLeaveOneTakeOut);
  b.name = "euclidean";

  motiondb::EvaluationReport report;
  report.store = "some/store.db";
  report.threads = 2;
  report.data.push_back(motiondb::summarize(data));
  report.configurations = {a, b};
  const std::string json = motiondb::report_json(report);
  INFO(json);
  REQUIRE(nlohmann::json::accept(json));
  const nlohmann::ordered_json doc = nlohmann::ordered_json::parse(json);
  REQUIRE(doc.contains("protocol"));
  CHECK(doc["protocol"] == "loto");
  CHECK(doc.begin().key() == "protocol");  // the layout's order, not sorted keys
  REQUIRE(doc.contains("settings"));
  REQUIRE(doc.contains("data"));
  CHECK(doc["data"]["store"] == "some/store.db");
  REQUIRE(doc.contains("configurations"));
  const auto& configurations = doc["configurations"];
  REQUIRE(configurations.size() == 2);
  const auto& first = configurations[0];
  CHECK(first["name"] == "test");
  CHECK(first["accuracy"].get<double>() == Approx(a.segments.accuracy()));
  CHECK(first["take_vote_accuracy"].get<double>() == Approx(a.takes.accuracy()));
  CHECK(first["per_gesture"].contains("quote\"back\\slash"));
  CHECK(first["per_phase"]["P1"]["segments"] == a.per_phase.at(Phase::kP1).count);
  const auto& counts = first["confusion"]["counts"];
  REQUIRE(counts.size() == 3);
  CHECK(counts[1][1] == a.confusion[1][1]);

  const nlohmann::json single = nlohmann::json::parse(motiondb::configuration_json(b));
  CHECK(single["name"] == "euclidean");
  CHECK(single["segments"] == data.rows());

  // NaN and infinity are null; names with bytes outside UTF-8 still give valid JSON.
  ConfigurationResult odd = b;
  odd.wall_seconds = std::nan("");
  odd.train_seconds_max = HUGE_VAL;
  odd.name = "bad\xff";
  const nlohmann::json parsed = nlohmann::json::parse(motiondb::configuration_json(odd));
  CHECK(parsed["timing"]["wall_seconds"].is_null());
  CHECK(parsed["timing"]["train_seconds_max"].is_null());
  CHECK(parsed["name"] == "bad\xc3\xbf");

  const std::string text = motiondb::report_text(report);
  CHECK_THAT(text, Contains("confusion matrix of test (euclidean in parentheses)"));
  CHECK_THAT(text, Contains("euclidean"));
  CHECK_THAT(motiondb::confusion_text(a, &b), Contains(" ("));

  const std::string svg = motiondb::confusion_svg(a, &b, "Fig. 4 <test>");
  CHECK(svg.rfind("<svg", 0) == 0);
  CHECK_THAT(svg, Contains("Fig. 4 &lt;test&gt;"));
  size_t cells = 0;
  for (size_t at = svg.find("class=\"cell\""); at != std::string::npos;
       at = svg.find("class=\"cell\"", at + 1)) {
    ++cells;
  }
  CHECK(cells == 9);

  const std::string tsv = motiondb::estimates_tsv(data, a);
  CHECK(static_cast<int>(std::count(tsv.begin(), tsv.end(), '\n')) == data.rows() + 1);
  const motiondb::EvaluationRecord record = motiondb::evaluation_record(a);
  CHECK(record.protocol == "loto");
  CHECK(record.configuration == "test");
  CHECK(record.segments == data.rows());
  CHECK(*record.accuracy == a.segments.accuracy());
  CHECK(record.result_json == motiondb::configuration_json(a));
}

namespace {

// A store holding a small generated gesture set (2 variations of each gesture), segmented.
std::filesystem::path generated_store() {
  const std::filesystem::path path = motiondb::test::temp_dir("evaluation") / "generated.db";
  motiondb::Store store = motiondb::Store::open(path).value();
  motiondb::GeneratorOptions options;
  options.variations = 2;
  options.fps = 30;
  const motiondb::SessionId session = store.insert_import_session("test").value();
  for (const motiondb::GeneratedTake& take : motiondb::generate_gesture_set(options)) {
    const motiondb::HandRig rig = motiondb::find_hand_rig(take.motion.skeleton).value();
    const motiondb::SkeletonId skeleton = store.insert_skeleton(take.motion.skeleton, rig).value();
    motiondb::NewTake row;
    row.source_path = "/generated/" + take.name + ".bvh";
    row.name = take.name;
    row.sha256 = motiondb::to_hex(motiondb::sha256(take.name));
    row.format = "bvh";
    row.gesture = take.gesture;
    row.has_fingers = true;
    const motiondb::TakeId id = store.insert_take(session, row, skeleton, take.motion).value();
    REQUIRE(motiondb::segment_stored_take(store, id, take.motion, rig, {}).ok());
  }
  return path;
}

}  // namespace

TEST_CASE("load_evaluation_data reads labelled segments and Jörg features from a store",
          "[evaluation]") {
  const std::filesystem::path path = generated_store();
  const motiondb::Store store = motiondb::Store::open(path).value();
  const auto five = motiondb::load_evaluation_data(store, FeatureSet::kPaper69, Scheme::kFivePhase);
  REQUIRE(five.ok());
  CHECK(five.value().rows() == store.count_segments(Scheme::kFivePhase).value());
  CHECK(five.value().features.cols() == motiondb::kNumFeatures);
  CHECK(five.value().takes() == 16);
  CHECK(five.value().label_names.size() == 8);
  CHECK(std::is_sorted(five.value().label_names.begin(), five.value().label_names.end()));
  const auto jorg =
      motiondb::load_evaluation_data(store, FeatureSet::kJorgWrist, Scheme::kTwoPhase);
  REQUIRE(jorg.ok());
  CHECK(jorg.value().rows() == store.count_segments(Scheme::kTwoPhase).value());
  CHECK(jorg.value().features.cols() == motiondb::kNumJorgFeatures);
  for (Phase phase : jorg.value().phases) CHECK((phase == Phase::kMotion || phase == Phase::kHold));

  // Every configuration runs on it; the take vote of the generated gestures is well above chance.
  for (const auto& configuration : motiondb::standard_configurations(small_spec(true, true))) {
    const EvaluationData& data =
        configuration.spec.feature_set == FeatureSet::kJorgWrist ? jorg.value() : five.value();
    EvaluationOptions options;
    options.threads = 2;
    options.protocol = Protocol::kTakeFolds;
    options.folds = 2;
    const auto result =
        motiondb::evaluate_configuration(data, configuration.name, configuration.spec, options);
    REQUIRE(result.ok());
    INFO(configuration.name << " " << result.value().segments.accuracy());
    CHECK(result.value().segments.accuracy() > 2.0 / 8);
  }

  const std::filesystem::path empty = motiondb::test::temp_dir("evaluation") / "empty.db";
  const motiondb::Store nothing = motiondb::Store::open(empty).value();
  const auto none =
      motiondb::load_evaluation_data(nothing, FeatureSet::kPaper69, Scheme::kFivePhase);
  REQUIRE_FALSE(none.ok());
  CHECK(none.error().code() == motiondb::ErrorCode::kNotFound);
}

TEST_CASE("evaluate_store: every configuration on its data set, the grid, estimates, rows",
          "[evaluation]") {
  const std::filesystem::path path = generated_store();
  motiondb::Store store = motiondb::Store::open(path).value();
  motiondb::EvaluationRequest request;
  request.base = small_spec(true, false);
  request.configurations = {{"paper", small_spec(true, false)},
                            motiondb::standard_configuration("jorg2012", request.base).value(),
                            motiondb::standard_configuration("euclidean", request.base).value()};
  request.options.protocol = Protocol::kTakeFolds;
  request.options.folds = 2;
  request.options.threads = 2;
  request.grid_axis = motiondb::GridAxis::kHidden;
  request.grid_values = {8};
  std::vector<std::string> started;
  int results = 0;
  int folds_done = 0;
  motiondb::EvaluationCallbacks callbacks;
  callbacks.on_start = [&](const motiondb::EvaluationStep& step) {
    started.push_back(step.configuration + (step.grid_value ? " grid" : ""));
    CHECK(step.folds == 2);
  };
  callbacks.on_fold = [&](int, int total) {
    CHECK(total == 2);
    ++folds_done;
  };
  callbacks.on_result = [&](const motiondb::EvaluationStep&, const ConfigurationResult&) {
    ++results;
  };
  const auto run = motiondb::evaluate_store(store, request, callbacks);
  INFO((run.ok() ? std::string() : run.error().to_string()));
  REQUIRE(run.ok());
  const motiondb::EvaluationReport& report = run.value().report;
  CHECK(started == std::vector<std::string>{"paper", "jorg2012", "euclidean", "paper grid"});
  CHECK(results == 4);
  CHECK(folds_done == 8);
  REQUIRE(report.configurations.size() == 3);
  CHECK(report.configurations[1].name == "jorg2012");
  CHECK(report.store == path.string());
  CHECK(report.folds == 2);
  REQUIRE(report.grid.has_value());
  CHECK(report.grid->values == std::vector<double>{8});
  REQUIRE(report.grid->results.size() == 1);
  CHECK(report.grid->results[0].spec.rbm.hidden == 8);
  // One data set per feature set and scheme: the 69 on five phases (paper and euclidean share
  // it) and Jörg's wrist features on two phases.
  REQUIRE(report.data.size() == 2);
  CHECK(run.value().data_sets.size() == 2);
  CHECK(run.value().data_of.at("paper") == run.value().data_of.at("euclidean"));

  const std::string tsv = motiondb::run_estimates_tsv(run.value());
  int rows = 1;
  for (const ConfigurationResult& r : report.configurations) {
    rows += static_cast<int>(r.estimated.size());
  }
  CHECK(static_cast<int>(std::count(tsv.begin(), tsv.end(), '\n')) == rows);

  REQUIRE(motiondb::record_evaluation(store, report).ok());
  const std::string dump = store.dump().value();
  std::istringstream lines(dump.substr(dump.find("table evaluation\n")));
  std::string line;
  std::getline(lines, line);
  int recorded = 0;
  while (std::getline(lines, line) && line.rfind("  ", 0) == 0) ++recorded;
  CHECK(recorded == 4);  // 3 configurations and 1 grid point
}

TEST_CASE("check_evaluation_request and fold_count", "[evaluation]") {
  motiondb::EvaluationRequest request;
  CHECK_FALSE(motiondb::check_evaluation_request(request).ok());  // no configurations
  request.configurations = {{"euclidean", small_spec(false, false)}};
  CHECK(motiondb::check_evaluation_request(request).ok());
  request.grid_axis = motiondb::GridAxis::kHidden;
  request.grid_values = {8};
  const motiondb::Status no_rbm = motiondb::check_evaluation_request(request);
  REQUIRE_FALSE(no_rbm.ok());
  CHECK_THAT(no_rbm.error().what(), Contains("must use the RBM"));
  request.configurations = {{"paper", small_spec(true, false)}};
  CHECK(motiondb::check_evaluation_request(request).ok());
  request.grid_values = {0};
  CHECK_FALSE(motiondb::check_evaluation_request(request).ok());  // hidden 0

  const EvaluationData data = synthetic(2, 3, 4, 3, 1.0, 5);
  EvaluationOptions options;
  CHECK(motiondb::fold_count(data, options).value() == 6);  // loto: one per take
  options.protocol = Protocol::kTakeFolds;
  options.folds = 3;
  CHECK(motiondb::fold_count(data, options).value() == 3);
  options.folds = 7;
  CHECK_FALSE(motiondb::fold_count(data, options).ok());
}

TEST_CASE("Bandai gestures: Jörg's wrist features beat the majority class under loto",
          "[evaluation][realdata]") {
  const std::filesystem::path dir = motiondb::test::data_dir() / "bandai1_gestures";
  REQUIRE(std::filesystem::is_directory(dir));
  const std::filesystem::path path = motiondb::test::temp_dir("evaluation") / "bandai1.db";
  motiondb::Store store = motiondb::Store::open(path).value();
  motiondb::ImportOptions options;
  options.label_pattern =
      motiondb::LabelPattern::compile(R"(^dataset-\d+_(.+?)_[^_]+_\d+\.bvh$)").value();
  options.after_insert = motiondb::segmenting_hook({});
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() == ".bvh") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  motiondb::ImportSession session;
  const motiondb::ImportReport imported = motiondb::import_files(store, files, options, &session);
  REQUIRE(imported.failed == 0);
  // A constant estimate of the most frequent gesture scores the majority rate of the data
  // (bandai1: 29.8% of the five-phase segments), not 1/labels (16.7%): that is the rate to beat.
  // The 69 arm features alone (euclidean) do not beat it on bandai1 (27.9%, doc/evaluation.md) and
  // are not claimed to.
  const auto configuration = motiondb::standard_configuration("jorg2012", ModelSpec{});
  REQUIRE(configuration.ok());
  const auto data = motiondb::load_evaluation_data(store, configuration.value().spec.feature_set,
                                                   configuration.value().spec.scheme);
  REQUIRE(data.ok());
  CHECK(data.value().takes() == static_cast<int>(files.size()));
  std::map<int, int> segments_of_label, takes_of_label;
  std::map<std::int64_t, int> label_of_take;
  for (int r = 0; r < data.value().rows(); ++r) {
    const auto i = static_cast<size_t>(r);
    ++segments_of_label[data.value().labels[i]];
    label_of_take[data.value().take_ids[i]] = data.value().labels[i];  // one label per file
  }
  for (const auto& [take, label] : label_of_take) ++takes_of_label[label];
  const auto most = [](const std::map<int, int>& counts) {
    int best = 0;
    for (const auto& [label, count] : counts) best = std::max(best, count);
    return best;
  };
  const double segment_majority =
      most(segments_of_label) / static_cast<double>(data.value().rows());
  const double take_majority = most(takes_of_label) / static_cast<double>(label_of_take.size());
  EvaluationOptions evaluation;
  evaluation.threads = 2;
  const auto result = motiondb::evaluate_configuration(data.value(), configuration.value().name,
                                                       configuration.value().spec, evaluation);
  REQUIRE(result.ok());
  INFO("segments " << result.value().segments.accuracy() << " (majority " << segment_majority
                   << "), takes " << result.value().takes.accuracy() << " (majority "
                   << take_majority << ")");
  CHECK(result.value().segments.accuracy() > segment_majority);
  CHECK(result.value().takes.accuracy() > take_majority);
}
