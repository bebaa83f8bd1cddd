// Reliability: declared sizes refused before allocating (peak memory measured in a child process),
// `motiondb import` killed at random moments, queries and a second import while an import runs,
// hostile names through the whole import path, damaged stores. doc/reliability.md records what
// these tests tried and what survived.
//
// Child processes: a test forks only while it holds no SQLite connection (no connection may cross
// fork()), and the CLI runs are fork + exec of the `motiondb` binary built next to this test
// (MOTIONDB_CLI_PATH). Environment knobs for longer runs: MOTIONDB_KILL_TRIALS (default 50),
// MOTIONDB_CONCURRENT_RUNS (default 4).
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"
#include "motiondb/import.h"
#include "motiondb/indexing.h"
#include "motiondb/labels.h"
#include "motiondb/phase_index.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"
#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using Catch::Contains;
using Catch::StartsWith;
using motiondb::ErrorCode;
using motiondb::Motion;
using motiondb::Store;
using motiondb::StoreOptions;

// ---------------------------------------------------------------------------------------------
// Processes

long status_kb(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field, 0) == 0)
      return std::strtol(line.c_str() + std::strlen(field), nullptr, 10);
  }
  return -1;
}

struct Measured {
  bool exited = false;      // the child returned normally (no signal)
  long extra_peak_kb = -1;  // peak RSS of the child above its RSS at fork
  std::string outcome;      // what the body returned
};

// Runs body in a forked child and measures the child's peak resident memory above what it shared
// with the parent at fork (VmHWM starts at the current RSS in a new process). The input should be
// built before the call so that only the work under test counts.
// Also WARNs the label, the peak and the outcome (shown with -s; doc/reliability.md quotes them).
Measured measure_in_child(const std::string& label, const std::function<std::string()>& body) {
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    close(fds[0]);
    const long start = status_kb("VmHWM:");
    std::string outcome;
    try {
      outcome = body();
    } catch (...) {
      outcome = "exception";
    }
    const std::string text = std::to_string(status_kb("VmHWM:") - start) + "\n" + outcome;
    const char* p = text.data();
    std::size_t left = text.size();
    while (left > 0) {
      const ssize_t n = write(fds[1], p, left);
      if (n <= 0) break;
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    close(fds[1]);
    std::_Exit(0);
  }
  close(fds[1]);
  std::string text;
  char buffer[4096];
  for (;;) {
    const ssize_t n = read(fds[0], buffer, sizeof(buffer));
    if (n <= 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  Measured measured;
  measured.exited = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  const std::size_t newline = text.find('\n');
  if (newline != std::string::npos) {
    measured.extra_peak_kb = std::strtol(text.c_str(), nullptr, 10);
    measured.outcome = text.substr(newline + 1);
  }
  WARN(label << ": peak " << measured.extra_peak_kb << " kB above the start; "
             << measured.outcome.substr(0, 200));
  return measured;
}

// "ok", or "[code name] where: what".
template <class T>
std::string outcome_of(const motiondb::Result<T>& result) {
  if (result.ok()) return "ok";
  return "[" + std::string(motiondb::error_code_name(result.error().code())) + "] " +
         result.error().to_string();
}
const std::string kLimitExceeded =
    "[" + std::string(motiondb::error_code_name(ErrorCode::kLimitExceeded)) + "]";

fs::path cli_path() { return MOTIONDB_CLI_PATH; }

// Starts `motiondb args...` with stdout and stderr going to `output`.
pid_t spawn_cli(const std::vector<std::string>& args, const fs::path& output) {
  std::vector<std::string> argv_text = {cli_path().string()};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& arg : argv_text) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int fd = open(output.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) std::_Exit(126);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    execv(argv[0], argv.data());
    std::_Exit(127);
  }
  return pid;
}

struct CliRun {
  int exit_code = -1;  // -1: killed by a signal
  int signal = 0;
  std::string output;
  long peak_kb = 0;  // the child's own peak RSS (wait4)
};

CliRun wait_cli(pid_t pid, const fs::path& output) {
  int status = 0;
  struct rusage usage {};
  REQUIRE(wait4(pid, &status, 0, &usage) == pid);
  CliRun run;
  if (WIFEXITED(status)) run.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) run.signal = WTERMSIG(status);
  run.output = motiondb::test::read_file(output);
  run.peak_kb = usage.ru_maxrss;
  return run;
}

CliRun run_cli(const std::vector<std::string>& args, const fs::path& output) {
  return wait_cli(spawn_cli(args, output), output);
}

std::vector<std::string> import_args(const fs::path& db, const std::vector<fs::path>& files) {
  std::vector<std::string> args = {"import", "--db", db.string()};
  for (const fs::path& file : files) args.push_back(file.string());
  return args;
}

int env_int(const char* name, int fallback) {
  const char* value = std::getenv(name);
  return value != nullptr && *value != '\0' ? std::atoi(value) : fallback;
}

// ---------------------------------------------------------------------------------------------
// Raw SQLite: checks that do not trust the Store code

class RawDb {
 public:
  explicit RawDb(const fs::path& path) {
    const int rc = sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr);
    INFO(path.string() << ": " << sqlite3_errmsg(db_));
    REQUIRE(rc == SQLITE_OK);
    sqlite3_busy_timeout(db_, 10000);
  }
  ~RawDb() { sqlite3_close(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;

  std::vector<std::vector<std::string>> rows(const std::string& sql) {
    sqlite3_stmt* stmt = nullptr;
    const int rc = sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr);
    INFO(sql << ": " << sqlite3_errmsg(db_));
    REQUIRE(rc == SQLITE_OK);
    std::vector<std::vector<std::string>> out;
    int step;
    while ((step = sqlite3_step(stmt)) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int c = 0; c < sqlite3_column_count(stmt); ++c) {
        const auto* text = reinterpret_cast<const char*>(sqlite3_column_blob(stmt, c));
        row.emplace_back(text != nullptr ? std::string(text, sqlite3_column_bytes(stmt, c)) : "");
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(stmt);
    INFO(sql << ": " << sqlite3_errmsg(db_));
    REQUIRE(step == SQLITE_DONE);
    return out;
  }
  std::string text(const std::string& sql) {
    const auto all = rows(sql);
    return all.empty() || all[0].empty() ? std::string() : all[0][0];
  }

 private:
  sqlite3* db_ = nullptr;
};

// What a take looks like in the store, keyed by the SHA-256 of its file.
struct TakeState {
  std::string name;
  std::int64_t frames = 0;
  std::int64_t segments = 0;
  std::int64_t features = 0;
  bool operator==(const TakeState& o) const {
    return name == o.name && frames == o.frames && segments == o.segments && features == o.features;
  }
};
using TakeSet = std::map<std::string, TakeState>;

// Checks that a store left behind by any run (finished, failed or killed) is consistent: SQLite's
// integrity and foreign-key checks pass, every take has its channel blob of the right size, no
// row is orphaned, no session or skeleton exists without a take; then that Store::open accepts it
// and loads every take. Returns its takes. A missing file is an empty store.
TakeSet check_store(const fs::path& db) {
  TakeSet takes;
  if (!fs::exists(db)) return takes;
  {
    RawDb raw(db);
    REQUIRE(raw.text("PRAGMA integrity_check") == "ok");
    REQUIRE(raw.rows("PRAGMA foreign_key_check").empty());
    if (raw.text("SELECT count(*) FROM sqlite_master WHERE name = 'segment_features'") == "0") {
      // Killed before the schema migration committed: nothing may be there.
      REQUIRE(raw.text("SELECT count(*) FROM sqlite_master") == "0");
      REQUIRE(raw.text("PRAGMA user_version") == "0");
    } else {
      const auto rows = raw.rows(
          "SELECT t.sha256, t.name, t.frame_count, s.channel_count, "
          "       coalesce(length(c.data), -1), "
          "       (SELECT count(*) FROM segment g WHERE g.take_id = t.id), "
          "       (SELECT count(*) FROM segment g JOIN segment_features f ON f.segment_id = g.id "
          "        WHERE g.take_id = t.id) "
          "FROM take t JOIN skeleton s ON s.id = t.skeleton_id "
          "LEFT JOIN take_channels c ON c.take_id = t.id");
      for (const auto& row : rows) {
        INFO("take " << row[1]);
        const std::int64_t frames = std::stoll(row[2]);
        REQUIRE(std::stoll(row[4]) == frames * std::stoll(row[3]) * 8);
        takes[row[0]] = TakeState{row[1], frames, std::stoll(row[5]), std::stoll(row[6])};
      }
      const char* orphans[] = {
          "SELECT count(*) FROM take_channels WHERE take_id NOT IN (SELECT id FROM take)",
          "SELECT count(*) FROM segment WHERE take_id NOT IN (SELECT id FROM take)",
          "SELECT count(*) FROM segment_features WHERE segment_id NOT IN (SELECT id FROM segment)",
          "SELECT count(*) FROM segment WHERE id NOT IN (SELECT segment_id FROM segment_features)",
          "SELECT count(*) FROM import_session WHERE id NOT IN (SELECT session_id FROM take)",
          "SELECT count(*) FROM skeleton WHERE id NOT IN (SELECT skeleton_id FROM take)",
      };
      for (const char* sql : orphans) {
        INFO(sql);
        REQUIRE(raw.text(sql) == "0");
      }
    }
  }
  auto store = Store::open(db);
  INFO(outcome_of(store));
  REQUIRE(store.ok());
  auto listed = store.value().list_takes();
  REQUIRE(listed.ok());
  REQUIRE(listed.value().size() == takes.size());
  for (const motiondb::TakeRecord& record : listed.value()) {
    INFO("take " << record.id);
    REQUIRE(store.value().load_take(record.id).ok());
  }
  return takes;
}

// Files of random motion on the test skeleton, written by save_bvh.
std::vector<fs::path> write_takes(const fs::path& dir, int count, int frames, std::uint32_t seed) {
  std::vector<fs::path> files;
  for (int i = 0; i < count; ++i) {
    const Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), frames,
                                                        seed + static_cast<std::uint32_t>(i));
    const fs::path path = dir / ("take_" + std::to_string(i) + ".bvh");
    const motiondb::Status saved = motiondb::save_bvh(motion, path);
    REQUIRE(saved.ok());
    files.push_back(path);
  }
  return files;
}

