// For the benches that time real captures held in memory and print their own summary table
// (import_bench, segment_bench): a Google Benchmark reporter that prints the usual console lines
// and keeps each benchmark's CPU time per iteration, by function name; the captures' paths.
#ifndef MOTIONDB_BENCH_CPU_TIME_RECORDER_H_
#define MOTIONDB_BENCH_CPU_TIME_RECORDER_H_

#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace motiondb::bench {

class CpuTimeRecorder : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.error_occurred || run.run_type != Run::RT_Iteration) continue;
      seconds_[run.run_name.function_name] =
          run.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(run.time_unit);
    }
    ConsoleReporter::ReportRuns(runs);
  }
  // Seconds of CPU per iteration of each benchmark that ran without error.
  const std::map<std::string, double>& seconds() const { return seconds_; }
  // The seconds of one benchmark; 0 if it did not run or failed.
  double seconds_of(const std::string& name) const {
    const auto it = seconds_.find(name);
    return it == seconds_.end() ? 0.0 : it->second;
  }

 private:
  std::map<std::string, double> seconds_;
};

// Every *.bvh file below `dir`, sorted; those read before an error if the walk fails.
inline std::vector<std::filesystem::path> bvh_files_under(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> paths;
  std::error_code error;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, error);
       !error && it != std::filesystem::recursive_directory_iterator(); it.increment(error)) {
    if (it->is_regular_file() && it->path().extension() == ".bvh") paths.push_back(it->path());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

}  // namespace motiondb::bench

#endif  // MOTIONDB_BENCH_CPU_TIME_RECORDER_H_
