// Group protocols (leave-one-style-out), the training rows each fold sees, and the learned
// default against equal weights on data where the informative features are few.
#include <Eigen/Core>
#include <catch2/catch.hpp>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "motiondb/eval/evaluation.h"
#include "motiondb/model.h"

namespace {

using Catch::Matchers::Contains;
using motiondb::EvaluationData;
using motiondb::EvaluationOptions;
using motiondb::ModelSpec;
using motiondb::Phase;
using motiondb::Protocol;

// gestures x styles x takes_per_style takes named "dataset-1_g<G>_<style>_00<T>", each with
// `segments` rows over phases P1..P3 and both hands. Column 0 separates the gestures; the other
// `noise` columns are noise, plus a per-style offset in column 1 (what a style shares).
EvaluationData styled(int gestures, int styles, int takes_per_style, int segments, int noise,
                      std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const std::vector<std::string> style_names = {"active", "calm", "happy", "sad", "old"};
  EvaluationData data;
  for (int g = 0; g < gestures; ++g) data.label_names.push_back("g" + std::to_string(g));
  std::vector<Eigen::VectorXd> rows;
  std::int64_t id = 1, take = 1;
  for (int g = 0; g < gestures; ++g) {
    for (int s = 0; s < styles; ++s) {
      for (int t = 0; t < takes_per_style; ++t, ++take) {
        const std::string name = "dataset-1_g" + std::to_string(g) + "_" +
                                 style_names[static_cast<size_t>(s)] + "_00" + std::to_string(t);
        for (int k = 0; k < segments; ++k) {
          Eigen::VectorXd row(1 + noise);
          row(0) = 3.0 * g + 0.4 * normal(rng);
          for (int d = 1; d <= noise; ++d) row(d) = 4.0 * normal(rng);
          row(1) += 5.0 * s;
          rows.push_back(row);
          data.segment_ids.push_back(id++);
          data.take_ids.push_back(take);
          data.take_names.push_back(name);
          data.phases.push_back(static_cast<Phase>(1 + k % 3));
          data.hands.push_back(k % 2 == 0 ? motiondb::Side::kLeft : motiondb::Side::kRight);
          data.labels.push_back(g);
        }
      }
    }
  }
  data.features.resize(static_cast<Eigen::Index>(rows.size()), 1 + noise);
  for (size_t r = 0; r < rows.size(); ++r) {
    data.features.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
  }
  return data;
}

const char* kStylePattern = "_([a-z]+)_[0-9]+$";

ModelSpec small_default() {
  ModelSpec spec;
  spec.feature_set = motiondb::FeatureSet::kPaper69;  // the data's columns are what counts
  spec.use_rbm = false;
  spec.rbm_inputs = false;
  spec.c_grid = {1e-3, 1e-1};
  spec.k_grid = {1, 3};
  return spec;
}

}  // namespace

TEST_CASE("row_groups takes the first capture group of the take name", "[evaluation]") {
  const EvaluationData data = styled(2, 3, 2, 6, 2, 1);
  std::vector<std::string> names;
  auto groups = motiondb::row_groups(data, kStylePattern, &names);
  REQUIRE(groups.ok());
  CHECK(names == std::vector<std::string>{"active", "calm", "happy"});
  for (int r = 0; r < data.rows(); ++r) {
    const std::string& take = data.take_names[static_cast<size_t>(r)];
    CHECK_THAT(take, Contains(names[static_cast<size_t>(groups.value()[static_cast<size_t>(r)])]));
  }
  auto no_group = motiondb::row_groups(data, "_[a-z]+_");
  REQUIRE_FALSE(no_group.ok());
  CHECK_THAT(no_group.error().what(), Contains("capture group"));
  auto no_match = motiondb::row_groups(data, "^take_([0-9]+)$");
  REQUIRE_FALSE(no_match.ok());
  CHECK_THAT(no_match.error().what(), Contains("dataset-1_g0_active_000"));
  CHECK_FALSE(motiondb::row_groups(data, "([a-z").ok());
}