void remove_store(const fs::path& db) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) {
    fs::remove(fs::path(db.string() + suffix));
  }
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// ---------------------------------------------------------------------------------------------
// Limits: declared sizes are refused before anything is allocated for them

// A BVH header of `joints` sibling joints under the root, then MOTION with `frames` declared.
std::string bvh_with(long joints, const std::string& frames_line) {
  std::string text =
      "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition "
      "Zposition Zrotation Xrotation Yrotation\n";
  for (long j = 0; j < joints; ++j) {
    text += "JOINT j" + std::to_string(j) +
            "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation "
            "Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n";
  }
  text += "}\nMOTION\n" + frames_line + "\nFrame Time: 0.01\n";
  return text;
}

std::string two_frames(long joints) {
  std::string frame = "0 0 0 0 0 0";
  for (long j = 0; j < joints; ++j) frame += " 1 2 3";
  return frame + "\n" + frame + "\n";
}

// 32 MiB above the child's starting point: far below any allocation of a declared size.
constexpr long kBoundKb = 32 * 1024;
// Under AddressSanitizer freed blocks wait in a quarantine (256 MiB by default) before they are
// reused, so a reader that grows and frees buffers peaks higher; the bounds then get this slack,
// still far below what reading a 3 GiB line whole would take.
#if defined(__SANITIZE_ADDRESS__)
#define MOTIONDB_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MOTIONDB_TEST_ASAN 1
#endif
#endif
#ifdef MOTIONDB_TEST_ASAN
constexpr long kSanitizerSlackKb = 512 * 1024;
#else
constexpr long kSanitizerSlackKb = 0;
#endif

TEST_CASE("a declared frame count is refused or bounded by the input before allocating",
          "[reliability][limits]") {
  const std::string huge = bvh_with(2, "Frames: 1000000000000") + two_frames(2);
  Measured m = measure_in_child("BVH Frames: 10^12",
                                [&] { return outcome_of(motiondb::parse_bvh(huge, "huge.bvh")); });
  REQUIRE(m.exited);
  CHECK_THAT(m.outcome, Contains(kLimitExceeded) && Contains("huge.bvh:") &&
                            Contains("more than the limit of 50000000"));
  CHECK(m.extra_peak_kb < kBoundKb);

  // Within BvhLimits::max_frames (50 M frames x 12 channels would be 4.8 GB) but the input holds
  // two frame lines: the matrix is never sized by the declaration.
  const std::string plausible = bvh_with(2, "Frames: 50000000") + two_frames(2);
  m = measure_in_child("BVH Frames: 50000000, 2 frame lines",
                       [&] { return outcome_of(motiondb::parse_bvh(plausible, "p.bvh")); });
  REQUIRE(m.exited);
  CHECK_THAT(m.outcome, Contains("'Frames: 50000000' but only 2 frame lines follow"));
  CHECK(m.extra_peak_kb < kBoundKb);
}

TEST_CASE("a million joints and 100000 levels of nesting are refused early and iteratively",
          "[reliability][limits]") {
  // No frame lines: a frame line of a million joints would trip max_line_bytes first (6 MB).
  const std::string wide = bvh_with(1000000, "Frames: 2");
  Measured m = measure_in_child("BVH with 1000000 joints",
                                [&] { return outcome_of(motiondb::parse_bvh(wide, "wide.bvh")); });
  REQUIRE(m.exited);
  CHECK_THAT(m.outcome, Contains(kLimitExceeded) && Contains("wide.bvh:") &&
                            Contains("more than 10000 joints"));
  CHECK(m.extra_peak_kb < kBoundKb);

  std::string deep = "HIERARCHY\nROOT j0\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n";
  for (int i = 1; i < 100000; ++i) {
    deep += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n";
  }
  deep += std::string(100000, '}') + "\nMOTION\nFrames: 1\nFrame Time: 0.1\n";
  m = measure_in_child("BVH nested 100000 deep",
                       [&] { return outcome_of(motiondb::parse_bvh(deep, "deep.bvh")); });
  REQUIRE(m.exited);  // no stack overflow
  CHECK_THAT(m.outcome, Contains(kLimitExceeded) && Contains("nested more than 1000 deep"));
  CHECK(m.extra_peak_kb < kBoundKb);

  std::string bones = ":root\n order RX\n:bonedata\n";
  for (int b = 0; b < 1000000; ++b) {
    bones += " begin\n name b" + std::to_string(b) + "\n direction 1 0 0\n length 1\n end\n";
  }
  m = measure_in_child("ASF with 1000000 bones",
                       [&] { return outcome_of(motiondb::parse_asf(bones, "bones.asf")); });
  REQUIRE(m.exited);
  CHECK_THAT(m.outcome, Contains(kLimitExceeded) && Contains("more than 10000 bones"));
  CHECK(m.extra_peak_kb < kBoundKb);
}

// A chain of `bones` bones, each the child of the previous one, each with three rotation dofs.
std::string asf_chain(int bones) {
  std::string text =
      ":units\n length 1\n angle deg\n:root\n order TX TY TZ RX RY RZ\n"
      " axis XYZ\n position 0 0 0\n orientation 0 0 0\n:bonedata\n";
  for (int b = 0; b < bones; ++b) {
    text += " begin\n name b" + std::to_string(b) +
            "\n direction 0 1 0\n length 0.01\n axis 0 0 0 XYZ\n dof rx ry rz\n end\n";
  }
  text += ":hierarchy\n begin\n root b0\n";
  for (int b = 0; b + 1 < bones; ++b) {
    text += " b" + std::to_string(b) + " b" + std::to_string(b + 1) + "\n";
  }
  return text + " end\n";
}

TEST_CASE("a 10000-bone ASF chain parses iteratively and its AMC reads", "[reliability][limits]") {
  const std::string text = asf_chain(10000);
  std::string amc = ":FULLY-SPECIFIED\n1\nroot 0 0 0 0 0 0\n";
  for (int b = 0; b < 10000; ++b) amc += "b" + std::to_string(b) + " 1 2 3\n";
  const Measured m = measure_in_child("ASF chain of 10000 bones + AMC", [&]() -> std::string {
    auto asf = motiondb::parse_asf(text, "chain.asf");
    if (!asf.ok()) return outcome_of(asf);
    auto motion = motiondb::parse_amc(amc, "chain.amc", asf.value());
    if (!motion.ok()) return outcome_of(motion);
    return "joints " + std::to_string(motion.value().skeleton.num_joints()) + " channels " +
           std::to_string(motion.value().channels.cols());
  });
  REQUIRE(m.exited);
  CHECK(m.outcome == "joints 10002 channels 30006");
}

