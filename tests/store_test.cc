#include "motiondb/store.h"

#include <sqlite3.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "motiondb/hand_rig.h"
#include "motiondb/sha256.h"
#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using Catch::Contains;
using motiondb::ErrorCode;
using motiondb::HandRig;
using motiondb::Motion;
using motiondb::NewTake;
using motiondb::Skeleton;
using motiondb::Store;
using motiondb::StoreOptions;
using motiondb::TakeId;

using motiondb::test::raw_sql;

std::string raw_text(const fs::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr) == SQLITE_OK);
  std::string text;
  if (sqlite3_step(stmt) == SQLITE_ROW) {
    const auto* chars = sqlite3_column_text(stmt, 0);
    if (chars != nullptr) text = reinterpret_cast<const char*>(chars);
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return text;
}

Store open_store(const fs::path& path, const StoreOptions& options = {}) {
  auto store = Store::open(path, options);
  if (!store.ok()) FAIL(store.error().to_string());
  return std::move(store).value();
}

using motiondb::test::rig_of;

NewTake new_take(const std::string& name, const std::string& content) {
  NewTake take;
  take.source_path = "/captures/" + name + ".bvh";
  take.name = name;
  take.sha256 = motiondb::to_hex(motiondb::sha256(content));
  take.format = "bvh";
  take.gesture = "wave";
  return take;
}

// Inserts a synthetic take (skeleton, session and take) and returns its id.
TakeId add_take(Store& store, const Motion& motion, const NewTake& take) {
  auto session = store.insert_import_session("test");
  REQUIRE(session.ok());
  auto skeleton = store.insert_skeleton(motion.skeleton, rig_of(motion.skeleton));
  REQUIRE(skeleton.ok());
  auto id = store.insert_take(session.value(), take, skeleton.value(), motion);
  if (!id.ok()) FAIL(id.error().to_string());
  return id.value();
}

std::string dump(const Store& store) {
  auto text = store.dump();
  REQUIRE(text.ok());
  return text.value();
}

void require_same_skeleton(const Skeleton& a, const Skeleton& b) {
  REQUIRE(a.num_joints() == b.num_joints());
  CHECK(a.metres_per_unit == b.metres_per_unit);
  for (int i = 0; i < a.num_joints(); ++i) {
    const motiondb::Joint& x = a.joints[static_cast<std::size_t>(i)];
    const motiondb::Joint& y = b.joints[static_cast<std::size_t>(i)];
    INFO("joint " << i << " " << x.name);
    CHECK(x.name == y.name);
    CHECK(x.parent == y.parent);
    CHECK(x.offset == y.offset);
    CHECK(x.axis.coeffs() == y.axis.coeffs());
    CHECK(x.channels == y.channels);
    CHECK(x.first_channel == y.first_channel);
    CHECK(x.end_site == y.end_site);
  }
}

void require_same_motion(const Motion& a, const Motion& b) {
  require_same_skeleton(a.skeleton, b.skeleton);
  CHECK(a.frame_time == b.frame_time);
  REQUIRE(a.channels.rows() == b.channels.rows());
  REQUIRE(a.channels.cols() == b.channels.cols());
  CHECK((a.channels.array() == b.channels.array()).all());  // bit-exact, not approximately
}

}  // namespace

TEST_CASE("Store::open creates a store at the library's schema version", "[store]") {
  const fs::path path = motiondb::test::temp_dir("store_open") / "new.db";
  {
    Store store = open_store(path);
    CHECK(Store::library_schema_version() >= 1);
    CHECK(store.schema_version() == Store::library_schema_version());
    CHECK(store.path() == path);
  }
  CHECK(fs::exists(path));
  CHECK(raw_text(path, "PRAGMA user_version") == std::to_string(Store::library_schema_version()));
  CHECK(raw_text(path, "PRAGMA application_id") == std::to_string(motiondb::kStoreApplicationId));
  CHECK(raw_text(path, "PRAGMA journal_mode") == "wal");
  for (const char* table :
       {"import_session", "joint", "schema_migration", "skeleton", "take", "take_channels"}) {
    INFO(table);
    CHECK(raw_text(path, std::string("SELECT count(*) FROM sqlite_master WHERE type = 'table' "
                                     "AND name = '") +
                             table + "'") == "1");
  }
  CHECK(raw_text(path, "SELECT count(*) FROM schema_migration") ==
        std::to_string(Store::library_schema_version()));
  CHECK(raw_text(path, "SELECT name FROM schema_migration WHERE version = 1") == "0001_init.sql");

  // Reopening changes nothing.
  std::string before;
  {
    Store store = open_store(path);
    before = dump(store);
  }
  Store again = open_store(path);
  CHECK(dump(again) == before);
}

TEST_CASE("Store::open migrates an empty SQLite file and records the migration", "[store]") {
  const fs::path path = motiondb::test::temp_dir("store_migrate") / "empty.db";
  raw_sql(path, "PRAGMA user_version = 0");  // creates a valid, empty database
  Store store = open_store(path);
  CHECK(store.schema_version() == Store::library_schema_version());
  const std::string sha = raw_text(path, "SELECT sha256 FROM schema_migration WHERE version = 1");
  CHECK(sha.size() == 64);
  CHECK(raw_text(path, "SELECT applied_at FROM schema_migration WHERE version = 1").size() == 20);
}

