#include "motiondb/file_io.h"

#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "test_util.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;
using Catch::Matchers::StartsWith;

void put(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST_CASE("read_file returns the whole file", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_read");
  std::string text;
  for (int i = 0; i < 20000; ++i) text += "line " + std::to_string(i) + "\n";
  put(dir / "a.txt", text);
  const Result<std::string> got = read_file(dir / "a.txt");
  REQUIRE(got.ok());
  CHECK(got.value() == text);
  put(dir / "empty", "");
  REQUIRE(read_file(dir / "empty").ok());
  CHECK(read_file(dir / "empty").value().empty());
}

TEST_CASE("read_file names what is missing, a directory, and a file over the size limit",
          "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_read_errors");
  ReadFileOptions options;
  options.what = "take";
  const auto missing = read_file(dir / "nothere.bvh", options);
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK(missing.error().to_string() == (dir / "nothere.bvh").string() + ": no such take");

  const auto folder = read_file(dir, options);
  REQUIRE_FALSE(folder.ok());
  CHECK(folder.error().code() == ErrorCode::kIoError);
  CHECK_THAT(folder.error().what(), StartsWith("cannot read take: "));

  put(dir / "big", std::string(1000, 'x'));
  options.max_bytes = 999;
  const auto big = read_file(dir / "big", options);
  REQUIRE_FALSE(big.ok());
  CHECK(big.error().code() == ErrorCode::kLimitExceeded);
  CHECK(big.error().what() == "file is 1000 bytes, more than the limit of 999");
  options.max_bytes = 1000;
  CHECK(read_file(dir / "big", options).ok());
}

TEST_CASE("read_file refuses an overlong line early, naming its number", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_lines");
  // The long line spans several 64 KiB read buffers.
  put(dir / "long", "short\nalso short\n" + std::string(200000, 'y') + "\nend\n");
  ReadFileOptions options;
  options.max_line_bytes = 100000;
  options.line_limit_note = "; stopped reading";
  const auto got = read_file(dir / "long", options);
  REQUIRE_FALSE(got.ok());
  CHECK(got.error().code() == ErrorCode::kLimitExceeded);
  CHECK(got.error().to_string() ==
        (dir / "long").string() + ":3: line is more than 100000 bytes long; stopped reading");
  options.max_line_bytes = 200000;  // the limit itself is allowed
  CHECK(read_file(dir / "long", options).ok());
  options.max_line_bytes = 0;  // not measured
  CHECK(read_file(dir / "long", options).ok());
}

TEST_CASE("write_file_atomically replaces the file and leaves no temporary file", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_write");
  const fs::path path = dir / "out.txt";
  put(path, "old content that is longer than the new one");
  REQUIRE(write_file_atomically(path, {"new ", "", "content"}).ok());
  CHECK(test::read_file(path) == "new content");
  REQUIRE(write_file_atomically(path, std::string_view("again")).ok());
  CHECK(test::read_file(path) == "again");
  REQUIRE(write_file_atomically(dir / "empty", std::string_view()).ok());
  CHECK(fs::file_size(dir / "empty") == 0);
  CHECK_FALSE(fs::exists(dir / "out.txt.tmp"));
  CHECK_FALSE(fs::exists(dir / "empty.tmp"));
}

TEST_CASE("write_file_atomically with a private temporary and without replacing", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_write_options");
  const fs::path path = dir / "out.txt";
  AtomicWriteOptions options;
  options.private_temp = true;
  options.no_replace = true;
  REQUIRE(write_file_atomically(path, {"first"}, options).ok());
  CHECK(test::read_file(path) == "first");
  const Status again = write_file_atomically(path, {"second"}, options);
  REQUIRE_FALSE(again.ok());
  CHECK(again.error().code() == ErrorCode::kIoError);
  CHECK_THAT(again.error().what(), Catch::Contains(path.string() + " already exists"));
  CHECK(test::read_file(path) == "first");  // untouched
  options.no_replace = false;
  // Writers racing for one path: each uses its own temporary, the last rename wins whole.
  std::vector<std::thread> writers;
  for (int t = 0; t < 4; ++t) {
    writers.emplace_back([&, t] {
      for (int i = 0; i < 20; ++i) {
        (void)write_file_atomically(path, {std::string(1000, static_cast<char>('a' + t))}, options);
      }
    });
  }
  for (std::thread& w : writers) w.join();
  const std::string last = test::read_file(path);
  REQUIRE(last.size() == 1000);
  CHECK(last == std::string(1000, last[0]));
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++files;
  CHECK(files == 1);  // no temporary left behind
}

TEST_CASE("write_file_atomically into a folder that cannot hold files fails cleanly", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_unwritable");
  put(dir / "plain", "a file, not a folder");
  const Status status = write_file_atomically(dir / "plain" / "out.txt", std::string_view("x"));
  REQUIRE_FALSE(status.ok());
  CHECK(status.error().code() == ErrorCode::kIoError);
  CHECK_THAT(status.error().to_string(),
             StartsWith((dir / "plain" / "out.txt.tmp").string() + ": cannot create: "));
  const Status missing = write_file_atomically(dir / "no" / "out.txt", std::string_view("x"));
  REQUIRE_FALSE(missing.ok());
  CHECK_FALSE(fs::exists(dir / "no"));
  CHECK(test::read_file(dir / "plain") == "a file, not a folder");
}

