#include "motiondb/model.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <type_traits>

#include "learning_random.h"
#include "motiondb/features.h"
#include "motiondb/model_selection.h"
#include "motiondb/sha256.h"

namespace motiondb {

std::string TrainingSet::sha256() const {
  Sha256 hash;
  const std::int64_t rows = features.rows();
  const std::int64_t cols = features.cols();
  hash.update(&rows, sizeof(rows));
  hash.update(&cols, sizeof(cols));
  for (std::int64_t r = 0; r < rows; ++r) {
    for (std::int64_t c = 0; c < cols; ++c) {
      const double value = features(r, c);
      hash.update(&value, sizeof(value));
    }
    const int phase = static_cast<int>(phases[r]);
    hash.update(&phase, sizeof(phase));
    const int label = labels[r];
    hash.update(&label, sizeof(label));
  }
  for (const std::string& name : label_names) hash.update(name.c_str(), name.size() + 1);
  return to_hex(hash.finish());
}

namespace {

Status check_training_set(const TrainingSet& data) {
  const auto rows = static_cast<size_t>(data.features.rows());
  if (rows == 0 || data.features.cols() == 0) {
    return Error(ErrorCode::kInvalidInput, "training set", "no segments to train on");
  }
  if (data.phases.size() != rows || data.labels.size() != rows) {
    return Error(ErrorCode::kInvalidInput, "training set",
                 "phases and labels must have one entry per row");
  }
  if (!data.features.allFinite()) {
    return Error(ErrorCode::kInvalidInput, "training set", "features contain NaN or infinity");
  }
  for (int label : data.labels) {
    if (label >= static_cast<int>(data.label_names.size())) {
      return Error(ErrorCode::kInvalidInput, "training set", "label index out of range");
    }
  }
  return {};
}

}  // namespace

namespace {

// Selection sampling (Knuth, TAOCP vol. 2, Algorithm S): `wanted` of the indices 0..count-1, each
// taken with probability (still wanted) / (indices left), which gives every wanted-subset the same
// chance, in ascending order. All of them when wanted >= count.
std::vector<Eigen::Index> selection_sample(Eigen::Index count, Eigen::Index wanted,
                                           std::uint64_t seed) {
  std::vector<Eigen::Index> chosen;
  wanted = std::min(std::max<Eigen::Index>(wanted, 0), count);
  chosen.reserve(static_cast<size_t>(wanted));
  if (wanted == count) {
    for (Eigen::Index i = 0; i < count; ++i) chosen.push_back(i);
    return chosen;
  }
  std::mt19937_64 rng(seed);
  for (Eigen::Index i = 0; i < count && static_cast<Eigen::Index>(chosen.size()) < wanted; ++i) {
    const auto left = static_cast<std::uint64_t>(count - i);
    const auto still =
        static_cast<std::uint64_t>(wanted - static_cast<Eigen::Index>(chosen.size()));
    if (learning_random::uniform_below(rng, left) < still) chosen.push_back(i);
  }
  return chosen;
}

// A seeded uniform sample of at most `limit` of `rows` (0: all), in order.
std::vector<int> sample_rows(const std::vector<int>& rows, std::int64_t limit, std::uint64_t seed) {
  if (limit <= 0 || static_cast<std::int64_t>(rows.size()) <= limit) return rows;
  std::vector<int> chosen;
  for (const Eigen::Index i : selection_sample(static_cast<Eigen::Index>(rows.size()), limit,
                                               seed ^ 0x6a09e667f3bcc909ULL)) {
    chosen.push_back(rows[static_cast<size_t>(i)]);
  }
  return chosen;
}

}  // namespace

namespace {

// The finger descriptors of `rows` as a matrix; rows without one are NaN.
Result<Eigen::MatrixXd> finger_matrix(const TrainingSet& data, const std::vector<int>& rows,
                                      Phase phase) {
  if (data.finger.size() != static_cast<size_t>(data.features.rows())) {
    return Error(ErrorCode::kInvalidInput, "training set",
                 "finger-neighbour triplets need a finger descriptor per row");
  }
  Eigen::Index width = 0;
  for (const int row : rows) width = std::max(width, data.finger[static_cast<size_t>(row)].size());
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(rows.size()), width,
                                                  std::numeric_limits<double>::quiet_NaN());
  for (size_t i = 0; i < rows.size(); ++i) {
    const Eigen::VectorXd& d = data.finger[static_cast<size_t>(rows[i])];
    if (d.size() == 0) continue;
    if (d.size() != width) {
      return Error(ErrorCode::kInvalidInput, "training set",
                   std::string("finger descriptors of phase ") + phase_name(phase) +
                       " differ in length (" + std::to_string(d.size()) + " and " +
                       std::to_string(width) + ")");
    }
    out.row(static_cast<Eigen::Index>(i)) = d.transpose();
  }
  return out;
}

}  // namespace