TEST_CASE("Store::open migrates a version-1 store forward and keeps its rows", "[store]") {
  // Build a version-1 store by hand from the released 0001_init.sql.
  const fs::path path = motiondb::test::temp_dir("store_upgrade") / "v1.db";
  const std::string init =
      motiondb::test::read_file(motiondb::test::source_dir() / ".." / "schemas" / "0001_init.sql");
  raw_sql(path, init);
  raw_sql(path, "INSERT INTO schema_migration VALUES (1, '0001_init.sql', '" +
                    motiondb::to_hex(motiondb::sha256(init)) +
                    "', '2024-01-01T00:00:00Z');"
                    "INSERT INTO import_session VALUES (1, '2024-01-01T00:00:00Z', '0.0', 'old');"
                    "PRAGMA application_id = " +
                    std::to_string(motiondb::kStoreApplicationId) + "; PRAGMA user_version = 1;");

  StoreOptions read_only;
  read_only.read_only = true;
  if (Store::library_schema_version() > 1) {
    auto stale = Store::open(path, read_only);
    REQUIRE_FALSE(stale.ok());
    CHECK(stale.error().code() == ErrorCode::kStale);
    CHECK_THAT(stale.error().what(), Contains("schema version 1") && Contains("to migrate it"));
  }
  Store store = open_store(path);
  CHECK(store.schema_version() == Store::library_schema_version());
  CHECK(raw_text(path, "SELECT count(*) FROM schema_migration") ==
        std::to_string(Store::library_schema_version()));
  CHECK(raw_text(path, "SELECT command_line FROM import_session WHERE id = 1") == "old");
  auto summary = store.summary();
  REQUIRE(summary.ok());
  CHECK(summary.value().sessions == 1);
}

TEST_CASE("Store::open refuses a store newer than the library", "[store]") {
  const fs::path path = motiondb::test::temp_dir("store_newer") / "newer.db";
  { open_store(path); }
  raw_sql(path, "PRAGMA user_version = 99");
  auto store = Store::open(path);
  REQUIRE_FALSE(store.ok());
  CHECK(store.error().code() == ErrorCode::kUnsupported);
  CHECK(store.error().where() == path.string());
  CHECK_THAT(store.error().what(), Contains("schema version 99") && Contains("newer motiondb"));
}

TEST_CASE("Store::open refuses files that are not motiondb stores", "[store]") {
  const fs::path dir = motiondb::test::temp_dir("store_foreign");

  SECTION("a text file") {
    const fs::path path = dir / "notes.db";
    std::ofstream(path) << "this is not a database, just some text that is long enough......\n"
                        << std::string(200, 'x');
    auto store = Store::open(path);
    REQUIRE_FALSE(store.ok());
    CHECK(store.error().where() == path.string());
    CHECK_THAT(store.error().what(), Contains("not a motiondb store"));
  }
  SECTION("another program's SQLite database") {
    const fs::path path = dir / "other.db";
    raw_sql(path, "CREATE TABLE customers (id INTEGER PRIMARY KEY, name TEXT)");
    auto store = Store::open(path);
    REQUIRE_FALSE(store.ok());
    CHECK(store.error().code() == ErrorCode::kCorrupt);
    CHECK_THAT(store.error().to_string(), Contains(path.string() + ": not a motiondb store"));
    // Refusing it did not touch it.
    CHECK(raw_text(path, "SELECT count(*) FROM sqlite_master") == "1");
  }
  SECTION("a wrong application_id") {
    const fs::path path = dir / "app.db";
    { open_store(path); }
    raw_sql(path, "PRAGMA application_id = 1234");
    auto store = Store::open(path);
    REQUIRE_FALSE(store.ok());
    CHECK(store.error().code() == ErrorCode::kCorrupt);
    CHECK_THAT(store.error().what(), Contains("application_id is 0x000004d2"));
  }
  SECTION("a directory") {
    auto store = Store::open(dir);
    REQUIRE_FALSE(store.ok());
    CHECK_THAT(store.error().what(), Contains("is a directory"));
  }
}

