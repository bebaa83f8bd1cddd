// `motiondb generate --out DIR [--seed N] [--variations N] [--fps F] [--noise X]`: writes the
// default labelled finger-gesture capture set (generator.h, doc/default_data.md): one BVH per take,
// labels.csv for `motiondb import --labels` and phases.csv. Exit 0, 1 if writing fails, 2 on a
// usage error.
#ifndef MOTIONDB_EVAL_GENERATE_COMMAND_H_
#define MOTIONDB_EVAL_GENERATE_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

// args exclude the program and subcommand names.
int run_generate(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_EVAL_GENERATE_COMMAND_H_
