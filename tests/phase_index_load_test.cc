// PhaseIndex::load with mapped files and the check record (doc/index_format.md, "Loading"): what
// is hashed when, which changes make a load hash again, and that a damaged file is refused
// whatever its timestamps say. Also: searches from several threads at once.
#include <sys/stat.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "../libmotiondb/src/index/phase_index_check_record.h"
#include "../libmotiondb/src/util/mapped_file.h"
#include "motiondb/phase_index.h"
#include "test_util.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using phase_index_detail::check_record_path;
using phase_index_detail::CheckRecord;
using phase_index_detail::decode_check_record;
using phase_index_detail::encode_check_record;

IndexIdentity load_identity() {
  IndexIdentity id;
  id.db_schema_version = 3;
  id.phase = 4;
  id.model_id = 11;
  id.rbm_sha256 = sha256("rbm");
  id.metric_weights_sha256 = sha256("weights");
  return id;
}

// An index of 600 points in 8-d saved as "<dir>/phase_4.mdbidx" (+ payload when approximate).
fs::path saved_index(const std::string& name, IndexAlgorithm algorithm) {
  const IndexMatrix points = test::normal_matrix(600, 8, 5).cast<float>();
  std::vector<std::int64_t> ids(600);
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<std::int64_t>(1000 + 3 * i);
  IndexBuildOptions options;
  options.algorithm = algorithm;
  options.search_checks = 64;
  const Result<PhaseIndex> built = PhaseIndex::build(points, ids, load_identity(), options);
  REQUIRE(built.ok());
  const fs::path dir = test::temp_dir(name);
  REQUIRE(built.value().save(dir, "phase_4").ok());
  return dir / "phase_4.mdbidx";
}

// Short stability window for tests: the files were written this long before they are trusted.
constexpr double kStable = 0.05;
void let_files_settle() { std::this_thread::sleep_for(std::chrono::milliseconds(120)); }

Result<PhaseIndex> load_with(const fs::path& header, IndexLoadOptions::Check check,
                             double stable = kStable) {
  IndexLoadOptions options;
  options.check = check;
  options.stable_seconds = stable;
  return PhaseIndex::load(header, load_identity(), "s.db", options);
}

// Overwrites one byte at `offset` in place (same inode and size), then sets the modification
// time back to what it was: only ctime, which user space cannot set, still tells.
void damage_in_place_keeping_mtime(const fs::path& path, std::size_t offset) {
  const fs::file_time_type mtime = fs::last_write_time(path);
  {
    std::fstream file(path, std::ios::in | std::ios::out | std::ios::binary);
    file.seekg(static_cast<std::streamoff>(offset));
    char byte = 0;
    file.read(&byte, 1);
    byte = static_cast<char>(byte ^ 0x10);
    file.seekp(static_cast<std::streamoff>(offset));
    file.write(&byte, 1);
    REQUIRE(file.good());
  }
  fs::last_write_time(path, mtime);
  REQUIRE(fs::last_write_time(path) == mtime);
}

TEST_CASE("a load after a full check skips the content hashes while the files are unchanged",
          "[index][load]") {
  const auto algorithm = GENERATE(IndexAlgorithm::kLinear, IndexAlgorithm::kKdTree);
  INFO(index_algorithm_name(algorithm));
  const fs::path header = saved_index("load_record", algorithm);
  // Just written: not yet stable, so the full check passes but records nothing.
  const Result<PhaseIndex> fresh = load_with(header, IndexLoadOptions::Check::kIfChanged, 3600);
  REQUIRE(fresh.ok());
  CHECK(fresh.value().content_hashed());
  CHECK_FALSE(fs::exists(check_record_path(header)));

  let_files_settle();
  const Result<PhaseIndex> first = load_with(header, IndexLoadOptions::Check::kIfChanged);
  REQUIRE(first.ok());
  CHECK(first.value().content_hashed());
  REQUIRE(fs::exists(check_record_path(header)));
  const Result<PhaseIndex> second = load_with(header, IndexLoadOptions::Check::kIfChanged);
  REQUIRE(second.ok());
  CHECK_FALSE(second.value().content_hashed());
  const IndexMatrix queries = test::normal_matrix(20, 8, 9).cast<float>();
  CHECK(first.value().search_batch(queries, 7).value() ==
        second.value().search_batch(queries, 7).value());
  CHECK(first.value().points() == second.value().points());

  // kFull and verify_index_files hash whatever the record says.
  const Result<PhaseIndex> full = load_with(header, IndexLoadOptions::Check::kFull);
  REQUIRE(full.ok());
  CHECK(full.value().content_hashed());
  CHECK(verify_index_files(header, load_identity(), "s.db").ok());
}