TEST_CASE("Store::open refuses a store whose tables do not match its version", "[store]") {
  const fs::path dir = motiondb::test::temp_dir("store_mismatch");
  const fs::path path = dir / "damaged.db";
  { open_store(path); }

  SECTION("a missing table") {
    raw_sql(path, "DROP TABLE take_channels");
    auto store = Store::open(path);
    REQUIRE_FALSE(store.ok());
    CHECK(store.error().code() == ErrorCode::kCorrupt);
    CHECK(store.error().to_string() ==
          path.string() + ": table take_channels is missing (schema version " +
              std::to_string(Store::library_schema_version()) + " defines it)");
  }
  SECTION("a changed table") {
    raw_sql(path, "ALTER TABLE take ADD COLUMN extra TEXT");
    auto store = Store::open(path);
    REQUIRE_FALSE(store.ok());
    CHECK_THAT(store.error().where(), Contains(path.string() + ": table take"));
    CHECK_THAT(store.error().what(), Contains("extra TEXT") && Contains("differ"));
  }
  SECTION("an edited migration") {
    raw_sql(path, "UPDATE schema_migration SET sha256 = '" + std::string(64, '0') + "'");
    auto store = Store::open(path);
    REQUIRE_FALSE(store.ok());
    CHECK_THAT(store.error().to_string(), Contains("0001_init.sql was applied with sha256 0000") &&
                                              Contains("a released migration was edited"));
  }
  SECTION("a user_version without the migrations") {
    const fs::path bare = dir / "bare.db";
    const std::string version = std::to_string(Store::library_schema_version());
    raw_sql(bare, "PRAGMA application_id = " + std::to_string(motiondb::kStoreApplicationId) +
                      "; PRAGMA user_version = " + version);
    auto store = Store::open(bare);
    REQUIRE_FALSE(store.ok());
    CHECK_THAT(store.error().what(),
               Contains("is missing (schema version " + version + " defines it)"));
  }
}

