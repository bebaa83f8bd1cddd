// ModelSpec (model_spec.h): the settings as text, in one table so that to_string, parse and set
// cannot disagree; their ranges; the presets.
#include "motiondb/model_spec.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <sstream>
#include <type_traits>

#include "util/settings_text.h"

namespace motiondb {

const char* feature_set_name(FeatureSet set) {
  switch (set) {
    case FeatureSet::kPaper69:
      return "paper69";
    case FeatureSet::kJorgWrist:
      return "jorg_wrist";
    case FeatureSet::kPaper69Context:
      return "paper69+context";
    case FeatureSet::kExtended:
      return "paper69+context+wrist_pose";
  }
  return "?";
}

Result<FeatureSet> parse_feature_set(std::string_view name) {
  for (FeatureSet set : {FeatureSet::kPaper69, FeatureSet::kJorgWrist, FeatureSet::kPaper69Context,
                         FeatureSet::kExtended}) {
    if (name == feature_set_name(set)) return set;
  }
  return Error(ErrorCode::kInvalidInput, "model spec",
               "unknown feature set '" + std::string(name) +
                   "' (paper69, paper69+context, paper69+context+wrist_pose or jorg_wrist)");
}

int feature_set_dimension(FeatureSet set) {
  switch (set) {
    case FeatureSet::kPaper69:
      return kNumFeatures;
    case FeatureSet::kJorgWrist:
      return kNumJorgFeatures;
    case FeatureSet::kPaper69Context:
      return kNumFeatures + kNumContextFeatures;
    case FeatureSet::kExtended:
      return kNumFeatures + kNumExtraFeatures;
  }
  return 0;
}

Result<Eigen::RowVectorXd> feature_row(FeatureSet set, const FeatureVector& features,
                                       const std::optional<ExtraFeatureVector>& extra) {
  if (set == FeatureSet::kJorgWrist) {
    return Error(ErrorCode::kInvalidInput, "features",
                 "jorg_wrist features are computed from the take, not stored");
  }
  const int extra_count = feature_set_dimension(set) - kNumFeatures;
  Eigen::RowVectorXd row(kNumFeatures + extra_count);
  row.head(kNumFeatures) = features.transpose();
  if (extra_count > 0) {
    if (!extra.has_value()) {
      return Error(ErrorCode::kNotFound, "features",
                   std::string("the segment has no ") + feature_set_name(set) +
                       " features (computed since schema 4): run `motiondb segment`");
    }
    row.tail(extra_count) = extra->head(extra_count).transpose();
  }
  return row;
}

const char* triplet_rule_name(TripletRule rule) {
  switch (rule) {
    case TripletRule::kUniform:
      return "uniform";
    case TripletRule::kNeighbours:
      return "neighbours";
    case TripletRule::kFingerNeighbours:
      return "finger-neighbours";
  }
  return "neighbours";
}

Result<TripletRule> parse_triplet_rule(std::string_view name) {
  if (name == "uniform") return TripletRule::kUniform;
  if (name == "neighbours") return TripletRule::kNeighbours;
  if (name == "finger-neighbours") return TripletRule::kFingerNeighbours;
  return Error(ErrorCode::kInvalidInput, "model spec",
               "unknown triplet rule '" + std::string(name) +
                   "' (uniform, neighbours or finger-neighbours)");
}

const char* weight_prior_name(WeightPrior prior) {
  return prior == WeightPrior::kZero ? "zero" : "euclidean";
}

Result<WeightPrior> parse_weight_prior(std::string_view name) {
  if (name == "zero") return WeightPrior::kZero;
  if (name == "euclidean") return WeightPrior::kEuclidean;
  return Error(ErrorCode::kInvalidInput, "model spec",
               "unknown prior '" + std::string(name) + "' (zero or euclidean)");
}

namespace {

// Every spec setting as text <-> value, in one table so to_string and parse cannot disagree.
struct SpecField {
  const char* key;
  std::function<std::string(const ModelSpec&)> get;
  std::function<Status(ModelSpec&, const std::string&)> set;
};

constexpr const char* kWhere = "model spec";

Result<double> parse_number(const std::string& key, const std::string& text) {
  return settings_text::number(kWhere, key, text);
}

// 17 significant digits, as every stored spec has spelled its numbers (settings_text::shortest
// would read back the same, but the stored text, and the JSON that quotes it, would change).
std::string number_text(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

template <class T>
std::string list_text(const std::vector<T>& values) {
  std::string out;
  for (const T& value : values) {
    if (!out.empty()) out += ',';
    out += number_text(static_cast<double>(value));
  }
  return out;
}

// "1,3,5" -> {1, 3, 5}; whole numbers for integer lists; empty text -> empty list.
template <class T>
Result<std::vector<T>> parse_list(const std::string& key, const std::string& text) {
  std::vector<T> out;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = std::min(text.find(',', start), text.size());
    MOTIONDB_TRY(const double value, parse_number(key, text.substr(start, end - start)));
    if (std::is_integral<T>::value && value != std::floor(value)) {
      return Error(ErrorCode::kInvalidInput, kWhere,
                   "setting '" + key + "' needs whole numbers, got '" + text + "'");
    }
    out.push_back(static_cast<T>(value));
    start = end + 1;
  }
  return out;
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
      {"triplet_rule",
       [](const ModelSpec& s) { return std::string(triplet_rule_name(s.triplet_rule)); },
       [](ModelSpec& s, const std::string& text) -> Status {
         MOTIONDB_TRY(s.triplet_rule, parse_triplet_rule(text));
         return {};
       }},
      MOTIONDB_SPEC_NUMBER("targets", targets, int),
      MOTIONDB_SPEC_NUMBER("impostors", impostors, int),
      {"prior", [](const ModelSpec& s) { return std::string(weight_prior_name(s.prior)); },
       [](ModelSpec& s, const std::string& text) -> Status {
         MOTIONDB_TRY(s.prior, parse_weight_prior(text));
         return {};
       }},
      MOTIONDB_SPEC_NUMBER("rbm_inputs", rbm_inputs, bool),
      MOTIONDB_SPEC_NUMBER("same_hand", same_hand, bool),
      MOTIONDB_SPEC_NUMBER("inner_folds", inner_folds, int),
      {"c_grid", [](const ModelSpec& s) { return list_text(s.c_grid); },
       [](ModelSpec& s, const std::string& text) -> Status {
         MOTIONDB_TRY(s.c_grid, parse_list<double>("c_grid", text));
         return {};
       }},
      {"k_grid", [](const ModelSpec& s) { return list_text(s.k_grid); },
       [](ModelSpec& s, const std::string& text) -> Status {
         MOTIONDB_TRY(s.k_grid, parse_list<int>("k_grid", text));
         return {};
       }},
      MOTIONDB_SPEC_NUMBER("metric_max_rows", metric_max_rows, std::int64_t),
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

namespace {

const SpecField* find_field(std::string_view key) {
  for (const SpecField& field : spec_fields()) {
    if (key == field.key) return &field;
  }
  return nullptr;
}

// What a stored spec without a key means: the behaviour before the key existed.
ModelSpec absent_keys() {
  ModelSpec spec;
  spec.feature_clip = 0.0;                    // did not clip
  spec.rbm_max_rows = 0;                      // trained the RBM on every row
  spec.metric_max_rows = 0;                   // and the metric on every row of a phase
  spec.triplet_rule = TripletRule::kUniform;  // the paper's pipeline as first configured
  spec.prior = WeightPrior::kZero;
  spec.rbm_inputs = false;
  spec.same_hand = false;
  spec.inner_folds = 0;
  return spec;
}

// Each "key=value" item of `settings` into *spec, unchecked.
Status set_fields(std::string_view settings, ModelSpec* spec) {
  return settings_text::for_each(
      settings, kWhere, [spec](const std::string& key, const std::string& value) -> Status {
        const SpecField* field = find_field(key);
        if (field == nullptr) {
          return Error(ErrorCode::kInvalidInput, kWhere,
                       "unknown setting '" + key + "=" + value + "'");
        }
        return field->set(*spec, value);
      });
}

}  // namespace

Result<ModelSpec> ModelSpec::parse(std::string_view text) {
  ModelSpec spec = absent_keys();
  MOTIONDB_TRY_STATUS(set_fields(text, &spec));
  MOTIONDB_TRY_STATUS(spec.validate());
  return spec;
}

Status ModelSpec::set(std::string_view settings) {
  ModelSpec changed = *this;
  MOTIONDB_TRY_STATUS(set_fields(settings, &changed));
  MOTIONDB_TRY_STATUS(changed.validate());
  *this = std::move(changed);
  return {};
}

namespace {

Status check_learning(const ModelSpec& spec) {
  auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "model spec", what);
  };
  const RbmOptions& rbm = spec.rbm;
  if (rbm.hidden < 1 || rbm.hidden > Rbm::kMaxUnits) {
    return bad("hidden must be in [1, " + std::to_string(Rbm::kMaxUnits) + "]");
  }
  if (rbm.epochs < 1) return bad("epochs must be at least 1");
  if (rbm.batch_size < 1) return bad("batch_size must be at least 1");
  if (rbm.cd_k < 1) return bad("cd_k must be at least 1");
  if (!(rbm.weight_learning_rate > 0) || !std::isfinite(rbm.weight_learning_rate) ||
      !(rbm.bias_learning_rate > 0) || !std::isfinite(rbm.bias_learning_rate)) {
    return bad("weight_learning_rate and bias_learning_rate must be finite and > 0");
  }
  if (!(rbm.momentum >= 0 && rbm.momentum < 1)) return bad("momentum must be in [0, 1)");
  if (!(rbm.weight_cost >= 0) || !std::isfinite(rbm.weight_cost)) {
    return bad("weight_cost must be finite and >= 0");
  }
  if (!(spec.metric.c > 0.0) || !std::isfinite(spec.metric.c))
    return bad("c must be finite and > 0");
  if (!(spec.metric.tolerance > 0) || !std::isfinite(spec.metric.tolerance)) {
    return bad("tolerance must be finite and > 0");
  }
  if (spec.metric.max_iterations < 1) return bad("max_iterations must be at least 1");
  if (spec.triplets.max_triplets < 1) return bad("max_triplets must be at least 1");
  if (spec.min_phase_segments < 1) return bad("min_phase_segments must be at least 1");
  return {};
}

}  // namespace

Status ModelSpec::validate() const {
  auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "model spec", what);
  };
  if (!(feature_clip >= 0.0) || !std::isfinite(feature_clip)) {
    return bad("feature_clip must be finite and >= 0");
  }
  if (feature_set == FeatureSet::kJorgWrist && (use_rbm || learn_weights)) {
    return bad(
        "feature_set jorg_wrist is the jorg2012 baseline's: it needs use_rbm=0 and "
        "learn_weights=0");
  }
  if (rbm_max_rows < 0) return bad("rbm_max_rows must be >= 0");
  if (metric_max_rows < 0) return bad("metric_max_rows must be >= 0");
  if (targets < 1 || impostors < 1) return bad("targets and impostors must be >= 1");
  if (inner_folds < 0 || inner_folds == 1) return bad("inner_folds must be 0 or >= 2");
  for (size_t i = 0; i < c_grid.size(); ++i) {
    if (!(c_grid[i] > 0.0) || (i > 0 && !(c_grid[i] > c_grid[i - 1]))) {
      return bad("c_grid must be positive and strictly increasing");
    }
  }
  for (int k : k_grid) {
    if (k < 1) return bad("k_grid values must be >= 1");
  }
  if (inner_folds > 0 && c_grid.empty()) return bad("inner_folds needs a c_grid");
  if (inner_folds > 0 && triplet_rule != TripletRule::kUniform && k_grid.empty()) {
    return bad("inner_folds with neighbour triplets needs a k_grid");
  }
  return check_learning(*this);
}