TEST_CASE("a file changed in place with its mtime set back is hashed again and refused",
          "[index][load][corrupt]") {
  const fs::path header = saved_index("load_forged_mtime", IndexAlgorithm::kKdTree);
  let_files_settle();
  REQUIRE(load_with(header, IndexLoadOptions::Check::kIfChanged).ok());
  REQUIRE(fs::exists(check_record_path(header)));
  const IndexHeaderInfo info = verify_index_files(header, load_identity()).value();

  SECTION("a point byte") {
    damage_in_place_keeping_mtime(header, info.header_size + 600 * 8 + 17);
    const Result<PhaseIndex> loaded = load_with(header, IndexLoadOptions::Check::kIfChanged);
    REQUIRE_FALSE(loaded.ok());
    CHECK(loaded.error().code() == ErrorCode::kCorrupt);
    CHECK_THAT(loaded.error().to_string(), Contains("points do not match their SHA-256"));
  }
  SECTION("a segment id byte") {
    damage_in_place_keeping_mtime(header, info.header_size + 3);
    const Result<PhaseIndex> loaded = load_with(header, IndexLoadOptions::Check::kIfChanged);
    REQUIRE_FALSE(loaded.ok());
    CHECK_THAT(loaded.error().to_string(), Contains("segment ids do not match"));
  }
  SECTION("a payload byte") {
    const fs::path payload = header.parent_path() / info.payload_name;
    damage_in_place_keeping_mtime(payload, fs::file_size(payload) / 2);
    const Result<PhaseIndex> loaded = load_with(header, IndexLoadOptions::Check::kIfChanged);
    REQUIRE_FALSE(loaded.ok());
    CHECK_THAT(loaded.error().to_string(), Contains("payload's SHA-256 differs"));
  }
  SECTION("a damaged copy renamed over the file, with the old mtime") {
    std::string bytes = test::read_file(header);
    bytes[info.header_size + 600 * 8 + 40] ^= 0x01;
    const fs::file_time_type mtime = fs::last_write_time(header);
    const fs::path copy = header.string() + ".copy";
    std::ofstream(copy, std::ios::binary) << bytes;
    fs::last_write_time(copy, mtime);
    fs::rename(copy, header);
    const Result<PhaseIndex> loaded = load_with(header, IndexLoadOptions::Check::kIfChanged);
    REQUIRE_FALSE(loaded.ok());
    CHECK_THAT(loaded.error().to_string(), Contains("points do not match"));
  }
}

