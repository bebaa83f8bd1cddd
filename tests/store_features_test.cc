// The store's feature families (schema 4): segment_extra_features written by insert_segments and
// read back by list_segments / get_segment, feature_def with families, and a store segmented under
// schema 3 migrating to nullopt extras that `motiondb segment` fills.
#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <string>
#include <vector>

#include "motiondb/analysis.h"
#include "motiondb/sha256.h"
#include "motiondb/store.h"
#include "test_util.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;

using test::query_rows;
using test::raw_sql;

std::string one(const fs::path& path, const std::string& sql) {
  const std::vector<std::string> rows = query_rows(path, sql);
  REQUIRE(rows.size() == 1);
  return rows[0];
}

NewTake new_take(int i) {
  NewTake take;
  take.source_path = "/captures/take" + std::to_string(i) + ".bvh";
  take.name = "take" + std::to_string(i);
  take.sha256 = std::string(63, '0') + std::to_string(i);
  take.format = "bvh";
  take.gesture = "wave";
  return take;
}

// A store at `path` with `count` random takes of the test skeleton, not segmented.
std::vector<TakeId> add_takes(Store& store, int count) {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = find_hand_rig(skeleton).value();
  const SkeletonId skeleton_id = store.insert_skeleton(skeleton, rig).value();
  const SessionId session = store.insert_import_session("test").value();
  std::vector<TakeId> takes;
  for (int i = 1; i <= count; ++i) {
    const Motion motion =
        test::random_motion(skeleton, 100 + 20 * i, static_cast<std::uint32_t>(i));
    takes.push_back(store.insert_take(session, new_take(i), skeleton_id, motion).value());
  }
  return takes;
}

DescribedSegment hand_made(Scheme scheme, Side hand, int first, int last, double seed) {
  DescribedSegment d;
  d.scheme = scheme;
  d.segment.hand = hand;
  d.segment.phase = scheme == Scheme::kFivePhase ? Phase::kP2 : Phase::kMotion;
  d.segment.first_frame = first;
  d.segment.last_frame = last;
  for (int i = 0; i < kNumFeatures; ++i) d.features[i] = seed + 0.001 * i;
  for (int i = 0; i < kNumExtraFeatures; ++i) d.extra[i] = -seed + 1.0 / (i + 3.0);
  return d;
}

