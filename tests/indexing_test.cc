// indexing.h end to end on a small generated store: training a model of the store (labels or
// finger motion, or one copied from another store), the store's model tables, building, replacing
// and loading the indices (stale when the store changes, retried when an index run finishes
// meanwhile), and the query that checks them against brute force. Queries: query_test.cc.
#include "motiondb/indexing.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <map>

#include "motiondb/analysis.h"
#include "motiondb/bvh.h"
#include "motiondb/eval/generator.h"
#include "motiondb/finger_motion.h"
#include "motiondb/import.h"
#include "motiondb/query.h"
#include "test_util.h"

namespace motiondb {
namespace {

// finger_candidates: per hand, the segments with matches, candidates in rank order.
void check_finger_candidates(const QueryResult& result) {
  const auto candidates = finger_candidates(result);
  size_t with_matches = 0;
  for (const QuerySegment& s : result.segments) with_matches += s.matches.empty() ? 0 : 1;
  CHECK(candidates[0].size() + candidates[1].size() == with_matches);
  for (int hand = 0; hand < 2; ++hand) {
    for (const QuerySegmentMatches& m : candidates[static_cast<size_t>(hand)]) {
      CHECK(static_cast<int>(m.segment.hand) == hand);
      const auto same =
          std::find_if(result.segments.begin(), result.segments.end(), [&](const QuerySegment& s) {
            return s.segment.hand == m.segment.hand &&
                   s.segment.first_frame == m.segment.first_frame;
          });
      REQUIRE(same != result.segments.end());
      REQUIRE(m.candidates.size() == same->matches.size());
      for (size_t i = 0; i < m.candidates.size(); ++i) {
        CHECK(m.candidates[i].take_id == same->matches[i].take_id);
        CHECK(m.candidates[i].first_frame == same->matches[i].first_frame);
        CHECK(m.candidates[i].distance == same->matches[i].distance);
      }
    }
  }
}

TEST_CASE("index, load and query a store: exact equals brute force, stale after a change",
          "[indexing][query]") {
  test::GeneratedStore g = test::generated_store(2, true);
  TrainOptions train;
  train.spec = test::quick_spec();
  const Result<std::int64_t> model = train_store_model(g.store, train);
  REQUIRE(model.ok());
  CHECK(g.store.latest_model().value() == model.value());
  const ModelRecord record = g.store.get_model(model.value()).value();
  CHECK(record.provenance.source == "labels");
  // The stored model equals the trained one in what it computes: training again on the same
  // rows with the same spec (seeded: the same model) gives the parameters and embeddings that the
  // store gives back.
  const Model loaded_model = g.store.load_model(model.value()).value();
  CHECK(loaded_model.spec().to_string() == train.spec.to_string());
  const StoreTrainingSet training = store_training_set(g.store, train).value();
  const Model trained = Model::train(training.data, train.spec).value();
  CHECK(record.provenance.training_set_sha256 == training.data.sha256());
  CHECK(loaded_model.mean() == trained.mean());
  CHECK(loaded_model.stddev() == trained.stddev());
  REQUIRE(loaded_model.rbm().has_value());
  REQUIRE(trained.rbm().has_value());
  CHECK(loaded_model.rbm()->parameters().weights == trained.rbm()->parameters().weights);
  CHECK(loaded_model.rbm()->parameters().visible_bias == trained.rbm()->parameters().visible_bias);
  CHECK(loaded_model.rbm()->parameters().hidden_bias == trained.rbm()->parameters().hidden_bias);
  REQUIRE(loaded_model.metrics().size() == trained.metrics().size());
  REQUIRE_FALSE(trained.metrics().empty());
  for (const auto& [phase, metric] : trained.metrics()) {
    INFO(phase_name(phase));
    REQUIRE(loaded_model.has_metric(phase));
    CHECK(loaded_model.metrics().at(phase).weights == metric.weights);
    const Eigen::MatrixXd stored_embedding =
        loaded_model.embed(training.data.features, phase).value();
    const Eigen::MatrixXd trained_embedding = trained.embed(training.data.features, phase).value();
    CHECK(stored_embedding.rows() == training.data.features.rows());
    CHECK((stored_embedding - trained_embedding).cwiseAbs().maxCoeff() <= 1e-12);
  }

  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  const std::filesystem::path dir = default_index_dir(g.path);
  const Result<std::vector<BuiltIndex>> built =
      build_store_indices(g.store, model.value(), dir, build);
  REQUIRE(built.ok());
  REQUIRE_FALSE(built.value().empty());
  const Result<LoadedIndices> indices = load_store_indices(g.store);
  REQUIRE(indices.ok());

  // Query with a stored take: each of its segments finds itself first, at distance ~0.
  const GeneratedTake& take = g.takes[3];
  const HandRig rig = find_hand_rig(take.motion.skeleton).value();
  QueryOptions options;
  options.k = 4;
  const Result<QueryResult> result =
      query_motion(g.store, indices.value(), take.motion, rig, options);
  REQUIRE(result.ok());
  REQUIRE_FALSE(result.value().segments.empty());
  CHECK(result.value().gesture_vote == std::optional<std::string>(take.gesture));
  int self_matches = 0;
  for (const QuerySegment& s : result.value().segments) {
    if (s.matches.empty()) continue;
    CHECK(s.matches.size() <= 4u);
    for (size_t i = 1; i < s.matches.size(); ++i)
      CHECK(s.matches[i - 1].distance <= s.matches[i].distance);
    if (s.matches[0].take == take.name && s.matches[0].first_frame == s.segment.first_frame) {
      ++self_matches;
      CHECK(s.matches[0].distance < 1e-3);
    }
  }
  CHECK(self_matches > 0);
  check_finger_candidates(result.value());
  // Index search == brute force for every segment.
  QueryOptions exact = options;
  exact.exact = true;
  const QueryResult brute = query_motion(g.store, indices.value(), take.motion, rig, exact).value();
  REQUIRE(brute.segments.size() == result.value().segments.size());
  for (size_t i = 0; i < brute.segments.size(); ++i) {
    REQUIRE(brute.segments[i].matches.size() == result.value().segments[i].matches.size());
    for (size_t m = 0; m < brute.segments[i].matches.size(); ++m) {
      CHECK(brute.segments[i].matches[m].segment_id ==
            result.value().segments[i].matches[m].segment_id);
    }
  }
  // Re-segmenting changes the segments: the indices are stale and say what to run.
  SegmentationOptions coarser;
  coarser.min_segment_seconds = 0.5;
  REQUIRE(resegment_store(g.store, coarser).ok());
  const Result<LoadedIndices> stale = load_store_indices(g.store);
  REQUIRE_FALSE(stale.ok());
  CHECK(stale.error().code() == ErrorCode::kStale);
  CHECK_THAT(stale.error().to_string(), Catch::Contains("motiondb index --db"));
}

TEST_CASE("a new model's indices replace the old set only once complete", "[indexing]") {
  test::GeneratedStore g = test::generated_store(1, true);
  TrainOptions train;
  train.spec = test::quick_spec();
  train.spec.use_rbm = false;
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  const std::filesystem::path dir = default_index_dir(g.path);
  const std::int64_t first = train_store_model(g.store, train).value();
  REQUIRE(build_store_indices(g.store, first, dir, build).ok());
  const auto files_of = [&](std::int64_t model) {
    int count = 0;
    const std::string prefix = "model_" + std::to_string(model) + "_phase_";
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      count += entry.path().filename().string().rfind(prefix, 0) == 0 ? 1 : 0;
    }
    return count;
  };
  CHECK(index_file_stem(first, Phase::kP2) == "model_" + std::to_string(first) + "_phase_P2");
  CHECK(files_of(first) >= 2);

