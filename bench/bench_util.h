// Helpers shared by the motiondb_bench_* programs: clocks, a memcpy bandwidth probe, peak RSS,
// real segment features from a store, and replication of real rows with jitter.
#ifndef MOTIONDB_BENCH_BENCH_UTIL_H_
#define MOTIONDB_BENCH_BENCH_UTIL_H_

#include <sys/resource.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "motiondb/error.h"

namespace motiondb::bench {

inline double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// CPU time of the whole process (all threads).
inline double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// CPU time of the calling thread: on a shared machine the time a single-threaded measurement
// actually ran, not the time it waited for a core.
inline double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Peak resident set size of this process so far, in MiB.
inline double peak_rss_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

// Bytes per second memcpy moves (bytes copied, not read + written) between two buffers of
// `bytes` each, in thread CPU time, best of `repeats` (the machine is shared; the best run is the
// least disturbed).
inline double memcpy_bandwidth(std::size_t bytes = std::size_t(256) << 20, int repeats = 5) {
  std::vector<char> a(bytes, 1), b(bytes, 2);
  double best = 1e30;
  for (int r = 0; r < repeats; ++r) {
    const double t0 = thread_cpu_seconds();
    std::memcpy(b.data(), a.data(), bytes);
    const double t = thread_cpu_seconds() - t0;
    best = std::min(best, t);
    a[static_cast<std::size_t>(r) % bytes] = b[bytes / 2];  // keep the copies observable
  }
  volatile char sink = b[bytes - 1];
  (void)sink;
  return static_cast<double>(bytes) / best;
}

// Exits with the error's message: benches have no one to return an error to.
template <typename T>
T take_or_die(Result<T> result, const char* what) {
  if (!result.ok()) {
    std::fprintf(stderr, "%s: %s\n", what, result.error().to_string().c_str());
    std::exit(1);
  }
  return std::move(result).value();
}
inline void check_or_die(const Status& status, const char* what) {
  if (!status.ok()) {
    std::fprintf(stderr, "%s: %s\n", what, status.error().to_string().c_str());
    std::exit(1);
  }
}

// n rows drawn from the rows of `base` in turn (row i copies base row i % base.rows()), each
// value plus Gaussian noise of `jitter` times its column's standard deviation. Row order is
// shuffled so that copies of one base row are not adjacent.
template <typename Matrix>
Matrix replicate_with_jitter(const Matrix& base, std::int64_t n, double jitter,
                             std::uint64_t seed) {
  using Scalar = typename Matrix::Scalar;
  const Eigen::Index d = base.cols();
  Eigen::Matrix<double, 1, Eigen::Dynamic> mean = base.template cast<double>().colwise().mean();
  Eigen::Matrix<double, 1, Eigen::Dynamic> sd(d);
  for (Eigen::Index c = 0; c < d; ++c) {
    sd(c) = std::sqrt((base.col(c).template cast<double>().array() - mean(c)).square().mean());
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<std::int64_t> order(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i % base.rows();
  std::shuffle(order.begin(), order.end(), rng);
  Matrix out(n, d);
  for (std::int64_t i = 0; i < n; ++i) {
    const auto src = order[static_cast<std::size_t>(i)];
    for (Eigen::Index c = 0; c < d; ++c) {
      out(i, c) =
          static_cast<Scalar>(static_cast<double>(base(src, c)) + jitter * sd(c) * normal(rng));
    }
  }
  return out;
}

// Command-line "--name value" lookup; `fallback` when absent.
inline std::string arg_value(int argc, char** argv, const char* name, const std::string& fallback) {
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  }
  return fallback;
}
inline bool has_flag(int argc, char** argv, const char* name) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], name) == 0) return true;
  }
  return false;
}

}  // namespace motiondb::bench

#endif  // MOTIONDB_BENCH_BENCH_UTIL_H_
