#include "motiondb/gesture_instance.h"

#include <algorithm>
#include <string>

namespace motiondb {

const char* instance_hands_name(InstanceHands hands) {
  switch (hands) {
    case InstanceHands::kLeft:
      return "left";
    case InstanceHands::kRight:
      return "right";
    case InstanceHands::kBoth:
      return "both";
  }
  return "?";
}

Result<InstanceHands> parse_instance_hands(std::string_view name) {
  for (InstanceHands hands : {InstanceHands::kLeft, InstanceHands::kRight, InstanceHands::kBoth}) {
    if (name == instance_hands_name(hands)) return hands;
  }
  return Error(ErrorCode::kInvalidInput, "gesture instance",
               "unknown hands '" + std::string(name) + "' (expected left, right or both)");
}

bool instance_has_hand(InstanceHands hands, Side side) {
  return hands == InstanceHands::kBoth || static_cast<int>(hands) == static_cast<int>(side);
}

bool is_rest_segment(const Segment& segment, const SegmentationOptions& options) {
  return segment.phase == Phase::kP3 && segment.d_first <= options.rest_distance &&
         segment.d_last <= options.rest_distance;
}

namespace {

struct Stretch {
  int first = 0;
  int last = 0;
  int segments = 0;
  unsigned hands = 0;  // bit 0 left, bit 1 right
};

// One hand's stretches between rests that reach far enough to be a gesture.
std::vector<Stretch> hand_stretches(const std::vector<Segment>& segments, Side side,
                                    const SegmentationOptions& options) {
  std::vector<Stretch> stretches;
  bool open = false;
  double reach = 0;
  const auto close = [&] {
    if (open && reach < options.gesture_reach) stretches.pop_back();
    open = false;
  };
  for (const Segment& segment : segments) {
    if (is_rest_segment(segment, options)) {
      close();
      continue;
    }
    if (!open) {
      stretches.push_back(
          {segment.first_frame, segment.last_frame, 0, 1u << static_cast<int>(side)});
      open = true;
      reach = 0;
    }
    stretches.back().last = segment.last_frame;
    ++stretches.back().segments;
    reach = std::max({reach, segment.d_first, segment.d_last});
  }
  close();
  return stretches;
}

Status check_order(const std::vector<Segment>& segments, Side side) {
  for (size_t i = 0; i < segments.size(); ++i) {
    const Segment& s = segments[i];
    const bool bad = s.last_frame < s.first_frame || s.first_frame < 0 ||
                     (i > 0 && s.first_frame <= segments[i - 1].last_frame);
    if (bad) {
      return Error(ErrorCode::kInvalidInput, "find_gesture_instances",
                   std::string(side_name(side)) + " segment " + std::to_string(i) + " (frames " +
                       std::to_string(s.first_frame) + ".." + std::to_string(s.last_frame) +
                       ") is out of order or overlaps the one before");
    }
  }
  return {};
}

}  // namespace

Result<std::vector<GestureInstance>> find_gesture_instances(
    const std::array<std::vector<Segment>, 2>& segments, const SegmentationOptions& options) {
  std::vector<Stretch> all;
  for (int s = 0; s < 2; ++s) {
    MOTIONDB_TRY_STATUS(check_order(segments[s], static_cast<Side>(s)));
    const std::vector<Stretch> hand = hand_stretches(segments[s], static_cast<Side>(s), options);
    all.insert(all.end(), hand.begin(), hand.end());
  }
  std::sort(all.begin(), all.end(), [](const Stretch& a, const Stretch& b) {
    return a.first != b.first ? a.first < b.first : a.hands < b.hands;
  });
  // Sweep in start order: a stretch overlapping the open instance joins it (either hand).
  std::vector<Stretch> joined;
  for (const Stretch& stretch : all) {
    if (!joined.empty() && stretch.first <= joined.back().last) {
      Stretch& open = joined.back();
      open.last = std::max(open.last, stretch.last);
      open.segments += stretch.segments;
      open.hands |= stretch.hands;
    } else {
      joined.push_back(stretch);
    }
  }
  std::vector<GestureInstance> instances;
  for (const Stretch& stretch : joined) {
    GestureInstance instance;
    instance.hands = stretch.hands == 3u   ? InstanceHands::kBoth
                     : stretch.hands == 1u ? InstanceHands::kLeft
                                           : InstanceHands::kRight;
    instance.first_frame = stretch.first;
    instance.last_frame = stretch.last;
    instance.segments = stretch.segments;
    instances.push_back(instance);
  }
  return instances;
}

}  // namespace motiondb
