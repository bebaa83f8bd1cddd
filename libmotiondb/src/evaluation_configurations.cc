// The named configurations of the comparison (standard and diagnostic), the paper's RBM grid
// (axes, Table 2 values, one setting changed) and run_grid, of evaluation.h.
#include <sstream>

#include "motiondb/evaluation.h"

namespace motiondb {

namespace {

Configuration make_configuration(const char* name, const ModelSpec& base, FeatureSet set,
                                 Scheme scheme, bool rbm, bool weights) {
  Configuration configuration{name, base};
  configuration.spec.feature_set = set;
  configuration.spec.scheme = scheme;
  configuration.spec.use_rbm = rbm;
  configuration.spec.learn_weights = weights;
  // The equal-weight baselines are defined on plainly standardized features: no clipping.
  if (!rbm && !weights) configuration.spec.feature_clip = 0.0;
  return configuration;
}

// The base's RBM and solver settings with the paper's features, triplets, regularizer and C grid.
Configuration paper_configuration(const char* name, const ModelSpec& base) {
  Configuration paper{name, base};
  const ModelSpec paper_spec = paper_model_spec();
  paper.spec.feature_set = paper_spec.feature_set;
  paper.spec.use_rbm = true;
  paper.spec.learn_weights = true;
  paper.spec.rbm_inputs = paper_spec.rbm_inputs;
  paper.spec.triplet_rule = paper_spec.triplet_rule;
  paper.spec.prior = paper_spec.prior;
  paper.spec.c_grid = paper_spec.c_grid;
  return paper;
}

}  // namespace

std::vector<Configuration> diagnostic_configurations(const ModelSpec& base) {
  return {
      make_configuration("jorg-five-phase", base, FeatureSet::kJorgWrist, Scheme::kFivePhase, false,
                         false),
      make_configuration("euclidean-two-phase", base, FeatureSet::kPaper69, Scheme::kTwoPhase,
                         false, false),
      [&] {
        Configuration clipped = make_configuration("euclidean-clipped", base, FeatureSet::kPaper69,
                                                   Scheme::kFivePhase, false, false);
        clipped.spec.feature_clip = base.feature_clip;
        return clipped;
      }(),
      [&] {
        Configuration hidden_only = paper_configuration("paper-hidden-only", base);
        hidden_only.spec.rbm_inputs = false;
        return hidden_only;
      }(),
  };
}

std::vector<Configuration> standard_configurations(const ModelSpec& base) {
  auto make = [&](const char* name, FeatureSet set, Scheme scheme, bool rbm, bool weights) {
    return make_configuration(name, base, set, scheme, rbm, weights);
  };
  // full: the base as given (default_model_spec() unless the caller changed it).
  Configuration full{"full", base};
  const Configuration paper = paper_configuration("paper", base);
  Configuration no_rbm{"no-rbm", base};
  no_rbm.spec.use_rbm = false;
  no_rbm.spec.rbm_inputs = false;
  return {
      full,
      paper,
      no_rbm,
      make("jorg2012", FeatureSet::kJorgWrist, Scheme::kTwoPhase, false, false),
      make("euclidean", FeatureSet::kPaper69, Scheme::kFivePhase, false, false),
      make("euclidean-extended", base.feature_set, Scheme::kFivePhase, false, false),
  };
}

Result<Configuration> standard_configuration(std::string_view name, const ModelSpec& base) {
  for (const auto& list : {standard_configurations(base), diagnostic_configurations(base)}) {
    for (const Configuration& configuration : list) {
      if (configuration.name == name) return configuration;
    }
  }
  return Error(
      ErrorCode::kInvalidInput, "evaluation",
      "unknown configuration '" + std::string(name) +
          "' (full, paper, no-rbm, jorg2012, euclidean, euclidean-extended, jorg-five-phase, "
          "euclidean-two-phase, euclidean-clipped, paper-hidden-only)");
}

const char* grid_axis_name(GridAxis axis) {
  switch (axis) {
    case GridAxis::kHidden:
      return "hidden";
    case GridAxis::kWeightLearningRate:
      return "lr1";
    case GridAxis::kBiasLearningRate:
      return "lr2";
    case GridAxis::kMomentum:
      return "momentum";
    case GridAxis::kWeightCost:
      return "cost";
  }
  return "?";
}

Result<GridAxis> parse_grid_axis(std::string_view name) {
  for (GridAxis axis : {GridAxis::kHidden, GridAxis::kWeightLearningRate,
                        GridAxis::kBiasLearningRate, GridAxis::kMomentum, GridAxis::kWeightCost}) {
    if (name == grid_axis_name(axis)) return axis;
  }
  return Error(ErrorCode::kInvalidInput, "evaluation",
               "unknown grid axis '" + std::string(name) + "' (hidden, lr1, lr2, momentum, cost)");
}

std::vector<double> paper_grid_values(GridAxis axis) {
  switch (axis) {
    case GridAxis::kHidden:
      return {50, 100, 250, 500, 750, 1000, 1500, 2000};
    case GridAxis::kWeightLearningRate:
    case GridAxis::kBiasLearningRate:
      return {0.02, 0.05, 0.1, 0.25, 0.5};
    case GridAxis::kMomentum:
      return {0.05, 0.1, 0.25};
    case GridAxis::kWeightCost:
      return {0.00002, 0.00005, 0.0001, 0.001, 0.01};
  }
  return {};
}

Result<ModelSpec> with_grid_value(const ModelSpec& spec, GridAxis axis, double value) {
  auto bad = [&](const char* rule) {
    std::ostringstream text;
    text << "grid value " << value << " for " << grid_axis_name(axis) << " " << rule;
    return Error(ErrorCode::kInvalidInput, "evaluation", text.str());
  };
  if (!std::isfinite(value)) return bad("is not finite");
  ModelSpec out = spec;
  switch (axis) {
    case GridAxis::kHidden:
      if (value < 1 || value > Rbm::kMaxUnits || value != std::floor(value)) {
        return bad("must be a whole number of units");
      }
      out.rbm.hidden = static_cast<int>(value);
      break;
    case GridAxis::kWeightLearningRate:
      if (!(value > 0)) return bad("must be positive");
      out.rbm.weight_learning_rate = value;
      break;
    case GridAxis::kBiasLearningRate:
      if (!(value > 0)) return bad("must be positive");
      out.rbm.bias_learning_rate = value;
      break;
    case GridAxis::kMomentum:
      if (value < 0 || value >= 1) return bad("must be in [0, 1)");
      out.rbm.momentum = value;
      break;
    case GridAxis::kWeightCost:
      if (value < 0) return bad("must not be negative");
      out.rbm.weight_cost = value;
      break;
  }
  return out;
}

Result<GridResult> run_grid(const EvaluationData& data, const Configuration& configuration,
                            GridAxis axis, const std::vector<double>& values,
                            const EvaluationOptions& options) {
  if (!configuration.spec.use_rbm) {
    return Error(
        ErrorCode::kInvalidInput, "evaluation",
        "the grid sweeps RBM settings; configuration '" + configuration.name + "' has no RBM");
  }
  if (values.empty()) return Error(ErrorCode::kInvalidInput, "evaluation", "no grid values");
  GridResult grid;
  grid.axis = axis;
  grid.configuration = configuration.name;
  for (double value : values) {
    MOTIONDB_TRY(const ModelSpec spec, with_grid_value(configuration.spec, axis, value));
    std::ostringstream name;
    name << configuration.name << "/" << grid_axis_name(axis) << "=" << value;
    MOTIONDB_TRY(ConfigurationResult result,
                 evaluate_configuration(data, name.str(), spec, options));
    grid.values.push_back(value);
    grid.results.push_back(std::move(result));
  }
  return grid;
}

}  // namespace motiondb
