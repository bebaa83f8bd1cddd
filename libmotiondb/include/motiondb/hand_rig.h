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

// Where a finger-chain joint sits in the hand, named by the bone it turns (finger_phalanges):
// kProximal turns the proximal phalanx (the knuckle, MCP), kMiddle the middle phalanx (PIP),
// kDistal the distal phalanx (DIP; the thumb's IP), kMetacarpal the metacarpal (the thumb's CMC,
// or a palm joint before the knuckle), kCarpal any joint nearer the wrist than that (GENEA's
// b_r_thumb0), kTip a joint at the finger's end whose rotation moves no bone (ZEGGS's
// RightHandIndex4: its End Site has zero length).
enum class Phalanx { kCarpal = 0, kMetacarpal, kProximal, kMiddle, kDistal, kTip };
const char* phalanx_name(Phalanx phalanx);  // "carpal", "metacarpal", "proximal", ..., "tip"

// The Phalanx of each joint of arm.fingers[finger], from the chain's shape, never from names:
// a last joint without a child joint whose End Sites (if any) have zero length is kTip; of the
// rest, the last three (two for the thumb, which has no middle phalanx) are proximal, middle,
// distal; the joint before them is kMetacarpal and any earlier ones kCarpal. A chain shorter
// than its phalanges (CMU's `rthumb`, the `rhand > rfingers` mitten) is read from the knuckle
// outwards: proximal, middle. `skeleton` is the one `arm` was found on. Empty for no chain.
std::vector<Phalanx> finger_phalanges(const Skeleton& skeleton, const ArmRig& arm, Finger finger);

// The joint of `finger` on `arm` with that Phalanx (finger_phalanges), or -1.
int finger_joint(const Skeleton& skeleton, const ArmRig& arm, Finger finger, Phalanx phalanx);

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
