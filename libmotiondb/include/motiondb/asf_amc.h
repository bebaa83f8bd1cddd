// Acclaim ASF (skeleton) and AMC (motion) reading, converted into the same Skeleton + Motion model
// as BVH, so that everything after the parser is format-agnostic.
//
// ASF: `:units` (mass, length, angle deg|rad), `:root` (order, axis, position, orientation),
// `:bonedata` (id, name, direction, length, axis + axis order, dof + dof order, limits),
// `:hierarchy`. AMC: `:FULLY-SPECIFIED` (then every bone with dofs must appear in every frame),
// `:DEGREES`/`:RADIANS` (default: the ASF's angle unit), frames with any subset of bones in any
// order (a bone absent from a frame is at rest, value 0, in that frame); frame numbers must count
// up by one. Errors carry "source:line: what".
//
// Model mapping: each ASF bone becomes a joint at the bone's start, whose offset is the parent
// bone's direction * length (the root's children: offset zero; the root's offset is `:root
// position`), whose `axis` is the bone's axis C, and whose channels are its dofs in REVERSE dof
// order: Acclaim applies the first listed rotation first (`dof rx ry rz` is M = Rz Ry Rx, as
// `axis a b c XYZ` is C = Rz(c) Ry(b) Rx(a)), while Joint composes channels in listed order. AMC
// translation values are added to the rest offset. A tip joint (end_site, named "<bone>_end") is
// added at the end of every leaf bone. Lengths are in ASF length units (metres_per_unit = 0.0254 /
// `:units length`, the CMU convention), angles in radians. The `l` (length) dof is refused.
#ifndef MOTIONDB_ASF_AMC_H_
#define MOTIONDB_ASF_AMC_H_

#include <filesystem>
#include <string_view>

#include "motiondb/error.h"
#include "motiondb/motion.h"

namespace motiondb {

struct AsfBoneLimit {
  double min = 0.0;
  double max = 0.0;  // radians for rotations, length units for translations
};

struct AsfLimits {
  long max_bones = 10000;
  long max_frames = 50'000'000;
  // AMC frames x channels (8 bytes each; the default is 1 GiB), checked before the matrix is
  // allocated: bones absent from a frame are at rest, so each short frame line costs a whole row.
  long long max_values = 1LL << 27;
};

// A parsed ASF file: the skeleton in our model plus what the AMC reader needs.
struct AsfSkeleton {
  Skeleton skeleton;
  bool angles_in_degrees = true;  // :units angle
  // Per joint of `skeleton`: the dof limits as declared, in dof order (empty where none).
  std::vector<std::vector<AsfBoneLimit>> limits;
};

Result<AsfSkeleton> parse_asf(std::string_view text, std::string_view source_name,
                              const AsfLimits& limits = {});
Result<AsfSkeleton> read_asf(const std::filesystem::path& path, const AsfLimits& limits = {});

// frame_time defaults to CMU's 120 fps; AMC files carry no frame time.
Result<Motion> parse_amc(std::string_view text, std::string_view source_name,
                         const AsfSkeleton& skeleton, double frame_time = 1.0 / 120.0,
                         const AsfLimits& limits = {});
Result<Motion> read_amc(const std::filesystem::path& path, const AsfSkeleton& skeleton,
                        double frame_time = 1.0 / 120.0, const AsfLimits& limits = {});

}  // namespace motiondb

#endif  // MOTIONDB_ASF_AMC_H_
