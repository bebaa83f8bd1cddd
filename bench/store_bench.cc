// motiondb_bench_store: segment + feature inserts per second through Store::insert_segments
// against a bare SQLite prepared-statement loop writing the same rows into the same schema, with
// the same pragmas (WAL, synchronous=NORMAL, foreign keys on) and the same transaction size, in
// one run.
//
//   motiondb_bench_store --store SRC.db [--rows 20000] [--per-take 25] [--txn 1000]
//                        [--reps 3] [--dir /tmp]
//
// SRC.db is any store with segments (tools/bench.sh imports bandai2_gestures); its five- and
// two-phase segments (real features) are cycled to make --rows rows. Both contenders write into a
// fresh store prepared identically (untimed): one session, the source's first skeleton and
// rows/per-take takes of one frame each. Timed: the inserts and commits only. Runs alternate
// between the two contenders; the table reports the median of --reps runs.
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_util.h"
#include "motiondb/features.h"
#include "motiondb/hand_rig.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"

namespace mb = motiondb::bench;
using motiondb::DescribedSegment;

namespace {

struct Timing {
  double wall = 0;
  double cpu = 0;  // process CPU time (user + system)
};

struct Setup {
  std::vector<motiondb::TakeId> takes;
  std::int64_t params_id = 0;
};

std::string hex_id(std::int64_t i) {
  char buf[65];
  std::snprintf(buf, sizeof(buf), "%064llx", static_cast<unsigned long long>(i));
  return buf;
}

// A fresh store at `path` with one session, one skeleton and `count` one-frame takes.
Setup prepare(const std::filesystem::path& path, const motiondb::StoredTake& source, int count) {
  std::filesystem::remove(path);
  std::filesystem::remove(path.string() + "-wal");
  std::filesystem::remove(path.string() + "-shm");
  motiondb::Store store = mb::take_or_die(motiondb::Store::open(path), "open target");
  motiondb::Transaction txn = mb::take_or_die(store.begin(), "begin");
  const motiondb::SessionId session =
      mb::take_or_die(store.insert_import_session("motiondb_bench_store"), "session");
  const motiondb::SkeletonId skeleton =
      mb::take_or_die(store.insert_skeleton(source.motion.skeleton, source.rig), "skeleton");
  motiondb::Motion one = source.motion;
  one.channels = source.motion.channels.topRows(1);
  Setup setup;
  for (int i = 0; i < count; ++i) {
    motiondb::NewTake take;
    take.source_path = "/bench/take_" + std::to_string(i) + ".bvh";
    take.name = "take_" + std::to_string(i);
    take.sha256 = hex_id(i + 1);
    take.format = "bvh";
    setup.takes.push_back(mb::take_or_die(store.insert_take(session, take, skeleton, one), "take"));
  }
  setup.params_id =
      mb::take_or_die(store.insert_segmentation_params("bench"), "segmentation params");
  mb::check_or_die(store.ensure_feature_defs(), "feature defs");
  mb::check_or_die(txn.commit(), "commit setup");
  return setup;
}

// The rows of take t: segments [t * per_take, (t + 1) * per_take) of the cycled source list,
// grouped by (scheme, hand) as insert_segments requires for its ordinals.
std::vector<DescribedSegment> take_rows(const std::vector<DescribedSegment>& source, int t,
                                        int per_take) {
  std::vector<DescribedSegment> rows;
  for (int i = 0; i < per_take; ++i) {
    rows.push_back(source[static_cast<std::size_t>(t * per_take + i) % source.size()]);
  }
  std::stable_sort(
      rows.begin(), rows.end(), [](const DescribedSegment& a, const DescribedSegment& b) {
        return std::make_pair(a.scheme, a.segment.hand) < std::make_pair(b.scheme, b.segment.hand);
      });
  return rows;
}

Timing run_motiondb(const std::filesystem::path& path, const Setup& setup,
                    const std::vector<std::vector<DescribedSegment>>& per_take, int txn_takes) {
  motiondb::Store store = mb::take_or_die(motiondb::Store::open(path), "open target");
  const std::optional<std::string> gesture = std::string("bench-gesture");
  const double t0 = mb::wall_seconds();
  const double c0 = mb::cpu_seconds();
  for (std::size_t t = 0; t < per_take.size();) {
    motiondb::Transaction txn = mb::take_or_die(store.begin(), "begin");
    for (int k = 0; k < txn_takes && t < per_take.size(); ++k, ++t) {
      mb::check_or_die(store.insert_segments(setup.takes[t], setup.params_id, per_take[t], gesture),
                       "insert_segments");
    }
    mb::check_or_die(txn.commit(), "commit");
  }
  return {mb::wall_seconds() - t0, mb::cpu_seconds() - c0};
}

void sql_or_die(sqlite3* db, int rc, const char* what) {
  if (rc != SQLITE_OK && rc != SQLITE_DONE && rc != SQLITE_ROW) {
    std::fprintf(stderr, "%s: %s\n", what, sqlite3_errmsg(db));
    std::exit(1);
  }
}

Timing run_bare(const std::filesystem::path& path, const Setup& setup,
                const std::vector<std::vector<DescribedSegment>>& per_take, int txn_takes) {
  sqlite3* db = nullptr;
  sql_or_die(db, sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), "open");
  sql_or_die(db,
             sqlite3_exec(db,
                          "PRAGMA foreign_keys = ON; PRAGMA journal_mode = WAL; "
                          "PRAGMA synchronous = NORMAL",
                          nullptr, nullptr, nullptr),
             "pragmas");
  std::string columns = "segment_id", values = "?";
  for (int f = 0; f < motiondb::kNumFeatures; ++f) {  // segment_features: the paper's 69
    const motiondb::FeatureDef& def = motiondb::feature_defs()[f];
    columns += ", " + def.name;
    values += ", ?";
  }
  const std::string features_sql =
      "INSERT INTO segment_features (" + columns + ") VALUES (" + values + ")";
  sqlite3_stmt* segment = nullptr;
  sqlite3_stmt* features = nullptr;
  sql_or_die(db,
             sqlite3_prepare_v2(db,
                                "INSERT INTO segment (take_id, params_id, scheme, hand, ordinal, "
                                "first_frame, last_frame, phase, gesture, d_first, d_last, "
                                "u_first, u_last) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                                -1, &segment, nullptr),
             "prepare segment");
  sql_or_die(db, sqlite3_prepare_v2(db, features_sql.c_str(), -1, &features, nullptr),
             "prepare features");
  const double t0 = mb::wall_seconds();
  const double c0 = mb::cpu_seconds();
  for (std::size_t t = 0; t < per_take.size();) {
    sql_or_die(db, sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), "begin");
    for (int k = 0; k < txn_takes && t < per_take.size(); ++k, ++t) {
      int ordinal = 0;
      const std::vector<DescribedSegment>& rows = per_take[t];
      for (std::size_t i = 0; i < rows.size(); ++i) {
        const DescribedSegment& s = rows[i];
        if (i > 0 &&
            (rows[i - 1].scheme != s.scheme || rows[i - 1].segment.hand != s.segment.hand)) {
          ordinal = 0;
        }
        sqlite3_bind_int64(segment, 1, setup.takes[t]);
        sqlite3_bind_int64(segment, 2, setup.params_id);
        sqlite3_bind_text(segment, 3, motiondb::scheme_name(s.scheme), -1, SQLITE_STATIC);
        sqlite3_bind_text(segment, 4, motiondb::side_name(s.segment.hand), -1, SQLITE_STATIC);
        sqlite3_bind_int(segment, 5, ordinal++);
        sqlite3_bind_int(segment, 6, s.segment.first_frame);
        sqlite3_bind_int(segment, 7, s.segment.last_frame);
        sqlite3_bind_text(segment, 8, motiondb::phase_name(s.segment.phase), -1, SQLITE_STATIC);
        sqlite3_bind_text(segment, 9, "bench-gesture", -1, SQLITE_STATIC);
        sqlite3_bind_double(segment, 10, s.segment.d_first);
        sqlite3_bind_double(segment, 11, s.segment.d_last);
        sqlite3_bind_double(segment, 12, s.segment.u_first);
        sqlite3_bind_double(segment, 13, s.segment.u_last);
        sql_or_die(db, sqlite3_step(segment), "insert segment");
        sqlite3_reset(segment);
        sqlite3_bind_int64(features, 1, sqlite3_last_insert_rowid(db));
        for (int f = 0; f < motiondb::kNumFeatures; ++f) {
          sqlite3_bind_double(features, f + 2, s.features[f]);
        }
        sql_or_die(db, sqlite3_step(features), "insert features");
        sqlite3_reset(features);
      }
    }
    sql_or_die(db, sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr), "commit");
  }
  const Timing seconds{mb::wall_seconds() - t0, mb::cpu_seconds() - c0};
  sqlite3_finalize(segment);
  sqlite3_finalize(features);
  sqlite3_close(db);
  return seconds;
}