const std::vector<ModelPreset>& model_presets() {
  // The equal-weight baselines are defined on plainly standardized features: no clipping.
  static const std::vector<ModelPreset> presets = {
      {"full", "", "the default model (a default ModelSpec)", true},
      {"paper",
       "feature_set=paper69;use_rbm=1;learn_weights=1;rbm_inputs=1;triplet_rule=uniform;"
       "prior=zero;same_hand=0;c_grid=1e-06,1e-05,0.0001,0.001,0.01,0.1,1",
       "the paper's pipeline: 69 features beside the RBM's hidden units, uniform triplets, the "
       "regularizer 1/2 |a|^2, matches of either hand (C by inner cross-validation)",
       true},
      {"no-rbm", "use_rbm=0;rbm_inputs=0",
       "without the RBM: the metric weighs the standardized "
       "features",
       true},
      {"jorg2012",
       "feature_set=jorg_wrist;scheme=two_phase;use_rbm=0;learn_weights=0;feature_clip=0",
       "Jörg et al. 2012: wrist position and orientation, two-phase segments, equal weights", true},
      {"euclidean",
       "feature_set=paper69;scheme=five_phase;use_rbm=0;learn_weights=0;feature_clip=0",
       "the 69 standardized features, equal weights", true},
      {"euclidean-extended", "scheme=five_phase;use_rbm=0;learn_weights=0;feature_clip=0",
       "the spec's own features standardized, equal weights", true},
      {"finger-motion",
       "feature_set=paper69;rbm_inputs=0;prior=zero;same_hand=0;triplet_rule=uniform;"
       "inner_folds=0",
       "what a store without labels trains from finger-motion triplets: the 69 features, RBM "
       "hidden units only, the zero prior, either hand, C as given",
       false},
      {"finger-neighbours",
       "feature_set=paper69+context+wrist_pose;use_rbm=1;rbm_inputs=1;prior=euclidean;"
       "same_hand=1;triplet_rule=finger-neighbours;inner_folds=3",
       "the default's features and metric with finger-neighbour triplets, C and k scored by "
       "finger error",
       false},
      {"jorg-five-phase",
       "feature_set=jorg_wrist;scheme=five_phase;use_rbm=0;learn_weights=0;feature_clip=0",
       "jorg2012's features on five-phase segments", false},
      {"euclidean-two-phase",
       "feature_set=paper69;scheme=two_phase;use_rbm=0;learn_weights=0;feature_clip=0",
       "euclidean on two-phase segments", false},
      {"euclidean-clipped", "feature_set=paper69;scheme=five_phase;use_rbm=0;learn_weights=0",
       "euclidean on features clipped as the spec clips them", false},
      {"paper-hidden-only",
       "feature_set=paper69;use_rbm=1;learn_weights=1;rbm_inputs=0;triplet_rule=uniform;"
       "prior=zero;same_hand=0;c_grid=1e-06,1e-05,0.0001,0.001,0.01,0.1,1",
       "paper with the RBM's hidden units alone (the literal reading of Sect. 4.1)", false},
  };
  return presets;
}

Result<ModelSpec> apply_model_preset(ModelSpec base, std::string_view name) {
  std::string names;
  for (const ModelPreset& preset : model_presets()) {
    if (name == preset.name) {
      MOTIONDB_TRY_STATUS(base.set(preset.settings));
      return base;
    }
    names += (names.empty() ? "" : ", ") + std::string(preset.name);
  }
  return Error(ErrorCode::kInvalidInput, "model spec",
               "unknown preset '" + std::string(name) + "' (" + names + ")");
}

}  // namespace motiondb