int Model::prior_ones() const {
  if (spec_.prior == WeightPrior::kZero) return 0;
  if (rbm_.has_value() && !spec_.rbm_inputs) return output_dimension();
  return input_dimension();
}

Result<MetricWeights> Model::learn_phase(const TrainingSet& data, Phase phase,
                                         const std::vector<int>& rows) const {
  const ModelSpec& spec = spec_;
  MetricOptions metric_options = spec.metric;
  metric_options.prior_ones = prior_ones();
  const auto given = data.triplets.find(phase);
  const bool old_uniform =
      spec.triplet_rule == TripletRule::kUniform && spec.inner_folds == 0 && !spec.same_hand;
  if (given != data.triplets.end() || old_uniform) {
    std::vector<Triplet> triplets;
    if (given != data.triplets.end()) {
      triplets = given->second;
    } else {
      std::vector<int> phase_labels;
      phase_labels.reserve(rows.size());
      for (const int row : rows) phase_labels.push_back(data.labels[row]);
      MOTIONDB_TRY(triplets, labelled_triplets(phase_labels, spec.triplets));
    }
    // Transform only the rows the triplets use, renumbered densely in phase order.
    std::vector<int> used;
    used.reserve(triplets.size() * 3);
    for (const Triplet& t : triplets) used.insert(used.end(), {t.r, t.f, t.g});
    std::sort(used.begin(), used.end());
    used.erase(std::unique(used.begin(), used.end()), used.end());
    if (!used.empty() && (used.front() < 0 || used.back() >= static_cast<int>(rows.size()))) {
      return Error(ErrorCode::kInvalidInput, "training set",
                   std::string("a triplet of phase ") + phase_name(phase) +
                       " refers to a row outside the phase's " + std::to_string(rows.size()) +
                       " rows");
    }
    std::vector<Eigen::Index> source_rows;
    source_rows.reserve(used.size());
    for (const int local : used) source_rows.push_back(rows[static_cast<size_t>(local)]);
    const auto dense = [&used](int local) {
      return static_cast<int>(std::lower_bound(used.begin(), used.end(), local) - used.begin());
    };
    for (Triplet& t : triplets) t = {dense(t.r), dense(t.f), dense(t.g)};
    MOTIONDB_TRY(const Eigen::MatrixXd phase_rows,
                 transform(data.features(source_rows, Eigen::all)));
    return learn_metric(phase_rows, triplets, metric_options);
  }

  // Label triplets of the spec's rule over a sample of the phase's rows, C and k by inner
  // cross-validation when the spec asks for it (model_selection.h).
  const std::vector<int> sample = sample_rows(rows, spec.metric_max_rows, spec.triplets.seed);
  PhaseRows in;
  MOTIONDB_TRY(in.rows, transform(data.features(sample, Eigen::all)));
  if (spec.triplet_rule == TripletRule::kFingerNeighbours) {
    MOTIONDB_TRY(in.finger, finger_matrix(data, sample, phase));
  }
  for (const int row : sample) {
    const auto r = static_cast<size_t>(row);
    in.labels.push_back(data.labels[r]);
    if (!data.groups.empty()) in.groups.push_back(data.groups[r]);
    if (!data.partitions.empty()) in.partitions.push_back(data.partitions[r]);
  }
  PhaseMetricSettings settings;
  settings.rule = spec.triplet_rule;
  settings.targets = spec.targets;
  settings.impostors = spec.impostors;
  settings.uniform = spec.triplets;
  settings.max_references = spec.metric_max_rows;
  settings.within_partitions = spec.same_hand;
  settings.metric = metric_options;
  settings.inner_folds = spec.inner_folds;
  if (rbm_.has_value() && spec.rbm_inputs) settings.selection_columns = input_dimension();
  settings.c_grid = spec.c_grid;
  settings.k_grid = spec.k_grid;
  MOTIONDB_TRY(PhaseMetric learned, learn_phase_metric(in, settings));
  return std::move(learned.metric);
}

