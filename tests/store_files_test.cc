// A store's files (issue 24): index paths relative to the store's index folder (copies and moves
// keep answering from their own files), an index that keeps answering after new takes are imported
// (counting the takes it does not cover) and turns stale when its segments change, the older
// models an index run prunes, the leftovers of killed runs, a first import that fails, and a store
// read by another user from a folder that user cannot write.
#include <grp.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "motiondb/analysis.h"
#include "motiondb/bvh.h"
#include "motiondb/eval/generator.h"
#include "motiondb/import.h"
#include "motiondb/indexing.h"
#include "motiondb/query.h"
#include "motiondb/verify.h"
#include "test_util.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

// Generated takes (30 fps) written as BVH files into `dir`: gestures [first, first + count).
std::vector<fs::path> write_generated(const fs::path& dir, int first, int count) {
  GeneratorOptions generator;
  generator.fps = 30;
  generator.variations = 1;
  std::vector<fs::path> files;
  for (int g = first; g < first + count; ++g) {
    Result<GeneratedTake> take = generate_take(generator, g, 1);
    REQUIRE(take.ok());
    files.push_back(dir / (take.value().name + ".bvh"));
    REQUIRE(save_bvh(take.value().motion, files.back()).ok());
  }
  return files;
}

ImportOptions segmenting() {
  ImportOptions options;
  options.after_insert = segmenting_hook({});
  return options;
}

void import_into(Store& store, const std::vector<fs::path>& files, bool replace = false) {
  ImportOptions options = segmenting();
  options.replace = replace;
  ImportSession session;
  const ImportReport report = import_files(store, files, options, &session);
  REQUIRE(report.failed == 0);
}

std::int64_t train_small(Store& store, std::uint64_t seed = 1) {
  TrainOptions train;
  train.spec = test::simple_spec();
  train.spec.use_rbm = false;
  train.spec.triplets.max_triplets = 100;
  train.spec.triplets.seed = seed;
  train.finger.triplets_per_reference = 3;
  Result<std::int64_t> model = train_store_model(store, train);
  INFO((model.ok() ? "" : model.error().to_string()));
  REQUIRE(model.ok());
  return model.value();
}

void index_into(Store& store, std::int64_t model, const fs::path& dir) {
  IndexBuildOptions build;
  build.algorithm = motiondb::IndexAlgorithm::kLinear;
  const Result<std::vector<BuiltIndex>> built = build_store_indices(store, model, dir, build);
  INFO((built.ok() ? "" : built.error().to_string()));
  REQUIRE(built.ok());
}

// A store of three generated takes in `dir`/store.db with a model and its exact indices in the
// store's index folder.
struct IndexedStore {
  fs::path dir, db;
  Store store;
  std::int64_t model = 0;
};

IndexedStore indexed_store(const std::string& name) {
  const fs::path dir = test::temp_dir(name);
  const fs::path db = dir / "store.db";
  Store store = Store::open(db).value();
  import_into(store, write_generated(dir, 0, 3));
  const std::int64_t model = train_small(store);
  index_into(store, model, store_index_folder(db));
  return {dir, db, std::move(store), model};
}

std::string loaded_outcome(const Store& store, const IndexLoadRequest& request = {}) {
  const Result<LoadedIndices> loaded = load_store_indices(store, request);
  return loaded.ok() ? "ok" : loaded.error().to_string();
}

