// The stages after segmentation, end to end on a small generated store: model training (model.h),
// finger-motion triplets (finger_motion.h), the store's model tables, index building and loading
// (indexing.h) and queries (query.h).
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

ModelSpec small_spec() {
  ModelSpec spec = test::simple_spec();
  spec.rbm.hidden = 16;
  spec.rbm.epochs = 5;
  spec.triplets.max_triplets = 2000;
  spec.metric.max_iterations = 200;
  return spec;
}

TEST_CASE("ModelSpec round-trips through text", "[model]") {
  ModelSpec spec = small_spec();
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
    ModelSpec spec = small_spec();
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
  CHECK_FALSE(Model::train(empty, small_spec()).ok());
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

TEST_CASE("finger triplets order segments by finger motion", "[model]") {
  std::vector<Eigen::VectorXd> descriptors;
  for (int i = 0; i < 30; ++i) descriptors.push_back(Eigen::VectorXd::Constant(3, i * 1.0));
  descriptors.push_back(Eigen::VectorXd());  // no fingers: in no triplet
  const std::vector<Triplet> triplets = finger_triplets(descriptors, FingerTripletOptions());
  REQUIRE_FALSE(triplets.empty());
  for (const Triplet& t : triplets) {
    CHECK(std::abs(t.f - t.r) < std::abs(t.g - t.r));
    CHECK(t.r != 30);
    CHECK(t.f != 30);
    CHECK(t.g != 30);
  }
  CHECK(finger_triplets(descriptors, FingerTripletOptions()) == triplets);  // deterministic
}

TEST_CASE("finger_descriptor samples the hand's finger rotations", "[model]") {
  const Skeleton skeleton = test::test_skeleton();
  const Motion motion = test::random_motion(skeleton, 40, 3);
  const HandRig rig = find_hand_rig(skeleton).value();
  const Result<Eigen::VectorXd> d = finger_descriptor(motion, rig, Side::kRight, 5, 30, 4);
  REQUIRE(d.ok());
  CHECK(d.value().size() ==
        4 * 3 * static_cast<Eigen::Index>(rig.arm(Side::kRight).finger_joints().size()));
  CHECK_FALSE(finger_descriptor(motion, rig, Side::kRight, 5, 40, 4).ok());
  HandRig no_fingers = rig;
  for (auto& chain : no_fingers.arms[1].fingers) chain.clear();
  CHECK(finger_descriptor(motion, no_fingers, Side::kRight, 0, 10).error().code() ==
        ErrorCode::kNotFound);
}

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
  train.spec = small_spec();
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
  train.spec = small_spec();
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
  std::vector<PhaseIndexRecord> for_first = current;
  for (PhaseIndexRecord& r : for_first) r.model_id = first;
  const auto dropped = g.store.replace_phase_indices(first, for_first);
  REQUIRE(dropped.ok());
  CHECK(dropped.value().size() == current.size());
  for (const PhaseIndexRecord& r : dropped.value()) CHECK(r.model_id == second);
  CHECK(g.store.indexed_models().value() == std::vector<std::int64_t>{first});
  CHECK(g.store.replace_phase_indices(second, {}).value().size() == current.size());
  CHECK(g.store.indexed_models().value().empty());
}