TEST_CASE("insert_segments stores the extra features, and list and get read them back",
          "[store][families]") {
  const fs::path path = test::temp_dir("store_extra") / "store.db";
  Store store = Store::open(path).value();
  const std::vector<TakeId> takes = add_takes(store, 1);
  const std::int64_t params = store.insert_segmentation_params("test").value();
  const std::vector<DescribedSegment> segments = {
      hand_made(Scheme::kFivePhase, Side::kRight, 0, 49, 1.0),
      hand_made(Scheme::kFivePhase, Side::kRight, 50, 119, 2.0),
      hand_made(Scheme::kTwoPhase, Side::kLeft, 0, 119, 3.0),
  };
  REQUIRE(store.insert_segments(takes[0], params, segments, std::nullopt).ok());
  const std::vector<SegmentRecord> five = store.list_segments(Scheme::kFivePhase).value();
  const std::vector<SegmentRecord> two = store.list_segments(Scheme::kTwoPhase).value();
  REQUIRE(five.size() == 2);
  REQUIRE(two.size() == 1);
  const std::vector<const SegmentRecord*> listed = {&five[0], &five[1], &two[0]};
  for (size_t i = 0; i < segments.size(); ++i) {
    INFO("segment " << i);
    REQUIRE(listed[i]->extra.has_value());
    CHECK(*listed[i]->extra == segments[i].extra);  // exact: REAL columns hold doubles
    CHECK(listed[i]->features == segments[i].features);
    const SegmentRecord got = store.get_segment(listed[i]->id).value();
    REQUIRE(got.extra.has_value());
    CHECK(*got.extra == segments[i].extra);
  }
  // The columns are named as feature_def.name, and feature_def knows every family.
  CHECK(one(path, "SELECT count(*) FROM feature_def") == "133");
  CHECK(one(path, "SELECT family FROM feature_def WHERE name = 'ctx_self_wrist_height_range'") ==
        "context");
  CHECK(one(path,
            "SELECT idx || '|' || family FROM feature_def WHERE name = "
            "'pose_last_wrist_rot_z1'") == "132|wrist_pose");
  CHECK(one(path, "SELECT pose_last_wrist_rot_z1 FROM segment_extra_features WHERE segment_id = " +
                      std::to_string(two[0].id)) ==
        one(path, "SELECT value FROM segment_feature WHERE idx = 132 AND segment_id = " +
                      std::to_string(two[0].id)));
  const std::vector<std::string> columns =
      query_rows(path,
                 "SELECT name FROM pragma_table_info('segment_extra_features') WHERE cid > 0 "
                 "ORDER BY cid");
  REQUIRE(columns.size() == static_cast<size_t>(kNumExtraFeatures));
  for (int i = 0; i < kNumExtraFeatures; ++i) CHECK(columns[i] == extra_feature_defs()[i].name);

  // A segment without a row (as after a migration) reads as nullopt; the view shows its 69 only.
  raw_sql(path,
          "DELETE FROM segment_extra_features WHERE segment_id = " + std::to_string(five[1].id));
  const SegmentRecord missing = store.get_segment(five[1].id).value();
  CHECK_FALSE(missing.extra.has_value());
  CHECK(missing.features == segments[1].features);
  CHECK(one(path, "SELECT count(*) FROM segment_feature WHERE segment_id = " +
                      std::to_string(five[1].id)) == "69");
  CHECK(store.list_segments(Scheme::kFivePhase).value()[0].extra.has_value());
  CHECK_FALSE(store.list_segments(Scheme::kFivePhase).value()[1].extra.has_value());

  // Deleting segments deletes their extra rows.
  REQUIRE(store.delete_all_segments().ok());
  CHECK(one(path, "SELECT count(*) FROM segment_extra_features") == "0");
}

TEST_CASE("ensure_feature_defs completes a feature_def holding only the paper's 69",
          "[store][families]") {
  const fs::path path = test::temp_dir("store_defs") / "store.db";
  {
    Store store = Store::open(path).value();
    CHECK(one(path, "SELECT count(*) FROM feature_def") == "0");  // a new store: empty
    REQUIRE(store.ensure_feature_defs().ok());
    CHECK(one(path, "SELECT count(*) FROM feature_def") == "133");
    raw_sql(path, "DELETE FROM feature_def WHERE idx >= 69");
    REQUIRE(store.ensure_feature_defs().ok());
  }
  CHECK(query_rows(path,
                   "SELECT family, count(*) FROM feature_def GROUP BY family ORDER BY family") ==
        std::vector<std::string>{"context|37", "paper69|69", "wrist_pose|27"});
  CHECK(one(path, "SELECT unit FROM feature_def WHERE name = 'ctx_other_wrist_mean_speed'") ==
        "arm/s");
  // Open also completes it.
  raw_sql(path, "DELETE FROM feature_def WHERE idx >= 69");
  { Store store = Store::open(path).value(); }
  CHECK(one(path, "SELECT count(*) FROM feature_def") == "133");
}

// Turns a store of the current schema back into what schema 3 left: no metric.targets and
// metric.selection (schema 5) and 0003's model_overview view, no segment_extra_features, no family
// column, feature_def with the 69, 0002's segment_feature view, user_version 3.
void downgrade_to_schema_3(const fs::path& path) {
  const std::string segments_sql =
      test::read_file(test::source_dir() / ".." / "schemas" / "0002_segments.sql");
  test::undo_versions_after_6(path);
  const std::size_t view = segments_sql.find("CREATE VIEW segment_feature AS");
  REQUIRE(view != std::string::npos);
  const std::string models_sql =
      test::read_file(test::source_dir() / ".." / "schemas" / "0003_models.sql");
  const std::size_t overview = models_sql.find("CREATE VIEW model_overview AS");
  REQUIRE(overview != std::string::npos);
  raw_sql(path,
          "DROP VIEW model_overview; ALTER TABLE metric DROP COLUMN targets; "
          "ALTER TABLE metric DROP COLUMN selection; " +
              models_sql.substr(overview));
  raw_sql(path, "DROP VIEW segment_feature; DROP TABLE segment_extra_features; " +
                    segments_sql.substr(view) +
                    "\nDELETE FROM feature_def WHERE idx >= 69;"
                    "ALTER TABLE feature_def DROP COLUMN family;"
                    "DELETE FROM schema_migration WHERE version >= 4; PRAGMA user_version = 3;");
}

