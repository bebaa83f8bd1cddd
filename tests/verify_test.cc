#include "motiondb/verify.h"

#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <fstream>

#include "motiondb/analysis.h"
#include "motiondb/bvh.h"
#include "motiondb/eval/generator.h"
#include "motiondb/import.h"
#include "motiondb/indexing.h"
#include "test_util.h"

namespace {

using motiondb::VerifyCheck;

// A store of three generated takes (30 fps) with segments, a small model and exact indices.
std::filesystem::path make_store(const std::string& name, bool with_indices) {
  const std::filesystem::path dir = motiondb::test::temp_dir("verify_" + name);
  motiondb::GeneratorOptions generator;
  generator.fps = 30;
  generator.variations = 1;
  std::vector<std::filesystem::path> files;
  for (int g = 0; g < 3; ++g) {
    auto take = motiondb::generate_take(generator, g, 1);
    REQUIRE(take.ok());
    files.push_back(dir / (take.value().name + ".bvh"));
    REQUIRE(motiondb::save_bvh(take.value().motion, files.back()).ok());
  }
  const std::filesystem::path db = dir / "store.db";
  motiondb::Store store = motiondb::Store::open(db).value();
  motiondb::ImportOptions options;
  options.after_insert = motiondb::segmenting_hook({});
  motiondb::ImportSession session;
  REQUIRE(motiondb::import_files(store, files, options, &session).failed == 0);
  if (with_indices) {
    motiondb::TrainOptions train;
    train.spec = motiondb::test::simple_spec();
    train.spec.rbm.hidden = 8;
    train.spec.rbm.epochs = 1;
    train.spec.triplets.max_triplets = 100;
    train.finger.triplets_per_reference = 3;
    auto model = motiondb::train_store_model(store, train);
    REQUIRE(model.ok());
    motiondb::IndexBuildOptions build;
    build.algorithm = motiondb::IndexAlgorithm::kLinear;
    REQUIRE(
        motiondb::build_store_indices(store, model.value(), motiondb::default_index_dir(db), build)
            .ok());
  }
  return db;
}

void execute(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* handle = nullptr;
  REQUIRE(sqlite3_open(db.string().c_str(), &handle) == SQLITE_OK);
  char* message = nullptr;
  const int rc = sqlite3_exec(handle, sql.c_str(), nullptr, nullptr, &message);
  INFO((message ? message : ""));
  sqlite3_free(message);
  sqlite3_close(handle);
  REQUIRE(rc == SQLITE_OK);
}

const VerifyCheck& find(const std::vector<VerifyCheck>& checks, const std::string& subject,
                        const std::string& check) {
  for (const VerifyCheck& c : checks) {
    if (c.subject == subject && c.check == check) return c;
  }
  FAIL("no check " << subject << ": " << check);
  return checks.front();
}

}  // namespace

TEST_CASE("verify_store passes a store with its indices", "[verify]") {
  const auto db = make_store("good", true);
  auto checks = motiondb::verify_store(db);
  REQUIRE(checks.ok());
  for (const VerifyCheck& c : checks.value()) {
    INFO(c.subject << ": " << c.check << ": " << c.detail);
    CHECK(c.passed);
  }
  CHECK(motiondb::all_passed(checks.value()));
  int index_checks = 0;
  for (const VerifyCheck& c : checks.value()) index_checks += c.subject.rfind("index P", 0) == 0;
  CHECK(index_checks >= 1);
}

