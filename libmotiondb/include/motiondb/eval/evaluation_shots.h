// The one-shot protocol (issue 25): a gesture library with N captures of each gesture, queried
// with captures it has never seen. Each fold's store is, for one group of takes (a style, say),
// the first N takes (by name) of each gesture of that group; its queries are every take of the
// other groups. A store gets its own model (trained on its segments alone, the fold's seeds), its
// segments' embeddings are searched exactly for each query segment's top k of the same phase (and
// hand), and each query take is estimated by the configuration's vote:
//   full                  the default: whole-gesture matching (instance_matching.h) of the take's
//                         stored instances, proposed by its segments' top k; the segments' vote
//                         where no instance aligns
//   segment-knn           the same model, the segments' vote (the default before issue 25)
//   jorg2012, euclidean   their configurations (evaluation.h), the segments' vote
//   instances-unweighted  plain DTW 1-NN: every store instance aligned with equal descriptor
//                         weights, no index, no learned metric
// Results share evaluation.h's ConfigurationResult (per-row vectors left empty: a take is queried
// once per fold it is not in) and EvaluationReport, so the JSON is the other protocols'.
#ifndef MOTIONDB_EVALUATION_SHOTS_H_
#define MOTIONDB_EVALUATION_SHOTS_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/eval/evaluation.h"
#include "motiondb/instance_matching.h"
#include "motiondb/store.h"

namespace motiondb {

struct ShotsOptions {
  int shots = 1;              // captures per gesture in each fold's store
  std::string group_pattern;  // row_groups: one fold per group (required)
  int k = 5;                  // matches per query segment
  InstanceMatchOptions instances;
  bool match_hand = true;  // as EvaluationOptions::match_hand
  std::uint64_t seed = 1;  // fold seeds as evaluate_configuration's
  // Called after each fold with (done, total).
  std::function<void(int done, int total)> on_fold;
};

struct ShotsConfiguration {
  enum class Vote { kInstances, kSegments, kAllInstances };
  std::string name;
  ModelSpec spec;
  Vote vote = Vote::kSegments;
};

// full, segment-knn, jorg2012, euclidean, instances-unweighted, from `base` as
// standard_configurations does.
std::vector<ShotsConfiguration> shots_configurations(const ModelSpec& base);

// Runs every configuration over every fold. kInvalidInput for shots < 1, a missing or bad group
// pattern, fewer than two groups or a fold whose store lacks some gesture of the data; errors of
// the store, training and alignment are passed on, naming the fold.
Result<EvaluationReport> evaluate_shots(const Store& store,
                                        const std::vector<ShotsConfiguration>& configurations,
                                        const ShotsOptions& options);

}  // namespace motiondb

#endif  // MOTIONDB_EVALUATION_SHOTS_H_
