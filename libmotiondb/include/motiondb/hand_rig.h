// Which joints of a skeleton are each side's shoulder, elbow, wrist and finger chains. Found by
// name rules covering the conventions we meet (ZEGGS/Mixamo-like `RightHandIndex1`, `mixamorig:`
// prefix, GENEA/TWH `b_r_index1`, CMU `rhumerus/rradius/rwrist/rhand/rfingers/rthumb`, Bandai
// `UpperArm_R`, Perception Neuron `RightInHandIndex`), or by an override file for a skeleton the
// rules cannot map.
#ifndef MOTIONDB_HAND_RIG_H_
#define MOTIONDB_HAND_RIG_H_

#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/motion.h"

namespace motiondb {

enum class Side { kLeft = 0, kRight = 1 };
enum class Finger { kThumb = 0, kIndex, kMiddle, kRing, kPinky };
constexpr int kNumFingers = 5;

const char* side_name(Side side);        // "left", "right"
const char* finger_name(Finger finger);  // "thumb", ...

// Rig roles as stored in the joint table's `role` column: "right.shoulder", "left.index.2", ...
struct ArmRig {
  int shoulder =
      -1;          // upper-arm joint (rotates the humerus): RightArm, b_r_arm, rhumerus, UpperArm_R
  int elbow = -1;  // forearm joint: RightForeArm, b_r_forearm, rradius, LowerArm_R
  int wrist = -1;  // hand joint: RightHand, b_r_wrist, rwrist, Hand_R
  // Joints of each finger chain from the hand outwards (metacarpal first where present), excluding
  // End Sites. Empty when the skeleton has no joints for that finger.
  std::array<std::vector<int>, kNumFingers> fingers;

  bool has_arm() const { return shoulder >= 0 && elbow >= 0 && wrist >= 0; }
  bool has_fingers() const;
  std::vector<int> finger_joints() const;  // all finger joints, finger by finger
};

struct HandRig {
  std::array<ArmRig, 2> arms;  // indexed by Side
  int root = 0;

  const ArmRig& arm(Side side) const { return arms[static_cast<int>(side)]; }
  bool has_fingers() const { return arms[0].has_fingers() || arms[1].has_fingers(); }
  // role of joint i ("right.wrist", "left.thumb.1", ...) or "" if none.
  std::string role(int joint) const;
};

// Name -> role assignments that replace the rules for the joints they name. One line per joint:
// `joint_name role`, roles as above (`right.shoulder`, `left.index.1`, ...); `#` starts a comment.
struct RigOverrides {
  std::vector<std::pair<std::string, std::string>> assignments;
};
Result<RigOverrides> parse_rig_overrides(std::string_view text, std::string_view source_name);

// Finds the rig by name rules, then applies overrides. Fails (kInvalidInput, naming the skeleton)
// only if an override names a missing joint or an unknown role; a skeleton with no recognisable arm
// gives a rig with has_arm() false on that side.
Result<HandRig> find_hand_rig(const Skeleton& skeleton, const RigOverrides& overrides = {});

}  // namespace motiondb

#endif  // MOTIONDB_HAND_RIG_H_
