// evaluate_store and what goes with it (evaluation_run.h): the data-set cache, the loop over the
// configurations and the grid loop that `motiondb evaluate` ran itself before.
#include "motiondb/eval/evaluation_run.h"

namespace motiondb {
namespace {

std::pair<int, int> data_key(const ModelSpec& spec) {
  return {static_cast<int>(spec.feature_set), static_cast<int>(spec.scheme)};
}

// The data set of `spec`, loaded on first use.
Result<const EvaluationData*> data_for(const Store& store, const ModelSpec& spec,
                                       EvaluationRun* run) {
  const std::pair<int, int> key = data_key(spec);
  auto it = run->data_sets.find(key);
  if (it == run->data_sets.end()) {
    MOTIONDB_TRY(EvaluationData data, load_evaluation_data(store, spec.feature_set, spec.scheme));
    it = run->data_sets.emplace(key, std::move(data)).first;
  }
  return &it->second;
}

EvaluationOptions with_callbacks(EvaluationOptions options, const EvaluationCallbacks& callbacks) {
  options.on_fold = callbacks.on_fold;
  options.on_train = nullptr;
  return options;
}

}  // namespace

Status check_evaluation_request(const EvaluationRequest& request) {
  auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "evaluate", what);
  };
  if (request.configurations.empty()) return bad("no configurations");
  if (!request.grid_axis.has_value()) return Status();
  const Configuration& swept = request.configurations.front();
  if (!swept.spec.use_rbm) {
    return bad("--grid sweeps the first configuration, which must use the RBM");
  }
  for (double value : request.grid_values) {
    const Result<ModelSpec> spec = with_grid_value(swept.spec, *request.grid_axis, value);
    if (!spec.ok()) return spec.error();
  }
  return Status();
}

namespace {

Status run_configurations(const Store& store, const EvaluationRequest& request,
                          const EvaluationCallbacks& callbacks, EvaluationRun* run) {
  const EvaluationOptions options = with_callbacks(request.options, callbacks);
  for (const Configuration& configuration : request.configurations) {
    MOTIONDB_TRY(const EvaluationData* data, data_for(store, configuration.spec, run));
    run->data_of[configuration.name] = data_key(configuration.spec);
    MOTIONDB_TRY(const int folds, fold_count(*data, options));
    const EvaluationStep step{configuration.name, std::nullopt, folds};
    if (callbacks.on_start) callbacks.on_start(step);
    MOTIONDB_TRY(ConfigurationResult result,
                 evaluate_configuration(*data, configuration.name, configuration.spec, options));
    if (callbacks.on_result) callbacks.on_result(step, result);
    run->report.configurations.push_back(std::move(result));
  }
  return Status();
}

Status run_grid_points(const EvaluationRequest& request, const EvaluationCallbacks& callbacks,
                       EvaluationRun* run) {
  const GridAxis axis = *request.grid_axis;
  const Configuration& swept = request.configurations.front();
  const EvaluationData& data = run->data_sets.at(run->data_of.at(swept.name));
  const EvaluationOptions options = with_callbacks(request.options, callbacks);
  GridResult sweep;
  sweep.axis = axis;
  sweep.configuration = swept.name;
  for (double value : request.grid_values) {
    MOTIONDB_TRY(const ModelSpec spec, with_grid_value(swept.spec, axis, value));
    MOTIONDB_TRY(const int folds, fold_count(data, options));
    const EvaluationStep step{swept.name, value, folds};
    if (callbacks.on_start) callbacks.on_start(step);
    MOTIONDB_TRY(GridResult one,
                 run_grid(data, Configuration{swept.name, spec}, axis, {value}, options));
    if (callbacks.on_result) callbacks.on_result(step, one.results.front());
    sweep.values.push_back(value);
    sweep.results.push_back(std::move(one.results.front()));
  }
  run->report.grid = std::move(sweep);
  return Status();
}

}  // namespace

Result<int> fold_count(const EvaluationData& data, const EvaluationOptions& options) {
  std::vector<int> groups;
  if (!options.group_pattern.empty()) {
    MOTIONDB_TRY(groups, row_groups(data, options.group_pattern));
  }
  MOTIONDB_TRY(const auto folds, make_folds(data, options.protocol, options.folds, groups));
  return static_cast<int>(folds.size());
}

Result<EvaluationRun> evaluate_store(const Store& store, const EvaluationRequest& request,
                                     const EvaluationCallbacks& callbacks) {
  MOTIONDB_TRY_STATUS(check_evaluation_request(request));
  EvaluationRun run;
  EvaluationReport& report = run.report;
  report.store = store.path().string();
  report.protocol = request.options.protocol;
  report.folds = request.options.folds;
  report.threads = request.options.threads;
  report.seed = request.options.seed;
  report.match_hand = request.options.match_hand;
  report.base = request.base;
  MOTIONDB_TRY_STATUS(run_configurations(store, request, callbacks, &run));
  if (request.grid_axis.has_value()) {
    MOTIONDB_TRY_STATUS(run_grid_points(request, callbacks, &run));
  }
  for (const auto& [key, data] : run.data_sets) report.data.push_back(summarize(data));
  return run;
}

std::string run_estimates_tsv(const EvaluationRun& run) {
  std::string tsv;
  for (const ConfigurationResult& r : run.report.configurations) {
    const EvaluationData& data = run.data_sets.at(run.data_of.at(r.name));
    const std::string part = estimates_tsv(data, r);
    tsv += tsv.empty() ? part : part.substr(part.find('\n') + 1);
  }
  return tsv;
}

Status record_evaluation(Store& store, const EvaluationReport& report) {
  MOTIONDB_TRY(Transaction transaction, store.begin());
  std::vector<const ConfigurationResult*> rows;
  for (const ConfigurationResult& r : report.configurations) rows.push_back(&r);
  if (report.grid.has_value()) {
    for (const ConfigurationResult& r : report.grid->results) rows.push_back(&r);
  }
  for (const ConfigurationResult* r : rows) {
    MOTIONDB_TRY(const std::int64_t id, store.insert_evaluation(evaluation_record(*r)));
    (void)id;
  }
  return transaction.commit();
}

}  // namespace motiondb
