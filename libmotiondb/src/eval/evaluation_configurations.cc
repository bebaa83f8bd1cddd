// The configurations of the comparison (the presets of model_spec.h), the paper's RBM grid
// (axes, Table 2 values, one setting changed) and run_grid, of evaluation.h.
#include <cassert>
#include <sstream>

#include "motiondb/eval/evaluation.h"

namespace motiondb {

std::vector<Configuration> standard_configurations(const ModelSpec& base) {
  std::vector<Configuration> out;
  for (const ModelPreset& preset : model_presets()) {
    if (!preset.compared) continue;
    Result<Configuration> configuration = standard_configuration(preset.name, base);
    // A compared preset applies to every valid base (model_spec_test checks it).
    assert(configuration.ok());
    out.push_back(std::move(configuration).value());
  }
  return out;
}

Result<Configuration> standard_configuration(std::string_view name, const ModelSpec& base) {
  MOTIONDB_TRY(ModelSpec spec, apply_model_preset(base, name));
  return Configuration{std::string(name), std::move(spec)};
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