TEST_CASE("write_file_atomically removes its temporary file when the rename fails", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_rename");
  const fs::path target = dir / "occupied";
  fs::create_directories(target / "child");  // a non-empty folder cannot be replaced by a file
  const Status status = write_file_atomically(target, std::string_view("content"));
  REQUIRE_FALSE(status.ok());
  CHECK(status.error().code() == ErrorCode::kIoError);
  CHECK_THAT(status.error().what(), StartsWith("cannot rename to " + target.string()));
  CHECK_FALSE(fs::exists(dir / "occupied.tmp"));
  CHECK(fs::is_directory(target / "child"));
}

TEST_CASE("issue 24: private temporary names say their target and whether the writer runs",
          "[file_io]") {
  const auto parsed = parse_private_temp_name("take.bvh.1234-7.tmp");
  REQUIRE(parsed.has_value());
  CHECK(parsed->target == "take.bvh");
  CHECK(parsed->pid == 1234);
  for (const char* other : {"take.bvh.tmp", "take.bvh.12a4-7.tmp", "take.bvh.1234-.tmp",
                            "take.bvh.-7.tmp", ".1234-7.tmp", "take.bvh.1234-7",
                            "model_1_phase_P2-"
                            "0123456789abcdef.flann.tmp",
                            "1234-7.tmp"}) {
    INFO(other);
    CHECK_FALSE(parse_private_temp_name(other).has_value());
  }
  PrivateTempName self{"x", static_cast<std::int64_t>(getpid())};
  CHECK(self.writer_running());
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) _exit(0);
  REQUIRE(waitpid(child, nullptr, 0) == child);
  const PrivateTempName gone{"x", static_cast<std::int64_t>(child)};
  CHECK_FALSE(gone.writer_running());
  CHECK_FALSE((PrivateTempName{"x", 0}.writer_running()));
  const std::string name = "out.bvh." + std::to_string(getpid()) + "-0.tmp";
  CHECK(parse_private_temp_name(name)->target == "out.bvh");
  CHECK(parse_private_temp_name(name)->writer_running());
}

TEST_CASE("issue 24: rename_if_absent never replaces a file", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_rename_if_absent");
  put(dir / "a", "first");
  put(dir / "b", "second");
  const Result<bool> refused = rename_if_absent(dir / "a", dir / "b");
  REQUIRE(refused.ok());
  CHECK_FALSE(refused.value());
  CHECK(test::read_file(dir / "b") == "second");
  CHECK(fs::exists(dir / "a"));
  const Result<bool> renamed = rename_if_absent(dir / "a", dir / "c");
  REQUIRE(renamed.ok());
  CHECK(renamed.value());
  CHECK(test::read_file(dir / "c") == "first");
  CHECK_FALSE(fs::exists(dir / "a"));
  const Result<bool> missing = rename_if_absent(dir / "nothere", dir / "d");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kIoError);
  CHECK(missing.error().where() == (dir / "nothere").string());
}

TEST_CASE("issue 24: a FileLock is exclusive and goes with its holder", "[file_io]") {
  const fs::path dir = test::temp_dir("file_io_lock");
  const fs::path path = dir / ".lock";
  CHECK_FALSE(FileLock::held_elsewhere(path));  // no file yet
  {
    Result<FileLock> lock = FileLock::acquire(path);
    REQUIRE(lock.ok());
    CHECK(fs::exists(path));
    CHECK(FileLock::held_elsewhere(path));
    // A second holder waits until the first lets go.
    bool second_held = false;
    std::thread waiter([&] {
      Result<FileLock> second = FileLock::acquire(path);
      second_held = second.ok();
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    FileLock moved = std::move(lock).value();  // moving keeps it held
    CHECK(FileLock::held_elsewhere(path));
    { const FileLock released = std::move(moved); }
    waiter.join();
    CHECK(second_held);
  }
  CHECK_FALSE(FileLock::held_elsewhere(path));
  // A killed holder leaves no lock behind.
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    Result<FileLock> held = FileLock::acquire(path);
    pause();
    _exit(held.ok() ? 0 : 1);
  }
  for (int i = 0; i < 500 && !FileLock::held_elsewhere(path); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK(FileLock::held_elsewhere(path));
  kill(child, SIGKILL);
  REQUIRE(waitpid(child, nullptr, 0) == child);
  CHECK_FALSE(FileLock::held_elsewhere(path));
  const Result<FileLock> unwritable = FileLock::acquire(dir / "no_such_folder" / ".lock");
  REQUIRE_FALSE(unwritable.ok());
  CHECK(unwritable.error().code() == ErrorCode::kIoError);
}

}  // namespace
}  // namespace motiondb