// Issue 24: the record vouches for files, not for the medium under them. Bytes that change
// there (bit rot) keep every recorded field; the ids and points are read by motiondb's own code,
// which any values leave safe, but the payload is parsed by FLANN, which trusts it (a damaged one
// can end the process: doc/reliability.md). So the payload is hashed on every load.
TEST_CASE("issue 24: a payload damaged underneath its check record is refused, never parsed",
          "[index][load][corrupt]") {
  const fs::path header = saved_index("load_bit_rot", IndexAlgorithm::kKdTree);
  let_files_settle();
  REQUIRE(load_with(header, IndexLoadOptions::Check::kIfChanged).ok());  // records
  REQUIRE_FALSE(load_with(header, IndexLoadOptions::Check::kIfChanged).value().content_hashed());
  const Result<PhaseIndex> good = load_with(header, IndexLoadOptions::Check::kFull);
  const fs::path payload = header.parent_path() / good.value().info().payload_name;
  const std::string original = test::read_file(payload);
  std::string damaged = original;
  for (std::size_t i = 100; i < damaged.size(); i += damaged.size() / 7) {
    damaged[i] = static_cast<char>(damaged[i] ^ 0x40);
  }
  {
    std::fstream file(payload, std::ios::in | std::ios::out | std::ios::binary);
    file.write(damaged.data(), static_cast<std::streamsize>(damaged.size()));
    REQUIRE(file.good());
  }
  // What bit rot would leave: a record that still describes the files as they are now.
  std::optional<CheckRecord> record =
      decode_check_record(test::read_file(check_record_path(header)));
  REQUIRE(record.has_value());
  struct stat st {};
  REQUIRE(::stat(payload.c_str(), &st) == 0);
  record->payload_file = phase_index_detail::file_identity(st);
  phase_index_detail::write_check_record(check_record_path(header), *record);

  const Result<PhaseIndex> loaded = load_with(header, IndexLoadOptions::Check::kIfChanged);
  REQUIRE_FALSE(loaded.ok());
  CHECK(loaded.error().code() == ErrorCode::kCorrupt);
  CHECK(loaded.error().where() == payload.string());
  CHECK_THAT(loaded.error().what(), Contains("payload's SHA-256 differs"));
}

TEST_CASE("a damaged, foreign or missing check record means a full check", "[index][load]") {
  const fs::path a = saved_index("load_record_a", IndexAlgorithm::kLinear);
  const fs::path b = saved_index("load_record_b", IndexAlgorithm::kLinear);
  let_files_settle();
  REQUIRE(load_with(a, IndexLoadOptions::Check::kIfChanged).ok());
  REQUIRE(load_with(b, IndexLoadOptions::Check::kIfChanged).ok());
  REQUIRE_FALSE(load_with(a, IndexLoadOptions::Check::kIfChanged).value().content_hashed());

  SECTION("damaged") {
    std::string record = test::read_file(check_record_path(a));
    record[20] ^= 0x01;
    std::ofstream(check_record_path(a), std::ios::binary | std::ios::trunc) << record;
  }
  SECTION("another index's record") {
    fs::copy_file(check_record_path(b), check_record_path(a), fs::copy_options::overwrite_existing);
  }
  SECTION("missing") { fs::remove(check_record_path(a)); }
  const Result<PhaseIndex> loaded = load_with(a, IndexLoadOptions::Check::kIfChanged);
  REQUIRE(loaded.ok());
  CHECK(loaded.value().content_hashed());
  // ... and that full check wrote a record that vouches again.
  CHECK_FALSE(load_with(a, IndexLoadOptions::Check::kIfChanged).value().content_hashed());
}

TEST_CASE("check records round-trip and refuse every truncation and changed byte",
          "[index][load]") {
  CheckRecord record;
  record.header_sha256 = sha256("header");
  record.header_file = {1, 2, 3, 4, 5};
  record.has_payload = true;
  record.payload_file = {6, 7, 8, 9, 10};
  record.stat_time_ns = 123456789;
  const std::string bytes = encode_check_record(record);
  const std::optional<CheckRecord> decoded = decode_check_record(bytes);
  REQUIRE(decoded.has_value());
  CHECK(phase_index_detail::check_record_vouches(*decoded, record));
  CHECK(decoded->stat_time_ns == record.stat_time_ns);
  for (std::size_t size = 0; size < bytes.size(); ++size) {
    INFO("truncated to " << size);
    CHECK_FALSE(decode_check_record(bytes.substr(0, size)).has_value());
  }
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    INFO("byte " << i);
    std::string changed = bytes;
    changed[i] = static_cast<char>(changed[i] ^ 0x04);
    CHECK_FALSE(decode_check_record(changed).has_value());
  }
  CheckRecord moved = record;
  moved.payload_file.ctime_ns += 1;
  CHECK_FALSE(phase_index_detail::check_record_vouches(record, moved));
  CHECK(phase_index_detail::files_were_stable(record, 0.1));
  moved.stat_time_ns = moved.payload_file.ctime_ns + 50000000;  // 50 ms after the last change
  CHECK_FALSE(phase_index_detail::files_were_stable(moved, 0.1));
}

