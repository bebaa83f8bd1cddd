// Pairing the finger joints of two rigs by what they are — finger (thumb .. pinky) and Phalanx
// (hand_rig.h: metacarpal, proximal, middle, distal, tip) — never by name or by place in the
// chain. synthesize_fingers (synthesis.h) carries each source finger joint's rotation to the query
// joint it is paired with here; a query joint without a partner stays at rest. So ZEGGS
// `RightHandThumb2` (the thumb's MCP) drives GENEA `b_r_thumb2`, not `b_r_thumb1`, and a CMU
// `rthumb` (one joint for the whole thumb) takes ZEGGS's thumb MCP. doc/synthesis.md, "Joint
// mapping", has the table for the shared rigs.
#ifndef MOTIONDB_FINGER_RETARGET_H_
#define MOTIONDB_FINGER_RETARGET_H_

#include <string>
#include <vector>

#include "motiondb/hand_rig.h"
#include "motiondb/motion.h"

namespace motiondb {

// What a finger joint is, independent of the rig: finger, phalanx (finger_phalanges) and, for a
// phalanx that occurs more than once in a chain (two carpal joints), its occurrence counted from
// the knuckle outwards, as retarget_finger_joints pairs them. Ordered like a chain: finger by
// finger, from the hand outwards.
struct FingerSlot {
  Finger finger = Finger::kThumb;
  Phalanx phalanx = Phalanx::kProximal;
  int occurrence = 0;

  bool operator==(const FingerSlot& other) const;
  bool operator<(const FingerSlot& other) const;
};

// The slot of each joint of arm.finger_joints(), in that order.
std::vector<FingerSlot> finger_slots(const Skeleton& skeleton, const ArmRig& arm);

// The slots of several arms (rigs) together, in chain order, each once: the descriptor layout of a
// store that mixes rigs (an arm's slots in its own order when there is one rig).
std::vector<FingerSlot> finger_slot_union(const std::vector<std::vector<FingerSlot>>& arms);

struct FingerJointPair {
  int query_joint = -1;   // a finger joint of the query arm
  int source_joint = -1;  // the source arm's joint of the same finger and phalanx, or -1
  Finger finger = Finger::kThumb;
  Phalanx phalanx = Phalanx::kProximal;
};

// One pair per finger joint of query_arm, in ArmRig::finger_joints() order (finger by finger, from
// the hand outwards): the source joint of the same FingerSlot. Each arm is read on its own
// skeleton (finger_phalanges).
std::vector<FingerJointPair> retarget_finger_joints(const Skeleton& query, const ArmRig& query_arm,
                                                    const Skeleton& source,
                                                    const ArmRig& source_arm);

// "b_r_thumb1 <- RightHandThumb1 (thumb metacarpal)" lines, one per pair ("at rest" without a
// partner): for logs and docs.
std::string retarget_table(const Skeleton& query, const Skeleton& source,
                           const std::vector<FingerJointPair>& pairs);

}  // namespace motiondb

#endif  // MOTIONDB_FINGER_RETARGET_H_