namespace {

// doc/schema.md, cut at its "### " headings: each heading line with the text below it.
std::vector<std::pair<std::string, std::string>> schema_doc_sections() {
  std::istringstream doc(
      motiondb::test::read_file(motiondb::test::source_dir() / ".." / "doc" / "schema.md"));
  std::vector<std::pair<std::string, std::string>> sections;
  std::string line;
  while (std::getline(doc, line)) {
    if (line.rfind("### ", 0) == 0) {
      sections.emplace_back(line, "");
    } else if (!sections.empty()) {
      sections.back().second += line + "\n";
    }
  }
  return sections;
}

// The `...` spans of a text, in order.
std::vector<std::string> backticked(const std::string& text) {
  std::vector<std::string> spans;
  for (std::size_t open = text.find('`'); open != std::string::npos;) {
    const std::size_t close = text.find('`', open + 1);
    if (close == std::string::npos) break;
    spans.push_back(text.substr(open + 1, close - open - 1));
    open = text.find('`', close + 1);
  }
  return spans;
}

// Whether doc/schema.md lists `column` of `table` (columns: the table's own order): in the first
// cell of a table row of a section whose heading names `table` or `table.column`, by name or
// inside a range "`first` … `last`".
bool documents_column(const std::vector<std::pair<std::string, std::string>>& sections,
                      const std::string& table, const std::vector<std::string>& columns,
                      const std::string& column) {
  const auto position = [&](const std::string& name) {
    return std::find(columns.begin(), columns.end(), name) - columns.begin();
  };
  for (const auto& [heading, body] : sections) {
    bool about_table = false;
    for (const std::string& name : backticked(heading)) {
      if (name == table || name.rfind(table + ".", 0) == 0) about_table = true;
    }
    if (!about_table) continue;
    std::istringstream lines(body);
    std::string row;
    while (std::getline(lines, row)) {
      if (row.rfind("| ", 0) != 0 || row.rfind("| column", 0) == 0) continue;
      const std::string cell = row.substr(0, row.find('|', 1));
      const std::vector<std::string> names = backticked(cell);
      if (std::find(names.begin(), names.end(), column) != names.end()) return true;
      if (names.size() == 2 && cell.find("…") != std::string::npos) {
        const auto at = position(column);
        if (position(names[0]) <= at && at <= position(names[1]) &&
            position(names[1]) < static_cast<std::ptrdiff_t>(columns.size())) {
          return true;
        }
      }
    }
  }
  return false;
}

// The text of every "- `view`: ..." item of doc/schema.md, continuation lines included.
std::string view_items(const std::string& view) {
  std::istringstream doc(
      motiondb::test::read_file(motiondb::test::source_dir() / ".." / "doc" / "schema.md"));
  std::string text;
  std::string line;
  bool inside = false;
  while (std::getline(doc, line)) {
    if (line.rfind("- ", 0) == 0 || line.empty() || line[0] != ' ') {
      inside = line.rfind("- `" + view + "`", 0) == 0;
    }
    if (inside) text += line + "\n";
  }
  return text;
}

bool names_word(const std::string& text, const std::string& word) {
  for (std::size_t at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) {
    const auto part = [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
    };
    const bool starts = at == 0 || !part(text[at - 1]);
    const bool ends = at + word.size() == text.size() || !part(text[at + word.size()]);
    if (starts && ends) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("doc/schema.md documents every table, column and view of a fresh store",
          "[store][schema][issue24]") {
  const fs::path path = motiondb::test::temp_dir("store_schema_doc") / "fresh.db";
  { open_store(path); }
  const auto sections = schema_doc_sections();
  const std::vector<std::string> tables = motiondb::test::query_rows(
      path,
      "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' "
      "ORDER BY name");
  CHECK(tables.size() >= 16);
  for (const std::string& table : tables) {
    const std::vector<std::string> columns = motiondb::test::query_rows(
        path, "SELECT name FROM pragma_table_info('" + table + "') ORDER BY cid");
    REQUIRE_FALSE(columns.empty());
    for (const std::string& column : columns) {
      INFO("table " << table << ", column " << column);
      CHECK(documents_column(sections, table, columns, column));
    }
  }
  const std::vector<std::string> views = motiondb::test::query_rows(
      path, "SELECT name FROM sqlite_master WHERE type = 'view' ORDER BY name");
  CHECK(views.size() >= 8);
  for (const std::string& view : views) {
    const std::string items = view_items(view);
    INFO("view " << view);
    REQUIRE_FALSE(items.empty());
    for (const std::string& column : motiondb::test::query_rows(
             path, "SELECT name FROM pragma_table_info('" + view + "') ORDER BY cid")) {
      INFO("column " << column);
      CHECK(names_word(items, column));
    }
  }
  // The checks can fail: an undocumented column is found.
  CHECK_FALSE(documents_column(sections, "take", {"id", "colour"}, "colour"));
  CHECK_FALSE(names_word(view_items("take_overview"), "colour"));
}

TEST_CASE("StoreOptions: create_if_missing and read_only", "[store]") {
  const fs::path dir = motiondb::test::temp_dir("store_options");
  StoreOptions no_create;
  no_create.create_if_missing = false;
  auto missing = Store::open(dir / "missing.db", no_create);
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK(missing.error().where() == (dir / "missing.db").string());
  CHECK_FALSE(fs::exists(dir / "missing.db"));

  StoreOptions read_only;
  read_only.read_only = true;
  CHECK_FALSE(Store::open(dir / "missing.db", read_only).ok());

  const fs::path path = dir / "store.db";
  { open_store(path); }
  Store store = open_store(path, read_only);
  CHECK(store.schema_version() == Store::library_schema_version());
  auto session = store.insert_import_session("read-only attempt");
  REQUIRE_FALSE(session.ok());
  CHECK_THAT(session.error().to_string(), Contains(path.string() + ": table import_session"));
}

TEST_CASE("StoreOptions::existing and existing_read_only open only a store that is there",
          "[store]") {
  const fs::path dir = motiondb::test::temp_dir("store_options_existing");
  CHECK_FALSE(StoreOptions::existing().create_if_missing);
  CHECK_FALSE(StoreOptions::existing().read_only);
  CHECK(StoreOptions::existing().busy_timeout_ms == StoreOptions().busy_timeout_ms);
  CHECK(StoreOptions::existing_read_only().read_only);
  for (const StoreOptions& options :
       {StoreOptions::existing(), StoreOptions::existing_read_only()}) {
    auto missing = Store::open(dir / "missing.db", options);
    REQUIRE_FALSE(missing.ok());
    CHECK(missing.error().code() == ErrorCode::kNotFound);
  }
  CHECK_FALSE(fs::exists(dir / "missing.db"));
  const fs::path path = dir / "store.db";
  { open_store(path); }
  CHECK(open_store(path, StoreOptions::existing()).insert_import_session("writes").ok());
  CHECK_FALSE(
      open_store(path, StoreOptions::existing_read_only()).insert_import_session("no").ok());
}

TEST_CASE("insert_skeleton shares identical skeletons", "[store]") {
  Store store = open_store(motiondb::test::temp_dir("store_dedup") / "s.db");
  const Skeleton skeleton = motiondb::test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  auto first = store.insert_skeleton(skeleton, rig);
  REQUIRE(first.ok());
  auto second = store.insert_skeleton(skeleton, rig);
  REQUIRE(second.ok());
  CHECK(second.value() == first.value());

  Skeleton renamed = skeleton;
  renamed.name = "another name";  // not part of the structure
  auto third = store.insert_skeleton(renamed, rig);
  REQUIRE(third.ok());
  CHECK(third.value() == first.value());

  Skeleton moved = skeleton;
  moved.joints[3].offset.x() += 1e-9;
  auto fourth = store.insert_skeleton(moved, rig);
  REQUIRE(fourth.ok());
  CHECK(fourth.value() != first.value());

  HandRig no_fingers = rig;
  for (auto& arm : no_fingers.arms) {
    for (auto& finger : arm.fingers) finger.clear();
  }
  auto fifth = store.insert_skeleton(skeleton, no_fingers);
  REQUIRE(fifth.ok());
  CHECK(fifth.value() != first.value());

  auto loaded = store.load_skeleton(fifth.value());
  REQUIRE(loaded.ok());
  CHECK_FALSE(loaded.value().has_fingers);
  auto with_fingers = store.load_skeleton(first.value());
  REQUIRE(with_fingers.ok());
  CHECK(with_fingers.value().has_fingers == rig.has_fingers());
  auto summary = store.summary();
  REQUIRE(summary.ok());
  CHECK(summary.value().skeletons.size() == 3);
}

TEST_CASE("skeleton_sha256 covers structure and rig but not the name", "[store]") {
  const Skeleton skeleton = motiondb::test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  const std::string hash = motiondb::skeleton_sha256(skeleton, rig);
  CHECK(hash.size() == 64);
  Skeleton renamed = skeleton;
  renamed.name = "x";
  CHECK(motiondb::skeleton_sha256(renamed, rig) == hash);
  Skeleton other_joint_name = skeleton;
  other_joint_name.joints[1].name = "Spine0";
  CHECK(motiondb::skeleton_sha256(other_joint_name, rig) != hash);
  Skeleton scaled = skeleton;
  scaled.metres_per_unit = 0.0254;
  CHECK(motiondb::skeleton_sha256(scaled, rig) != hash);
  Skeleton reordered = skeleton;
  std::swap(reordered.joints[1].channels[0], reordered.joints[1].channels[1]);
  CHECK(motiondb::skeleton_sha256(reordered, rig) != hash);
  Skeleton negative_zero = skeleton;
  negative_zero.joints[0].offset.x() = -0.0;  // SQLite cannot keep the sign of zero
  CHECK(motiondb::skeleton_sha256(negative_zero, rig) == hash);
}

TEST_CASE("load_motion returns exactly the motion that was inserted", "[store][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 9u));
  INFO("seed " << seed);
  Store store = open_store(motiondb::test::temp_dir("store_roundtrip") / "r.db");
  Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(),
                                                static_cast<int>(10 + 17 * seed), seed);
  motion.frame_time = 1.0 / (29.0 + seed);
  motion.skeleton.joints[2].axis = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
  motion.channels(0, 0) = -0.0;
  motion.channels(1, 1) = std::numeric_limits<double>::denorm_min();
  const TakeId id = add_take(store, motion, new_take("take" + std::to_string(seed), "x"));

  auto loaded = store.load_motion(id);
  REQUIRE(loaded.ok());
  require_same_motion(loaded.value(), motion);
  CHECK(loaded.value().skeleton.name == motion.skeleton.name);
  CHECK(std::signbit(loaded.value().channels(0, 0)));

  auto take = store.load_take(id);
  REQUIRE(take.ok());
  const HandRig rig = rig_of(motion.skeleton);
  for (int j = 0; j < motion.skeleton.num_joints(); ++j) {
    CHECK(take.value().rig.role(j) == rig.role(j));
  }
  CHECK(take.value().record.frame_count == motion.num_frames());
  CHECK(take.value().record.gesture == std::optional<std::string>("wave"));
}

TEST_CASE("a take with zero frames round-trips", "[store]") {
  Store store = open_store(motiondb::test::temp_dir("store_empty_take") / "e.db");
  Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 0, 1);
  const TakeId id = add_take(store, motion, new_take("empty", "empty"));
  auto loaded = store.load_motion(id);
  REQUIRE(loaded.ok());
  CHECK(loaded.value().num_frames() == 0);
  CHECK(loaded.value().channels.cols() == motion.skeleton.num_channels());
}

TEST_CASE("get_take, list_takes and find_take_by_sha256", "[store]") {
  Store store = open_store(motiondb::test::temp_dir("store_list") / "l.db");
  const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 20, 3);
  NewTake a = new_take("a", "content a");
  NewTake b = new_take("b", "content b");
  b.gesture.reset();
  b.format = "amc";
  b.skeleton_source = "/captures/subject.asf";
  b.has_fingers = true;
  const TakeId id_a = add_take(store, motion, a);
  const TakeId id_b = add_take(store, motion, b);