TEST_CASE("AMC frame numbers beyond the limit are refused by value, not allocated",
          "[reliability][limits]") {
  const auto asf = motiondb::parse_asf(asf_chain(3), "chain.asf");
  REQUIRE(asf.ok());
  for (const char* number : {"1099511627776", "50000001", "99999999999999999999999999"}) {
    INFO(number);
    const std::string amc = std::string(number) + "\nb0 1 2 3\n";
    const Measured m = measure_in_child("AMC frame number " + std::string(number), [&] {
      return outcome_of(motiondb::parse_amc(amc, "big.amc", asf.value()));
    });
    REQUIRE(m.exited);
    CHECK_THAT(m.outcome, Contains(kLimitExceeded) &&
                              Contains("big.amc:1: frame number '" + std::string(number)));
    CHECK(m.extra_peak_kb < kBoundKb);
  }
}

// A file of `size` bytes that starts with `head` and continues as a hole (zeros, no newline):
// sparse, so it costs no disk or memory until someone reads it.
fs::path sparse_file(const fs::path& path, const std::string& head, off_t size) {
  {
    std::ofstream out(path, std::ios::binary);
    out << head;
  }
  REQUIRE(truncate(path.c_str(), size) == 0);
  return path;
}

constexpr off_t kThreeGiB = off_t{3} << 30;

TEST_CASE("a line of gigabytes is refused after BvhLimits::max_line_bytes, not read whole",
          "[reliability][limits]") {
  const fs::path dir = motiondb::test::temp_dir("reliability_long_line");
  const fs::path zeros = sparse_file(dir / "zeros.bvh", "", kThreeGiB);
  const fs::path late = sparse_file(dir / "late.bvh", bvh_with(2, "Frames: 2"), kThreeGiB);
  for (const fs::path& file : {zeros, late}) {
    INFO(file.string());
    const Measured m =
        measure_in_child("read_bvh of a 3 GiB sparse file " + file.filename().string(),
                         [&] { return outcome_of(motiondb::read_bvh(file)); });
    REQUIRE(m.exited);
    CHECK_THAT(m.outcome, Contains(kLimitExceeded) && Contains(file.string() + ":") &&
                              Contains("BvhLimits::max_line_bytes"));
    CHECK(m.extra_peak_kb < 4 * kBoundKb + kSanitizerSlackKb);

    const CliRun run = run_cli(import_args(dir / "store.db", {file}), dir / "import.out");
    INFO(run.output);
    CHECK(run.exit_code == 1);
    CHECK_THAT(run.output, Contains(file.string() + ":") && Contains("failed 1"));
    CHECK(run.peak_kb < 8 * kBoundKb + kSanitizerSlackKb);  // the whole process, not 3 GiB
  }
  const fs::path amc = sparse_file(dir / "zeros.amc", "", kThreeGiB);
  const fs::path asf = dir / "chain.asf";
  std::ofstream(asf) << asf_chain(3);
  const CliRun run = run_cli(
      {"import", "--db", (dir / "store.db").string(), "--skeleton", asf.string(), amc.string()},
      dir / "amc.out");
  INFO(run.output);
  CHECK(run.exit_code == 1);
  CHECK_THAT(run.output, Contains(amc.string() + ":1: "));
  CHECK(run.peak_kb < 8 * kBoundKb + kSanitizerSlackKb);
}

TEST_CASE("an AMC line of millions of values is refused without a token per value",
          "[reliability][limits]") {
  const auto asf = motiondb::parse_asf(asf_chain(3), "chain.asf");
  REQUIRE(asf.ok());
  std::string amc = "1\nb0";
  for (int i = 0; i < 10000000; ++i) amc += " 1";
  amc += "\n";
  const Measured m = measure_in_child("AMC bone line of 10000000 values", [&] {
    return outcome_of(motiondb::parse_amc(amc, "wide.amc", asf.value()));
  });
  REQUIRE(m.exited);
  CHECK_THAT(m.outcome, Contains("wide.amc:2: "));
  CHECK(m.extra_peak_kb < kBoundKb);  // 10 M tokens would be 160 MB of string_views
}

TEST_CASE("AMC frames x channels beyond AsfLimits::max_values are refused before allocating",
          "[reliability][limits]") {
  // A bone absent from a frame is at rest, so "1\n2\n3\n..." is a valid AMC file in which every
  // two or three bytes cost a whole row of the channel matrix (here 30006 channels: 240 kB).
  const auto asf = motiondb::parse_asf(asf_chain(10000), "chain.asf");
  REQUIRE(asf.ok());
  std::string amc;
  for (int f = 1; f <= 1000000; ++f) amc += std::to_string(f) + "\n";  // 6.9 MB of text
  Measured m = measure_in_child("AMC of 1000000 empty frames x 30006 channels", [&] {
    return outcome_of(motiondb::parse_amc(amc, "rows.amc", asf.value()));
  });
  REQUIRE(m.exited);
  CHECK_THAT(m.outcome, Contains(kLimitExceeded) && Contains("rows.amc:") &&
                            Contains("AsfLimits::max_values"));
  CHECK(m.extra_peak_kb < kBoundKb);  // the matrix would be 240 GB

  motiondb::AsfLimits small;
  small.max_values = 30006 * 3;
  CHECK(motiondb::parse_amc("1\n2\n3\n", "three.amc", asf.value(), 0.01, small).ok());
  auto four = motiondb::parse_amc("1\n2\n3\n4\n", "four.amc", asf.value(), 0.01, small);
  REQUIRE_FALSE(four.ok());
  CHECK(four.error().code() == ErrorCode::kLimitExceeded);
}

// ---------------------------------------------------------------------------------------------
// Findings of the fuzz targets' checks (tests/fuzz/regressions/): each input and its error

