// `motiondb info --db FILE`: what a store holds — takes per format with frames and duration,
// skeletons with their rig (arms and fingers found), gesture labels with counts, unlabelled takes.
// Opens the store read-only. Exit 0, 1 if the store cannot be read, 2 on a usage error.
#ifndef MOTIONDB_INSPECT_INFO_COMMAND_H_
#define MOTIONDB_INSPECT_INFO_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

// args exclude the program and subcommand names.
int run_info(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_INSPECT_INFO_COMMAND_H_