  // A newer model without indices (a killed or --train-only run): the old set answers, noted.
  train.spec.rbm.seed = 2;
  train.spec.triplets.seed = 2;
  const std::int64_t second = train_store_model(g.store, train).value();
  Result<LoadedIndices> loaded = load_store_indices(g.store);
  REQUIRE(loaded.ok());
  CHECK(loaded.value().model_id == first);
  CHECK_THAT(loaded.value().note,
             Catch::Contains("model " + std::to_string(second) + ", the newest, has no indices"));
  // Asking for the new model by id still refuses.
  CHECK_FALSE(load_store_indices(g.store, second).ok());

  // Once the second set is built it replaces the first: rows and files.
  REQUIRE(build_store_indices(g.store, second, dir, build).ok());
  loaded = load_store_indices(g.store);
  REQUIRE(loaded.ok());
  CHECK(loaded.value().model_id == second);
  CHECK(loaded.value().note.empty());
  CHECK(g.store.indexed_models().value() == std::vector<std::int64_t>{second});
  CHECK(files_of(first) == 0);
  CHECK(files_of(second) >= 2);
  // Issue 24: the older model went with its set (it could never answer again).
  CHECK(g.store.get_model(first).error().code() == ErrorCode::kNotFound);
  // A leftover of an interrupted build of another model is removed too; foreign files stay.
  std::ofstream(dir / "model_99_phase_P1.mdbidx.tmp") << "half";
  std::ofstream(dir / "notes.txt") << "mine";
  REQUIRE(build_store_indices(g.store, second, dir, build).ok());
  CHECK_FALSE(std::filesystem::exists(dir / "model_99_phase_P1.mdbidx.tmp"));
  CHECK(std::filesystem::exists(dir / "notes.txt"));
  CHECK(load_store_indices(g.store).ok());