TEST_CASE("issue: ASF bone names an AMC file cannot address are refused", "[reliability][fuzz]") {
  // fuzz_asf writes an AMC file for every skeleton that parses; a bone named '123' made it fail
  // ("a frame number line must hold only the number"), a bone named ':side' likewise.
  const fs::path dir = motiondb::test::source_dir() / "fuzz" / "regressions" / "asf";
  const std::pair<const char*, const char*> cases[] = {
      {"bone_named_number.asf", ":18: bone name '123' cannot be used in an AMC file"},
      {"bone_named_like_keyword.asf", ":39: bone name ':side' cannot be used in an AMC file"},
  };
  for (const auto& [file, expected] : cases) {
    INFO(file);
    auto asf = motiondb::read_asf(dir / file);
    REQUIRE_FALSE(asf.ok());
    CHECK(asf.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(asf.error().to_string(), Contains((dir / file).string() + expected));
  }
}

// ---------------------------------------------------------------------------------------------
// Kills: `motiondb import` SIGKILLed at random moments

// Imports `files` into a fresh store and returns its takes (the reference for a completed import)
// and how long the run took.
std::pair<TakeSet, double> clean_import(const fs::path& dir, const std::vector<fs::path>& files) {
  const fs::path db = dir / "clean.db";
  remove_store(db);
  const auto start = std::chrono::steady_clock::now();
  const CliRun run = run_cli(import_args(db, files), dir / "clean.out");
  const double seconds = seconds_since(start);
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
  TakeSet takes = check_store(db);
  REQUIRE(takes.size() == files.size());
  for (const auto& [sha, take] : takes) {
    INFO(take.name);
    CHECK(take.segments > 0);  // segmentation ran inside the import, so kills can hit it too
  }
  return {takes, seconds};
}

// A kill trial whose run finishes before the kill is repeated with half the delay, at most 12
// times (delays down to 1/4096 of the first: a kill before the run can have done anything).
constexpr double kSmallestDelayScale = 1.0 / 4096;

// `trials` runs of: up to three SIGKILLs of `motiondb import` in a row at random moments, each
// followed by check_store, then a rerun that must complete the store.
void import_kill_trials(const std::string& name, int trials) {
  const fs::path dir = motiondb::test::temp_dir(name);
  const std::vector<fs::path> files = write_takes(dir, 6, 150, 500);
  const auto [reference, import_seconds] = clean_import(dir, files);
  std::mt19937 rng(20240611u);
  std::uniform_real_distribution<double> delay(0.0, import_seconds);
  int kills = 0;
  int finished_before_kill = 0;
  std::map<std::size_t, int> takes_after_kill;  // number of takes present -> times seen
  const fs::path db = dir / "killed.db";
  for (int trial = 0; trial < trials; ++trial) {
    INFO("trial " << trial << " (seed 20240611)");
    remove_store(db);
    // Up to three kills in a row on the same store, each run resuming what the last one left. A
    // first run that finishes before its kill is repeated on an empty store with half the delay:
    // every trial kills at least once, however loaded the machine (issue 16).
    double scale = 1.0;
    for (int k = 0; k < 3; ++k) {
      const double wait = scale * delay(rng);
      const pid_t pid = spawn_cli(import_args(db, files), dir / "killed.out");
      std::this_thread::sleep_for(std::chrono::duration<double>(wait));
      kill(pid, SIGKILL);
      const CliRun run = wait_cli(pid, dir / "killed.out");
      if (run.signal != SIGKILL) {
        INFO(run.output);
        REQUIRE(run.exit_code == 0);
        ++finished_before_kill;
      }
      const TakeSet partial = check_store(db);
      for (const auto& [sha, take] : partial) {
        INFO("take " << take.name << " after a kill " << wait << " s into the import");
        REQUIRE(reference.count(sha) == 1);
        REQUIRE(take == reference.at(sha));  // all of it or nothing
      }
      if (run.signal != SIGKILL && k == 0) {
        INFO("the import finished before its kill " << wait << " s in, with the delay halved "
                                                    << std::lround(-std::log2(scale)) << " times");
        REQUIRE(scale > kSmallestDelayScale);
        remove_store(db);
        scale /= 2;
        k = -1;  // this trial again, sooner
        continue;
      }
      if (run.signal != SIGKILL) break;
      ++kills;
      ++takes_after_kill[partial.size()];
      if (partial.size() == reference.size()) break;
    }
    const CliRun rerun = run_cli(import_args(db, files), dir / "rerun.out");
    INFO(rerun.output);
    REQUIRE(rerun.exit_code == 0);
    REQUIRE(check_store(db) == reference);
  }
  std::string histogram;
  for (const auto& [count, times] : takes_after_kill) {
    histogram += " " + std::to_string(count) + ":" + std::to_string(times);
  }
  WARN("kill trials: " << trials << ", SIGKILLs delivered: " << kills
                       << ", runs that finished first: " << finished_before_kill << ", import time "
                       << import_seconds << " s, takes present after a kill" << histogram);
  CHECK(kills >= trials);  // by construction: a trial repeats until a kill lands
}

TEST_CASE("motiondb import killed at random moments leaves whole takes that a rerun completes",
          "[reliability][kill]") {
  import_kill_trials("reliability_kill", env_int("MOTIONDB_KILL_TRIALS", 4));
}

// The long run doc/reliability.md quotes: motiondb_tests "[.kill-long]" -s
TEST_CASE("motiondb import killed in 50 trials", "[.kill-long]") {
  import_kill_trials("reliability_kill_long", env_int("MOTIONDB_KILL_TRIALS", 50));
}

// ---------------------------------------------------------------------------------------------
// Kills and corruption: `motiondb index` and the files `motiondb query` loads

// A small labelled store with indices, built through the CLI: `motiondb generate --variations 2`
// (16 takes), `motiondb import --labels`, then a fast `motiondb index` (exact search, no RBM, 100
// triplets per phase: well under a second, so a random kill often lands in the writing).
struct IndexedStore {
  fs::path dir;
  fs::path db;
  fs::path index_dir;
  fs::path motion;               // a take of the store, used as the query
  std::set<std::string> phases;  // the phases the first index run recorded
  double index_seconds = 0;
};

std::vector<std::string> fast_index_args(const fs::path& db, int seed) {
  return {"index",     "--db",  db.string(),        "--exact", "--set",
          "use_rbm=0", "--set", "max_triplets=100", "--seed",  std::to_string(seed)};
}

std::vector<std::string> query_args(const IndexedStore& s) {
  return {"query", "--db", s.db.string(), "-k", "2", s.motion.string()};
}

// The latest model of the store and the phases recorded for it ({0, {}} without a model).
std::pair<std::int64_t, std::set<std::string>> recorded_indices(const fs::path& db) {
  StoreOptions read_only;
  read_only.read_only = true;
  auto store = Store::open(db, read_only);
  INFO(outcome_of(store));
  REQUIRE(store.ok());
  auto latest = store.value().latest_model();
  REQUIRE(latest.ok());
  if (!latest.value().has_value()) return {0, {}};
  auto records = store.value().list_phase_indices(*latest.value());
  REQUIRE(records.ok());
  std::set<std::string> phases;
  for (const motiondb::PhaseIndexRecord& r : records.value()) phases.insert(phase_name(r.phase));
  return {*latest.value(), phases};
}

IndexedStore make_indexed_store(const std::string& name) {
  IndexedStore s;
  s.dir = motiondb::test::temp_dir(name);
  s.db = s.dir / "store.db";
  s.index_dir = fs::path(s.db.string() + ".indices");
  const fs::path takes = s.dir / "takes";
  const CliRun generated =
      run_cli({"generate", "--out", takes.string(), "--variations", "2"}, s.dir / "generate.out");
  INFO(generated.output);
  REQUIRE(generated.exit_code == 0);
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(takes)) {
    if (entry.path().extension() == ".bvh") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() == 16);
  s.motion = files.front();
  std::vector<std::string> args = import_args(s.db, files);
  args.insert(args.end(), {"--labels", (takes / "labels.csv").string()});
  const CliRun imported = run_cli(args, s.dir / "import.out");
  INFO(imported.output);
  REQUIRE(imported.exit_code == 0);
  const auto start = std::chrono::steady_clock::now();
  const CliRun indexed = run_cli(fast_index_args(s.db, 1), s.dir / "index.out");
  s.index_seconds = seconds_since(start);
  INFO(indexed.output);
  REQUIRE(indexed.exit_code == 0);
  s.phases = recorded_indices(s.db).second;
  REQUIRE(s.phases.size() >= 2);
  return s;
}

// `motiondb query` against the store: "answered" (every phase had its index), "partial" (it
// answered, but some query segment had no index for its phase), or "refused" (exit 1 and a
// message that says what to run). A crash, a signal or any other exit fails the test.
std::string query_outcome(const IndexedStore& s, std::string* output = nullptr) {
  const CliRun run = run_cli(query_args(s), s.dir / "query.out");
  if (output != nullptr) *output = run.output;
  INFO(run.output);
  REQUIRE(run.signal == 0);
  if (run.exit_code == 0) {
    REQUIRE_THAT(run.output, Contains("gesture vote:"));
    return run.output.find("no index for phase") == std::string::npos ? "answered" : "partial";
  }
  REQUIRE(run.exit_code == 1);
  REQUIRE_THAT(run.output, StartsWith("motiondb: "));
  REQUIRE_THAT(run.output, Contains("run `motiondb index --db " + s.db.string() + "`"));
  return "refused";
}

// Every index file under its final name is whole: verify_index_files reads the header, checks
// the CRCs and the data sections; only `.tmp` files (never loaded) may be half-written.
int check_index_files(const fs::path& index_dir) {
  int temporary = 0;
  if (!fs::exists(index_dir)) return 0;
  for (const auto& entry : fs::directory_iterator(index_dir)) {
    const fs::path& path = entry.path();
    if (path.extension() == ".tmp") {
      ++temporary;
    } else if (path.extension() == motiondb::kIndexHeaderExtension) {
      const auto verified = motiondb::verify_index_files(path, std::nullopt);
      INFO(outcome_of(verified));
      REQUIRE(verified.ok());
    }
  }
  return temporary;
}

// True while the child `pid` has not exited (it stays waitable).
bool running(pid_t pid) {
  siginfo_t info{};
  return waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
         info.si_pid == 0;
}

// Names, sizes and modification times of the files in `dir`: changes when a run writes there.
std::string listing(const fs::path& dir) {
  std::string text;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::error_code ignored;
    text += entry.path().filename().string() + " " + std::to_string(entry.file_size(ignored)) +
            " " + std::to_string(entry.last_write_time(ignored).time_since_epoch().count()) + "\n";
  }
  return text;
}

