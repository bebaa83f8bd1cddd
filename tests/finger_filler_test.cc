// finger_filler.h: the front door gives what the pipeline's own calls give (query_motion with the
// store's segmentation, synthesize_fingers with the recommended synthesis), from many threads at
// once, and refuses what it cannot answer.
#include "motiondb/finger_filler.h"

#include <catch2/catch.hpp>
#include <string>
#include <thread>
#include <vector>

#include "motiondb/bvh.h"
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
  IndexedStore s{test::generated_store(1, true), 0};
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

// The motion synthesize_fingers gives from the matches, with the takes loaded from `store`.
std::string synthesized_text(const Store& store, const Motion& body, const HandRig& rig,
                             const QueryResult& matches) {
  std::map<std::int64_t, StoredTake> takes;
  auto sources = [&](std::int64_t id) -> Result<FingerSource> {
    auto it = takes.find(id);
    if (it == takes.end()) it = takes.emplace(id, store.load_take(id).value()).first;
    return FingerSource{&it->second.motion, &it->second.rig};
  };
  const Result<SynthesisResult> out =
      synthesize_fingers(body, rig, finger_candidates(matches), sources, SynthesisOptions{});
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

    const std::string text = synthesized_text(s.g.store, body, rig, expected);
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
