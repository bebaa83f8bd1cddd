#include "motiondb/eval/within_set_regression.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <string>

namespace motiondb {

namespace {

Error invalid(const std::string& what) {
  return Error(ErrorCode::kInvalidInput, "fit_within_sets", what);
}

}  // namespace

Eigen::VectorXd WithinSetModel::predict(const Eigen::MatrixXd& x) const {
  return x * scale.cwiseInverse().asDiagonal() * weights;
}

Result<WithinSetModel> fit_within_sets(const std::vector<Eigen::MatrixXd>& features,
                                       const std::vector<Eigen::VectorXd>& targets, double ridge,
                                       const std::vector<size_t>& use) {
  if (features.size() != targets.size()) {
    return invalid(std::to_string(features.size()) + " feature sets but " +
                   std::to_string(targets.size()) + " target sets");
  }
  if (!std::isfinite(ridge) || ridge < 0) return invalid("ridge must be finite and >= 0");
  std::vector<size_t> sets = use;
  if (sets.empty()) {
    for (size_t i = 0; i < features.size(); ++i) sets.push_back(i);
  }
  Eigen::Index rows = 0, columns = -1;
  for (size_t i : sets) {
    if (i >= features.size()) return invalid("set " + std::to_string(i) + " does not exist");
    const Eigen::MatrixXd& f = features[i];
    if (f.rows() != targets[i].size()) {
      return invalid("set " + std::to_string(i) + " has " + std::to_string(f.rows()) +
                     " rows of features but " + std::to_string(targets[i].size()) + " targets");
    }
    if (columns >= 0 && f.cols() != columns) {
      return invalid("set " + std::to_string(i) + " has " + std::to_string(f.cols()) +
                     " columns, the others " + std::to_string(columns));
    }
    if (!f.allFinite() || !targets[i].allFinite()) {
      return invalid("set " + std::to_string(i) + " has non-finite values");
    }
    columns = f.cols();
    rows += f.rows();
  }
  if (rows == 0 || columns <= 0) return invalid("no alternatives to fit");

  Eigen::MatrixXd x(rows, columns);
  Eigen::VectorXd y(rows);
  Eigen::Index r = 0;
  for (size_t i : sets) {
    const Eigen::MatrixXd& f = features[i];
    if (f.rows() == 0) continue;
    x.middleRows(r, f.rows()) = f.rowwise() - f.colwise().mean();
    y.segment(r, f.rows()) = targets[i].array() - targets[i].mean();
    r += f.rows();
  }
  WithinSetModel model;
  model.scale = x.array().square().colwise().mean().sqrt().transpose();
  for (Eigen::Index c = 0; c < model.scale.size(); ++c) {
    if (!(model.scale[c] > 1e-12)) model.scale[c] = 1;
  }
  const Eigen::MatrixXd z = x * model.scale.cwiseInverse().asDiagonal();
  Eigen::MatrixXd gram = z.transpose() * z;
  gram.diagonal().array() += ridge * static_cast<double>(rows) + 1e-12;
  model.weights = gram.ldlt().solve(z.transpose() * y);
  return model;
}

}  // namespace motiondb
