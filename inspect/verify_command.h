// `motiondb verify --db FILE [--index DIR]`: checks the store's consistency and every recorded
// per-phase index (verify.h), printing one line per check ("ok" or "FAIL", what was checked, and
// the object at fault). Exit 0 if every check passes, 1 otherwise, 2 on a usage error.
#ifndef MOTIONDB_INSPECT_VERIFY_COMMAND_H_
#define MOTIONDB_INSPECT_VERIFY_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

// args exclude the program and subcommand names.
int run_verify(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_INSPECT_VERIFY_COMMAND_H_