  auto takes = store.list_takes();
  REQUIRE(takes.ok());
  REQUIRE(takes.value().size() == 2);
  CHECK(takes.value()[0].id == id_a);
  CHECK(takes.value()[1].id == id_b);
  const motiondb::TakeRecord& record = takes.value()[1];
  CHECK(record.name == "b");
  CHECK(record.source_path == b.source_path);
  CHECK(record.sha256 == b.sha256);
  CHECK(record.format == "amc");
  CHECK(record.skeleton_source == b.skeleton_source);
  CHECK_FALSE(record.gesture.has_value());
  CHECK(record.has_fingers);
  CHECK(record.frame_count == 20);
  CHECK(record.frame_time == motion.frame_time);
  CHECK(record.skeleton_id == takes.value()[0].skeleton_id);  // shared

  auto found = store.find_take_by_sha256(a.sha256);
  REQUIRE(found.ok());
  CHECK(found.value() == std::optional<TakeId>(id_a));
  std::string upper = a.sha256;
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  CHECK(store.find_take_by_sha256(upper).value() == std::optional<TakeId>(id_a));
  auto none = store.find_take_by_sha256(std::string(64, 'f'));
  REQUIRE(none.ok());
  CHECK_FALSE(none.value().has_value());

  auto got = store.get_take(id_b);
  REQUIRE(got.ok());
  CHECK(got.value().name == "b");
  auto missing = store.get_take(999);
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK_THAT(missing.error().where(), Contains(": table take, id 999"));
}

