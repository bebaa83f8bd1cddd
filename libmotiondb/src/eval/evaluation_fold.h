// Private to libmotiondb: what the fold runners of evaluation.cc (take and group folds) and
// evaluation_shots.cc (one-shot folds) share: a fold's training set, its seeds, row gathering.
#ifndef MOTIONDB_SRC_EVALUATION_FOLD_H_
#define MOTIONDB_SRC_EVALUATION_FOLD_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "motiondb/eval/evaluation.h"
#include "motiondb/model.h"

namespace motiondb::evaluation_fold {

// Seed of one random stream (1 RBM, 2 triplets, 3 metric) of one fold.
std::uint64_t fold_seed(std::uint64_t seed, int fold, std::uint64_t stream);

// `spec` with the fold's RBM, triplet and metric seeds and same_hand = match_hand.
ModelSpec fold_spec(const ModelSpec& spec, std::uint64_t seed, int fold, bool match_hand);

// The rows of `features`, in the order given.
Eigen::MatrixXd gather(const Eigen::MatrixXd& features, const std::vector<int>& rows);

// The training set of `rows` (features, phases, labels, label names; groups = `groups[row]` where
// given, else the row's take, so that target neighbours and inner folds respect them; partitions
// = the rows' hands).
TrainingSet training_set(const EvaluationData& data, const std::vector<int>& rows,
                         const std::vector<int>& groups);

}  // namespace motiondb::evaluation_fold

#endif  // MOTIONDB_SRC_EVALUATION_FOLD_H_
