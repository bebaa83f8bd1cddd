// `motiondb evaluate-fingers --db FILE --take TAKE.bvh [options]`: finger accuracy on real data
// (doc/finger_evaluation.md). Splits a real finger take (the first --store-fraction into the store
// --db, created if missing; the rest held out), queries with the held-out body motion, synthesizes
// fingers with each method variant and baseline, and prints accuracy, liveliness and smoothness as
// a table or JSON; one evaluation row per method unless --no-record. --query-takes and --loto
// query whole takes. Exit 0, 1 on a failed evaluation, 2 on a usage error.
#ifndef MOTIONDB_EVAL_FINGER_EVALUATE_COMMAND_H_
#define MOTIONDB_EVAL_FINGER_EVALUATE_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

// args exclude the program and subcommand names.
int run_finger_evaluate(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_EVAL_FINGER_EVALUATE_COMMAND_H_