TEST_CASE("issue 24: phase_index paths are relative to the store's index folder",
          "[indexing][store]") {
  IndexedStore s = indexed_store("relative_paths");
  const std::vector<std::string> recorded =
      test::query_rows(s.db, "SELECT header_path FROM phase_index ORDER BY phase");
  REQUIRE_FALSE(recorded.empty());
  for (const std::string& path : recorded) {
    CHECK_THAT(path, Catch::Matchers::StartsWith("model_" + std::to_string(s.model) + "_phase_P"));
    CHECK(path.find('/') == std::string::npos);
  }
  // The typed rows give the resolved file, inside the store's folder.
  for (const PhaseIndexRecord& r : s.store.list_phase_indices(s.model).value()) {
    CHECK(fs::path(r.header_path).parent_path() == store_index_folder(s.db));
    CHECK(fs::exists(r.header_path));
  }
  CHECK(store_index_folder(s.db) == fs::path(s.db.string() + ".indices"));
  CHECK(default_index_dir(s.db) == store_index_folder(s.db));

  // A folder elsewhere is recorded relative to the index folder, and resolves back.
  const fs::path elsewhere = s.dir / "elsewhere";
  index_into(s.store, s.model, elsewhere);
  for (const std::string& path : test::query_rows(s.db, "SELECT header_path FROM phase_index")) {
    CHECK_THAT(path, Catch::Matchers::StartsWith("../elsewhere/model_"));
  }
  for (const PhaseIndexRecord& r : s.store.list_phase_indices(s.model).value()) {
    CHECK(fs::path(r.header_path).parent_path() == elsewhere);
  }
  CHECK(loaded_outcome(s.store) == "ok");
}

TEST_CASE("issue 24: a copied or moved store answers from its own index files",
          "[indexing][store]") {
  IndexedStore s = indexed_store("copied_store");
  s.store = Store::open(":memory:").value();  // closed: the file holds every row (no -wal)
  const fs::path copy = s.dir / "copy";
  fs::create_directories(copy);
  fs::copy_file(s.db, copy / "store.db");
  fs::copy(store_index_folder(s.db), store_index_folder(copy / "store.db"));
  fs::copy_file(s.db, s.dir / "renamed.db");  // a copy beside the original, under another name
  fs::remove_all(store_index_folder(s.db));

  const Store copied = Store::open(copy / "store.db", StoreOptions::existing_read_only()).value();
  CHECK(loaded_outcome(copied) == "ok");
  for (const PhaseIndexRecord& r : copied.list_phase_indices(s.model).value()) {
    CHECK(fs::path(r.header_path).parent_path() == store_index_folder(copy / "store.db"));
  }
  const Store renamed =
      Store::open(s.dir / "renamed.db", StoreOptions::existing_read_only()).value();
  const std::string refused = loaded_outcome(renamed);
  CHECK_THAT(refused, Contains((s.dir / "renamed.db.indices").string()) &&
                          Contains("index header does not exist") &&
                          Contains("run `motiondb index --db " + (s.dir / "renamed.db").string()) &&
                          Contains("--index DIR"));
  // --index names the folder that holds the files.
  IndexLoadRequest request;
  request.index_dir = store_index_folder(copy / "store.db");
  CHECK(loaded_outcome(renamed, request) == "ok");
  request.index_dir = s.dir / "nothing_here";
  CHECK_THAT(loaded_outcome(renamed, request),
             Contains((s.dir / "nothing_here").string()) && Contains("does not exist"));
}

// Turns the store back into schema 5 with absolute index paths, as motiondb before issue 24 wrote
// them: 0003's phase_index (no CHECK on the path), no migrations 6 and 7.
void downgrade_to_schema_5(const fs::path& db) {
  const std::string models_sql =
      test::read_file(test::source_dir() / ".." / "schemas" / "0003_models.sql");
  const std::size_t begin = models_sql.find("CREATE TABLE phase_index (");
  const std::size_t end = models_sql.find(") WITHOUT ROWID;", begin);
  REQUIRE(end != std::string::npos);
  test::undo_versions_after_6(db);
  test::raw_sql(db,
                "CREATE TABLE old_rows AS SELECT * FROM phase_index; DROP TABLE phase_index; " +
                    models_sql.substr(begin, end + 16 - begin) +
                    " INSERT INTO phase_index SELECT * FROM old_rows; DROP TABLE old_rows;"
                    " DELETE FROM schema_migration WHERE version >= 6; PRAGMA user_version = 5;");
}

