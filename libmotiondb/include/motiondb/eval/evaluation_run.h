// One whole `motiondb evaluate` run as a library call: the configurations of a comparison (and
// optionally a grid over one RBM setting of the first), each evaluated on the data set it needs
// (loaded from the store once per feature set and scheme), gathered into an EvaluationReport; the
// report's estimates as one TSV; the report's rows written to the store's evaluation table. The
// command line only parses its options into an EvaluationRequest and writes what comes back.
//
// Data flow: EvaluationRequest -> evaluate_store (load_evaluation_data, evaluate_configuration,
// run_grid of evaluation.h) -> EvaluationRun -> report_json / report_text / estimates /
// record_evaluation.
#ifndef MOTIONDB_EVALUATION_RUN_H_
#define MOTIONDB_EVALUATION_RUN_H_

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/eval/evaluation.h"
#include "motiondb/store.h"

namespace motiondb {

struct EvaluationRequest {
  // Evaluated in this order; the first is the one a grid sweeps (it must use the RBM then).
  std::vector<Configuration> configurations;
  // Protocol, folds, threads, seed, hand matching and group pattern of every configuration.
  // on_fold and on_train are replaced by the run's own (EvaluationCallbacks).
  EvaluationOptions options;
  ModelSpec base;  // the training settings the configurations came from (recorded in the report)
  // With an axis: the first configuration once more per value (each value must be valid for
  // the axis: with_grid_value).
  std::optional<GridAxis> grid_axis;
  std::vector<double> grid_values;
};

// One configuration or grid point about to run, or just finished.
struct EvaluationStep {
  std::string configuration;         // its name (for a grid point, the swept configuration's)
  std::optional<double> grid_value;  // set for a grid point
  int folds = 0;                     // folds it runs
};

// All optional; called from the calling thread, except on_fold (see EvaluationOptions::on_fold).
struct EvaluationCallbacks {
  std::function<void(const EvaluationStep&)> on_start;
  std::function<void(int done, int total)> on_fold;
  std::function<void(const EvaluationStep&, const ConfigurationResult&)> on_result;
};

struct EvaluationRun {
  EvaluationReport report;  // store = the store's path
  // The data sets, by (feature set, scheme), and the key of each configuration's.
  std::map<std::pair<int, int>, EvaluationData> data_sets;
  std::map<std::string, std::pair<int, int>> data_of;  // configuration name -> key
};

// The number of folds `options` gives on `data` (make_folds, with row_groups when the options
// have a group pattern); kInvalidInput as make_folds or row_groups.
Result<int> fold_count(const EvaluationData& data, const EvaluationOptions& options);

// kInvalidInput for a request without configurations, a grid whose first configuration has no
// RBM, or a grid value out of range for the axis (with_grid_value's error).
Status check_evaluation_request(const EvaluationRequest& request);

// Runs the request on the store's labelled segments: check_evaluation_request, then each
// configuration in order (callbacks.on_start before, on_result after it), then each grid value;
// errors of load_evaluation_data, evaluate_configuration and run_grid are passed on.
Result<EvaluationRun> evaluate_store(const Store& store, const EvaluationRequest& request,
                                     const EvaluationCallbacks& callbacks = {});

// estimates_tsv of every configuration of the run, in order, under one header line.
std::string run_estimates_tsv(const EvaluationRun& run);

// One evaluation row per configuration and grid point (evaluation_record), in one transaction.
Status record_evaluation(Store& store, const EvaluationReport& report);

}  // namespace motiondb

#endif  // MOTIONDB_EVALUATION_RUN_H_
