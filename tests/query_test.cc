// query.h on a small generated store: hand matching, batches of files (inputs, outputs, the work
// of query_batch) and the store's segmentation settings. The front door: finger_filler_test.cc.
#include "motiondb/query.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <map>

#include "motiondb/bvh.h"
#include "motiondb/import.h"
#include "motiondb/indexing.h"
#include "test_util.h"

namespace motiondb {
namespace {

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
  train.spec = test::quick_spec();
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
  train.spec = test::quick_spec();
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

}  // namespace
}  // namespace motiondb

namespace motiondb {
namespace {

// A store of two variations of every generated gesture (each gesture repeats across takes), with
// a small model's exact indices.
LoadedIndices small_model_indices(test::GeneratedStore& g) {
  TrainOptions train;
  train.spec = test::simple_spec();
  train.spec.rbm.hidden = 16;
  train.spec.rbm.epochs = 3;
  train.spec.triplets.max_triplets = 500;
  const std::int64_t model = train_store_model(g.store, train).value();
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  REQUIRE(build_store_indices(g.store, model, default_index_dir(g.path), build).ok());
  return load_store_indices(g.store).value();
}

struct RepeatedStore {
  test::GeneratedStore g = test::generated_store(2, true);
  LoadedIndices indices = small_model_indices(g);
};

TEST_CASE("exclude_take keeps a store take out of its own query, and calibrate_instances",
          "[query][instances]") {
  RepeatedStore s;
  const std::vector<TakeRecord> takes = s.g.store.list_takes().value();
  REQUIRE(takes.size() >= 4);
  const StoredTake take = s.g.store.load_take(takes[1].id).value();
  QueryOptions options;
  const QueryResult all =
      query_motion(s.g.store, s.indices, take.motion, take.rig, options).value();
  bool itself = false;
  for (const QuerySegment& q : all.segments) {
    for (const QueryMatch& m : q.matches) itself = itself || m.take_id == takes[1].id;
  }
  CHECK(itself);  // a store take finds itself ...
  options.exclude_take = takes[1].id;
  const QueryResult others =
      query_motion(s.g.store, s.indices, take.motion, take.rig, options).value();
  REQUIRE(others.segments.size() == all.segments.size());
  for (size_t i = 0; i < others.segments.size(); ++i) {
    // ... and, excluded, still gets k matches from the others.
    CHECK(others.segments[i].matches.size() == all.segments[i].matches.size());
    for (const QueryMatch& m : others.segments[i].matches) CHECK(m.take_id != takes[1].id);
  }
  REQUIRE_FALSE(others.instances.empty());
  for (const QueryInstance& i : others.instances) {
    for (const InstanceMatch& m : i.matches) CHECK(m.take_id != takes[1].id);
  }

  // The calibration of 4 takes, spread over the store: the median of their instances' costs of the
  // best match of their own gesture (every take here is labelled and has a repeat).
  TakeCache cache;
  const Result<InstanceCalibration> calibration =
      calibrate_instances(s.g.store, s.indices, QueryOptions{}, &cache, 4);
  REQUIRE(calibration.ok());
  CHECK(calibration.value().takes_queried == 4);
  std::vector<double> costs;
  for (size_t n = 0; n < 4; ++n) {
    const TakeRecord& queried = takes[n * takes.size() / 4];
    const StoredTake stored = s.g.store.load_take(queried.id).value();
    QueryOptions self;
    self.exclude_take = queried.id;
    self.instances.matches = self.instances.proposals;
    const QueryResult r =
        query_motion(s.g.store, s.indices, stored.motion, stored.rig, self).value();
    REQUIRE(queried.gesture.has_value());
    for (const QueryInstance& i : r.instances) {
      for (const InstanceMatch& m : i.matches) {
        if (m.gesture == queried.gesture) {
          costs.push_back(m.cost);
          break;
        }
      }
    }
  }
  REQUIRE_FALSE(costs.empty());
  std::sort(costs.begin(), costs.end());
  CHECK(calibration.value().instances == static_cast<int>(costs.size()));
  REQUIRE(calibration.value().median_cost.has_value());
  CHECK(*calibration.value().median_cost == Approx(costs[costs.size() / 2]));

  // Recorded for the model, read back by the store.
  const Result<InstanceCalibration> recorded = record_instance_calibration(s.g.store, s.indices);
  REQUIRE(recorded.ok());
  const std::optional<InstanceCalibration> read =
      s.g.store.get_instance_calibration(s.indices.model_id).value();
  REQUIRE(read.has_value());
  CHECK(read->takes_queried == static_cast<int>(takes.size()));
  CHECK(read->median_cost == recorded.value().median_cost);

  // A library of one capture per gesture has no repeats to calibrate against.
  test::GeneratedStore one = test::generated_store(1, true);
  const LoadedIndices one_indices = small_model_indices(one);
  TakeCache one_cache;
  const Result<InstanceCalibration> none =
      calibrate_instances(one.store, one_indices, QueryOptions{}, &one_cache);
  REQUIRE(none.ok());
  CHECK(none.value().takes_queried == static_cast<int>(one.takes.size()));
  CHECK(none.value().instances == 0);
  CHECK_FALSE(none.value().median_cost.has_value());
}

}  // namespace
}  // namespace motiondb
