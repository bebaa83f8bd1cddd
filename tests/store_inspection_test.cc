#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <fstream>

#include "motiondb/analysis.h"
#include "motiondb/bvh.h"
#include "motiondb/eval/generator.h"
#include "motiondb/import.h"
#include "motiondb/indexing.h"
#include "motiondb/store.h"
#include "test_util.h"

namespace motiondb {
namespace {

// A store of `takes` generated takes (30 fps) with their segments.
std::filesystem::path make_store(const std::string& name, int takes = 2) {
  const std::filesystem::path dir = test::temp_dir("store_inspection_" + name);
  GeneratorOptions generator;
  generator.fps = 30;
  generator.variations = 1;
  std::vector<std::filesystem::path> files;
  for (int g = 0; g < takes; ++g) {
    auto take = generate_take(generator, g, 1);
    REQUIRE(take.ok());
    files.push_back(dir / (take.value().name + ".bvh"));
    REQUIRE(save_bvh(take.value().motion, files.back()).ok());
  }
  const std::filesystem::path db = dir / "store.db";
  Store store = Store::open(db).value();
  ImportOptions options;
  options.after_insert = segmenting_hook({});
  ImportSession session;
  REQUIRE(import_files(store, files, options, &session).failed == 0);
  return db;
}

void execute(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* handle = nullptr;
  REQUIRE(sqlite3_open(db.string().c_str(), &handle) == SQLITE_OK);
  const int rc = sqlite3_exec(handle, sql.c_str(), nullptr, nullptr, nullptr);
  sqlite3_close(handle);
  REQUIRE(rc == SQLITE_OK);
}

Store inspect(const std::filesystem::path& db) {
  Result<Store> store = Store::open_for_inspection(db);
  REQUIRE(store.ok());
  return std::move(store).value();
}

TEST_CASE("inspection reads a sound store's facts", "[store][inspection]") {
  const auto db = make_store("sound");
  const Store store = inspect(db);
  const auto integrity = store.inspect_integrity();
  REQUIRE(integrity.ok());
  CHECK(integrity.value() == std::vector<std::string>{"ok"});
  const auto dangling = store.inspect_foreign_keys();
  REQUIRE(dangling.ok());
  CHECK(dangling.value().empty());

  const auto takes = Store::open(db).value().list_takes();
  REQUIRE(takes.ok());
  REQUIRE(takes.value().size() == 2);
  const auto frames = store.inspect_take_frames();
  REQUIRE(frames.ok());
  REQUIRE(frames.value().size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    CHECK(frames.value()[i].take == takes.value()[i].id);
    CHECK(frames.value()[i].name == takes.value()[i].name);
    CHECK(frames.value()[i].frame_count == takes.value()[i].frame_count);
  }
  const auto sizes = store.inspect_channel_sizes();
  REQUIRE(sizes.ok());
  REQUIRE(sizes.value().size() == 2);
  for (const TakeChannelsSize& s : sizes.value()) {
    REQUIRE(s.channel_count.has_value());
    REQUIRE(s.blob_bytes.has_value());
    CHECK(*s.blob_bytes == s.frame_count * *s.channel_count * 8);
  }

  const auto spans = store.inspect_segment_spans();
  REQUIRE(spans.ok());
  REQUIRE_FALSE(spans.value().empty());
  std::int64_t next = 0;
  for (std::size_t i = 0; i < spans.value().size(); ++i) {
    const SegmentSpan& s = spans.value()[i];
    const bool fresh = i == 0 || s.take != spans.value()[i - 1].take ||
                       s.scheme != spans.value()[i - 1].scheme ||
                       s.hand != spans.value()[i - 1].hand;
    if (fresh) next = 0;
    CHECK(s.first_frame == next);
    next = s.last_frame + 1;
  }
  const auto bare = store.inspect_segments_without_features();
  REQUIRE(bare.ok());
  CHECK(bare.value().empty());
  const auto models = store.list_model_ids();
  REQUIRE(models.ok());
  CHECK(models.value().empty());
}

TEST_CASE("inspection names damaged rows", "[store][inspection]") {
  const auto db = make_store("damaged");
  const std::int64_t victim = inspect(db).inspect_segment_spans().value().front().segment_id;
  execute(db, "UPDATE take_channels SET data = substr(data, 1, 80) WHERE take_id = 2");
  execute(db, "DELETE FROM segment_features WHERE segment_id = " + std::to_string(victim));
  execute(db, "DELETE FROM take_channels WHERE take_id = 1");
  const Store store = inspect(db);
  const auto sizes = store.inspect_channel_sizes();
  REQUIRE(sizes.ok());
  REQUIRE(sizes.value().size() == 2);
  CHECK(sizes.value()[0].take == 1);
  CHECK_FALSE(sizes.value()[0].blob_bytes.has_value());
  CHECK(sizes.value()[1].take == 2);
  CHECK(sizes.value()[1].blob_bytes == std::optional<std::int64_t>(80));
  const auto bare = store.inspect_segments_without_features();
  REQUIRE(bare.ok());
  CHECK(bare.value() == std::vector<std::int64_t>{victim});
}

TEST_CASE("list_model_ids lists every model in id order", "[store][inspection]") {
  const auto db = make_store("models", 3);
  Store store = Store::open(db).value();
  TrainOptions train;
  train.spec = test::simple_spec();
  train.spec.rbm.hidden = 8;
  train.spec.rbm.epochs = 1;
  train.spec.triplets.max_triplets = 100;
  train.finger.triplets_per_reference = 3;
  auto first = train_store_model(store, train);
  REQUIRE(first.ok());
  auto second = train_store_model(store, train);
  REQUIRE(second.ok());
  const auto ids = store.list_model_ids();
  REQUIRE(ids.ok());
  REQUIRE(ids.value().size() == 2);
  CHECK(ids.value()[0] < ids.value()[1]);
  CHECK(store.latest_model().value() == ids.value()[1]);
}

TEST_CASE("open_for_inspection opens what open refuses, and inspection then reports SQLite's error",
          "[store][inspection]") {
  const auto dir = test::temp_dir("store_inspection_foreign");
  { std::ofstream(dir / "text.db") << "not a database\n"; }
  StoreOptions options;
  options.create_if_missing = false;
  options.read_only = true;
  CHECK_FALSE(Store::open(dir / "text.db", options).ok());
  const Store store = inspect(dir / "text.db");
  const auto integrity = store.inspect_integrity();
  REQUIRE_FALSE(integrity.ok());
  CHECK_THAT(integrity.error().to_string(), Catch::Contains("text.db"));
  CHECK_FALSE(store.inspect_take_frames().ok());
  const auto missing = Store::open_for_inspection(dir / "nothere.db");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kIoError);
  CHECK_THAT(missing.error().what(), Catch::StartsWith("cannot open: "));
}

}  // namespace
}  // namespace motiondb
