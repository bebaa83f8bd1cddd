// Private to libmotiondb: what a PhaseIndex holds, shared by phase_index_build.cc (which fills it)
// and phase_index.cc (load, save, search).
#ifndef MOTIONDB_SRC_PHASE_INDEX_IMPL_H_
#define MOTIONDB_SRC_PHASE_INDEX_IMPL_H_

#include <cstdint>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/phase_index.h"
#include "phase_index_exact.h"
#include "phase_index_flann.h"
#include "util/mapped_file.h"

namespace motiondb {

struct PhaseIndex::Impl {
  IndexHeaderInfo info;
  // The rows: built indices own them (owned_points), loaded ones point into header_file.
  IndexMatrix owned_points;
  MappedFile header_file;
  MappedFile payload_file;  // loaded approximate indices: FLANN's serialization, mapped
  const float* points_data = nullptr;
  std::vector<std::int64_t> ids;
  phase_index_detail::FlannIndexPtr flann;  // null for kLinear; indexes points()
  std::string payload;                      // built: FLANN's serialization of `flann`
  std::vector<IndexTuningTrial> trials;
  bool content_hashed = true;

  IndexMatrixView points() const {
    return IndexMatrixView(points_data, static_cast<Eigen::Index>(info.num_points),
                           static_cast<Eigen::Index>(info.feature_dim));
  }
  std::string_view payload_bytes() const {
    return payload.empty() ? payload_file.bytes() : std::string_view(payload);
  }
  // The exact scanner's per-row norms cost one pass over the points, so they are computed on the
  // first exact search only: an approximate index that is never scanned never reads every row.
  const phase_index_detail::ExactScanner& exact() const {
    std::call_once(exact_once_, [this] { exact_.init(points()); });
    return exact_;
  }

  phase_index_detail::FlannParams flann_params() const {
    return {info.algorithm, static_cast<int>(info.kdtree_trees),
            static_cast<int>(info.kmeans_branching), static_cast<int>(info.kmeans_iterations),
            static_cast<int>(info.search_checks)};
  }

 private:
  mutable std::once_flag exact_once_;
  mutable phase_index_detail::ExactScanner exact_;
};

}  // namespace motiondb

#endif  // MOTIONDB_SRC_PHASE_INDEX_IMPL_H_
