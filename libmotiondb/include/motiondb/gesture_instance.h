// Gesture instances (issue 25): the stretch of a take from a hand leaving rest to its return,
// found from the five-phase segments of both hands. A hand's stretch is a maximal run of its
// segments that are not rests (a rest: a P3 segment with the wrist within
// SegmentationOptions::rest_distance of its rest position at both ends); a stretch that never
// leaves the rest position by SegmentationOptions::gesture_reach arm lengths is a fidget, not a
// gesture. Stretches of the two hands that overlap in time are one two-handed instance (joined
// transitively), spanning both. Instances are what whole-gesture matching compares
// (gesture_alignment.h): the per-phase indices propose store instances, an alignment decides.
#ifndef MOTIONDB_GESTURE_INSTANCE_H_
#define MOTIONDB_GESTURE_INSTANCE_H_

#include <array>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/segmentation.h"

namespace motiondb {

enum class InstanceHands { kLeft = 0, kRight = 1, kBoth = 2 };

// "left", "right", "both" (the store's spelling).
const char* instance_hands_name(InstanceHands hands);
Result<InstanceHands> parse_instance_hands(std::string_view name);
// Whether `hands` includes `side`.
bool instance_has_hand(InstanceHands hands, Side side);

struct GestureInstance {
  InstanceHands hands = InstanceHands::kRight;
  int first_frame = 0;  // inclusive, in the take's frames
  int last_frame = 0;
  int segments = 0;  // five-phase segments of its hands that lie in it (rests excluded)

  int num_frames() const { return last_frame - first_frame + 1; }
};

// Whether `segment` is a rest in the sense above.
bool is_rest_segment(const Segment& segment, const SegmentationOptions& options);

// The instances of one take from its five-phase segments per hand (index = Side; each hand's in
// frame order, tiling the take, or empty for a hand without an arm), in frame order. Fails with
// kInvalidInput if a hand's segments are out of order or overlap.
Result<std::vector<GestureInstance>> find_gesture_instances(
    const std::array<std::vector<Segment>, 2>& segments, const SegmentationOptions& options);

}  // namespace motiondb

#endif  // MOTIONDB_GESTURE_INSTANCE_H_