Result<Model> Model::train(const TrainingSet& data, const ModelSpec& spec,
                           const std::function<void(const TrainingProgress&)>& on_progress) {
  MOTIONDB_TRY_STATUS(check_training_set(data));
  MOTIONDB_TRY_STATUS(spec.validate());
  const auto n = static_cast<size_t>(data.features.rows());
  if ((!data.groups.empty() && data.groups.size() != n) ||
      (!data.partitions.empty() && data.partitions.size() != n)) {
    return Error(ErrorCode::kInvalidInput, "training set",
                 "groups and partitions must be empty or have one entry per row");
  }
  Model model;
  model.spec_ = spec;
  model.mean_ = data.features.colwise().mean().transpose();
  model.stddev_ =
      ((data.features.rowwise() - model.mean_.transpose()).array().square().colwise().mean())
          .sqrt()
          .transpose();
  for (Eigen::Index i = 0; i < model.stddev_.size(); ++i) {
    if (!(model.stddev_[i] > 1e-12 * std::max(1.0, std::abs(model.mean_[i])))) {
      model.stddev_[i] = 1.0;
    }
  }
  if (spec.use_rbm) {
    RbmOptions options = spec.rbm;
    const std::vector<Eigen::Index> rows = rbm_training_rows(data.features.rows(), spec);
    const Eigen::MatrixXd sample = static_cast<Eigen::Index>(rows.size()) == data.features.rows()
                                       ? data.features
                                       : Eigen::MatrixXd(data.features(rows, Eigen::all));
    const Eigen::MatrixXd input = spec.feature_clip > 0.0 ? model.standardize(sample) : sample;
    MOTIONDB_TRY(Rbm rbm, Rbm::train(input, options, [&](int epoch, double error) {
                   if (on_progress) on_progress({"rbm", epoch, options.epochs, error});
                 }));
    model.rbm_ = std::move(rbm);
  }

  std::map<Phase, std::vector<int>> rows_of_phase;
  for (int r = 0; r < static_cast<int>(data.phases.size()); ++r) {
    rows_of_phase[data.phases[r]].push_back(r);
  }
  int done = 0;
  for (const auto& [phase, rows] : rows_of_phase) {
    ++done;
    if (static_cast<int>(rows.size()) < spec.min_phase_segments) continue;
    MetricWeights metric;
    if (!spec.learn_weights) {
      metric.weights = Eigen::VectorXd::Ones(model.output_dimension());
      metric.report.converged = true;
      metric.options = spec.metric;
    } else {
      MOTIONDB_TRY(metric, model.learn_phase(data, phase, rows));
    }
    if (on_progress) {
      on_progress({std::string("metric ") + phase_name(phase), done,
                   static_cast<int>(rows_of_phase.size()), metric.report.objective});
    }
    model.metrics_[phase] = std::move(metric);
  }
  return model;
}