std::int64_t count_rows(const std::filesystem::path& path) {
  motiondb::Store store = mb::take_or_die(motiondb::Store::open(path), "reopen");
  return mb::take_or_die(store.count_segments(motiondb::Scheme::kFivePhase), "count") +
         mb::take_or_die(store.count_segments(motiondb::Scheme::kTwoPhase), "count");
}

}  // namespace

int main(int argc, char** argv) {
  const std::string source_path = mb::arg_value(argc, argv, "--store", "");
  if (source_path.empty()) {
    std::fprintf(stderr,
                 "usage: motiondb_bench_store --store SRC.db [--rows N] [--per-take N] "
                 "[--txn N] [--reps N] [--dir DIR]\n");
    return 2;
  }
  const int rows = std::stoi(mb::arg_value(argc, argv, "--rows", "20000"));
  const int per_take = std::stoi(mb::arg_value(argc, argv, "--per-take", "25"));
  const int txn_rows = std::stoi(mb::arg_value(argc, argv, "--txn", "1000"));
  const int reps = std::stoi(mb::arg_value(argc, argv, "--reps", "3"));
  const std::filesystem::path dir = mb::arg_value(argc, argv, "--dir", "/tmp");
  if (rows < per_take || per_take < 1 || txn_rows < per_take || reps < 1) {
    std::fprintf(stderr, "need rows >= per-take >= 1, txn >= per-take, reps >= 1\n");
    return 2;
  }
  const int takes = rows / per_take;
  const int txn_takes = txn_rows / per_take;

  std::vector<DescribedSegment> source;
  motiondb::StoredTake source_take;
  {
    const motiondb::Store src = mb::take_or_die(
        motiondb::Store::open(source_path, motiondb::StoreOptions::existing_read_only()),
        "open source");
    for (motiondb::Scheme scheme : {motiondb::Scheme::kFivePhase, motiondb::Scheme::kTwoPhase}) {
      for (const motiondb::SegmentRecord& r : mb::take_or_die(src.list_segments(scheme), "list")) {
        source.push_back({r.scheme, r.segment, r.features});
      }
    }
    if (source.empty()) {
      std::fprintf(stderr, "%s has no segments\n", source_path.c_str());
      return 1;
    }
    const auto all_takes = mb::take_or_die(src.list_takes(), "list takes");
    source_take = mb::take_or_die(src.load_take(all_takes.front().id), "load take");
  }
  std::vector<std::vector<DescribedSegment>> per_take_rows;
  for (int t = 0; t < takes; ++t) per_take_rows.push_back(take_rows(source, t, per_take));
  const std::int64_t total_rows = static_cast<std::int64_t>(takes) * per_take;

  const std::filesystem::path a = dir / "motiondb_bench_store_api.db";
  const std::filesystem::path b = dir / "motiondb_bench_store_bare.db";
  std::vector<double> api_s, bare_s, api_c, bare_c;
  for (int r = 0; r < reps; ++r) {
    // Alternate which contender goes first so that drift on a shared machine hits both.
    for (int which = 0; which < 2; ++which) {
      const bool api = (which == 0) == (r % 2 == 0);
      const std::filesystem::path& path = api ? a : b;
      const Setup setup = prepare(path, source_take, takes);
      const Timing s = api ? run_motiondb(path, setup, per_take_rows, txn_takes)
                           : run_bare(path, setup, per_take_rows, txn_takes);
      if (count_rows(path) != total_rows) {
        std::fprintf(stderr, "%s: wrong row count after the run\n", path.c_str());
        return 1;
      }
      (api ? api_s : bare_s).push_back(s.wall);
      (api ? api_c : bare_c).push_back(s.cpu);
    }
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const double api = median(api_s), bare = median(bare_s);
  const double api_cpu = median(api_c), bare_cpu = median(bare_c);
  std::printf(
      "\nStore inserts: %lld segment rows (+ one segment_features row each, 69 REAL), "
      "%d per insert_segments call, %d per transaction, median of %d runs; %zu real "
      "source segments from %s\n",
      static_cast<long long>(total_rows), per_take, txn_takes * per_take, reps, source.size(),
      source_path.c_str());
  std::printf("%-34s %9s %12s %8s %9s %12s %8s\n", "writer", "wall s", "segments/s", "vs bare",
              "CPU s", "segments/s", "vs bare");
  std::printf("%-34s %9.3f %12.0f %7.2fx %9.3f %12.0f %7.2fx\n", "motiondb Store::insert_segments",
              api, static_cast<double>(total_rows) / api, bare / api, api_cpu,
              static_cast<double>(total_rows) / api_cpu, bare_cpu / api_cpu);
  std::printf("%-34s %9.3f %12.0f %7.2fx %9.3f %12.0f %7.2fx\n", "bare SQLite prepared statements",
              bare, static_cast<double>(total_rows) / bare, 1.0, bare_cpu,
              static_cast<double>(total_rows) / bare_cpu, 1.0);
  std::printf(
      "('vs bare' = bare time / motiondb time, target >= 0.5x; CPU = process user + "
      "system time)\n");
  for (const auto& p : {a, b}) {
    std::filesystem::remove(p);
    std::filesystem::remove(p.string() + "-wal");
    std::filesystem::remove(p.string() + "-shm");
  }
  return 0;
}