  // Store::replace_phase_indices directly: returns the rows it drops; refuses mixed sets.
  const std::vector<PhaseIndexRecord> current = g.store.list_phase_indices(second).value();
  REQUIRE(current.size() >= 2);
  std::vector<PhaseIndexRecord> wrong_model = current;
  wrong_model[0].model_id = first;
  CHECK(g.store.replace_phase_indices(second, wrong_model).error().code() ==
        ErrorCode::kInvalidInput);
  std::vector<PhaseIndexRecord> twice = current;
  twice[1].phase = twice[0].phase;
  CHECK(g.store.replace_phase_indices(second, twice).error().code() == ErrorCode::kInvalidInput);
  CHECK(g.store.list_phase_indices(second).value().size() == current.size());  // unchanged
  train.spec.triplets.seed = 3;
  const std::int64_t third = train_store_model(g.store, train).value();
  std::vector<PhaseIndexRecord> for_third = current;
  for (PhaseIndexRecord& r : for_third) r.model_id = third;
  const auto dropped = g.store.replace_phase_indices(third, for_third);
  REQUIRE(dropped.ok());
  CHECK(dropped.value().size() == current.size());
  for (const PhaseIndexRecord& r : dropped.value()) CHECK(r.model_id == second);
  CHECK(g.store.indexed_models().value() == std::vector<std::int64_t>{third});
  CHECK(g.store.replace_phase_indices(second, {}).value().size() == current.size());
  CHECK(g.store.indexed_models().value().empty());
}

TEST_CASE("unlabelled stores learn from finger motion, models transfer between stores",
          "[indexing]") {
  test::GeneratedStore unlabelled = test::generated_store(1, false);
  TrainOptions train;
  train.spec = test::quick_spec();
  const Result<StoreTrainingSet> set = store_training_set(unlabelled.store, train);
  REQUIRE(set.ok());
  CHECK(set.value().source == "finger_motion");
  train.triplets = TripletSource::kLabels;
  CHECK_FALSE(store_training_set(unlabelled.store, train).ok());

  test::GeneratedStore labelled = test::generated_store(1, true);
  train.triplets = TripletSource::kAuto;
  const std::int64_t model = train_store_model(labelled.store, train).value();
  const Result<std::int64_t> copied = transfer_model(unlabelled.store, labelled.store, model);
  REQUIRE(copied.ok());
  const ModelRecord record = unlabelled.store.get_model(copied.value()).value();
  CHECK(record.provenance.source == "transferred");
  CHECK(record.rbm_sha256 == labelled.store.get_model(model).value().rbm_sha256);
  CHECK(load_store_indices(unlabelled.store).error().code() == ErrorCode::kNotFound);

  // The default spec on an unlabelled store: finger-motion triplets with the finger-motion preset.
  TrainOptions defaults;
  defaults.spec = ModelSpec{};
  defaults.spec.rbm.hidden = 8;
  defaults.spec.rbm.epochs = 2;
  const ModelSpec expected = apply_model_preset(defaults.spec, "finger-motion").value();
  CHECK(expected.feature_set == FeatureSet::kPaper69);
  CHECK(expected.triplet_rule == TripletRule::kUniform);
  CHECK(expected.prior == WeightPrior::kZero);
  CHECK_FALSE(expected.rbm_inputs);
  CHECK_FALSE(expected.same_hand);
  CHECK(expected.inner_folds == 0);
  CHECK(expected.rbm.hidden == 8);
  const std::int64_t finger_model = train_store_model(unlabelled.store, defaults).value();
  const ModelRecord finger_record = unlabelled.store.get_model(finger_model).value();
  CHECK(finger_record.provenance.source == "finger_motion");
  CHECK(finger_record.spec == expected.to_string());
}

TEST_CASE("list_phase_segment_ids gives list_segment_ids' ids without the feature rows",
          "[indexing][store]") {
  test::GeneratedStore g = test::generated_store(1, true);
  for (const Phase phase : {Phase::kP1, Phase::kP2, Phase::kP3, Phase::kP4, Phase::kP5}) {
    INFO(phase_name(phase));
    const std::vector<std::int64_t> ids =
        g.store.list_phase_segment_ids(Scheme::kFivePhase, phase).value();
    CHECK(ids == g.store.list_segment_ids(Scheme::kFivePhase, phase).value());
    CHECK(std::is_sorted(ids.begin(), ids.end()));
  }
  CHECK(g.store.list_phase_segment_ids(Scheme::kTwoPhase, Phase::kP1).value().empty());
}

TEST_CASE("a load racing a finishing motiondb index retries once on the new set",
          "[indexing][concurrency]") {
  test::GeneratedStore g = test::generated_store(1, true);
  TrainOptions train;
  train.spec = test::quick_spec();
  train.spec.use_rbm = false;
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  const std::filesystem::path dir = default_index_dir(g.path);
  const std::int64_t first = train_store_model(g.store, train).value();
  REQUIRE(build_store_indices(g.store, first, dir, build).ok());
  train.spec.triplets.seed = 2;
  const std::int64_t second = train_store_model(g.store, train).value();
  Store reader = Store::open(g.path, StoreOptions::existing_read_only()).value();
  int finished = 0;
  // The rows name the first model's files; the second model's set replaces them (and deletes
  // those files) before any is opened.
  const Result<LoadedIndices> loaded = load_store_indices(reader, std::nullopt, [&] {
    REQUIRE(build_store_indices(g.store, second, dir, build).ok());
    ++finished;
  });
  REQUIRE(loaded.ok());
  CHECK(finished == 1);
  CHECK(loaded.value().model_id == second);
  CHECK(loaded.value().note.empty());

  // Only once: files that stay missing are the store's real state.
  for (const PhaseIndexRecord& r : g.store.list_phase_indices(second).value()) {
    std::filesystem::remove(r.header_path);
  }
  const Result<LoadedIndices> missing = load_store_indices(reader);
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
}

}  // namespace
}  // namespace motiondb