TEST_CASE("unlabelled stores learn from finger motion, models transfer between stores",
          "[indexing]") {
  test::GeneratedStore unlabelled = test::generated_store(1, false);
  TrainOptions train;
  train.spec = small_spec();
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

TEST_CASE("same-hand models match only segments of the query's hand, and --match overrides it",
          "[indexing][query]") {
  test::GeneratedStore g = test::generated_store(1, true);
  TrainOptions train;
  train.spec = ModelSpec{};
  train.spec.rbm.hidden = 8;
  train.spec.rbm.epochs = 3;
  train.spec.c_grid = {1e-3};
  train.spec.k_grid = {1};
  const Result<std::int64_t> model = train_store_model(g.store, train);
  REQUIRE(model.ok());
  const Model loaded = g.store.load_model(model.value()).value();
  CHECK(loaded.spec().same_hand);
  CHECK(loaded.spec().feature_set == FeatureSet::kExtended);
  CHECK(loaded.output_dimension() == 133 + 8);
  // k and the selection survive the store.
  for (const auto& [phase, metric] : loaded.metrics()) {
    CHECK(metric.targets == 1);
    CHECK_THAT(metric.selection, Catch::Contains("inner-cv"));
  }
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  REQUIRE(build_store_indices(g.store, model.value(), default_index_dir(g.path), build).ok());
  const LoadedIndices indices = load_store_indices(g.store).value();
  const GeneratedTake& take = g.takes[2];
  const HandRig rig = find_hand_rig(take.motion.skeleton).value();
  QueryOptions options;
  options.k = 6;
  const QueryResult same = query_motion(g.store, indices, take.motion, rig, options).value();
  int matches = 0;
  for (const QuerySegment& s : same.segments) {
    for (const QueryMatch& m : s.matches) {
      CHECK(m.hand == s.segment.hand);
      ++matches;
    }
    if (!s.matches.empty()) CHECK(s.matches.size() == 6u);
  }
  CHECK(matches > 0);
  options.hand_match = QueryOptions::HandMatch::kAny;
  const QueryResult any = query_motion(g.store, indices, take.motion, rig, options).value();
  REQUIRE(any.segments.size() == same.segments.size());
  bool other_hand = false;
  for (size_t i = 0; i < any.segments.size(); ++i) {
    if (any.segments[i].matches.empty()) continue;
    // The unrestricted nearest is at least as near as the same-hand nearest.
    CHECK(any.segments[i].matches[0].distance <= same.segments[i].matches[0].distance + 1e-6);
    for (const QueryMatch& m : any.segments[i].matches) {
      other_hand = other_hand || m.hand != any.segments[i].segment.hand;
    }
  }
  CHECK(other_hand);  // the generated gestures move both hands alike: some cross over
}

// A generated store with one model's exact indices, and `count` of its takes written as BVH files
// (the inputs of a batch) in <store folder>/in.
struct BatchFixture {
  test::GeneratedStore g;
  std::vector<std::filesystem::path> inputs;
};

BatchFixture batch_fixture(std::size_t count) {
  BatchFixture f{test::generated_store(1, true), {}};
  TrainOptions train;
  train.spec = small_spec();
  train.spec.use_rbm = false;
  const std::int64_t model = train_store_model(f.g.store, train).value();
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  REQUIRE(build_store_indices(f.g.store, model, default_index_dir(f.g.path), build).ok());
  const std::filesystem::path in = f.g.path.parent_path() / "in";
  std::filesystem::create_directories(in);
  for (std::size_t i = 0; i < count; ++i) {
    const GeneratedTake& take = f.g.takes[i];
    f.inputs.push_back(in / (take.name + ".bvh"));
    REQUIRE(save_bvh(take.motion, f.inputs.back()).ok());
  }
  return f;
}

// Runs a batch and returns its items by input position.
std::map<std::size_t, BatchItem> run_batch(const BatchQueryRequest& request,
                                           BatchSummary* summary) {
  std::map<std::size_t, BatchItem> items;
  std::vector<std::size_t> order;  // no Catch assertions on the workers: Catch is not thread-safe
  const Result<BatchSummary> result = query_batch(request, [&](const BatchItem& item) {
    order.push_back(item.input);
    items.emplace(item.input, item);
  });
  REQUIRE(result.ok());
  for (std::size_t i = 0; i < order.size(); ++i) CHECK(order[i] == i);  // in input order
  *summary = result.value();
  return items;
}

TEST_CASE("collect_take_files and batch_output_paths: folders, duplicates, collisions",
          "[query][batch]") {
  const std::filesystem::path dir = test::temp_dir("batch_inputs");
  std::filesystem::create_directories(dir / "takes" / "sub");
  for (const char* name : {"b.bvh", "a.BVH", "c.amc", "notes.txt", "sub/d.bvh"}) {
    std::ofstream(dir / "takes" / name) << "x";
  }
  const auto inputs =
      collect_take_files({dir / "takes", dir / "takes" / "b.bvh", dir / "gone.bvh"});
  REQUIRE(inputs.ok());
  CHECK(inputs.value() ==
        std::vector<std::filesystem::path>{dir / "takes" / "a.BVH", dir / "takes" / "b.bvh",
                                           dir / "takes" / "c.amc", dir / "gone.bvh"});
  std::filesystem::create_directories(dir / "empty");
  CHECK(collect_take_files({dir / "empty"}).error().code() == ErrorCode::kInvalidInput);
  // Issue 24: links that cannot be followed are inputs (they fail, saying why), never skipped.
  std::filesystem::create_directories(dir / "links");
  std::filesystem::create_symlink("loop.bvh", dir / "links" / "loop.bvh");
  std::filesystem::create_symlink("nowhere.bvh", dir / "links" / "dangling.bvh");
  std::filesystem::create_directory_symlink(dir / "takes" / "sub", dir / "links" / "folder.bvh");
  const auto links = collect_take_files({dir / "links"});
  REQUIRE(links.ok());
  CHECK(links.value() == std::vector<std::filesystem::path>{dir / "links" / "dangling.bvh",
                                                            dir / "links" / "loop.bvh"});

  const auto outputs = batch_output_paths(inputs.value(), dir / "out");
  REQUIRE(outputs.ok());
  CHECK(outputs.value()[0] == dir / "out" / "a.bvh");
  CHECK(outputs.value()[2] == dir / "out" / "c.bvh");
  const auto collide = batch_output_paths({dir / "x" / "t.bvh", dir / "y" / "t.amc"}, dir / "out");
  REQUIRE_FALSE(collide.ok());
  CHECK_THAT(collide.error().what(), Catch::Contains("would write it"));
  const auto onto_input = batch_output_paths({dir / "takes" / "b.bvh"}, dir / "takes");
  REQUIRE_FALSE(onto_input.ok());
  CHECK_THAT(onto_input.error().what(), Catch::Contains("would overwrite an input"));
}

TEST_CASE("query_batch answers every good input once, reports bad ones and keeps going",
          "[query][batch]") {
  BatchFixture f = batch_fixture(3);
  const std::filesystem::path bad = f.g.path.parent_path() / "in" / "broken.bvh";
  std::ofstream(bad) << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n";
  const std::filesystem::path out = f.g.path.parent_path() / "out";
  std::filesystem::create_directories(out);
  BatchQueryRequest request;
  request.db = f.g.path;
  request.inputs = {f.inputs[0], bad, f.inputs[1], f.inputs[2]};
  request.outputs = batch_output_paths(request.inputs, out).value();
  request.query.k = 3;
  std::ofstream(request.outputs[2]) << "mine";  // an existing output
  const auto threads = GENERATE(1, 3);
  request.threads = threads;
  INFO("threads " << threads);
  BatchSummary summary;
  std::map<std::size_t, BatchItem> items = run_batch(request, &summary);
  REQUIRE(items.size() == 4);
  CHECK(summary.done == 4);
  CHECK(summary.failed == 2);
  REQUIRE(items[1].error.has_value());
  CHECK_THAT(items[1].error->to_string(), Catch::StartsWith(bad.string() + ":"));
  REQUIRE(items[2].error.has_value());
  CHECK_THAT(items[2].error->to_string(), Catch::Contains("already exists; --force replaces it"));
  CHECK(test::read_file(request.outputs[2]) == "mine");
  CHECK_FALSE(std::filesystem::exists(request.outputs[1]));
  for (const std::size_t i : {std::size_t{0}, std::size_t{3}}) {
    INFO("input " << i);
    REQUIRE_FALSE(items[i].error.has_value());
    CHECK(items[i].output == request.outputs[i]);
    CHECK(read_bvh(items[i].output).ok());
    CHECK(items[i].source_takes > 0);
    // The same answer as one query_motion on the same store.
    const LoadedIndices indices = load_store_indices(f.g.store).value();
    const Motion motion = read_bvh(request.inputs[i]).value();
    const QueryResult single = query_motion(f.g.store, indices, motion,
                                            find_hand_rig(motion.skeleton).value(), request.query)
                                   .value();
    REQUIRE(single.segments.size() == items[i].result.segments.size());
    for (std::size_t s = 0; s < single.segments.size(); ++s) {
      REQUIRE(single.segments[s].matches.size() == items[i].result.segments[s].matches.size());
      for (std::size_t m = 0; m < single.segments[s].matches.size(); ++m) {
        CHECK(single.segments[s].matches[m].segment_id ==
              items[i].result.segments[s].matches[m].segment_id);
      }
    }
  }
  // With force the existing output is replaced; the others are rewritten the same way.
  request.force = true;
  items = run_batch(request, &summary);
  CHECK(summary.failed == 1);
  CHECK_FALSE(items[2].error.has_value());
  CHECK(read_bvh(request.outputs[2]).ok());
  for (const auto& entry : std::filesystem::directory_iterator(out)) {
    CHECK(entry.path().extension() == ".bvh");  // no temporary file left behind
  }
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

TEST_CASE("store_segmentation_options reads the store's settings once for many queries",
          "[query][batch]") {
  test::GeneratedStore g = test::generated_store(1, true);
  SegmentationOptions changed;
  changed.smoothing_seconds *= 2;
  // A settings row no segment uses: the store's settings stay the ones its segments were made with.
  REQUIRE(g.store.insert_segmentation_params(changed.to_string()).ok());
  const SegmentationOptions read = store_segmentation_options(g.store).value();
  CHECK(read.to_string() == SegmentationOptions().to_string());
  TrainOptions train;
  train.spec = small_spec();
  train.spec.use_rbm = false;
  const std::int64_t model = train_store_model(g.store, train).value();
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  REQUIRE(build_store_indices(g.store, model, default_index_dir(g.path), build).ok());
  const LoadedIndices indices = load_store_indices(g.store).value();
  const GeneratedTake& take = g.takes[2];
  const HandRig rig = find_hand_rig(take.motion.skeleton).value();
  const QueryResult once = query_motion(g.store, indices, take.motion, rig, {}).value();
  const QueryResult given = query_motion(g.store, indices, take.motion, rig, {}, read).value();
  CHECK(once.segmentation_settings == given.segmentation_settings);
  REQUIRE(once.segments.size() == given.segments.size());
  for (std::size_t i = 0; i < once.segments.size(); ++i) {
    REQUIRE(once.segments[i].matches.size() == given.segments[i].matches.size());
    for (std::size_t m = 0; m < once.segments[i].matches.size(); ++m) {
      CHECK(once.segments[i].matches[m].segment_id == given.segments[i].matches[m].segment_id);
    }
  }
}

TEST_CASE("a load racing a finishing motiondb index retries once on the new set",
          "[indexing][concurrency]") {
  test::GeneratedStore g = test::generated_store(1, true);
  TrainOptions train;
  train.spec = small_spec();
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