TEST_CASE("verify_store passes a newest model without indices while an older one answers",
          "[verify]") {
  const auto db = make_store("train_only", true);
  {
    motiondb::Store store = motiondb::Store::open(db).value();
    motiondb::TrainOptions train;  // as `motiondb index --train-only`: a model, no indices
    train.spec = motiondb::test::simple_spec();
    train.spec.rbm.hidden = 8;
    train.spec.rbm.epochs = 1;
    train.spec.rbm.seed = 2;
    train.spec.triplets.max_triplets = 100;
    REQUIRE(motiondb::train_store_model(store, train).ok());
  }
  auto checks = motiondb::verify_store(db);
  REQUIRE(checks.ok());
  for (const VerifyCheck& c : checks.value()) {
    INFO(c.subject << ": " << c.check << ": " << c.detail);
    CHECK(c.passed);
  }
  const VerifyCheck& answering = find(checks.value(), "queries", "a model with indices answers");
  CHECK_THAT(answering.detail, Catch::Contains("model 1, the newest with indices; model 2 (the "
                                               "newest) has none (trained with --train-only"));

  // Without any indices at all nothing answers: that fails.
  execute(db, "DELETE FROM phase_index");
  checks = motiondb::verify_store(db);
  REQUIRE(checks.ok());
  const VerifyCheck& none = find(checks.value(), "queries", "a model with indices answers");
  CHECK_FALSE(none.passed);
  CHECK_THAT(none.detail, Catch::Contains("no other model has any; run `motiondb index"));
}

TEST_CASE("verify_store names a take whose channel blob has the wrong size", "[verify]") {
  const auto db = make_store("channels", false);
  execute(db, "UPDATE take_channels SET data = substr(data, 1, 80) WHERE take_id = 2");
  auto checks = motiondb::verify_store(db);
  REQUIRE(checks.ok());
  CHECK_FALSE(motiondb::all_passed(checks.value()));
  const VerifyCheck& c = find(checks.value(), "takes", "channels = frames x channels");
  CHECK_FALSE(c.passed);
  CHECK(c.detail.find("take 2 (") != std::string::npos);
  CHECK(c.detail.find("channels blob 80 bytes") != std::string::npos);
  CHECK(find(checks.value(), "segments", "tile each take per hand").passed);
}

TEST_CASE("verify_store finds gaps in the segments and missing features", "[verify]") {
  const auto db = make_store("segments", false);
  SECTION("a deleted segment leaves a gap") {
    execute(db,
            "DELETE FROM segment WHERE id = (SELECT a.id FROM segment a JOIN segment b ON "
            "b.take_id = a.take_id AND b.scheme = a.scheme AND b.hand = a.hand AND b.ordinal = 2 "
            "WHERE a.scheme = 'five_phase' AND a.ordinal = 1 ORDER BY a.id LIMIT 1)");
    REQUIRE(motiondb::Store::open(db).value().count_segments(motiondb::Scheme::kFivePhase).ok());
    auto checks = motiondb::verify_store(db);
    REQUIRE(checks.ok());
    const VerifyCheck& c = find(checks.value(), "segments", "tile each take per hand");
    CHECK_FALSE(c.passed);
    CHECK(c.detail.find("(gap)") != std::string::npos);
    CHECK(c.detail.find(" five_phase ") != std::string::npos);
  }
  SECTION("a segment without its feature row") {
    execute(db, "DELETE FROM segment_features WHERE segment_id = 3");
    auto checks = motiondb::verify_store(db);
    REQUIRE(checks.ok());
    const VerifyCheck& c = find(checks.value(), "segments", "features present");
    CHECK_FALSE(c.passed);
    CHECK(c.detail.find("table segment, id 3: no features") != std::string::npos);
  }
}

