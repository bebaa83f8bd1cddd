// `motiondb import --db FILE [--labels CSV | --label-pattern RE] [--skeleton ASF] [--replace]
// [--rig-overrides FILE] [--no-segment] FILES...`: imports BVH and AMC captures into a store, one
// transaction per file, going on after a failed file. Each new take is segmented and its features
// stored in the same transaction (analysis.h segmenting_hook) unless --no-segment. Prints a summary
// line; exit 0, 1 if any file failed, 2 on a usage error.
#ifndef MOTIONDB_IMPORTERS_IMPORT_COMMAND_H_
#define MOTIONDB_IMPORTERS_IMPORT_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

// args exclude the program and subcommand names.
int run_import(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_IMPORTERS_IMPORT_COMMAND_H_
