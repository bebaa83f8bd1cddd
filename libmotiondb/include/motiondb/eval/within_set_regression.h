// Linear regression within sets of alternatives: fits y ~ x w where each set's means of x and y
// are removed first (a fixed effect per set), on columns standardized over all sets, with a ridge
// penalty. What it learns is what makes one alternative of a set better than another of the same
// set, which is all a choice among them needs: the finger-error re-ranker (doc/
// finger_evaluation.md, "finger-rerank") fits it to the candidates of store self-queries.
#ifndef MOTIONDB_WITHIN_SET_REGRESSION_H_
#define MOTIONDB_WITHIN_SET_REGRESSION_H_

#include <Eigen/Core>
#include <vector>

#include "motiondb/error.h"

namespace motiondb {

struct WithinSetModel {
  Eigen::VectorXd weights;  // per standardized column, in units of y
  Eigen::VectorXd scale;    // the columns' standard deviations within sets (1 where constant)

  // x (rows = alternatives) times the weights; comparable within one set only.
  Eigen::VectorXd predict(const Eigen::MatrixXd& x) const;
};

// features[i] (alternatives x columns, the same columns for every set) and targets[i] (one per
// alternative) for the sets given by `use` (all sets when empty). ridge >= 0 is relative: the
// penalty is ridge * (number of alternatives). kInvalidInput on mismatched sizes, non-finite
// values, a negative ridge or no alternatives.
Result<WithinSetModel> fit_within_sets(const std::vector<Eigen::MatrixXd>& features,
                                       const std::vector<Eigen::VectorXd>& targets, double ridge,
                                       const std::vector<size_t>& use = {});

}  // namespace motiondb

#endif  // MOTIONDB_WITHIN_SET_REGRESSION_H_