TEST_CASE("verify_store reports damaged and stale indices", "[verify]") {
  const auto db = make_store("indices", true);
  const auto dir = motiondb::default_index_dir(db);
  SECTION("a flipped header byte") {
    std::filesystem::path header;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().extension() == ".mdbidx") header = entry.path();
    }
    REQUIRE_FALSE(header.empty());
    {
      std::fstream file(header, std::ios::in | std::ios::out | std::ios::binary);
      file.seekp(40);
      file.put('\x7f');
    }
    auto checks = motiondb::verify_store(db);
    REQUIRE(checks.ok());
    CHECK_FALSE(motiondb::all_passed(checks.value()));
    bool named = false;
    for (const VerifyCheck& c : checks.value()) {
      named =
          named || (!c.passed && c.detail.find(header.filename().string()) != std::string::npos);
    }
    CHECK(named);
  }
  SECTION("the store changed after indexing") {
    execute(db, "DELETE FROM take WHERE id = 3");
    auto checks = motiondb::verify_store(db);
    REQUIRE(checks.ok());
    CHECK_FALSE(find(checks.value(), "phase_index", "rows fit models and segments").passed);
    bool stale = false;
    for (const VerifyCheck& c : checks.value()) {
      stale =
          stale || (!c.passed && c.detail.find("run `motiondb index --db") != std::string::npos);
    }
    CHECK(stale);
  }
}

TEST_CASE("issue 24: verify_store warns about takes not indexed and leftover files", "[verify]") {
  const auto db = make_store("warnings", true);
  auto checks = motiondb::verify_store(db);
  REQUIRE(checks.ok());
  CHECK(motiondb::all_passed(checks.value()));
  CHECK(motiondb::count_warnings(checks.value()) == 0);
  CHECK_FALSE(find(checks.value(), "phase_index", "every take in the index").warning);

  // A take imported after indexing: the indices still answer; a warning names the take.
  motiondb::GeneratorOptions generator;
  generator.fps = 30;
  auto take = motiondb::generate_take(generator, 5, 1);
  REQUIRE(take.ok());
  const auto file = db.parent_path() / (take.value().name + ".bvh");
  REQUIRE(motiondb::save_bvh(take.value().motion, file).ok());
  {
    motiondb::Store store = motiondb::Store::open(db).value();
    motiondb::ImportOptions options;
    options.after_insert = motiondb::segmenting_hook({});
    motiondb::ImportSession session;
    REQUIRE(motiondb::import_files(store, {file}, options, &session).imported == 1);
  }
  // And a partial file a killed `motiondb index` left.
  std::ofstream(motiondb::default_index_dir(db) / "model_5_phase_P2.mdbidx.tmp") << "partial";
  checks = motiondb::verify_store(db);
  REQUIRE(checks.ok());
  CHECK(motiondb::all_passed(checks.value()));
  CHECK(motiondb::count_warnings(checks.value()) == 2);
  const VerifyCheck& coverage = find(checks.value(), "phase_index", "every take in the index");
  CHECK(coverage.warning);
  CHECK_THAT(coverage.detail, Catch::Matchers::Contains("1 take of the store not in the index") &&
                                  Catch::Matchers::Contains("take 4 (" + take.value().name + ")"));
  const VerifyCheck& leftovers =
      find(checks.value(), "index folder", "no leftovers of killed runs");
  CHECK(leftovers.warning);
  CHECK_THAT(leftovers.detail, Catch::Matchers::Contains("model_5_phase_P2.mdbidx.tmp"));
  // With --index naming another folder, that folder's leftovers are the ones looked at.
  motiondb::VerifyOptions elsewhere;
  elsewhere.index_dir = db.parent_path() / "empty";
  std::filesystem::create_directories(*elsewhere.index_dir);
  checks = motiondb::verify_store(db, elsewhere);
  REQUIRE(checks.ok());
  CHECK_FALSE(find(checks.value(), "index folder", "no leftovers of killed runs").warning);
}

TEST_CASE("verify_store on a missing or foreign file", "[verify]") {
  const auto dir = motiondb::test::temp_dir("verify_missing");
  auto missing = motiondb::verify_store(dir / "nothere.db");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == motiondb::ErrorCode::kNotFound);
  {
    std::ofstream text(dir / "text.db");
    text << "not a database\n";
  }
  auto foreign = motiondb::verify_store(dir / "text.db");
  REQUIRE(foreign.ok());
  CHECK_FALSE(motiondb::all_passed(foreign.value()));
  CHECK_FALSE(foreign.value().front().passed);
}
