// finger_filler.h: the front door gives what the pipeline's own calls give (query_motion with the
// store's segmentation, synthesize_fingers with the recommended synthesis), from many threads at
// once, and refuses what it cannot answer.
#include "motiondb/finger_filler.h"

#include <catch2/catch.hpp>
#include <string>
#include <thread>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/finger_plan.h"
#include "motiondb/indexing.h"
#include "test_util.h"

namespace motiondb {
namespace {

// A labelled generated store with a small model and exact indices.
struct IndexedStore {
  test::GeneratedStore g;
  std::int64_t model_id = 0;
};

IndexedStore indexed_store() {
  IndexedStore s{test::generated_store(2, true), 0};  // every gesture twice: repeats
  TrainOptions train;
  train.spec = test::simple_spec();
  train.spec.rbm.hidden = 16;
  train.spec.rbm.epochs = 3;
  train.spec.triplets.max_triplets = 500;
  s.model_id = train_store_model(s.g.store, train).value();
  IndexBuildOptions build;
  build.algorithm = IndexAlgorithm::kLinear;
  REQUIRE(build_store_indices(s.g.store, s.model_id, default_index_dir(s.g.path), build).ok());
  return s;
}

// The motion synthesize_fingers gives from the finger plan of the matches, with the takes loaded
// from `store`.
std::string synthesized_text(const Store& store, const Motion& body, const HandRig& rig,
                             const QueryResult& matches, const InstanceCalibration& calibration) {
  TakeCache cache;
  const SegmentationOptions segmentation = store_segmentation_options(store).value();
  const auto plan = plan_fingers(store, matches, body.frame_time, segmentation, calibration,
                                 FingerPlanOptions{}, &cache);
  REQUIRE(plan.ok());
  auto sources = [&](std::int64_t id) -> Result<FingerSource> {
    const StoredTake* take = cache.take(store, id).value();
    return FingerSource{&take->motion, &take->rig};
  };
  const Result<SynthesisResult> out =
      synthesize_fingers(body, rig, plan.value(), sources, SynthesisOptions{});
  REQUIRE(out.ok());
  return write_bvh(out.value().motion);
}

TEST_CASE("FingerFiller answers as query_motion and synthesize_fingers do", "[filler][query]") {
  IndexedStore s = indexed_store();
  const Result<FingerFiller> filler = FingerFiller::open(s.g.path);
  REQUIRE(filler.ok());
  CHECK(filler.value().model_id() == s.model_id);
  CHECK(filler.value().note().empty());
  CHECK(filler.value().options().query.k == 5);
  const LoadedIndices indices = load_store_indices(s.g.store).value();
  // Not recorded by build_store_indices: the filler computed it as calibrate_instances does.
  TakeCache cache;
  const InstanceCalibration calibration =
      calibrate_instances(s.g.store, indices, QueryOptions{}, &cache).value();
  CHECK(filler.value().calibration().median_cost == calibration.median_cost);
  CHECK(filler.value().calibration().instances == calibration.instances);
  REQUIRE(calibration.median_cost.has_value());
  for (const std::size_t t : {std::size_t{0}, std::size_t{5}}) {
    const Motion& body = s.g.takes[t].motion;
    INFO("take " << s.g.takes[t].name);
    const HandRig rig = query_rig(body.skeleton, "body").value();
    const QueryResult expected =
        query_motion(s.g.store, indices, body, rig, QueryOptions{}).value();
    const Result<QueryResult> answered = filler.value().query(body);
    REQUIRE(answered.ok());
    CHECK(query_result_json(answered.value(), body.frame_time) ==
          query_result_json(expected, body.frame_time));
    CHECK(query_result_json(filler.value().query(body, rig).value(), body.frame_time) ==
          query_result_json(expected, body.frame_time));

    const std::string text = synthesized_text(s.g.store, body, rig, expected, calibration);
    const Result<Motion> filled = filler.value().fill(body);
    REQUIRE(filled.ok());
    CHECK(write_bvh(filled.value()) == text);
    const Result<FilledMotion> synthesized = filler.value().synthesize(body, rig, expected);
    REQUIRE(synthesized.ok());
    CHECK(write_bvh(synthesized.value().motion) == text);
    CHECK(synthesized.value().source_takes >= 1);
    CHECK(synthesized.value().rig.arm(Side::kRight).has_fingers());
  }
}

TEST_CASE("FingerFiller plays along the calibration `motiondb index` records", "[filler][query]") {
  IndexedStore s = indexed_store();
  REQUIRE(s.g.store.get_instance_calibration(s.model_id).value() == std::nullopt);
  const LoadedIndices indices = load_store_indices(s.g.store).value();
  const Result<InstanceCalibration> recorded = record_instance_calibration(s.g.store, indices);
  REQUIRE(recorded.ok());
  const std::optional<InstanceCalibration> read =
      s.g.store.get_instance_calibration(s.model_id).value();
  REQUIRE(read.has_value());
  CHECK(read->median_cost == recorded.value().median_cost);
  CHECK(read->takes_queried == static_cast<int>(s.g.takes.size()));

  // The recorded row is what the filler uses: a calibration under which no match is confident
  // enough gives the per-segment plan's fingers, the measured one other fingers.
  const Motion& body = s.g.takes[2].motion;
  const HandRig rig = query_rig(body.skeleton, "body").value();
  const std::string measured = write_bvh(FingerFiller::open(s.g.path).value().fill(body).value());
  InstanceCalibration strict = *read;
  strict.median_cost = *read->median_cost * 1e-6;
  REQUIRE(s.g.store.put_instance_calibration(s.model_id, strict).ok());
  const FingerFiller filler = FingerFiller::open(s.g.path).value();
  CHECK(filler.calibration().median_cost == strict.median_cost);
  const QueryResult matches = filler.query(body).value();
  CHECK(write_bvh(filler.fill(body).value()) ==
        synthesized_text(s.g.store, body, rig, matches, strict));
  CHECK(write_bvh(filler.fill(body).value()) != measured);
}

TEST_CASE("FingerFiller: concurrent fills give what one thread gives", "[filler][query]") {
  IndexedStore s = indexed_store();
  const FingerFiller filler = FingerFiller::open(s.g.path).value();
  std::vector<std::string> expected;
  for (const GeneratedTake& take : s.g.takes) {
    expected.push_back(write_bvh(filler.fill(take.motion).value()));
  }
  std::vector<std::vector<std::string>> got(4);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < got.size(); ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 2; ++round) {
        for (std::size_t i = 0; i < s.g.takes.size(); ++i) {
          const std::size_t take = (i + t * 3) % s.g.takes.size();  // each thread its own order
          const Result<Motion> filled = filler.fill(s.g.takes[take].motion);
          got[t].push_back(filled.ok() ? write_bvh(filled.value()) : filled.error().to_string());
          got[t].back() += "#" + std::to_string(take);
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (std::size_t t = 0; t < got.size(); ++t) {
    REQUIRE(got[t].size() == 2 * s.g.takes.size());
    for (const std::string& text : got[t]) {
      const std::size_t take = std::stoul(text.substr(text.rfind('#') + 1));
      CHECK(text.substr(0, text.rfind('#')) == expected[take]);
    }
  }
}

TEST_CASE("FingerFiller refuses what it cannot answer", "[filler][query]") {
  const Result<FingerFiller> missing = FingerFiller::open(test::temp_dir("filler") / "no.db");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);

  test::GeneratedStore unindexed = test::generated_store(1, true);
  const Result<FingerFiller> no_model = FingerFiller::open(unindexed.path);
  REQUIRE_FALSE(no_model.ok());
  CHECK(no_model.error().code() == ErrorCode::kNotFound);
  CHECK_THAT(no_model.error().what(), Catch::Contains("motiondb index"));

  IndexedStore s = indexed_store();
  FillerOptions bad_k;
  bad_k.query.k = 0;
  CHECK(FingerFiller::open(s.g.path, bad_k).error().code() == ErrorCode::kInvalidInput);
  FillerOptions bad_synthesis;
  bad_synthesis.synthesis.anchor_weight = 2;
  const Result<FingerFiller> refused = FingerFiller::open(s.g.path, bad_synthesis);
  REQUIRE_FALSE(refused.ok());
  CHECK_THAT(refused.error().what(), Catch::Contains("anchor_weight"));

  // A skeleton without arms has nothing to query.
  const FingerFiller filler = FingerFiller::open(s.g.path).value();
  Motion armless = test::random_motion(test::test_skeleton(), 10, 1);
  armless.skeleton.joints.resize(1);
  armless.channels.conservativeResize(Eigen::NoChange, armless.skeleton.num_channels());
  const Result<Motion> filled = filler.fill(armless);
  REQUIRE_FALSE(filled.ok());
  CHECK(filled.error().code() == ErrorCode::kInvalidInput);
  CHECK_THAT(filled.error().to_string(), Catch::StartsWith("query motion: no arm"));
  CHECK_THAT(query_rig(armless.skeleton, "x.bvh").error().to_string(),
             Catch::StartsWith("x.bvh: no arm (shoulder, elbow, wrist)"));
}

}  // namespace
}  // namespace motiondb
