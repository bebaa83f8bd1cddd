// `motiondb evaluate --db FILE [--protocol loto|loo|kfold] [--folds K] ...`: the paper's
// gesture-estimation evaluation (Sect. 6) on a store's labelled segments, for the configurations
// full, no-rbm, jorg2012 and euclidean side by side, optionally with the RBM grid (Fig. 3).
// Prints text tables or JSON, writes the confusion matrix (Fig. 4) and grid plot as SVG, and
// records one evaluation row per configuration in the store. doc/evaluation.md describes it.
// Exit 0, 1 on a failed evaluation, 2 on a usage error.
#ifndef MOTIONDB_EVAL_EVALUATE_COMMAND_H_
#define MOTIONDB_EVAL_EVALUATE_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

// args exclude the program and subcommand names.
int run_evaluate(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_EVAL_EVALUATE_COMMAND_H_
