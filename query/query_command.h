// `motiondb query --db FILE BODY.bvh | --skeleton S.asf BODY.amc [-k 5] [--hand left|right|both]
// [--format table|json|tsv] [--exact] [--synthesize OUT.bvh]`: ranked finger segments for each
// segment of new body motion, and optionally a BVH of the body with synthesized fingers.
// Exit 0, 1 on failure (bad input, stale index), 2 on a usage error.
#ifndef MOTIONDB_QUERY_QUERY_COMMAND_H_
#define MOTIONDB_QUERY_QUERY_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

int run_query(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_QUERY_QUERY_COMMAND_H_