TEST_CASE("insert_take refuses inconsistent takes", "[store]") {
  Store store = open_store(motiondb::test::temp_dir("store_bad_take") / "b.db");
  const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 5, 4);
  auto session = store.insert_import_session("test");
  REQUIRE(session.ok());
  auto skeleton = store.insert_skeleton(motion.skeleton, rig_of(motion.skeleton));
  REQUIRE(skeleton.ok());
  const std::string before = dump(store);

  NewTake take = new_take("t", "t");
  auto expect_failure = [&](const NewTake& row, const Motion& m, const std::string& message) {
    auto id = store.insert_take(session.value(), row, skeleton.value(), m);
    REQUIRE_FALSE(id.ok());
    CHECK_THAT(id.error().to_string(), Contains(message));
  };
  NewTake bad_sha = take;
  bad_sha.sha256 = "abc";
  expect_failure(bad_sha, motion, "sha256 must be 64 lower-case hex digits");
  NewTake bad_format = take;
  bad_format.format = "fbx";
  expect_failure(bad_format, motion, "format must be 'bvh' or 'amc'");
  NewTake empty_gesture = take;
  empty_gesture.gesture = "";
  expect_failure(empty_gesture, motion, "empty gesture label");
  Motion narrow = motion;
  narrow.channels.conservativeResize(Eigen::NoChange, narrow.channels.cols() - 1);
  expect_failure(take, narrow, "columns");
  Motion no_time = motion;
  no_time.frame_time = 0.0;
  expect_failure(take, no_time, "frame time 0 s is outside the physical range");
  auto no_skeleton = store.insert_take(session.value(), take, 12345, motion);
  REQUIRE_FALSE(no_skeleton.ok());
  CHECK(no_skeleton.error().code() == ErrorCode::kNotFound);
  CHECK(dump(store) == before);

  REQUIRE(store.insert_take(session.value(), take, skeleton.value(), motion).ok());
  auto duplicate = store.insert_take(session.value(), take, skeleton.value(), motion);
  REQUIRE_FALSE(duplicate.ok());
  CHECK_THAT(duplicate.error().what(), Contains("already imported as take 1"));

  Skeleton broken = motion.skeleton;
  broken.joints[2].parent = 5;
  auto invalid = store.insert_skeleton(broken, HandRig());
  REQUIRE_FALSE(invalid.ok());
  CHECK(invalid.error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("Transaction rolls back unless committed", "[store]") {
  Store store = open_store(motiondb::test::temp_dir("store_txn") / "t.db");
  const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 8, 5);
  const std::string empty = dump(store);

  SECTION("destructor") {
    {
      auto txn = store.begin();
      REQUIRE(txn.ok());
      CHECK(store.in_transaction());
      add_take(store, motion, new_take("a", "a"));
      CHECK(dump(store) != empty);
    }
    CHECK_FALSE(store.in_transaction());
    CHECK(dump(store) == empty);
  }
  SECTION("explicit rollback") {
    auto txn = store.begin();
    REQUIRE(txn.ok());
    add_take(store, motion, new_take("a", "a"));
    REQUIRE(txn.value().rollback().ok());
    CHECK_FALSE(txn.value().active());
    CHECK(dump(store) == empty);
  }
  SECTION("commit") {
    auto txn = store.begin();
    REQUIRE(txn.ok());
    const TakeId id = add_take(store, motion, new_take("a", "a"));
    REQUIRE(txn.value().commit().ok());
    CHECK_FALSE(txn.value().commit().ok());  // already committed
    const std::string committed = dump(store);
    CHECK(committed != empty);
    // Survives reopening.
    Store reopened = open_store(store.path());
    CHECK(dump(reopened) == committed);
    CHECK(reopened.load_motion(id).ok());
  }
  SECTION("one at a time") {
    auto first = store.begin();
    REQUIRE(first.ok());
    auto second = store.begin();
    REQUIRE_FALSE(second.ok());
    CHECK_THAT(second.error().what(), Contains("already open"));
  }
  SECTION("a moved Store keeps its transaction") {
    auto txn = store.begin();
    REQUIRE(txn.ok());
    Store moved = std::move(store);
    add_take(moved, motion, new_take("a", "a"));
    REQUIRE(txn.value().commit().ok());
    CHECK(moved.list_takes().value().size() == 1);
  }
}

TEST_CASE("a second connection waits for the write lock and sees only committed data", "[store]") {
  const fs::path path = motiondb::test::temp_dir("store_two") / "two.db";
  Store writer = open_store(path);
  StoreOptions impatient;
  impatient.busy_timeout_ms = 50;
  Store other = open_store(path, impatient);
  const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 8, 6);
  auto txn = writer.begin();
  REQUIRE(txn.ok());
  add_take(writer, motion, new_take("a", "a"));
  CHECK(other.list_takes().value().empty());
  auto blocked = other.begin();
  REQUIRE_FALSE(blocked.ok());
  CHECK(blocked.error().code() == ErrorCode::kIoError);
  CHECK_THAT(blocked.error().to_string(), Contains(path.string()));
  REQUIRE(txn.value().commit().ok());
  CHECK(other.list_takes().value().size() == 1);
}

