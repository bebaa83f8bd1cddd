// Private to libmotiondb: what a PhaseIndex holds, shared by phase_index_build.cc (which fills it)
// and phase_index.cc (load, save, search).
#ifndef MOTIONDB_SRC_PHASE_INDEX_IMPL_H_
#define MOTIONDB_SRC_PHASE_INDEX_IMPL_H_

#include <cstdint>
#include <string>
#include <vector>

#include "motiondb/phase_index.h"
#include "phase_index_exact.h"
#include "phase_index_flann.h"

namespace motiondb {

struct PhaseIndex::Impl {
  IndexHeaderInfo info;
  IndexMatrix points;
  std::vector<std::int64_t> ids;
  phase_index_detail::ExactScanner exact;
  phase_index_detail::FlannIndexPtr flann;  // null for kLinear; indexes `points`
  std::string payload;                      // FLANN's serialization of `flann`
  std::vector<IndexTuningTrial> trials;

  phase_index_detail::FlannParams flann_params() const {
    return {info.algorithm, static_cast<int>(info.kdtree_trees),
            static_cast<int>(info.kmeans_branching), static_cast<int>(info.kmeans_iterations),
            static_cast<int>(info.search_checks)};
  }
};

}  // namespace motiondb

#endif  // MOTIONDB_SRC_PHASE_INDEX_IMPL_H_
