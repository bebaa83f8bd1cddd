// Whole-gesture alignment (issue 25): per-frame descriptors of both arms over a gesture instance,
// resampled to a fixed rate, and dynamic time warping (DTW) of a query instance against a store
// instance. The per-phase indices propose store instances; this alignment decides among them, and
// its path carries the chosen instance's fingers frame by frame (synthesis.h, frame_map).
//
// Descriptor of one sample, per arm (left, then right; zeros for an arm the rig lacks):
//   wrist and elbow positions relative to the same arm's shoulder, in arm lengths      (6)
//   the wrist's orientation relative to its rest orientation (the mean over the fifth of the
//     take's frames in which the wrist hangs lowest), two rotation-matrix columns         (6)
//   the velocities of the two positions times velocity_seconds                          (6)
// all in the root-relative frame (kinematics.h) turned by take_lateral_sign (features.h), so that
// rigs facing either way and rigs of different rest orientations compare. Each block is multiplied
// by its weight divided by the square root of its width, so that a weight of 1 gives each block
// the same say whatever its number of columns.
#ifndef MOTIONDB_GESTURE_ALIGNMENT_H_
#define MOTIONDB_GESTURE_ALIGNMENT_H_

#include <Eigen/Core>
#include <array>
#include <optional>
#include <utility>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/motion.h"
#include "motiondb/segmentation.h"

namespace motiondb {

struct AlignmentOptions {
  double sample_rate = 15.0;  // descriptor samples per second
  double position_weight = 1.0;
  double orientation_weight = 1.0;
  double velocity_weight = 1.0;
  double velocity_seconds = 0.1;  // velocities in arm lengths per this many seconds
};

constexpr int kDescriptorBlockWidth = 6;
constexpr int kDescriptorWidth = 2 * 3 * kDescriptorBlockWidth;  // two arms, three blocks

// The descriptors of frames [first_frame, last_frame] sampled at options.sample_rate (the first
// and last frame always included), one row per sample; `frames` gives each row's (fractional)
// take frame. kInvalidInput if the frames lie outside the take or the options are out of range.
struct DescriptorSequence {
  Eigen::MatrixXf rows;
  std::vector<double> frames;
  int num_samples() const { return static_cast<int>(rows.rows()); }
};
Result<DescriptorSequence> instance_descriptors(const ArmTracks& tracks, int first_frame,
                                                int last_frame, const AlignmentOptions& options);

// One alignment of a query sequence against a store sequence: `path` pairs (query sample, store
// sample), both non-decreasing, from query sample 0 to the last; cost = the path's summed local
// costs (Euclidean distance of two rows) weighted by the steps, divided by the steps' total
// length, i.e. the mean distance along the path.
struct Alignment {
  double cost = 0;
  std::vector<std::pair<int, int>> path;
  int store_first = 0;  // store samples the query was matched to
  int store_last = 0;
};

// Subsequence DTW: the whole query against the best part of `store`, steps (1,1), (1,2) and (2,1)
// (every stretch between 1/2 and 2, so no part is stretched more than twice), symmetric weights
// (a step of (di, dj) weighs di + dj), the store part's start and end free. None when no part of
// `store` can take the query under those slopes (the store shorter than half the query) or a
// sequence is empty. O(query x store) time, O(store) memory for the cost, O(query x store) bytes
// for the path.
std::optional<Alignment> align_subsequence(const Eigen::MatrixXf& query,
                                           const Eigen::MatrixXf& store);

// The store frame (fractional) that each query frame of [query.frames.front(),
// query.frames.back()] reads along `alignment`: the path's sample pairs mapped to their frames,
// interpolated linearly between samples and kept non-decreasing.
std::vector<double> aligned_frames(const Alignment& alignment, const DescriptorSequence& query,
                                   const DescriptorSequence& store);

// Ok if every option is in range (sample_rate in [1, 240], weights finite and >= 0 with one > 0,
// velocity_seconds in (0, 10]); else kInvalidInput naming it.
Status check_alignment_options(const AlignmentOptions& options);

}  // namespace motiondb

#endif  // MOTIONDB_GESTURE_ALIGNMENT_H_