TEST_CASE("delete_take removes the take, its channels and an unused skeleton", "[store]") {
  const fs::path path = motiondb::test::temp_dir("store_delete") / "d.db";
  Store store = open_store(path);
  const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 8, 7);
  const TakeId a = add_take(store, motion, new_take("a", "a"));
  const TakeId b = add_take(store, motion, new_take("b", "b"));

  REQUIRE(store.delete_take(a).ok());
  CHECK(raw_text(path, "SELECT count(*) FROM take_channels") == "1");
  CHECK(raw_text(path, "SELECT count(*) FROM skeleton") == "1");  // b still uses it
  CHECK_FALSE(store.get_take(a).ok());
  CHECK(store.load_motion(b).ok());

  REQUIRE(store.delete_take(b).ok());
  CHECK(raw_text(path, "SELECT count(*) FROM take") == "0");
  CHECK(raw_text(path, "SELECT count(*) FROM take_channels") == "0");
  CHECK(raw_text(path, "SELECT count(*) FROM skeleton") == "0");
  CHECK(raw_text(path, "SELECT count(*) FROM joint") == "0");

  auto again = store.delete_take(b);
  REQUIRE_FALSE(again.ok());
  CHECK(again.error().code() == ErrorCode::kNotFound);

  // Ids are never reused (AUTOINCREMENT), so an old id cannot name a new take.
  const TakeId c = add_take(store, motion, new_take("c", "c"));
  CHECK(c > b);
}

TEST_CASE("names with quotes, SQL and non-UTF-8 bytes round-trip", "[store]") {
  const fs::path path = motiondb::test::temp_dir("store_injection") / "i.db";
  Store store = open_store(path);
  Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 6, 8);
  const std::string nasty[] = {
      "O'Brien \"the\" hand",
      "x'); DROP TABLE take; --",
      "Robert\"); DELETE FROM joint WHERE (\"1\"=\"1",
      "\xff\xfe\x80 not utf-8 \xc3\x28",
      "%s %n ? ?1 :name @x $y",
  };
  motion.skeleton.name = nasty[1];
  motion.skeleton.joints[1].name = nasty[0];
  motion.skeleton.joints[2].name = nasty[3];
  motion.skeleton.joints[3].name = nasty[2];
  NewTake take = new_take(nasty[1], "nasty");
  take.source_path = std::string("/tmp/") + nasty[3] + ".bvh";
  take.gesture = nasty[4];
  take.skeleton_source = nasty[2];
  const TakeId id = add_take(store, motion, take);

  auto loaded = store.load_take(id);
  REQUIRE(loaded.ok());
  require_same_motion(loaded.value().motion, motion);
  CHECK(loaded.value().motion.skeleton.name == nasty[1]);
  CHECK(loaded.value().record.name == nasty[1]);
  CHECK(loaded.value().record.source_path == take.source_path);
  CHECK(loaded.value().record.gesture == take.gesture);
  CHECK(loaded.value().record.skeleton_source == take.skeleton_source);
  CHECK(raw_text(path, "SELECT count(*) FROM take") == "1");
  CHECK(raw_text(path, "SELECT count(*) FROM joint") ==
        std::to_string(motion.skeleton.num_joints()));
  auto summary = store.summary();
  REQUIRE(summary.ok());
  REQUIRE(summary.value().gestures.size() == 1);
  CHECK(summary.value().gestures[0].gesture == nasty[4]);
}

TEST_CASE("load_skeleton and load_motion detect edited rows", "[store]") {
  const fs::path path = motiondb::test::temp_dir("store_corrupt") / "c.db";
  TakeId id = 0;
  {
    Store store = open_store(path);
    id = add_take(store, motiondb::test::random_motion(motiondb::test::test_skeleton(), 6, 9),
                  new_take("a", "a"));
  }
  SECTION("an offset changed by hand") {
    raw_sql(path, "UPDATE joint SET offset_x = offset_x + 1 WHERE idx = 2");
    Store store = open_store(path);
    auto motion = store.load_motion(id);
    REQUIRE_FALSE(motion.ok());
    CHECK(motion.error().code() == ErrorCode::kCorrupt);
    CHECK_THAT(motion.error().to_string(),
               Contains(path.string() + ": table skeleton, id 1") && Contains("sha256"));
  }
  SECTION("an unknown channel name") {
    raw_sql(path, "UPDATE joint SET channels = 'Zrotation Wrotation Xrotation' WHERE idx = 1");
    Store store = open_store(path);
    auto motion = store.load_motion(id);
    REQUIRE_FALSE(motion.ok());
    CHECK_THAT(motion.error().to_string(),
               Contains("table joint, skeleton_id 1, idx 1") && Contains("'Wrotation'"));
  }
  SECTION("a truncated channel blob") {
    raw_sql(path, "UPDATE take_channels SET data = substr(data, 1, 80)");
    Store store = open_store(path);
    auto motion = store.load_motion(id);
    REQUIRE_FALSE(motion.ok());
    CHECK_THAT(motion.error().to_string(),
               Contains("table take_channels, take_id 1") && Contains("80 bytes"));
  }
  SECTION("a missing joint row") {
    raw_sql(path, "DELETE FROM joint WHERE idx = 3");
    Store store = open_store(path);
    auto motion = store.load_motion(id);
    REQUIRE_FALSE(motion.ok());
    CHECK(motion.error().code() == ErrorCode::kCorrupt);
  }
}

