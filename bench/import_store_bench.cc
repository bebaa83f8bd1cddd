// motiondb_bench_import_store: the whole import of a folder of BVH takes into a fresh store, as
// `motiondb import` runs it, against assimp's bare parse of the same files, in one process
// (issue 14, item 3: "whole import no slower than assimp's bare parse").
//
//   motiondb_bench_import_store --data DIR [--label-pattern RE] [--reps N] [--work DIR]
//
// Each repetition runs both, alternating which goes first: assimp reads every *.bvh of DIR from
// disk (`Assimp::Importer::ReadFile`, a fresh importer per file, no post-processing), and motiondb
// opens a new store in WORK and imports the same files with the CLI's options (segments and
// features of each take in its own transaction, labels from the pattern). The motiondb side
// includes creating the store (its migrations) and reading and hashing the files. Prints wall
// and process CPU seconds per run, the best of N of each, and the ratios assimp / motiondb
// (above 1: motiondb is faster).
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "bench_util.h"
#include "motiondb/analysis.h"
#include "motiondb/import.h"
#include "motiondb/labels.h"
#include "motiondb/store.h"

namespace {

namespace fs = std::filesystem;
using motiondb::bench::cpu_seconds;
using motiondb::bench::wall_seconds;

struct Times {
  double wall = std::numeric_limits<double>::infinity();
  double cpu = std::numeric_limits<double>::infinity();
  void keep_best(double w, double c) {
    wall = std::min(wall, w);
    cpu = std::min(cpu, c);
  }
};

bool run_assimp(const std::vector<fs::path>& paths, double* wall, double* cpu) {
  const double w0 = wall_seconds();
  const double c0 = cpu_seconds();
  for (const fs::path& path : paths) {
    Assimp::Importer importer;  // fresh per file (see import_bench.cc)
    if (importer.ReadFile(path.string(), 0) == nullptr) {
      std::fprintf(stderr, "assimp cannot read %s: %s\n", path.c_str(), importer.GetErrorString());
      return false;
    }
  }
  *cpu = cpu_seconds() - c0;
  *wall = wall_seconds() - w0;
  return true;
}

bool run_motiondb(const std::vector<fs::path>& paths, const motiondb::ImportOptions& options,
                  const fs::path& db, double* wall, double* cpu) {
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
  const double w0 = wall_seconds();
  const double c0 = cpu_seconds();
  {
    motiondb::Result<motiondb::Store> store = motiondb::Store::open(db);
    if (!store.ok()) {
      std::fprintf(stderr, "%s\n", store.error().to_string().c_str());
      return false;
    }
    motiondb::ImportSession session;
    session.command_line = "motiondb_bench_import_store";
    const motiondb::ImportReport report =
        motiondb::import_files(store.value(), paths, options, &session, {});
    if (report.failed > 0 || report.imported != static_cast<int>(paths.size())) {
      std::fprintf(stderr, "import: %d of %zu files failed\n", report.failed, paths.size());
      return false;
    }
  }  // closing the store checkpoints its WAL: part of the import
  *cpu = cpu_seconds() - c0;
  *wall = wall_seconds() - w0;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data;
  fs::path work = fs::temp_directory_path();
  std::string label_pattern;
  int reps = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", arg.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--data") {
      data = value();
    } else if (arg == "--label-pattern") {
      label_pattern = value();
    } else if (arg == "--reps") {
      reps = std::max(1, std::atoi(value().c_str()));
    } else if (arg == "--work") {
      work = value();
    } else {
      std::fprintf(stderr,
                   "usage: motiondb_bench_import_store --data DIR [--label-pattern RE] "
                   "[--reps N] [--work DIR]\n");
      return 2;
    }
  }
  std::vector<fs::path> paths;
  std::error_code error;
  for (fs::directory_iterator it(data, error), end; !error && it != end; it.increment(error)) {
    if (it->is_regular_file() && it->path().extension() == ".bvh") paths.push_back(it->path());
  }
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) {
    std::fprintf(stderr, "no .bvh files in '%s' (--data)\n", data.c_str());
    return 2;
  }
  std::uintmax_t bytes = 0;
  for (const fs::path& p : paths) bytes += fs::file_size(p, error);

  motiondb::ImportOptions options;
  options.after_insert = motiondb::segmenting_hook(motiondb::SegmentationOptions());
  if (!label_pattern.empty()) {
    motiondb::Result<motiondb::LabelPattern> pattern =
        motiondb::LabelPattern::compile(label_pattern);
    if (!pattern.ok()) {
      std::fprintf(stderr, "%s\n", pattern.error().to_string().c_str());
      return 2;
    }
    options.label_pattern = std::move(pattern).value();
  }
  fs::create_directories(work, error);
  const fs::path db = work / "motiondb_bench_import_store.db";

  Times assimp_best;
  Times motiondb_best;
  std::printf("%zu files, %.1f MB\n", paths.size(), static_cast<double>(bytes) / 1e6);
  std::printf("%-4s %-10s %9s %9s\n", "rep", "run", "wall s", "CPU s");
  for (int rep = 0; rep < reps; ++rep) {
    for (int turn = 0; turn < 2; ++turn) {
      const bool assimp_turn = (turn == 0) == (rep % 2 == 0);
      double wall = 0;
      double cpu = 0;
      const bool ok = assimp_turn ? run_assimp(paths, &wall, &cpu)
                                  : run_motiondb(paths, options, db, &wall, &cpu);
      if (!ok) return 1;
      (assimp_turn ? assimp_best : motiondb_best).keep_best(wall, cpu);
      std::printf("%-4d %-10s %9.3f %9.3f\n", rep + 1, assimp_turn ? "assimp" : "motiondb", wall,
                  cpu);
    }
  }
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix, error);

  std::printf("\nWhole import vs assimp's bare parse (best of %d)\n", reps);
  std::printf("%-40s %9s %9s\n", "run", "wall s", "CPU s");
  std::printf("%-40s %9.3f %9.3f\n", "assimp ReadFile, every file", assimp_best.wall,
              assimp_best.cpu);
  std::printf("%-40s %9.3f %9.3f\n", "motiondb import (store, segments)", motiondb_best.wall,
              motiondb_best.cpu);
  std::printf("%-40s %8.2fx %8.2fx\n", "ratio assimp / motiondb (>= 1: target)",
              assimp_best.wall / motiondb_best.wall, assimp_best.cpu / motiondb_best.cpu);
  return 0;
}