std::vector<Eigen::Index> Model::rbm_training_rows(Eigen::Index rows, const ModelSpec& spec) {
  const Eigen::Index wanted =
      spec.rbm_max_rows > 0 ? std::min<Eigen::Index>(rows, spec.rbm_max_rows) : rows;
  return selection_sample(rows, wanted, spec.rbm.seed ^ 0x9e3779b97f4a7c15ULL);
}

Result<Model> Model::from_parts(ModelSpec spec, Eigen::VectorXd mean, Eigen::VectorXd stddev,
                                std::optional<Rbm> rbm, std::map<Phase, MetricWeights> metrics,
                                std::string where) {
  if (mean.size() != stddev.size() || mean.size() == 0) {
    return Error(ErrorCode::kCorrupt, where, "standardization statistics have mismatched sizes");
  }
  if (spec.use_rbm != rbm.has_value()) {
    return Error(ErrorCode::kCorrupt, where, "the spec and the stored RBM disagree");
  }
  if (rbm.has_value() && rbm->visible() != mean.size()) {
    return Error(ErrorCode::kCorrupt, where, "the RBM's visible units do not match the features");
  }
  Model model;
  model.spec_ = std::move(spec);
  model.mean_ = std::move(mean);
  model.stddev_ = std::move(stddev);
  model.rbm_ = std::move(rbm);
  for (const auto& [phase, metric] : metrics) {
    if (metric.weights.size() != model.output_dimension()) {
      return Error(ErrorCode::kCorrupt, where,
                   std::string("metric of phase ") + phase_name(phase) + " has " +
                       std::to_string(metric.weights.size()) + " weights, expected " +
                       std::to_string(model.output_dimension()));
    }
  }
  model.metrics_ = std::move(metrics);
  return model;
}

int Model::output_dimension() const {
  if (!rbm_.has_value()) return static_cast<int>(mean_.size());
  return rbm_->hidden() + (spec_.rbm_inputs ? static_cast<int>(mean_.size()) : 0);
}

Result<Eigen::MatrixXd> Model::transform(const Eigen::MatrixXd& raw) const {
  if (raw.cols() != mean_.size()) {
    return Error(ErrorCode::kInvalidInput, "model",
                 "features have " + std::to_string(raw.cols()) + " columns, the model expects " +
                     std::to_string(mean_.size()));
  }
  if (!rbm_.has_value()) return standardize(raw);
  if (!spec_.rbm_inputs) {
    return spec_.feature_clip > 0.0 ? rbm_->transform(standardize(raw)) : rbm_->transform(raw);
  }
  const Eigen::MatrixXd z = standardize(raw);
  MOTIONDB_TRY(const Eigen::MatrixXd hidden,
               spec_.feature_clip > 0.0 ? rbm_->transform(z) : rbm_->transform(raw));
  Eigen::MatrixXd both(raw.rows(), z.cols() + hidden.cols());
  both << z, hidden;
  return both;
}

Eigen::MatrixXd Model::standardize(const Eigen::MatrixXd& raw) const {
  Eigen::MatrixXd z =
      (raw.rowwise() - mean_.transpose()).array().rowwise() / stddev_.transpose().array();
  if (spec_.feature_clip > 0.0) {
    z = z.cwiseMax(-spec_.feature_clip).cwiseMin(spec_.feature_clip);
  }
  return z;
}

Result<Eigen::MatrixXd> Model::embed(const Eigen::MatrixXd& raw, Phase phase) const {
  const auto metric = metrics_.find(phase);
  if (metric == metrics_.end()) {
    return Error(ErrorCode::kNotFound, "model",
                 std::string("no metric for phase ") + phase_name(phase) +
                     " (too few training segments of that phase)");
  }
  MOTIONDB_TRY(const Eigen::MatrixXd transformed, transform(raw));
  return scale_by_metric(metric->second.weights, transformed);
}

}  // namespace motiondb