TEST_CASE("issue 24: migration 6 makes the absolute index paths of older stores relative",
          "[indexing][store]") {
  IndexedStore s = indexed_store("migrate_paths");
  const fs::path custom = s.dir / "custom";
  s.store = Store::open(":memory:").value();  // closes the store
  downgrade_to_schema_5(s.db);
  const std::string folder = fs::absolute(store_index_folder(s.db)).string();
  // Phase P1 in the store's own folder; P2 in a folder named like another store's (a copy made
  // before the migration: its own folder is meant); P3 in a custom folder.
  test::raw_sql(s.db, "UPDATE phase_index SET header_path = '" + folder +
                          "/' || header_path; UPDATE phase_index SET header_path = '/old/place/"
                          "other.db.indices/model_1_phase_P2.mdbidx' WHERE phase = 'P2';"
                          "UPDATE phase_index SET header_path = '" +
                          custom.string() + "/model_1_phase_P3.mdbidx' WHERE phase = 'P3';");
  REQUIRE_FALSE(Store::open(s.db, StoreOptions::existing_read_only()).ok());  // needs migrating
  s.store = Store::open(s.db).value();
  CHECK(s.store.schema_version() == Store::library_schema_version());
  CHECK(test::query_rows(s.db,
                         "SELECT phase, header_path FROM phase_index WHERE phase <= 'P3' "
                         "ORDER BY phase") ==
        std::vector<std::string>{"P1|model_1_phase_P1.mdbidx", "P2|model_1_phase_P2.mdbidx",
                                 "P3|../custom/model_1_phase_P3.mdbidx"});
  // The new rule holds from now on: no absolute path gets in.
  sqlite3* raw = nullptr;
  REQUIRE(sqlite3_open(s.db.c_str(), &raw) == SQLITE_OK);
  sqlite3_extended_result_codes(raw, 1);
  const int rc = sqlite3_exec(raw, "UPDATE phase_index SET header_path = '/abs/x.mdbidx'", nullptr,
                              nullptr, nullptr);
  sqlite3_close(raw);
  CHECK(rc == SQLITE_CONSTRAINT_CHECK);
}

TEST_CASE("issue 24: an index keeps answering after an import and counts the takes it misses",
          "[indexing][store]") {
  IndexedStore s = indexed_store("coverage");
  {
    const Result<LoadedIndices> loaded = load_store_indices(s.store);
    REQUIRE(loaded.ok());
    CHECK(loaded.value().takes_not_indexed == 0);
    CHECK(loaded.value().note.empty());
  }
  fs::create_directories(s.dir / "more");
  import_into(s.store, write_generated(s.dir / "more", 3, 2));  // two new takes
  const Result<LoadedIndices> loaded = load_store_indices(s.store);
  INFO((loaded.ok() ? "" : loaded.error().to_string()));
  REQUIRE(loaded.ok());
  CHECK(loaded.value().model_id == s.model);
  CHECK(loaded.value().takes_not_indexed == 2);
  CHECK_THAT(loaded.value().note, Contains("2 takes of the store are not in the index") &&
                                      Contains("motiondb index --db " + s.db.string()));
  const std::vector<PhaseIndexRecord> rows = s.store.list_phase_indices(s.model).value();
  CHECK(takes_not_indexed(s.store, rows).value().size() == 2);

  // A query says so, and in its JSON.
  const StoredTake take = s.store.load_take(1).value();
  const QueryResult result =
      query_motion(s.store, loaded.value(), take.motion, take.rig, QueryOptions()).value();
  CHECK(result.note == loaded.value().note);
  CHECK_THAT(query_result_json(result, take.motion.frame_time),
             Contains("\"note\": \"2 takes of the store are not in the index"));

  // Indexed segments that change make it stale: a take re-imported (--replace)...
  const std::vector<fs::path> first = write_generated(s.dir, 0, 1);
  import_into(s.store, first, /*replace=*/true);
  const Result<LoadedIndices> replaced = load_store_indices(s.store);
  REQUIRE_FALSE(replaced.ok());
  CHECK(replaced.error().code() == ErrorCode::kStale);
  CHECK_THAT(replaced.error().what(), Contains("segments_sha256"));
  // ... and a new index covers every take again.
  const std::int64_t second = train_small(s.store, 2);
  index_into(s.store, second, store_index_folder(s.db));
  CHECK(load_store_indices(s.store).value().takes_not_indexed == 0);
  // Re-segmenting every take (new segment rows) makes it stale too.
  REQUIRE(resegment_store(s.store, SegmentationOptions()).ok());
  const Result<LoadedIndices> resegmented = load_store_indices(s.store);
  REQUIRE_FALSE(resegmented.ok());
  CHECK(resegmented.error().code() == ErrorCode::kStale);
}