TEST_CASE("a loaded index keeps answering after its files are deleted", "[index][load]") {
  const fs::path header = saved_index("load_deleted", IndexAlgorithm::kKdTree);
  const Result<PhaseIndex> loaded = load_with(header, IndexLoadOptions::Check::kIfChanged);
  REQUIRE(loaded.ok());
  const IndexMatrix queries = test::normal_matrix(10, 8, 3).cast<float>();
  const auto before = loaded.value().search_batch(queries, 5).value();
  fs::remove_all(header.parent_path());  // as a finishing `motiondb index` deletes the old set
  CHECK(loaded.value().search_batch(queries, 5).value() == before);
}

TEST_CASE("searches from several threads at once give the single-threaded results",
          "[index][load][concurrency]") {
  const auto algorithm =
      GENERATE(IndexAlgorithm::kLinear, IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans);
  INFO(index_algorithm_name(algorithm));
  const fs::path header = saved_index("load_threads", algorithm);
  let_files_settle();
  const Result<PhaseIndex> loaded = load_with(header, IndexLoadOptions::Check::kIfChanged);
  REQUIRE(loaded.ok());
  const PhaseIndex& index = loaded.value();
  const IndexMatrix queries = test::normal_matrix(64, 8, 21).cast<float>();
  std::vector<std::vector<Neighbour>> expected;
  for (Eigen::Index j = 0; j < queries.rows(); ++j) {
    expected.push_back(index.search(queries.row(j), 9).value());
  }
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 5; ++round) {
        for (Eigen::Index j = 0; j < queries.rows(); ++j) {
          const Result<std::vector<Neighbour>> got = index.search(queries.row(j), 9);
          if (!got.ok() || got.value() != expected[static_cast<std::size_t>(j)]) ++mismatches[t];
        }
        // Loads of the same files race on writing the record too.
        if (!load_with(header, IndexLoadOptions::Check::kFull).ok()) ++mismatches[t];
      }
    });
  }
  for (std::thread& t : threads) t.join();
  CHECK(mismatches == std::vector<int>(4, 0));
  CHECK(decode_check_record(test::read_file(check_record_path(header))).has_value());
}

TEST_CASE("MappedFile maps regular files and names what is missing", "[index][load]") {
  const fs::path dir = test::temp_dir("mapped_file");
  std::ofstream(dir / "three", std::ios::binary) << "abc";
  std::ofstream(dir / "empty", std::ios::binary).flush();
  const Result<MappedFile> three = MappedFile::open(dir / "three", "test file");
  REQUIRE(three.ok());
  CHECK(three.value().bytes() == "abc");
  CHECK(three.value().stat().st_size == 3);
  const Result<MappedFile> empty = MappedFile::open(dir / "empty", "test file");
  REQUIRE(empty.ok());
  CHECK(empty.value().bytes().empty());
  const Result<MappedFile> missing = MappedFile::open(dir / "none", "test file");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK_THAT(missing.error().to_string(), Contains("test file does not exist"));
  const Result<MappedFile> folder = MappedFile::open(dir, "test file");
  REQUIRE_FALSE(folder.ok());
  CHECK(folder.error().code() == ErrorCode::kIoError);
}

}  // namespace
}  // namespace motiondb
