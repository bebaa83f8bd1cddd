// The helpers of test_util.h that fail the running Catch test with REQUIRE (rig_of, raw_sql,
// query_rows, parse_at_rest, generated_store): only motiondb_tests links this file, not the
// programs that use test_util.cc without Catch (tests/consumers/make_synth_bvh).
#include <sqlite3.h>

#include <catch2/catch.hpp>

#include "motiondb/analysis.h"
#include "motiondb/bvh.h"
#include "test_util.h"

namespace motiondb::test {

Motion parse_at_rest(std::string text, int frames, int channels, const std::string& name) {
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < channels; ++c) text += c ? " 0" : "0";
    text += "\n";
  }
  Result<Motion> motion = parse_bvh(text, name);
  REQUIRE(motion.ok());
  return motion.value();
}

HandRig rig_of(const Skeleton& skeleton) {
  Result<HandRig> rig = find_hand_rig(skeleton);
  REQUIRE(rig.ok());
  return rig.value();
}

void raw_sql(const std::filesystem::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  char* message = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message);
  INFO((message != nullptr ? message : ""));
  sqlite3_free(message);
  sqlite3_close(db);
  REQUIRE(rc == SQLITE_OK);
}

void undo_versions_after_6(const std::filesystem::path& path) {
  const std::string segments_sql = read_file(source_dir() / ".." / "schemas" / "0002_segments.sql");
  const std::size_t suspicious = segments_sql.find("CREATE VIEW suspicious_segment AS");
  const std::size_t after_suspicious = segments_sql.find("-- Per take and hand", suspicious);
  REQUIRE(after_suspicious != std::string::npos);
  raw_sql(path,
          "DROP TABLE instance_calibration; DROP VIEW segmentation_audit; DROP VIEW "
          "gesture_instance_overview; "
          "DROP VIEW suspicious_segment; DROP TABLE gesture_instance; "
          "ALTER TABLE segment DROP COLUMN rest_frames; "
          "DELETE FROM audit_threshold WHERE name = 'long_segment_s'; " +
              segments_sql.substr(suspicious, after_suspicious - suspicious));
}

std::vector<std::string> query_rows(const std::filesystem::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr) == SQLITE_OK);
  std::vector<std::string> rows;
  while (sqlite3_step(stmt) == SQLITE_ROW) {
    std::string row;
    for (int c = 0; c < sqlite3_column_count(stmt); ++c) {
      if (c > 0) row += '|';
      const unsigned char* text = sqlite3_column_text(stmt, c);
      row += text != nullptr ? reinterpret_cast<const char*>(text) : "NULL";
    }
    rows.push_back(row);
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return rows;
}

GeneratedStore generated_store(int variations, bool labelled) {
  GeneratorOptions options;
  options.variations = variations;
  options.fps = 60;
  const std::filesystem::path path = temp_dir("pipeline") / "store.db";
  Store store = Store::open(path).value();
  std::vector<GeneratedTake> takes = generate_gesture_set(options);
  const SessionId session = store.insert_import_session("pipeline_test").value();
  int i = 0;
  for (const GeneratedTake& take : takes) {
    const HandRig rig = find_hand_rig(take.motion.skeleton).value();
    Transaction txn = store.begin().value();
    const SkeletonId skeleton = store.insert_skeleton(take.motion.skeleton, rig).value();
    NewTake row;
    row.source_path = "/generated/" + take.name + ".bvh";
    row.name = take.name;
    row.sha256 = std::string(56, '0') + std::to_string(10000000 + i++);
    row.format = "bvh";
    if (labelled) row.gesture = take.gesture;
    row.has_fingers = true;
    const TakeId id = store.insert_take(session, row, skeleton, take.motion).value();
    REQUIRE(segment_stored_take(store, id, take.motion, rig, SegmentationOptions()).ok());
    REQUIRE(txn.commit().ok());
  }
  return {path, std::move(store), std::move(takes)};
}

}  // namespace motiondb::test
