// `motiondb segment --db FILE [--set key=value ...]`: recomputes every take's segments and
// features with new segmentation settings, atomically.
#ifndef MOTIONDB_IMPORTERS_SEGMENT_COMMAND_H_
#define MOTIONDB_IMPORTERS_SEGMENT_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

int run_segment(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_IMPORTERS_SEGMENT_COMMAND_H_
