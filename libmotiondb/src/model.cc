#include "motiondb/model.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <random>
#include <sstream>

#include "learning_random.h"
#include "motiondb/sha256.h"

namespace motiondb {

const char* feature_set_name(FeatureSet set) {
  return set == FeatureSet::kPaper69 ? "paper69" : "jorg_wrist";
}

Result<FeatureSet> parse_feature_set(std::string_view name) {
  if (name == "paper69") return FeatureSet::kPaper69;
  if (name == "jorg_wrist") return FeatureSet::kJorgWrist;
  return Error(ErrorCode::kInvalidInput, "model spec",
               "unknown feature set '" + std::string(name) + "' (paper69 or jorg_wrist)");
}

namespace {

// Every spec setting as text <-> value, in one table so to_string and parse cannot disagree.
struct SpecField {
  const char* key;
  std::function<std::string(const ModelSpec&)> get;
  std::function<Status(ModelSpec&, const std::string&)> set;
};

Result<double> parse_number(const std::string& key, const std::string& text) {
  double value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(value)) {
    return Error(ErrorCode::kInvalidInput, "model spec",
                 "setting '" + key + "' needs a number, got '" + text + "'");
  }
  return value;
}

std::string number_text(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

#define MOTIONDB_SPEC_NUMBER(KEY, EXPR, TYPE)                                         \
  SpecField {                                                                         \
    KEY, [](const ModelSpec& s) { return number_text(static_cast<double>(s.EXPR)); }, \
        [](ModelSpec& s, const std::string& text) -> Status {                         \
          MOTIONDB_TRY(const double v, parse_number(KEY, text));                      \
          s.EXPR = static_cast<TYPE>(v);                                              \
          return {};                                                                  \
        }                                                                             \
  }

const std::vector<SpecField>& spec_fields() {
  static const std::vector<SpecField> fields = {
      {"feature_set",
       [](const ModelSpec& s) { return std::string(feature_set_name(s.feature_set)); },
       [](ModelSpec& s, const std::string& text) -> Status {
         MOTIONDB_TRY(s.feature_set, parse_feature_set(text));
         return {};
       }},
      {"scheme", [](const ModelSpec& s) { return std::string(scheme_name(s.scheme)); },
       [](ModelSpec& s, const std::string& text) -> Status {
         if (text == "five_phase") {
           s.scheme = Scheme::kFivePhase;
         } else if (text == "two_phase") {
           s.scheme = Scheme::kTwoPhase;
         } else {
           return Error(ErrorCode::kInvalidInput, "model spec", "unknown scheme '" + text + "'");
         }
         return {};
       }},
      MOTIONDB_SPEC_NUMBER("use_rbm", use_rbm, bool),
      MOTIONDB_SPEC_NUMBER("learn_weights", learn_weights, bool),
      MOTIONDB_SPEC_NUMBER("feature_clip", feature_clip, double),
      MOTIONDB_SPEC_NUMBER("hidden", rbm.hidden, int),
      MOTIONDB_SPEC_NUMBER("weight_learning_rate", rbm.weight_learning_rate, double),
      MOTIONDB_SPEC_NUMBER("bias_learning_rate", rbm.bias_learning_rate, double),
      MOTIONDB_SPEC_NUMBER("momentum", rbm.momentum, double),
      MOTIONDB_SPEC_NUMBER("weight_cost", rbm.weight_cost, double),
      MOTIONDB_SPEC_NUMBER("epochs", rbm.epochs, int),
      MOTIONDB_SPEC_NUMBER("batch_size", rbm.batch_size, int),
      MOTIONDB_SPEC_NUMBER("cd_k", rbm.cd_k, int),
      MOTIONDB_SPEC_NUMBER("rbm_seed", rbm.seed, std::uint64_t),
      MOTIONDB_SPEC_NUMBER("c", metric.c, double),
      MOTIONDB_SPEC_NUMBER("tolerance", metric.tolerance, double),
      MOTIONDB_SPEC_NUMBER("max_iterations", metric.max_iterations, int),
      MOTIONDB_SPEC_NUMBER("metric_seed", metric.seed, std::uint64_t),
      MOTIONDB_SPEC_NUMBER("max_triplets", triplets.max_triplets, std::int64_t),
      MOTIONDB_SPEC_NUMBER("triplet_seed", triplets.seed, std::uint64_t),
      MOTIONDB_SPEC_NUMBER("min_phase_segments", min_phase_segments, int),
      MOTIONDB_SPEC_NUMBER("rbm_max_rows", rbm_max_rows, std::int64_t),
  };
  return fields;
}

#undef MOTIONDB_SPEC_NUMBER

}  // namespace

RbmOptions pipeline_rbm_options() {
  RbmOptions options;
  options.weight_learning_rate = 0.005;
  options.bias_learning_rate = 0.01;
  return options;
}

TripletOptions pipeline_triplet_options() {
  TripletOptions options;
  options.max_triplets = 20000;
  return options;
}

std::string ModelSpec::to_string() const {
  std::string out;
  for (const SpecField& field : spec_fields()) {
    if (!out.empty()) out += ';';
    out += field.key;
    out += '=';
    out += field.get(*this);
  }
  return out;
}

Result<ModelSpec> ModelSpec::parse(std::string_view text) {
  ModelSpec spec;
  spec.feature_clip = 0.0;  // specs written before the setting existed did not clip
  spec.rbm_max_rows = 0;    // ... and trained the RBM on every row
  while (!text.empty()) {
    const size_t end = std::min(text.find(';'), text.size());
    const std::string item(text.substr(0, end));
    text.remove_prefix(std::min(end + 1, text.size()));
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    const std::string key = item.substr(0, eq);
    const SpecField* field = nullptr;
    for (const SpecField& candidate : spec_fields()) {
      if (key == candidate.key) field = &candidate;
    }
    if (field == nullptr || eq == std::string::npos) {
      return Error(ErrorCode::kInvalidInput, "model spec", "unknown setting '" + item + "'");
    }
    MOTIONDB_TRY_STATUS(field->set(spec, item.substr(eq + 1)));
  }
  if (!(spec.feature_clip >= 0.0)) {
    return Error(ErrorCode::kInvalidInput, "model spec", "feature_clip must be >= 0");
  }
  if (spec.rbm_max_rows < 0) {
    return Error(ErrorCode::kInvalidInput, "model spec", "rbm_max_rows must be >= 0");
  }
  return spec;
}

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

Result<Model> Model::train(const TrainingSet& data, const ModelSpec& spec,
                           const std::function<void(const TrainingProgress&)>& on_progress) {
  MOTIONDB_TRY_STATUS(check_training_set(data));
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
  if (!(spec.feature_clip >= 0.0) || !std::isfinite(spec.feature_clip)) {
    return Error(ErrorCode::kInvalidInput, "model spec", "feature_clip must be finite and >= 0");
  }
  if (spec.rbm_max_rows < 0) {
    return Error(ErrorCode::kInvalidInput, "model spec", "rbm_max_rows must be >= 0");
  }
  if (spec.use_rbm) {
    RbmOptions options = spec.rbm;
    const std::vector<Eigen::Index> rows = rbm_training_rows(data.features.rows(), spec);
    const Eigen::MatrixXd sample =
        static_cast<Eigen::Index>(rows.size()) == data.features.rows()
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
      std::vector<Triplet> triplets;
      const auto given = data.triplets.find(phase);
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
                   model.transform(data.features(source_rows, Eigen::all)));
      MOTIONDB_TRY(metric, learn_metric(phase_rows, triplets, spec.metric));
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
  std::vector<Eigen::Index> chosen;
  const Eigen::Index wanted =
      spec.rbm_max_rows > 0 ? std::min<Eigen::Index>(rows, spec.rbm_max_rows) : rows;
  chosen.reserve(static_cast<size_t>(std::max<Eigen::Index>(wanted, 0)));
  if (wanted == rows) {
    for (Eigen::Index r = 0; r < rows; ++r) chosen.push_back(r);
    return chosen;
  }
  // Selection sampling (Knuth, TAOCP vol. 2, Algorithm S): row r is taken with probability
  // (still wanted) / (rows left), which gives every wanted-subset the same chance, in row order.
  std::mt19937_64 rng(spec.rbm.seed ^ 0x9e3779b97f4a7c15ULL);
  for (Eigen::Index r = 0; r < rows && static_cast<Eigen::Index>(chosen.size()) < wanted; ++r) {
    const auto left = static_cast<std::uint64_t>(rows - r);
    const auto still = static_cast<std::uint64_t>(wanted - static_cast<Eigen::Index>(chosen.size()));
    if (learning_random::uniform_below(rng, left) < still) chosen.push_back(r);
  }
  return chosen;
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
  return rbm_.has_value() ? rbm_->hidden() : static_cast<int>(mean_.size());
}

Result<Eigen::MatrixXd> Model::transform(const Eigen::MatrixXd& raw) const {
  if (raw.cols() != mean_.size()) {
    return Error(ErrorCode::kInvalidInput, "model",
                 "features have " + std::to_string(raw.cols()) + " columns, the model expects " +
                     std::to_string(mean_.size()));
  }
  if (rbm_.has_value()) {
    return spec_.feature_clip > 0.0 ? rbm_->transform(standardize(raw)) : rbm_->transform(raw);
  }
  return standardize(raw);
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