TEST_CASE("issue 24: an index run prunes the models older than the one that answers",
          "[indexing][store]") {
  IndexedStore s = indexed_store("prune");
  const std::int64_t train_only = train_small(s.store, 2);  // `motiondb index --train-only`
  CHECK(test::query_rows(s.db, "SELECT id FROM model ORDER BY id") ==
        std::vector<std::string>{std::to_string(s.model), std::to_string(train_only)});
  // The answering model stays while a newer one has no indices.
  CHECK(load_store_indices(s.store).value().model_id == s.model);
  EvaluationRecord evaluation;
  evaluation.protocol = "loto";
  evaluation.configuration = "full";
  evaluation.result_json = "{}";
  evaluation.model_id = s.model;
  REQUIRE(s.store.insert_evaluation(evaluation).ok());

  const std::int64_t third = train_small(s.store, 3);
  index_into(s.store, third, store_index_folder(s.db));
  CHECK(test::query_rows(s.db, "SELECT id FROM model") ==
        std::vector<std::string>{std::to_string(third)});
  CHECK(test::query_rows(s.db, "SELECT count(*) FROM metric WHERE model_id <> " +
                                   std::to_string(third)) == std::vector<std::string>{"0"});
  // The evaluation stays, without its model.
  CHECK(test::query_rows(s.db, "SELECT protocol, model_id IS NULL FROM evaluation") ==
        std::vector<std::string>{"loto|1"});
  CHECK(load_store_indices(s.store).value().model_id == third);

  // A model newer than the one indexed is kept (it may be indexed next).
  const std::int64_t fourth = train_small(s.store, 4);
  index_into(s.store, third, store_index_folder(s.db));
  CHECK(test::query_rows(s.db, "SELECT id FROM model ORDER BY id") ==
        std::vector<std::string>{std::to_string(third), std::to_string(fourth)});
}

// A process id that is certainly not running: a child that has exited and been reaped.
pid_t dead_pid() {
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) _exit(0);
  REQUIRE(waitpid(pid, nullptr, 0) == pid);
  return pid;
}

void touch(const fs::path& path) { std::ofstream(path) << "partial"; }