TEST_CASE("a schema-3 store migrates to nullopt extras and `motiondb segment` fills them",
          "[store][families][cli]") {
  const fs::path dir = test::temp_dir("store_schema3");
  const fs::path path = dir / "old.db";
  {
    Store store = Store::open(path).value();
    add_takes(store, 2);
    REQUIRE(resegment_store(store, SegmentationOptions()).ok());
  }
  downgrade_to_schema_3(path);
  const std::int64_t segments = std::stoll(one(path, "SELECT count(*) FROM segment"));
  REQUIRE(segments > 0);
  REQUIRE(one(path, "PRAGMA user_version") == "3");

  {
    Store store = Store::open(path).value();
    CHECK(store.schema_version() == Store::library_schema_version());
    for (Scheme scheme : {Scheme::kFivePhase, Scheme::kTwoPhase}) {
      const std::vector<SegmentRecord> listed = store.list_segments(scheme).value();
      REQUIRE_FALSE(listed.empty());
      for (const SegmentRecord& r : listed) {
        CHECK_FALSE(r.extra.has_value());
        CHECK_FALSE(r.features.isZero());
      }
    }
  }
  CHECK(one(path, "SELECT count(*) FROM segment_extra_features") == "0");
  CHECK(one(path, "SELECT count(*) FROM feature_def") == "133");  // completed by open
  CHECK(one(path, "SELECT count(*) FROM feature_def WHERE family = 'paper69'") == "69");
  CHECK(one(path, "SELECT count(*) = 69 * " + std::to_string(segments) + " FROM segment_feature") ==
        "1");

  const fs::path log = dir / "segment.log";
  const std::string command = std::string("'") + MOTIONDB_CLI_PATH + "' segment --db '" +
                              path.string() + "' > '" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  INFO(test::read_file(log));
  REQUIRE(status == 0);

  Store store = Store::open(path).value();
  for (Scheme scheme : {Scheme::kFivePhase, Scheme::kTwoPhase}) {
    for (const SegmentRecord& r : store.list_segments(scheme).value()) {
      REQUIRE(r.extra.has_value());
      CHECK_FALSE(r.extra->isZero());
    }
  }
  // Exactly what describe_take computes for the first take.
  const StoredTake take = store.load_take(store.list_takes().value()[0].id).value();
  const std::vector<DescribedSegment> expected =
      describe_take(take.motion, take.rig, SegmentationOptions()).value();
  std::vector<SegmentRecord> stored;
  for (Scheme scheme : {Scheme::kFivePhase, Scheme::kTwoPhase}) {
    for (const SegmentRecord& r : store.list_segments(scheme).value()) {
      if (r.take_id == take.record.id) stored.push_back(r);
    }
  }
  // list_segments is by id within a scheme; describe_take by hand within a scheme.
  size_t matched = 0;
  for (const DescribedSegment& d : expected) {
    for (const SegmentRecord& r : stored) {
      if (r.scheme == d.scheme && r.segment.hand == d.segment.hand &&
          r.segment.first_frame == d.segment.first_frame) {
        CHECK(*r.extra == d.extra);
        ++matched;
      }
    }
  }
  CHECK(matched == expected.size());
  const std::int64_t now = std::stoll(one(path, "SELECT count(*) FROM segment"));
  CHECK(one(path, "SELECT count(*) FROM segment_extra_features") == std::to_string(now));
  CHECK(one(path, "SELECT count(*) = 133 * " + std::to_string(now) + " FROM segment_feature") ==
        "1");
}

}  // namespace
}  // namespace motiondb