namespace motiondb {
namespace {

TEST_CASE("instance calibration rows: round trip, checks, gone with their model", "[indexing]") {
  test::GeneratedStore g = test::generated_store(1, true);
  TrainOptions train;
  train.spec = test::quick_spec();
  const std::int64_t first = train_store_model(g.store, train).value();
  CHECK(g.store.get_instance_calibration(first).value() == std::nullopt);
  InstanceCalibration c;
  c.takes_queried = 7;
  c.instances = 12;
  c.median_cost = 0.25;
  REQUIRE(g.store.put_instance_calibration(first, c).ok());
  std::optional<InstanceCalibration> read = g.store.get_instance_calibration(first).value();
  REQUIRE(read.has_value());
  CHECK(read->takes_queried == 7);
  CHECK(read->instances == 12);
  CHECK(read->median_cost == 0.25);
  // A second put replaces the first; none found is a valid calibration (no median).
  const InstanceCalibration none{3, 0, std::nullopt};
  REQUIRE(g.store.put_instance_calibration(first, none).ok());
  read = g.store.get_instance_calibration(first).value();
  REQUIRE(read.has_value());
  CHECK(read->instances == 0);
  CHECK_FALSE(read->median_cost.has_value());

  for (const InstanceCalibration& bad :
       {InstanceCalibration{1, 2, std::nullopt}, InstanceCalibration{1, 0, 0.5},
        InstanceCalibration{1, 2, 0.0}, InstanceCalibration{-1, 2, 0.5}}) {
    const Status refused = g.store.put_instance_calibration(first, bad);
    REQUIRE_FALSE(refused.ok());
    CHECK(refused.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(refused.error().to_string(), Catch::Contains("instance_calibration"));
  }
  CHECK_FALSE(g.store.put_instance_calibration(first + 100, c).ok());  // no such model

  // When the model goes (a newer one's indices replace its own), its calibration goes with it.
  train.spec.rbm.seed = 2;
  const std::int64_t second = train_store_model(g.store, train).value();
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  REQUIRE(build_store_indices(g.store, second, default_index_dir(g.path), build).ok());
  CHECK(g.store.get_instance_calibration(first).value() == std::nullopt);
}

}  // namespace
}  // namespace motiondb
