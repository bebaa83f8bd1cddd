// BVH (Biovision Hierarchy) reading and writing. parse_bvh turns text into a Motion, validating as
// it goes and reporting "source:line: what" on any error; write_bvh turns a Motion back into text
// such that parse(write(parse(f))) equals parse(f) within 1e-6.
//
// Accepted: any hierarchy depth; any subset and order of the six channels on any joint (the
// rotation order of each joint is its channel order); End Site; tabs, CRLF, a missing final
// newline, numbers in scientific notation. Refused with file:line: `Frames:` disagreeing with the
// number of frame lines, a frame line with the wrong number of values, NaN/inf, a zero or negative
// frame time, duplicate joint names, unbalanced braces, unknown or repeated channel names, a
// CHANNELS count that disagrees with the names listed, a missing OFFSET, keywords outside any
// joint's braces, text after the last frame, and sizes beyond BvhLimits (checked before anything
// is allocated for them). Numbers are parsed with std::from_chars, in place, in one pass.
//
// The Motion produced:
// - Skeleton::joints in file order (depth-first, parent < index). Every ROOT/JOINT is a joint; each
//   End Site is a joint too, with end_site = true, no channels and an empty name. So ZEGGS has 75
//   named joints plus its End Sites; Skeleton::find() sees only the named ones.
// - Joint::channels in file order (that order is the joint's rotation order), first_channel = its
//   column in Motion::channels; columns follow the file. Rotation channels are converted from
//   degrees to radians; position channels and offsets stay in the file's unit. Skeleton::name is
//   left empty (BVH names no skeleton).
// - Skeleton::metres_per_unit, guessed (BVH has no unit) from the rest-pose size S = the largest
//   side of the bounding box of the origin and all joints (End Sites included) placed by their
//   offsets alone: S <= 20 -> metres (1.0); 20 < S <= 1000 -> centimetres (0.01); S > 1000 ->
//   millimetres (0.001). The origin counts because the root's OFFSET (hips above the floor) is
//   part of the scale; the largest side rather than the Y extent, so Z-up files guess the same.
//   A human is ~1.8 in metres, ~170 in centimetres, ~1700 in millimetres. Callers who know
//   better overwrite it.
// - One ROOT per file (a second one fails with kUnsupported).
//
// Errors: Error::where is "source_name:LINE" (read_bvh: the path); code kInvalidInput for
// malformed text, kLimitExceeded for sizes beyond BvhLimits.
#ifndef MOTIONDB_BVH_H_
#define MOTIONDB_BVH_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "motiondb/error.h"
#include "motiondb/file_io.h"
#include "motiondb/motion.h"

namespace motiondb {

// Limits checked while parsing, before any memory is allocated for what they bound. The channel
// matrix is also never allocated beyond what the remaining input can hold (two bytes per value).
struct BvhLimits {
  long max_joints = 10000;  // joints including End Sites
  long max_depth = 1000;    // nesting of joint blocks (parsing is iterative at any depth)
  long max_frames = 50'000'000;
  long max_channels_per_joint = 6;
  long max_line_bytes = 4L << 20;  // longest line, newline excluded (a frame line of 10000 joints
                                   // x 6 channels at ~24 characters per value is ~1.4 MiB)
};

Result<Motion> parse_bvh(std::string_view text, std::string_view source_name,
                         const BvhLimits& limits = {});
// Reads the whole file and calls parse_bvh with the file's path as source name.
Result<Motion> read_bvh(const std::filesystem::path& path, const BvhLimits& limits = {});

// BVH text of a motion: deterministic (same motion -> same bytes), tabs for indentation, "\n" line
// ends. If any joint has a non-identity axis the motion goes through with_euler_channels() (ZXY)
// first. Joints are written depth-first from the root; an end_site joint without channels or
// children is written as an End Site. Numbers use fixed notation with at most 9 decimals (angles in
// degrees), so parse_bvh(write_bvh(m)) equals m within 1e-6. Lengths are written in the motion's
// unit when parse_bvh's unit guess (above) gives metres_per_unit back; otherwise offsets and
// position channels are converted to the unit (cm, m or mm) the guess will recover. Names with
// whitespace or braces get '_' in their place; unnamed non-End-Site joints become "joint<index>".
// The motion must be valid (Skeleton::validate, finite values) for the text to parse again;
// save_bvh checks that.
std::string write_bvh(const Motion& motion);
// Checks the motion (valid skeleton, channel matrix width, finite values, positive frame time),
// then writes write_bvh's text to path.tmp, fsyncs it and renames it over path; the temp file is
// removed on failure. Errors name the path (kInvalidInput, kIoError). `write` chooses the
// temporary name and whether an existing file may be replaced (file_io.h).
Status save_bvh(const Motion& motion, const std::filesystem::path& path,
                const AtomicWriteOptions& write = {});

}  // namespace motiondb

#endif  // MOTIONDB_BVH_H_
