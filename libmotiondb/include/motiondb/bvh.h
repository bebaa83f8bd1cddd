// BVH (Biovision Hierarchy) reading and writing. parse_bvh turns text into a Motion, validating as
// it goes and reporting "source:line: what" on any error; write_bvh turns a Motion back into text
// such that parse(write(parse(f))) equals parse(f) within 1e-6.
//
// Accepted: any hierarchy depth; any subset and order of the six channels on any joint (the
// rotation order of each joint is its channel order); End Site; tabs, CRLF, a missing final
// newline, numbers in scientific notation. Refused with file:line: `Frames:` disagreeing with the
// number of frame lines, a frame line with the wrong number of values, NaN/inf, a zero or negative
// frame time, duplicate joint names, unbalanced braces, declared sizes beyond the limits below.
#ifndef MOTIONDB_BVH_H_
#define MOTIONDB_BVH_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "motiondb/error.h"
#include "motiondb/motion.h"

namespace motiondb {

struct BvhLimits {
  long max_joints = 10000;
  long max_depth = 1000;
  long max_frames = 50'000'000;
  long max_channels_per_joint = 6;
};

Result<Motion> parse_bvh(std::string_view text, std::string_view source_name,
                         const BvhLimits& limits = {});
// Reads the whole file and calls parse_bvh with the file's path as source name.
Result<Motion> read_bvh(const std::filesystem::path& path, const BvhLimits& limits = {});

// BVH text of a motion. Joints with a non-identity axis are converted first (with_euler_channels).
// Angles are written in degrees with enough digits for the 1e-6 round trip.
std::string write_bvh(const Motion& motion);
// Writes to path.tmp, flushes and renames over path.
Status save_bvh(const Motion& motion, const std::filesystem::path& path);

}  // namespace motiondb

#endif  // MOTIONDB_BVH_H_