// `trials` SIGKILLs of `motiondb index` at a random moment in [0, 1.2 x its duration] or, every
// other trial, within 50 ms of its first write to the index folder. After each:
// the index files under their final names are whole, the store passes check_store, and `motiondb
// query` answers with the previous indices; then an uninterrupted run records a full new set.
void index_kill_trials(const std::string& name, int trials) {
  const IndexedStore s = make_indexed_store(name);
  REQUIRE(query_outcome(s) == "answered");
  const TakeSet takes = check_store(s.db);
  std::mt19937 rng(20261212u);
  std::uniform_real_distribution<double> delay(0.0, 1.2 * s.index_seconds);
  std::map<std::string, int> outcomes;
  int kills = 0;
  int temporaries = 0;
  std::uniform_real_distribution<double> write_delay(0.0, 0.05);
  int finished_before_kill = 0;
  double scale = 1.0;  // halved each time a trial's run finishes before its kill
  for (int trial = 0; trial < trials; ++trial) {
    INFO("trial " << trial << " (seed 20261212)");
    // Even trials: a random moment of the whole run (mostly training). Odd trials: aim at the
    // writing, a random moment within 50 ms after the index folder first changes. A run that
    // finishes before its kill is checked like any other, then the trial is repeated with half the
    // delay: every trial kills once, however loaded the machine (issue 16).
    const bool aim_at_writing = trial % 2 == 1;
    const std::string before = listing(s.index_dir);
    double wait = scale * (aim_at_writing ? write_delay(rng) : delay(rng));  // then: until the kill
    const pid_t pid = spawn_cli(fast_index_args(s.db, 2 + trial), s.dir / "killed.out");
    const auto spawned = std::chrono::steady_clock::now();
    if (aim_at_writing) {
      while (listing(s.index_dir) == before && running(pid) && seconds_since(spawned) < 30) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    wait = seconds_since(spawned);
    kill(pid, SIGKILL);
    const CliRun run = wait_cli(pid, s.dir / "killed.out");
    INFO("killed " << wait << " s into the run: " << run.output);
    if (run.signal == SIGKILL) {
      ++kills;
    } else {
      REQUIRE(run.exit_code == 0);
    }
    temporaries += check_index_files(s.index_dir);
    REQUIRE(check_store(s.db) == takes);  // the takes are never touched
    const std::string outcome = query_outcome(s);
    ++outcomes[std::string(aim_at_writing ? "at the writing " : "anywhere ") +
               (run.signal == SIGKILL ? "killed, " : "finished, ") + outcome];
    // A killed run leaves the previous set answering (its files have other names, and the new
    // set replaces it in one write only when complete).
    REQUIRE(outcome == "answered");
    const CliRun rerun = run_cli(fast_index_args(s.db, 1000 + trial), s.dir / "rerun.out");
    INFO(rerun.output);
    REQUIRE(rerun.exit_code == 0);
    REQUIRE(recorded_indices(s.db).second == s.phases);
    REQUIRE(query_outcome(s) == "answered");
    if (run.signal != SIGKILL) {
      ++finished_before_kill;
      REQUIRE(scale > kSmallestDelayScale);
      scale /= 2;
      --trial;  // this trial again, sooner
    } else {
      scale = 1.0;
    }
  }
  std::string histogram;
  for (const auto& [outcome, times] : outcomes) {
    histogram += "; " + outcome + ": " + std::to_string(times);
  }
  WARN("index kill trials: " << trials << ", SIGKILLs delivered: " << kills
                             << ", runs that finished first: " << finished_before_kill
                             << ", index time " << s.index_seconds
                             << " s, .tmp files seen after a kill: " << temporaries << histogram);
  CHECK(kills == trials);  // by construction: a trial repeats until its kill lands
}

TEST_CASE("motiondb index killed at random moments leaves the previous indices answering",
          "[reliability][kill][index]") {
  index_kill_trials("reliability_index_kill", env_int("MOTIONDB_KILL_TRIALS", 3));
}

// The long run doc/reliability.md quotes: motiondb_tests "[.kill-long]" -s
TEST_CASE("motiondb index killed in 60 trials", "[.kill-long]") {
  index_kill_trials("reliability_index_kill_long", env_int("MOTIONDB_KILL_TRIALS", 60));
}

// The smallest recorded header file of the store, and its bytes.
std::pair<fs::path, std::string> smallest_index(const IndexedStore& s) {
  fs::path best;
  std::uintmax_t best_size = 0;
  for (const auto& entry : fs::directory_iterator(s.index_dir)) {
    if (entry.path().extension() != motiondb::kIndexHeaderExtension) continue;
    const std::uintmax_t size = fs::file_size(entry.path());
    if (best.empty() || size < best_size) {
      best = entry.path();
      best_size = size;
    }
  }
  REQUIRE_FALSE(best.empty());
  return {best, motiondb::test::read_file(best)};
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

// The message `motiondb query` must give for a header byte changed at `offset` (the header layout
// of doc/index_format.md: magic, format version, header size, then CRC-covered fields), or for the
// data sections behind the header.
std::vector<std::string> expected_for_byte(std::size_t offset, std::size_t header_size) {
  if (offset < 8) return {"bad magic"};
  if (offset < 12) return {"format version"};
  if (offset < 16) return {"header size", "CRC-32C", "shorter than"};
  if (offset < header_size) return {"header CRC-32C mismatch"};
  return {"segment ids do not match", "points do not match"};
}

bool contains_any(const std::string& text, const std::vector<std::string>& needles) {
  return std::any_of(needles.begin(), needles.end(),
                     [&](const std::string& n) { return text.find(n) != std::string::npos; });
}

// Runs `motiondb query` on the store with `bytes` in place of the index file `path`: the query
// must refuse with exit 1, naming the file and one of `expected`, and never abort (FLANN or
// otherwise).
void expect_query_refuses(const IndexedStore& s, const fs::path& path, const std::string& bytes,
                          const std::vector<std::string>& expected, const std::string& what) {
  write_bytes(path, bytes);
  const CliRun run = run_cli(query_args(s), s.dir / "corrupt.out");
  INFO(what << ": " << run.output);
  REQUIRE(run.signal == 0);
  REQUIRE(run.exit_code == 1);
  CHECK_THAT(run.output, StartsWith("motiondb: " + path.string() + ": "));
  CHECK(contains_any(run.output, expected));
}

// Every changed header byte (both masks), every 8th-byte truncation and a sample of data bytes
// when `every` is set; otherwise one byte of each header region, three truncations and one data
// byte. Returns the number of damaged files the query refused.
int corrupt_through_cli(const std::string& name, bool every) {
  const IndexedStore s = make_indexed_store(name);
  const auto [path, original] = smallest_index(s);
  const auto info = motiondb::read_index_header(original, path.string());
  INFO(outcome_of(info));
  REQUIRE(info.ok());
  const std::size_t header_size = info.value().header_size;
  REQUIRE(header_size < original.size());
  int refused = 0;
  std::vector<std::size_t> offsets;
  if (every) {
    for (std::size_t i = 0; i < header_size; ++i) offsets.push_back(i);
    for (std::size_t i = header_size; i < original.size(); i += 97) offsets.push_back(i);
  } else {
    offsets = {3, 9, 13, 40, header_size - 1, header_size + 3, original.size() - 2};
  }
  for (const std::size_t i : offsets) {
    for (const unsigned char mask :
         {static_cast<unsigned char>(0x01), static_cast<unsigned char>(0xFF)}) {
      if (!every && mask == 0xFF) continue;
      std::string bytes = original;
      bytes[i] = static_cast<char>(bytes[i] ^ mask);
      expect_query_refuses(s, path, bytes, expected_for_byte(i, header_size),
                           "byte " + std::to_string(i) + " xor " + std::to_string(mask));
      ++refused;
    }
  }
  std::vector<std::size_t> sizes;
  if (every) {
    for (std::size_t size = 0; size < original.size(); size += 8) sizes.push_back(size);
  } else {
    sizes = {0, 24, original.size() - 8};
  }
  for (const std::size_t size : sizes) {
    expect_query_refuses(s, path, original.substr(0, size),
                         {"too short", "shorter than its", "truncated or overwritten"},
                         "truncated to " + std::to_string(size));
    ++refused;
  }
  expect_query_refuses(s, path, original + "x", {"truncated or overwritten"}, "one byte appended");
  ++refused;
  write_bytes(path, original);
  CHECK(query_outcome(s) == "answered");
  // Issue: a model with some of its indices recorded (a kill between two phases) answered the
  // query with phases missing; it must be refused, naming the phase.
  RawDb(s.db).rows("DELETE FROM phase_index WHERE phase = (SELECT max(phase) FROM phase_index)");
  std::string output;
  CHECK(query_outcome(s, &output) == "refused");
  CHECK_THAT(output, Contains("has no index for phase") && Contains("interrupted"));
  return refused;
}

TEST_CASE("motiondb query --format json prints one document that nlohmann parses",
          "[reliability][query]") {
  const IndexedStore s = make_indexed_store("query_json");
  const CliRun run =
      run_cli({"query", "--db", s.db.string(), "-k", "2", "--format", "json", s.motion.string()},
              s.dir / "query_json.out");
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
  REQUIRE(nlohmann::json::accept(run.output));
  const nlohmann::ordered_json doc = nlohmann::ordered_json::parse(run.output);
  CHECK(doc.begin().key() == "frame_time");
  CHECK(doc["frame_time"].is_number());
  REQUIRE(doc["segments"].is_array());
  REQUIRE_FALSE(doc["segments"].empty());
  std::size_t matches = 0;
  for (const auto& segment : doc["segments"]) {
    CHECK(segment["hand"].is_string());
    CHECK(segment["phase"].is_string());
    CHECK(segment["first_frame"].is_number_integer());
    CHECK(segment["last_frame"].get<int>() >= segment["first_frame"].get<int>());
    for (const auto& match : segment["matches"]) {
      ++matches;
      CHECK(match["rank"].is_number_integer());
      CHECK(match["distance"].is_number());
      CHECK(match["take"].is_string());
      CHECK(match["segment_id"].is_number_integer());
    }
  }
  CHECK(matches > 0);
  CHECK((doc["gesture_vote"].is_string() || doc["gesture_vote"].is_null()));
}

TEST_CASE("motiondb query refuses a damaged index file with a specific message",
          "[reliability][corrupt][index]") {
  CHECK(corrupt_through_cli("reliability_index_corrupt", false) == 11);
}

// The long run doc/reliability.md quotes: motiondb_tests "[.corrupt-long]" -s
TEST_CASE("motiondb query refuses every changed header byte and every 8th-byte truncation",
          "[.corrupt-long]") {
  const int refused = corrupt_through_cli("reliability_index_corrupt_long", true);
  WARN("damaged index files refused by motiondb query: " << refused);
}

// Issue 24: `motiondb index` builds FLANN structures only from 10,000 points a phase, so every
// index the CLI tests damaged was exact. Here the store's set is rebuilt with a forced k-d forest
// or k-means tree (same model, through build_store_indices) and its largest payload damaged:
// every `motiondb query` refuses with exit 1, naming the payload and what is wrong with it.
TEST_CASE("issue 24: motiondb query refuses damaged FLANN payloads by name",
          "[reliability][corrupt][index]") {
  const auto algorithm =
      GENERATE(motiondb::IndexAlgorithm::kKdTree, motiondb::IndexAlgorithm::kKMeans);
  INFO(motiondb::index_algorithm_name(algorithm));
  const IndexedStore s = make_indexed_store("reliability_payload_corrupt");
  {
    Store store = Store::open(s.db, StoreOptions::existing()).value();
    motiondb::IndexBuildOptions approximate;
    approximate.algorithm = algorithm;
    approximate.search_checks = 32;
    approximate.kmeans_branching = 4;
    const std::int64_t model = store.latest_model().value().value();
    const auto built = motiondb::build_store_indices(store, model, s.index_dir, approximate);
    INFO(outcome_of(built));
    REQUIRE(built.ok());
  }
  REQUIRE(query_outcome(s) == "answered");
  fs::path payload;
  for (const auto& entry : fs::directory_iterator(s.index_dir)) {
    if (entry.path().extension() != motiondb::kIndexPayloadExtension) continue;
    if (payload.empty() || fs::file_size(entry.path()) > fs::file_size(payload)) {
      payload = entry.path();
    }
  }
  REQUIRE_FALSE(payload.empty());
  const std::string original = motiondb::test::read_file(payload);
  const std::size_t size = original.size();
  int refused = 0;
  const auto expect = [&](const std::string& bytes, const std::string& message,
                          const std::string& what) {
    expect_query_refuses(s, payload, bytes, {message}, what);
    ++refused;
  };
  for (const std::size_t i : {std::size_t{0}, std::size_t{13}, std::size_t{40}, std::size_t{77},
                              size / 3, size / 2, size - 1}) {
    std::string bytes = original;
    bytes[i] = static_cast<char>(bytes[i] ^ 0x5A);
    expect(bytes, "payload's SHA-256 differs", "byte " + std::to_string(i));
  }
  for (const std::size_t n : {std::size_t{0}, std::size_t{16}, size / 2, size - 1}) {
    expect(original.substr(0, n), "payload is " + std::to_string(n) + " bytes",
           "truncated to " + std::to_string(n));
  }
  expect(original + "x", "payload is " + std::to_string(size + 1) + " bytes", "a byte appended");
  fs::remove(payload);
  const CliRun missing = run_cli(query_args(s), s.dir / "corrupt.out");
  INFO(missing.output);
  CHECK(missing.signal == 0);
  CHECK(missing.exit_code == 1);
  CHECK_THAT(missing.output, StartsWith("motiondb: " + payload.string() + ": ") &&
                                 Contains("is missing; run `motiondb index --db"));
  write_bytes(payload, original);
  CHECK(query_outcome(s) == "answered");
  CHECK(refused == 12);
}

// ---------------------------------------------------------------------------------------------
// Concurrency: readers and a second writer while an import runs

// One read-only pass over the store as `motiondb query` makes it; every few passes `motiondb
// info` as well. `seen`: the takes the last pass saw (committed takes never disappear).
void read_store(const fs::path& db, const fs::path& dir, int pass, std::size_t* seen,
                int* info_runs) {
  StoreOptions read_only;
  read_only.read_only = true;
  auto store = Store::open(db, read_only);
  INFO(outcome_of(store));
  REQUIRE(store.ok());
  auto takes = store.value().list_takes();
  INFO(outcome_of(takes));
  REQUIRE(takes.ok());
  REQUIRE(takes.value().size() >= *seen);
  *seen = takes.value().size();
  REQUIRE(store.value().load_take(takes.value().back().id).ok());
  REQUIRE(store.value().summary().ok());
  if (pass % 5 == 4) {
    const CliRun info = run_cli({"info", "--db", db.string()}, dir / "info.out");
    INFO(info.output);
    REQUIRE(info.exit_code == 0);
    REQUIRE_THAT(info.output, Contains("takes: "));
    ++*info_runs;
  }
}

TEST_CASE("queries keep answering while an import runs in another process",
          "[reliability][concurrency]") {
  const fs::path dir = motiondb::test::temp_dir("reliability_readers");
  std::vector<fs::path> files = write_takes(dir, 10, 300, 700);
  const fs::path db = dir / "store.db";
  {
    const CliRun first = run_cli(import_args(db, {files[0]}), dir / "first.out");
    INFO(first.output);
    REQUIRE(first.exit_code == 0);
  }
  // The sixth file is a FIFO: the import commits takes 2-5, then waits for the FIFO's bytes
  // until the test has read the store kReadsWhileHeld times, so those reads certainly overlap
  // the running import however the machine is loaded (issue 16: no rate is required).
  constexpr int kReadsWhileHeld = 10;
  const std::string held_bytes = motiondb::test::read_file(files[5]);
  files[5] = dir / "take_5_fifo.bvh";
  REQUIRE(mkfifo(files[5].c_str(), 0600) == 0);
  const pid_t importer = spawn_cli(import_args(db, files), dir / "import.out");
  std::size_t seen = 1;
  int reads = 0;
  int info_runs = 0;
  const auto spawned = std::chrono::steady_clock::now();
  while (seen < 5) {  // takes 1-5 committed: the importer is at the FIFO or about to be
    REQUIRE(waitpid(importer, nullptr, WNOHANG) == 0);
    REQUIRE(seconds_since(spawned) < 300);  // a hang guard, not a rate
    read_store(db, dir, reads++, &seen, &info_runs);
  }
  for (int i = 0; i < kReadsWhileHeld; ++i) read_store(db, dir, reads++, &seen, &info_runs);
  int exited = 0;
  REQUIRE(waitpid(importer, &exited, WNOHANG) == 0);  // still importing: it cannot pass the FIFO
  CHECK(seen == 5);
  {
    std::ofstream fifo(files[5], std::ios::binary);
    fifo << held_bytes;
  }
  while (waitpid(importer, &exited, WNOHANG) == 0) read_store(db, dir, reads++, &seen, &info_runs);
  REQUIRE(WIFEXITED(exited));
  REQUIRE(WEXITSTATUS(exited) == 0);
  CHECK(check_store(db).size() == files.size());
  WARN("reads of the store during the import: " << reads << " (" << info_runs
                                                << " with `motiondb info`), " << kReadsWhileHeld
                                                << " of them while it waited at the FIFO");
}

// Issue 24: the test above reads the store; this one queries its indices. An import into an
// indexed store made every query stale until `motiondb index` ran again; now the indices answer
// during the import (held at a FIFO in its middle) and after it, saying how many takes they miss.
TEST_CASE("issue 24: queries of an indexed store keep answering while and after takes import",
          "[reliability][concurrency][index]") {
  const IndexedStore s = make_indexed_store("reliability_query_during_import");
  const fs::path more = s.dir / "more";
  const CliRun generated =
      run_cli({"generate", "--out", more.string(), "--variations", "1", "--seed", "7"},
              s.dir / "generate_more.out");
  INFO(generated.output);
  REQUIRE(generated.exit_code == 0);
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(more)) {
    if (entry.path().extension() == ".bvh") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() == 8);
  // The fourth file is a FIFO: the import commits three takes, then waits at it.
  const std::string held_bytes = motiondb::test::read_file(files[3]);
  fs::remove(files[3]);
  REQUIRE(mkfifo(files[3].c_str(), 0600) == 0);
  const pid_t importer = spawn_cli(import_args(s.db, files), s.dir / "import_more.out");
  const auto spawned = std::chrono::steady_clock::now();
  // 16 + 3 committed: the importer is at the FIFO.
  const auto committed = [&] {
    const std::vector<std::string> rows =
        motiondb::test::query_rows(s.db, "SELECT count(*) FROM take");
    return rows.empty() ? std::string() : rows.front();
  };
  while (committed() != "19") {
    REQUIRE(waitpid(importer, nullptr, WNOHANG) == 0);
    REQUIRE(seconds_since(spawned) < 300);  // a hang guard, not a rate
    std::string output;
    REQUIRE(query_outcome(s, &output) == "answered");
  }
  for (int i = 0; i < 3; ++i) {
    std::string output;
    REQUIRE(query_outcome(s, &output) == "answered");
    CHECK_THAT(output, Contains("note: 3 takes of the store are not in the index"));
  }
  REQUIRE(waitpid(importer, nullptr, WNOHANG) == 0);  // still importing
  {
    std::ofstream fifo(files[3], std::ios::binary);
    fifo << held_bytes;
  }
  int exited = 0;
  REQUIRE(waitpid(importer, &exited, 0) == importer);
  REQUIRE(WIFEXITED(exited));
  CHECK(WEXITSTATUS(exited) == 0);
  std::string output;
  REQUIRE(query_outcome(s, &output) == "answered");
  CHECK_THAT(output, Contains("note: 8 takes of the store are not in the index"));
  // `motiondb index` takes them in.
  const CliRun indexed = run_cli(fast_index_args(s.db, 3), s.dir / "reindex.out");
  INFO(indexed.output);
  REQUIRE(indexed.exit_code == 0);
  REQUIRE(query_outcome(s, &output) == "answered");
  CHECK_FALSE(Contains("not in the index").match(output));
}

TEST_CASE("issue: a Store::open that waited out another's migration kept the write lock",
          "[reliability][concurrency]") {
  // Two connections find an empty store and both start migrating; the one that waits for the
  // other's migration must end its own (empty) transaction, or its next begin() fails with
  // "cannot start a transaction within a transaction" and it blocks every other writer.
  const fs::path db = motiondb::test::temp_dir("reliability_migration_race") / "race.db";
  sqlite3* holder = nullptr;
  REQUIRE(sqlite3_open(db.c_str(), &holder) == SQLITE_OK);
  REQUIRE(sqlite3_exec(holder, "PRAGMA journal_mode = WAL; BEGIN IMMEDIATE", nullptr, nullptr,
                       nullptr) == SQLITE_OK);
  std::vector<std::optional<motiondb::Result<Store>>> opened(2);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < opened.size(); ++i) {
    threads.emplace_back([&opened, &db, i] { opened[i].emplace(Store::open(db)); });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // both wait for the lock
  REQUIRE(sqlite3_exec(holder, "ROLLBACK", nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(holder);
  for (std::thread& thread : threads) thread.join();
  for (auto& store : opened) {
    REQUIRE(store.has_value());
    INFO(outcome_of(*store));
    REQUIRE(store->ok());
    auto transaction = store->value().begin();
    INFO(outcome_of(transaction));
    REQUIRE(transaction.ok());
    CHECK(transaction.value().commit().ok());
  }
}

TEST_CASE("two imports into the same store at once neither corrupt nor lose takes",
          "[reliability][concurrency]") {
  const fs::path dir = motiondb::test::temp_dir("reliability_writers");
  const std::vector<fs::path> files = write_takes(dir, 10, 150, 900);
  const auto [reference, import_seconds] = clean_import(dir, files);
  (void)import_seconds;
  // A imports 0..6, B imports 3..9: four files overlap, so both try to insert the same takes.
  const std::vector<fs::path> a(files.begin(), files.begin() + 7);
  const std::vector<fs::path> b(files.begin() + 3, files.end());
  const int runs = env_int("MOTIONDB_CONCURRENT_RUNS", 4);
  int clean_failures = 0;
  for (int run = 0; run < runs; ++run) {
    INFO("run " << run);
    const fs::path db = dir / ("both_" + std::to_string(run) + ".db");
    if (run % 2 == 1) {  // odd runs: the store exists; even runs: both processes create it
      const CliRun first =
          run_cli({"import", "--db", db.string(), files[0].string()}, dir / "first.out");
      REQUIRE(first.exit_code == 0);
    }
    const pid_t pa = spawn_cli(import_args(db, a), dir / "a.out");
    const pid_t pb = spawn_cli(import_args(db, b), dir / "b.out");
    const CliRun ra = wait_cli(pa, dir / "a.out");
    const CliRun rb = wait_cli(pb, dir / "b.out");
    INFO("A: " << ra.output << "\nB: " << rb.output);
    for (const CliRun* r : {&ra, &rb}) {
      REQUIRE(r->signal == 0);
      // Waiting is the rule; a failure must be clean and say why.
      if (r->exit_code != 0) {
        REQUIRE(r->exit_code == 1);
        REQUIRE_THAT(r->output, Contains("locked") || Contains("busy"));
        ++clean_failures;
      }
    }
    const TakeSet after = check_store(db);
    for (const auto& [sha, take] : after) REQUIRE(take == reference.at(sha));
    if (ra.exit_code == 0 && rb.exit_code == 0) REQUIRE(after == reference);
    // Whatever failed cleanly completes on a second run.
    const CliRun rest = run_cli(import_args(db, files), dir / "rest.out");
    REQUIRE(rest.exit_code == 0);
    REQUIRE(check_store(db) == reference);
  }
  WARN("concurrent import runs: " << runs << ", clean failures: " << clean_failures);
}

// ---------------------------------------------------------------------------------------------
// Injection: names reach SQL only as bound parameters, through the whole import path

// Names a BVH joint can carry (no whitespace or braces): quotes, SQL, comments, format and
// parameter markers, invalid UTF-8.
const std::vector<std::string> kNastyJointNames = {
    "x');DROP/**/TABLE/**/take;--",
    "O'Brien\"s;",
    "\xff\xfe\x80\xc3\x28",
    "%s%n?1:name@x$y",
};
const std::string kNastyStem = "it's \"x\"; DROP TABLE take; -- \xff\xfe\xc3\x28";
const std::string kNastyLabel = "'); DELETE FROM take; -- \xfe\xff";

std::set<std::string> schema_objects(const fs::path& db) {
  RawDb raw(db);
  std::set<std::string> names;
  for (const auto& row : raw.rows("SELECT type || ' ' || name FROM sqlite_master")) {
    names.insert(row[0]);
  }
  return names;
}

TEST_CASE("hostile file names, labels and joint names go through motiondb import as data",
          "[reliability][injection]") {
  const fs::path dir = motiondb::test::temp_dir("reliability_injection");
  Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 40, 77);
  // Hips, Spine, Head and the last finger joint get hostile names.
  const std::vector<int> renamed = {0, 1, 2, motion.skeleton.find("LeftHandPinky3")};
  REQUIRE(renamed[3] > 0);
  for (std::size_t k = 0; k < renamed.size(); ++k) {
    motion.skeleton.joints[static_cast<std::size_t>(renamed[k])].name = kNastyJointNames[k];
  }
  const fs::path file = dir / (kNastyStem + ".bvh");
  REQUIRE(motiondb::save_bvh(motion, file).ok());
  // The CSV names the file in a quoted field with doubled quotes.
  std::string quoted_file;
  for (char c : kNastyStem + ".bvh")
    quoted_file += c == '"' ? std::string("\"\"") : std::string(1, c);
  {
    std::ofstream csv(dir / "labels;'x'.csv", std::ios::binary);
    csv << "file,gesture\n\"" << quoted_file << "\",\"" << kNastyLabel << "\"\n";
  }
  const fs::path db = dir / "store'; DROP TABLE take; --.db";
  const CliRun run = run_cli({"import", "--db", db.string(), "--labels",
                              (dir / "labels;'x'.csv").string(), "--verbose", file.string()},
                             dir / "import.out");
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
  CHECK_THAT(run.output, Contains("imported 1 takes"));

  // Every table is still there, the take holds the names byte for byte.
  const fs::path fresh = dir / "fresh.db";
  { REQUIRE(Store::open(fresh).ok()); }
  CHECK(schema_objects(db) == schema_objects(fresh));
  {
    RawDb raw(db);
    CHECK(raw.text("SELECT count(*) FROM take") == "1");
    CHECK(raw.text("SELECT name FROM take") == kNastyStem);
    CHECK(raw.text("SELECT gesture FROM take") == kNastyLabel);
    CHECK(raw.text("SELECT count(*) FROM segment WHERE gesture = (SELECT gesture FROM take)") ==
          raw.text("SELECT count(*) FROM segment"));
    CHECK_THAT(raw.text("SELECT command_line FROM import_session"), Contains("DROP TABLE take"));
  }
  auto store = Store::open(db);
  REQUIRE(store.ok());
  auto takes = store.value().list_takes();
  REQUIRE(takes.ok());
  REQUIRE(takes.value().size() == 1);
  auto loaded = store.value().load_take(takes.value()[0].id);
  REQUIRE(loaded.ok());
  const motiondb::Skeleton& skeleton = loaded.value().motion.skeleton;
  for (int j : renamed)
    CHECK(skeleton.joints[static_cast<std::size_t>(j)].name ==
          motion.skeleton.joints[static_cast<std::size_t>(j)].name);
  CHECK(loaded.value().record.gesture == std::optional<std::string>(kNastyLabel));

  const CliRun info = run_cli({"info", "--db", db.string()}, dir / "info.out");
  INFO(info.output);
  CHECK(info.exit_code == 0);
  CHECK_THAT(info.output, Contains(kNastyLabel));
}

TEST_CASE("hostile ASF bone names and AMC file names import as data", "[reliability][injection]") {
  const fs::path dir = motiondb::test::temp_dir("reliability_injection_amc");
  const std::string bone = "l'hand\";DROP/**/TABLE/**/joint;--\xff";
  const std::string asf =
      ":units\n length 1\n angle deg\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n"
      " position 0 0 0\n orientation 0 0 0\n:bonedata\n begin\n name " +
      bone +
      "\n direction 0 1 0\n length 1\n axis 0 0 0 XYZ\n dof rx ry rz\n end\n"
      ":hierarchy\n begin\n root " +
      bone + "\n end\n";
  const fs::path asf_path = dir / "sk'el;eton.asf";
  const fs::path amc_path = dir / "take'); DELETE FROM take; --.amc";
  std::ofstream(asf_path, std::ios::binary) << asf;
  std::ofstream(amc_path, std::ios::binary) << "1\nroot 0 0 0 0 0 0\n"
                                            << bone << " 1 2 3\n2\n"
                                            << bone << " 4 5 6\n";
  const fs::path db = dir / "store.db";
  const CliRun run =
      run_cli({"import", "--db", db.string(), "--skeleton", asf_path.string(), amc_path.string()},
              dir / "import.out");
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
  RawDb raw(db);
  CHECK(raw.text("SELECT name FROM take") == amc_path.stem().string());
  CHECK(raw.text("SELECT name FROM joint WHERE idx = 1") == bone);
  CHECK(raw.text("SELECT skeleton_source FROM take") == fs::weakly_canonical(asf_path).string());
  CHECK(raw.text("SELECT count(*) FROM joint") == "3");  // root, the bone, its tip
}

// ---------------------------------------------------------------------------------------------
// Damaged stores

std::string file_bytes(const fs::path& path) { return motiondb::test::read_file(path); }

TEST_CASE("stores with a wrong user_version or damaged tables are refused with a message",
          "[reliability][store]") {
  const fs::path dir = motiondb::test::temp_dir("reliability_versions");
  const fs::path db = dir / "v.db";
  { REQUIRE(Store::open(db).ok()); }
  const std::string version = std::to_string(Store::library_schema_version());
  auto set_version = [&](const std::string& value) {
    RawDb raw(db);
    raw.rows("PRAGMA user_version = " + value);
  };

  SECTION("a negative user_version") {
    set_version("-1");
    auto store = Store::open(db);
    REQUIRE_FALSE(store.ok());
    CHECK(store.error().code() == ErrorCode::kUnsupported);
    CHECK_THAT(store.error().to_string(), Contains(db.string()) && Contains("schema version -1"));
  }
  SECTION("an older user_version over newer tables: the migration fails and changes nothing") {
    set_version("1");
    {
      RawDb raw(db);
      raw.rows("PRAGMA wal_checkpoint(TRUNCATE)");
    }
    const std::string before = file_bytes(db);
    auto store = Store::open(db);
    REQUIRE_FALSE(store.ok());
    CHECK_THAT(store.error().to_string(), Contains(db.string()) && Contains("0002"));
    {
      RawDb raw(db);
      raw.rows("PRAGMA wal_checkpoint(TRUNCATE)");
      CHECK(raw.text("PRAGMA user_version") == "1");
    }
    CHECK(file_bytes(db) == before);
  }
  SECTION("a missing table, opened read-only") {
    {
      RawDb raw(db);
      raw.rows("DROP TABLE segment_features");
    }
    StoreOptions read_only;
    read_only.read_only = true;
    auto store = Store::open(db, read_only);
    REQUIRE_FALSE(store.ok());
    CHECK(store.error().code() == ErrorCode::kCorrupt);
    CHECK_THAT(store.error().to_string(),
               Contains("table segment_features is missing (schema version " + version));
  }
}

// Opens a damaged store and reads everything; returns what happened. Errors are fine, crashes
// (and sanitizer reports, in the ASan build) are not.
std::string read_everything(const fs::path& db) {
  auto store = Store::open(db);
  if (!store.ok()) return "refused at open";
  auto takes = store.value().list_takes();
  if (!takes.ok()) return "list_takes failed";
  for (const motiondb::TakeRecord& take : takes.value()) {
    if (!store.value().load_take(take.id).ok()) return "a take failed to load";
  }
  if (!store.value().summary().ok()) return "summary failed";
  if (!store.value().dump().ok()) return "dump failed";
  return "read back";
}

TEST_CASE("damaged store files give errors, never crashes", "[reliability][store]") {
  const fs::path dir = motiondb::test::temp_dir("reliability_corruption");
  const std::vector<fs::path> files = write_takes(dir, 3, 200, 1100);
  const fs::path good = dir / "good.db";
  {
    const CliRun run = run_cli(import_args(good, files), dir / "good.out");
    REQUIRE(run.exit_code == 0);
    RawDb raw(good);
    raw.rows("PRAGMA wal_checkpoint(TRUNCATE)");
  }
  const std::string bytes = file_bytes(good);
  REQUIRE(bytes.size() > 8192);
  std::mt19937 rng(31337u);
  std::map<std::string, int> outcomes;
  const fs::path db = dir / "damaged.db";
  auto write_damaged = [&](const std::string& content) {
    remove_store(db);
    std::ofstream(db, std::ios::binary) << content;
  };
  int cases = 0;
  // Truncated at every page boundary and in the middle of pages.
  for (std::size_t size = 0; size < bytes.size(); size += 2048) {
    write_damaged(bytes.substr(0, size));
    ++outcomes["truncated: " + read_everything(db)];
    ++cases;
  }
  // 40 copies with 16 random bytes overwritten each, and 40 with one page zeroed.
  for (int i = 0; i < 40; ++i) {
    std::string damaged = bytes;
    for (int k = 0; k < 16; ++k) damaged[rng() % damaged.size()] = static_cast<char>(rng());
    write_damaged(damaged);
    ++outcomes["bytes overwritten: " + read_everything(db)];
    ++cases;
  }
  for (int i = 0; i < 40; ++i) {
    std::string damaged = bytes;
    const std::size_t page = rng() % (bytes.size() / 4096);
    std::fill(damaged.begin() + static_cast<long>(page * 4096),
              damaged.begin() + static_cast<long>(page * 4096 + 4096), '\0');
    write_damaged(damaged);
    ++outcomes["page zeroed: " + read_everything(db)];
    ++cases;
  }
  std::string summary;
  for (const auto& [what, count] : outcomes)
    summary += "\n  " + what + ": " + std::to_string(count);
  WARN("damaged store cases: " << cases << summary);
  CHECK(outcomes.size() > 1);  // the damage was noticed at least sometimes
}

}  // namespace
