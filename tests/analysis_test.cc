#include "motiondb/analysis.h"

#include <sqlite3.h>

#include <catch2/catch.hpp>

#include "test_util.h"

namespace motiondb {
namespace {

struct Fixture {
  std::filesystem::path path;
  Store store;
  std::vector<TakeId> takes;
};

NewTake new_take(int i, std::optional<std::string> gesture) {
  NewTake take;
  take.source_path = "/captures/take" + std::to_string(i) + ".bvh";
  take.name = "take" + std::to_string(i);
  take.sha256 = std::string(63, '0') + std::to_string(i);
  take.format = "bvh";
  take.gesture = std::move(gesture);
  return take;
}

// A store with three random takes (two labelled), imported without segments.
Fixture make_fixture() {
  const std::filesystem::path path = test::temp_dir("analysis") / "store.db";
  Store store = Store::open(path).value();
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = find_hand_rig(skeleton).value();
  const SkeletonId skeleton_id = store.insert_skeleton(skeleton, rig).value();
  const SessionId session = store.insert_import_session("test").value();
  std::vector<TakeId> takes;
  for (int i = 1; i <= 3; ++i) {
    const Motion motion = test::random_motion(skeleton, 90 + 30 * i, static_cast<std::uint32_t>(i));
    const std::optional<std::string> gesture =
        i == 3 ? std::nullopt : std::optional<std::string>(i == 1 ? "wave" : "ok");
    takes.push_back(store.insert_take(session, new_take(i, gesture), skeleton_id, motion).value());
  }
  return {path, std::move(store), takes};
}

using test::query_rows;
using test::raw_sql;

TEST_CASE("segment_stored_take stores what describe_take computes", "[analysis]") {
  Fixture fx = make_fixture();
  const SegmentationOptions options;
  for (TakeId take : fx.takes) {
    const StoredTake stored = fx.store.load_take(take).value();
    REQUIRE(segment_stored_take(fx.store, take, stored.motion, stored.rig, options).ok());
  }
  const std::vector<SegmentRecord> five = fx.store.list_segments(Scheme::kFivePhase).value();
  const std::vector<SegmentRecord> two = fx.store.list_segments(Scheme::kTwoPhase).value();
  REQUIRE_FALSE(five.empty());
  REQUIRE_FALSE(two.empty());
  CHECK(fx.store.count_segments(Scheme::kFivePhase).value() ==
        static_cast<std::int64_t>(five.size()));

  // The first take's five-phase segments and features equal a direct computation.
  const StoredTake first = fx.store.load_take(fx.takes[0]).value();
  const std::vector<DescribedSegment> expected =
      describe_take(first.motion, first.rig, options).value();
  std::vector<DescribedSegment> expected_five;
  for (const DescribedSegment& s : expected) {
    if (s.scheme == Scheme::kFivePhase) expected_five.push_back(s);
  }
  std::vector<SegmentRecord> stored_five;
  for (const SegmentRecord& r : five) {
    if (r.take_id == fx.takes[0]) stored_five.push_back(r);
  }
  REQUIRE(stored_five.size() == expected_five.size());
  for (size_t i = 0; i < stored_five.size(); ++i) {
    CHECK(stored_five[i].segment.first_frame == expected_five[i].segment.first_frame);
    CHECK(stored_five[i].segment.phase == expected_five[i].segment.phase);
    CHECK(stored_five[i].segment.hand == expected_five[i].segment.hand);
    CHECK(stored_five[i].gesture == std::optional<std::string>("wave"));
    CHECK(stored_five[i].take_name == "take1");
    CHECK((stored_five[i].features - expected_five[i].features).norm() == 0.0);
    REQUIRE(stored_five[i].extra.has_value());
    CHECK((*stored_five[i].extra - expected_five[i].extra).norm() == 0.0);
  }
  // Phase filter; list_segment_ids gives the same ids in the same order.
  std::size_t listed = 0;
  for (const Phase phase :
       {Phase::kP1, Phase::kP2, Phase::kP3, Phase::kP4, Phase::kP5, Phase::kMotion, Phase::kHold}) {
    const bool two_phase = phase == Phase::kMotion || phase == Phase::kHold;
    const Scheme scheme = two_phase ? Scheme::kTwoPhase : Scheme::kFivePhase;
    std::vector<std::int64_t> ids;
    for (const SegmentRecord& r : fx.store.list_segments(scheme, phase).value()) {
      CHECK(r.segment.phase == phase);
      ids.push_back(r.id);
    }
    CHECK(fx.store.list_segment_ids(scheme, phase).value() == ids);
    listed += ids.size();
  }
  CHECK(listed == five.size() + two.size());
  // feature_def was filled: the 133 features of the three families.
  CHECK(query_rows(fx.path, "SELECT count(*) FROM feature_def") == std::vector<std::string>{"133"});
  CHECK(query_rows(fx.path,
                   "SELECT family, count(*), min(idx), max(idx) FROM feature_def GROUP BY "
                   "family ORDER BY min(idx)") ==
        std::vector<std::string>{"paper69|69|0|68", "context|37|69|105", "wrist_pose|27|106|132"});
}

TEST_CASE("the audit views answer on a segmented store", "[analysis]") {
  Fixture fx = make_fixture();
  REQUIRE(resegment_store(fx.store, SegmentationOptions()).ok());
  const auto counts =
      query_rows(fx.path, "SELECT gesture, total FROM gesture_phase_count ORDER BY gesture");
  REQUIRE(counts.size() == 3);  // NULL, ok, wave
  CHECK(counts[0].rfind("NULL|", 0) == 0);
  const auto overview = query_rows(
      fx.path, "SELECT count(*) FROM segment_overview WHERE take = 'take2' AND seconds > 0");
  CHECK(overview[0] != "0");
  // Unlabelled take 3: its segments are suspicious as 'unlabelled' (unless short first).
  const auto suspicious = query_rows(
      fx.path,
      "SELECT count(*) FROM suspicious_segment WHERE take = 'take3' AND reason = 'unlabelled'");
  CHECK(suspicious[0] != "0");
  // Long per-feature view: 69 + 64 rows per segment, named and numbered as feature_def.
  const auto long_rows = query_rows(
      fx.path, "SELECT count(*) = 133 * (SELECT count(*) FROM segment) FROM segment_feature");
  CHECK(long_rows[0] == "1");
  const auto misnamed = query_rows(
      fx.path,
      "SELECT count(*) FROM segment_feature v LEFT JOIN feature_def d ON d.idx = v.idx AND "
      "d.name = v.name WHERE d.idx IS NULL");
  CHECK(misnamed[0] == "0");
  // take_missing_phase lists (take, hand, phase) triples that are absent.
  const auto missing = query_rows(
      fx.path,
      "SELECT count(*) FROM take_missing_phase m WHERE EXISTS (SELECT 1 FROM segment s WHERE "
      "s.take_id = m.take_id AND s.hand = m.hand AND s.phase = m.missing_phase AND s.scheme = "
      "'five_phase')");
  CHECK(missing[0] == "0");
}

TEST_CASE("resegment_store replaces every segment, or changes nothing", "[analysis]") {
  Fixture fx = make_fixture();
  const Result<ResegmentReport> first = resegment_store(fx.store, SegmentationOptions());
  REQUIRE(first.ok());
  CHECK(first.value().takes == 3);
  const std::int64_t before = first.value().five_phase_segments;

  SegmentationOptions coarse;
  coarse.min_segment_seconds = 1.0;
  std::size_t progress_calls = 0;
  const Result<ResegmentReport> second =
      resegment_store(fx.store, coarse, [&](std::size_t, std::size_t) { ++progress_calls; });
  REQUIRE(second.ok());
  CHECK(progress_calls == 3);
  CHECK(second.value().five_phase_segments < before);
  const auto params = query_rows(fx.path, "SELECT count(DISTINCT params_id) FROM segment");
  CHECK(params[0] == "1");
  const auto settings = query_rows(fx.path,
                                   "SELECT settings FROM segmentation_params WHERE id = (SELECT "
                                   "params_id FROM segment LIMIT 1)");
  CHECK(settings[0] == coarse.to_string());

  // Make the insert of any segment of take 2 fail: the whole recomputation must roll back.
  const std::string dump_before = fx.store.dump().value();
  raw_sql(fx.path,
          "CREATE TRIGGER fail_take2 BEFORE INSERT ON segment WHEN NEW.take_id = 2 "
          "BEGIN SELECT RAISE(ABORT, 'injected failure'); END;");
  const std::string dump_with_trigger = fx.store.dump().value();
  const Result<ResegmentReport> failed = resegment_store(fx.store, SegmentationOptions());
  REQUIRE_FALSE(failed.ok());
  CHECK_THAT(failed.error().to_string(), Catch::Contains("injected failure"));
  CHECK(fx.store.dump().value() == dump_with_trigger);
  CHECK(dump_before != dump_with_trigger);  // the dump does see schema objects
}

}  // namespace
}  // namespace motiondb
