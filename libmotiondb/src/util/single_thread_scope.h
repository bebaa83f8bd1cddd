// Private to libmotiondb: OpenMP (and with it Eigen's products) on one thread for a scope.
#ifndef MOTIONDB_SRC_SINGLE_THREAD_SCOPE_H_
#define MOTIONDB_SRC_SINGLE_THREAD_SCOPE_H_

#include <omp.h>

namespace motiondb {

// Sets the calling thread's OpenMP thread count to 1 for its lifetime and restores it afterwards.
// The count is per thread (an OpenMP ICV), so other threads are not affected. Eigen, built with
// OpenMP, sizes its parallel products by it too (unless Eigen::setNbThreads was called).
//
// Why (doc/performance.md, section 9): training runs many small parallel regions (the metric
// solver's passes, the RBM's 32-row batch products); on a shared 2-core machine the team's idle
// threads spin between them. perf on `motiondb index` of bandai2: 57 % of the samples in libgomp,
// 58 s user against 22 s on one thread. One thread also makes a trained RBM the same bits on every
// machine, whatever its core count (the metric solver's results do not depend on it).
class SingleThreadScope {
 public:
  SingleThreadScope() : previous_(omp_get_max_threads()) { omp_set_num_threads(1); }
  ~SingleThreadScope() { omp_set_num_threads(previous_); }
  SingleThreadScope(const SingleThreadScope&) = delete;
  SingleThreadScope& operator=(const SingleThreadScope&) = delete;

 private:
  int previous_;
};

}  // namespace motiondb

#endif  // MOTIONDB_SRC_SINGLE_THREAD_SCOPE_H_
