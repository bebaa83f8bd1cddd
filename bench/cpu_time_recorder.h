// A Google Benchmark reporter for the benches that print their own summary table: prints the usual
// console lines and keeps each benchmark's CPU time per iteration, by function name.
#ifndef MOTIONDB_BENCH_CPU_TIME_RECORDER_H_
#define MOTIONDB_BENCH_CPU_TIME_RECORDER_H_

#include <benchmark/benchmark.h>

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

 private:
  std::map<std::string, double> seconds_;
};

}  // namespace motiondb::bench

#endif  // MOTIONDB_BENCH_CPU_TIME_RECORDER_H_