TEST_CASE("summary counts takes, formats, skeletons and labels", "[store]") {
  Store store = open_store(motiondb::test::temp_dir("store_summary") / "s.db");
  const Motion a = motiondb::test::random_motion(motiondb::test::test_skeleton(), 30, 10);
  Motion b = motiondb::test::random_motion(motiondb::test::test_skeleton(), 12, 11);
  b.skeleton.metres_per_unit = 0.0254;
  NewTake t1 = new_take("t1", "1");
  NewTake t2 = new_take("t2", "2");
  t2.has_fingers = true;
  NewTake t3 = new_take("t3", "3");
  t3.gesture.reset();
  t3.format = "amc";
  NewTake t4 = new_take("t4", "4");
  t4.gesture = "bow";
  add_take(store, a, t1);
  add_take(store, a, t2);
  add_take(store, b, t3);
  add_take(store, b, t4);

  auto result = store.summary();
  REQUIRE(result.ok());
  const motiondb::StoreSummary& summary = result.value();
  CHECK(summary.schema_version == Store::library_schema_version());
  CHECK(summary.sessions == 4);
  CHECK(summary.takes == 4);
  CHECK(summary.takes_with_fingers == 1);
  CHECK(summary.unlabelled_takes == 1);
  REQUIRE(summary.formats.size() == 2);
  CHECK(summary.formats[0].format == "amc");
  CHECK(summary.formats[0].takes == 1);
  CHECK(summary.formats[0].frames == 12);
  CHECK(summary.formats[1].format == "bvh");
  CHECK(summary.formats[1].takes == 3);
  CHECK(summary.formats[1].frames == 72);
  CHECK(summary.formats[1].seconds == Approx(72 * a.frame_time));
  REQUIRE(summary.gestures.size() == 2);
  CHECK(summary.gestures[0].gesture == "bow");
  CHECK(summary.gestures[0].takes == 1);
  CHECK(summary.gestures[1].gesture == "wave");
  CHECK(summary.gestures[1].takes == 2);
  REQUIRE(summary.skeletons.size() == 2);
  CHECK(summary.skeletons[0].takes == 2);
  CHECK(summary.skeletons[0].joint_count == a.skeleton.num_joints());
  CHECK(summary.skeletons[0].channel_count == a.skeleton.num_channels());
  CHECK(summary.skeletons[1].metres_per_unit == 0.0254);
  CHECK(summary.skeletons[0].joint_names[0] == "Hips");
  const HandRig rig = rig_of(a.skeleton);
  CHECK(summary.skeletons[0].rig.arm(motiondb::Side::kRight).wrist ==
        rig.arm(motiondb::Side::kRight).wrist);
}

TEST_CASE("rig_from_roles inverts HandRig::role", "[store]") {
  const Skeleton skeleton = motiondb::test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  std::vector<std::string> roles;
  for (int i = 0; i < skeleton.num_joints(); ++i) roles.push_back(rig.role(i));
  const HandRig rebuilt = motiondb::rig_from_roles(roles);
  CHECK(rebuilt.root == rig.root);
  for (int s = 0; s < 2; ++s) {
    const motiondb::ArmRig& x = rig.arms[static_cast<std::size_t>(s)];
    const motiondb::ArmRig& y = rebuilt.arms[static_cast<std::size_t>(s)];
    CHECK(x.shoulder == y.shoulder);
    CHECK(x.elbow == y.elbow);
    CHECK(x.wrist == y.wrist);
    CHECK(x.fingers == y.fingers);
  }
  CHECK(rig.has_fingers());
  // Unknown roles are ignored; chain numbers order the finger joints.
  const HandRig odd = motiondb::rig_from_roles(
      {"root", "left.index.2", "sideways.wrist", "left.index.1", "left.wrist", "left.index.x"});
  CHECK(odd.root == 0);
  CHECK(odd.arm(motiondb::Side::kLeft).wrist == 4);
  CHECK(odd.arm(motiondb::Side::kLeft).fingers[1] == std::vector<int>{3, 1});
  CHECK(odd.arm(motiondb::Side::kRight).wrist == -1);
}

TEST_CASE("dump shows every row and changes with content", "[store]") {
  Store store = open_store(motiondb::test::temp_dir("store_dump") / "d.db");
  const std::string empty = dump(store);
  CHECK_THAT(empty,
             Contains("user_version " + std::to_string(Store::library_schema_version()) + "\n") &&
                 Contains("table take_channels\n") &&
                 Contains("schema table joint: CREATE TABLE joint"));
  const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 4, 12);
  add_take(store, motion, new_take("dumped", "d"));
  const std::string full = dump(store);
  CHECK_THAT(full, Contains("'dumped'") &&
                       Contains("blob(" + std::to_string(4 * motion.skeleton.num_channels() * 8) +
                                " bytes, sha256 "));
  CHECK(dump(store) == full);
}

TEST_CASE("an in-memory store works for tests and scratch work", "[store]") {
  Store store = open_store(":memory:");
  CHECK(store.schema_version() == Store::library_schema_version());
  const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 3, 13);
  const TakeId id = add_take(store, motion, new_take("m", "m"));
  auto loaded = store.load_motion(id);
  REQUIRE(loaded.ok());
  require_same_motion(loaded.value(), motion);
}