TEST_CASE("issue 24: an index run removes the partial files of killed runs in its folder",
          "[indexing][store]") {
  IndexedStore s = indexed_store("index_leftovers");
  const fs::path folder = store_index_folder(s.db);
  const std::string dead = std::to_string(dead_pid());
  const std::string alive = std::to_string(getpid());
  const std::int64_t next = s.model + 1;  // the model the next index run trains
  const std::string next_stem = "model_" + std::to_string(next) + "_phase_P1";
  // A killed index run's partial files, its complete header of a set never recorded, and a
  // killed query's check record.
  const std::vector<std::string> leftovers = {
      "model_9_phase_P1.mdbidx.tmp", "model_9_phase_P2-0123456789abcdef.flann.tmp",
      "model_9_phase_P3.mdbidx", next_stem + ".mdbidx.checked." + dead + "-3.tmp"};
  const std::vector<std::string> kept = {
      next_stem + ".mdbidx.checked." + alive + "-3.tmp",  // a query writing its record now
      "notes.txt.tmp", "other.db"};
  for (const std::string& name : leftovers) touch(folder / name);
  for (const std::string& name : kept) touch(folder / name);
  std::vector<std::string> found;
  for (const fs::path& p : leftover_index_files(folder, s.model).value()) {
    found.push_back(p.filename().string());
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> expected = leftovers;
  std::sort(expected.begin(), expected.end());
  CHECK(found == expected);

  REQUIRE(train_small(s.store, 2) == next);
  index_into(s.store, next, folder);
  for (const std::string& name : leftovers) CHECK_FALSE(fs::exists(folder / name));
  for (const std::string& name : kept) CHECK(fs::exists(folder / name));
  CHECK(leftover_index_files(folder, next).value().empty());
  CHECK(leftover_index_files(s.dir / "no_such_folder", next).value().empty());
}

TEST_CASE("issue 24: a batch removes the temporaries its killed runs left of its outputs",
          "[query][store]") {
  IndexedStore s = indexed_store("batch_leftovers");
  const fs::path out = s.dir / "out";
  fs::create_directories(out);
  const std::vector<fs::path> inputs = write_generated(s.dir, 0, 1);
  const std::string name = inputs.front().stem().string() + ".bvh";
  const std::string dead = std::to_string(dead_pid());
  touch(out / (name + "." + dead + "-0.tmp"));                      // a killed batch's
  touch(out / (name + "." + std::to_string(getpid()) + "-7.tmp"));  // a live writer's
  touch(out / ("other.bvh." + dead + "-0.tmp"));                    // not one of these outputs
  BatchQueryRequest request;
  request.db = s.db;
  request.inputs = inputs;
  request.outputs = batch_output_paths(inputs, out).value();
  request.force = true;
  const Result<BatchSummary> summary = query_batch(request, {});
  REQUIRE(summary.ok());
  CHECK(summary.value().failed == 0);
  CHECK_FALSE(fs::exists(out / (name + "." + dead + "-0.tmp")));
  CHECK(fs::exists(out / (name + "." + std::to_string(getpid()) + "-7.tmp")));
  CHECK(fs::exists(out / ("other.bvh." + dead + "-0.tmp")));
  CHECK(fs::exists(out / name));
}

TEST_CASE("issue 24: a first import whose files all fail creates no store", "[import][store]") {
  const fs::path dir = test::temp_dir("first_import");
  const fs::path db = dir / "new.db";
  std::ofstream(dir / "broken.bvh") << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n";
  const std::vector<fs::path> good = write_generated(dir, 0, 1);
  // The good file fails after its insert, inside the transaction (as a take that cannot be
  // segmented does).
  ImportOptions failing_hook;
  failing_hook.after_insert = [](Store&, TakeId, const Motion&, const HandRig&) -> Status {
    return Error(ErrorCode::kInvalidInput, "hook", "refused");
  };
  ImportSession session;
  const std::vector<fs::path> failing = {dir / "broken.bvh", dir / "missing.bvh", good.front()};
  Result<ImportReport> report = import_files_into(db, failing, failing_hook, &session);
  REQUIRE(report.ok());
  CHECK(report.value().failed == 3);
  for (const fs::path& leftover :
       {db, fs::path(db.string() + "-wal"), fs::path(db.string() + "-shm")}) {
    CHECK_FALSE(fs::exists(leftover));
  }
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    names.push_back(entry.path().filename().string());
  }
  CHECK(names.size() == 2);  // broken.bvh and the good file: no temporary store either

  // The first good file creates it; later failures leave it as it is.
  std::vector<fs::path> mixed = {dir / "broken.bvh", good.front(), dir / "missing.bvh"};
  std::vector<std::size_t> reported;
  report = import_files_into(db, mixed, segmenting(), &session,
                             [&](std::size_t i, const FileOutcome&) { reported.push_back(i); });
  REQUIRE(report.ok());
  CHECK(report.value().imported == 1);
  CHECK(report.value().failed == 2);
  CHECK(reported == std::vector<std::size_t>{0, 1, 2});
  const Store store = Store::open(db, StoreOptions::existing_read_only()).value();
  CHECK(store.list_takes().value().size() == 1);
  // An existing store is used as it is.
  ImportSession again;
  report = import_files_into(db, good, segmenting(), &again);
  REQUIRE(report.ok());
  CHECK(report.value().skipped == 1);
  CHECK_FALSE(import_files_into(dir, good, segmenting(), &again).ok());  // a folder is no store
}