TEST_CASE("the groups protocol holds out one whole group per fold", "[evaluation]") {
  const EvaluationData data = styled(2, 3, 2, 6, 2, 2);
  auto groups = motiondb::row_groups(data, kStylePattern);
  REQUIRE(groups.ok());
  auto folds = motiondb::make_folds(data, Protocol::kGroups, 0, groups.value());
  REQUIRE(folds.ok());
  REQUIRE(folds.value().size() == 3);
  std::set<int> seen;
  for (const auto& fold : folds.value()) {
    std::set<int> fold_groups;
    for (int r : fold) {
      fold_groups.insert(groups.value()[static_cast<size_t>(r)]);
      CHECK(seen.insert(r).second);
    }
    CHECK(fold_groups.size() == 1);
  }
  CHECK(static_cast<int>(seen.size()) == data.rows());
  CHECK_FALSE(motiondb::make_folds(data, Protocol::kGroups, 0, {}).ok());
  const std::vector<int> one(static_cast<size_t>(data.rows()), 0);
  CHECK_FALSE(motiondb::make_folds(data, Protocol::kGroups, 0, one).ok());
  CHECK(motiondb::parse_protocol("groups").value() == Protocol::kGroups);
  CHECK(std::string(motiondb::protocol_name(Protocol::kGroups)) == "groups");
}

TEST_CASE("no fold trains on a held-out row, under every protocol and configuration",
          "[evaluation]") {
  const EvaluationData data = styled(2, 3, 2, 6, 2, 3);
  for (const Protocol protocol :
       {Protocol::kLeaveOneTakeOut, Protocol::kTakeFolds, Protocol::kGroups}) {
    EvaluationOptions options;
    options.protocol = protocol;
    options.folds = protocol == Protocol::kTakeFolds ? 3 : 0;
    options.group_pattern = protocol == Protocol::kGroups ? kStylePattern : "";
    options.threads = 2;
    auto groups = motiondb::row_groups(data, kStylePattern);
    REQUIRE(groups.ok());
    auto folds =
        motiondb::make_folds(data, protocol, options.folds,
                             protocol == Protocol::kGroups ? groups.value() : std::vector<int>{});
    REQUIRE(folds.ok());
    std::mutex mutex;
    std::vector<std::vector<int>> seen(folds.value().size());
    options.on_train = [&](const motiondb::FoldTraining& fold) {
      std::lock_guard<std::mutex> lock(mutex);
      seen[static_cast<size_t>(fold.fold)] = fold.training_rows;
      // The groups and hands the inner folds and triplets use are the training rows' own.
      REQUIRE(fold.training.groups.size() == fold.training_rows.size());
      REQUIRE(fold.training.partitions.size() == fold.training_rows.size());
    };
    auto result = motiondb::evaluate_configuration(data, "full", small_default(), options);
    REQUIRE(result.ok());
    for (size_t f = 0; f < folds.value().size(); ++f) {
      INFO("protocol " << motiondb::protocol_name(protocol) << " fold " << f);
      const std::set<int> held(folds.value()[f].begin(), folds.value()[f].end());
      REQUIRE(static_cast<int>(seen[f].size() + held.size()) == data.rows());
      for (int r : seen[f]) CHECK(held.count(r) == 0);
    }
  }
}

TEST_CASE("the learned default beats equal weights where few features carry the gesture",
          "[evaluation]") {
  // Four styles: each training part has three, so the inner folds (one style held out) still
  // train on two and target neighbours from another style exist.
  const EvaluationData data = styled(3, 4, 2, 12, 6, 4);
  EvaluationOptions options;
  options.protocol = Protocol::kGroups;
  options.group_pattern = kStylePattern;
  options.threads = 2;
  ModelSpec equal = small_default();
  equal.learn_weights = false;
  auto euclidean = motiondb::evaluate_configuration(data, "euclidean", equal, options);
  auto learned = motiondb::evaluate_configuration(data, "full", small_default(), options);
  REQUIRE(euclidean.ok());
  REQUIRE(learned.ok());
  CHECK(learned.value().segments.accuracy() > euclidean.value().segments.accuracy() + 0.1);
  CHECK(learned.value().group_pattern == kStylePattern);
  CHECK(learned.value().match_hand);
  // One choice per fold and phase, each from the grids (or the prior).
  CHECK(learned.value().metric_choices.size() == 4 * 3);
  for (const auto& choice : learned.value().metric_choices) {
    CHECK((choice.c == 0.0 || choice.c == 1e-3 || choice.c == 1e-1));
    CHECK((choice.targets == 1 || choice.targets == 3));
  }
}
