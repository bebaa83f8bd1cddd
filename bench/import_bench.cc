// motiondb_bench_import: how fast parse_bvh reads real captures, against assimp's BVH loader and
// against a floor that only converts the same MOTION numbers with std::from_chars.
//
//   motiondb_bench_import [DATA_DIR] [--benchmark_* flags]
//
// Loads every *.bvh under DATA_DIR (default: MOTIONDB_TEST_DATA_DIR) into memory once, runs the
// three benchmarks over the whole set in one process, then prints one table: MB/s, frames/s and
// the ratios between the three, all from that one run (CPU time).
#include <assimp/scene.h>
#include <benchmark/benchmark.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "cpu_time_recorder.h"
#include "motiondb/bvh.h"

namespace {

struct Capture {
  std::string name;
  std::string text;
  size_t motion_begin = 0;  // first byte after the "Frame Time:" line
};

struct DataSet {
  std::vector<Capture> captures;
  size_t bytes = 0;
  long long frames = 0;
  long long values = 0;  // frames x channels
};

size_t find_frame_data(const std::string& text) {
  const size_t motion = text.find("MOTION");
  const size_t time = text.find("Frame Time", motion == std::string::npos ? 0 : motion);
  const size_t line_end = text.find('\n', time == std::string::npos ? text.size() : time);
  return line_end == std::string::npos ? text.size() : line_end + 1;
}

bool load(const std::filesystem::path& dir, DataSet* data) {
  for (const auto& path : motiondb::bench::bvh_files_under(dir)) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    Capture capture{std::filesystem::relative(path, dir).string(), text.str(), 0};
    capture.motion_begin = find_frame_data(capture.text);
    const motiondb::Result<motiondb::Motion> motion =
        motiondb::parse_bvh(capture.text, capture.name);
    if (!motion.ok()) {
      std::fprintf(stderr, "%s\n", motion.error().to_string().c_str());
      return false;
    }
    Assimp::Importer importer;
    if (importer.ReadFileFromMemory(capture.text.data(), capture.text.size(), 0, "bvh") ==
        nullptr) {
      std::fprintf(stderr, "assimp cannot read %s: %s\n", capture.name.c_str(),
                   importer.GetErrorString());
      return false;
    }
    data->bytes += capture.text.size();
    data->frames += motion.value().num_frames();
    data->values += motion.value().channels.size();
    data->captures.push_back(std::move(capture));
  }
  return !data->captures.empty();
}

void set_counters(benchmark::State& state, const DataSet& data) {
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * data.bytes));
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(data.frames),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

void bm_motiondb(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Capture& capture : data->captures) {
      motiondb::Result<motiondb::Motion> motion = motiondb::parse_bvh(capture.text, capture.name);
      if (!motion.ok()) state.SkipWithError(motion.error().to_string().c_str());
      benchmark::DoNotOptimize(motion.value().channels.data());
    }
  }
  set_counters(state, *data);
}

// A fresh Importer per file: assimp 5.2.5's BVH loader keeps state between reads, so a reused
// Importer fails on the second Bandai file ("Unexpected end of file while trying to read a
// float"). Constructing one costs ~7 us, under 0.2% of its parse time here.
void bm_assimp(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Capture& capture : data->captures) {
      Assimp::Importer importer;
      const aiScene* scene =
          importer.ReadFileFromMemory(capture.text.data(), capture.text.size(), 0, "bvh");
      if (scene == nullptr) state.SkipWithError(importer.GetErrorString());
      benchmark::DoNotOptimize(scene);
      importer.FreeScene();
    }
  }
  set_counters(state, *data);
}

// The floor: every number of the MOTION block converted with std::from_chars and stored, with no
// validation, line counting or hierarchy. A parser cannot do less work than this.
void bm_from_chars_floor(benchmark::State& state, const DataSet* data) {
  std::vector<double> values(static_cast<size_t>(data->values) + 1);
  long long converted = 0;
  for (auto _ : state) {
    converted = 0;
    for (const Capture& capture : data->captures) {
      const char* p = capture.text.data() + capture.motion_begin;
      const char* const end = capture.text.data() + capture.text.size();
      double* out = values.data();
      for (;;) {
        while (p != end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
        if (p == end) break;
        const auto [ptr, ec] = std::from_chars(p, end, *out);
        if (ec != std::errc()) {
          ++p;
          continue;
        }
        p = ptr;
        ++out;
      }
      converted += out - values.data();
      benchmark::DoNotOptimize(values.data());
    }
  }
  if (converted != data->values) state.SkipWithError("floor converted a different count");
  set_counters(state, *data);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const std::filesystem::path dir = argc > 1 ? argv[1] : MOTIONDB_BENCH_DATA_DIR;
  DataSet data;
  if (!load(dir, &data)) {
    std::fprintf(stderr, "no readable BVH files under %s\n", dir.string().c_str());
    return 1;
  }
  const struct {
    const char* name;
    void (*function)(benchmark::State&, const DataSet*);
  } kBenchmarks[] = {{"motiondb parse_bvh", bm_motiondb},
                     {"assimp ReadFileFromMemory", bm_assimp},
                     {"from_chars floor", bm_from_chars_floor}};
  for (const auto& bench : kBenchmarks) {
    benchmark::RegisterBenchmark(bench.name, bench.function, &data)
        ->Unit(benchmark::kMillisecond)
        ->MinTime(2.0);
  }
  motiondb::bench::CpuTimeRecorder recorder;
  benchmark::RunSpecifiedBenchmarks(&recorder);
  benchmark::Shutdown();

  const double assimp = recorder.seconds_of("assimp ReadFileFromMemory");
  const double floor = recorder.seconds_of("from_chars floor");
  std::printf("\nBVH import: %zu files, %.1f MB, %lld frames, %lld values, under %s\n",
              data.captures.size(), static_cast<double>(data.bytes) / 1e6, data.frames, data.values,
              dir.string().c_str());
  std::printf("%-27s %10s %12s %11s %14s\n", "parser", "MB/s", "frames/s", "vs assimp", "vs floor");
  for (const auto& bench : kBenchmarks) {
    const double t = recorder.seconds_of(bench.name);
    if (t <= 0) {
      std::printf("%-27s %10s\n", bench.name, "(not run)");
      continue;
    }
    char vs_assimp[32] = "-";
    char vs_floor[32] = "-";
    if (assimp > 0) std::snprintf(vs_assimp, sizeof(vs_assimp), "%.1fx", assimp / t);
    if (floor > 0) std::snprintf(vs_floor, sizeof(vs_floor), "%.2fx", floor / t);
    std::printf("%-27s %10.1f %12.0f %11s %14s\n", bench.name,
                static_cast<double>(data.bytes) / 1e6 / t, static_cast<double>(data.frames) / t,
                vs_assimp, vs_floor);
  }
  std::printf("(ratios from this one run; 'vs floor' below 1 means slower than the floor)\n");
  return 0;
}