// What a reader of the store at `db` can do, as one line per failure ("" when everything works):
// open it read-only, read its takes and summary, load its indices, inspect and verify it.
std::string read_only_uses(const fs::path& db) {
  std::string failures;
  const auto fail = [&](const Error& e) { failures += e.to_string() + "\n"; };
  {
    Result<Store> store = Store::open(db, StoreOptions::existing_read_only());
    if (!store.ok()) return store.error().to_string();
    if (Result<std::vector<TakeRecord>> takes = store.value().list_takes(); !takes.ok()) {
      fail(takes.error());
    } else if (takes.value().size() != 3) {
      failures += std::to_string(takes.value().size()) + " takes\n";
    }
    if (Result<StoreSummary> summary = store.value().summary(); !summary.ok())
      fail(summary.error());
    if (Result<LoadedIndices> loaded = load_store_indices(store.value()); !loaded.ok()) {
      fail(loaded.error());
    }
  }
  {
    Result<Store> inspect = Store::open_for_inspection(db);
    if (!inspect.ok()) return failures + inspect.error().to_string();
    Result<std::vector<std::string>> integrity = inspect.value().inspect_integrity();
    if (!integrity.ok()) fail(integrity.error());
  }
  Result<std::vector<VerifyCheck>> checks = verify_store(db);
  if (!checks.ok()) {
    fail(checks.error());
  } else {
    for (const VerifyCheck& c : checks.value()) {
      if (!c.passed) failures += c.subject + ": " + c.check + ": " + c.detail + "\n";
    }
  }
  for (const char* suffix : {"-wal", "-shm"}) {
    if (fs::exists(db.string() + suffix)) failures += std::string(suffix) + " file created\n";
  }
  return failures;
}

// read_only_uses(db) as user and group 65534 (nobody), in a child process.
std::string read_only_uses_as_nobody(const fs::path& db) {
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    close(fds[0]);
    std::string text;
    if (setgroups(0, nullptr) != 0 || setgid(65534) != 0 || setuid(65534) != 0) {
      text = "cannot become user 65534";
    } else {
      text = read_only_uses(db);
    }
    const ssize_t written = write(fds[1], text.data(), text.size());
    _exit(written == static_cast<ssize_t>(text.size()) ? 0 : 1);
  }
  close(fds[1]);
  std::string text;
  char buffer[4096];
  for (ssize_t n; (n = read(fds[0], buffer, sizeof buffer)) > 0;) {
    text.append(buffer, static_cast<std::size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  CHECK(WIFEXITED(status));
  return text;
}

TEST_CASE("issue 24: another user reads a store from a folder it cannot write",
          "[store][readonly]") {
  IndexedStore s = indexed_store("read_only_folder");
  s.store = Store::open(":memory:").value();  // the last connection closes: no -wal, no -shm
  REQUIRE_FALSE(fs::exists(s.db.string() + "-wal"));
  REQUIRE_FALSE(fs::exists(s.db.string() + "-shm"));
  if (geteuid() == 0) {
    // Root writes anywhere: the reader is user 65534, for whom the folder (0755, root's) is
    // read-only.
    INFO("as user 65534");
    CHECK(read_only_uses_as_nobody(s.db).empty());
  } else {
    fs::permissions(s.dir, fs::perms::owner_write | fs::perms::group_write,
                    fs::perm_options::remove);
    const std::string failures = read_only_uses(s.db);
    fs::permissions(s.dir, fs::perms::owner_write, fs::perm_options::add);
    CHECK(failures.empty());
  }
}

}  // namespace
}  // namespace motiondb
