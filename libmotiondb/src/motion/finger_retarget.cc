// Finger joints paired by finger and phalanx (finger_retarget.h). Carpal joints, the only role a
// chain can hold more than once, are counted from the metacarpal towards the wrist so that the
// one next to the metacarpal pairs first.
#include "motiondb/finger_retarget.h"

#include <algorithm>

namespace motiondb {

namespace {

// For each joint of one chain, how many joints of the same phalanx lie between it and the
// knuckle (0 for the one nearest the knuckle).
std::vector<int> occurrence(const std::vector<Phalanx>& roles) {
  std::vector<int> out(roles.size(), 0);
  for (size_t k = roles.size(); k-- > 0;) {
    for (size_t later = k + 1; later < roles.size(); ++later) {
      if (roles[later] == roles[k]) ++out[k];
    }
  }
  return out;
}

}  // namespace

bool FingerSlot::operator==(const FingerSlot& other) const {
  return finger == other.finger && phalanx == other.phalanx && occurrence == other.occurrence;
}

// Chain order: finger, then phalanx from the wrist outwards; of two carpal joints the one nearer
// the wrist (the higher occurrence) first.
bool FingerSlot::operator<(const FingerSlot& other) const {
  if (finger != other.finger) return finger < other.finger;
  if (phalanx != other.phalanx) return phalanx < other.phalanx;
  return occurrence > other.occurrence;
}

std::vector<FingerSlot> finger_slots(const Skeleton& skeleton, const ArmRig& arm) {
  std::vector<FingerSlot> slots;
  for (int f = 0; f < kNumFingers; ++f) {
    const Finger finger = static_cast<Finger>(f);
    const std::vector<Phalanx> roles = finger_phalanges(skeleton, arm, finger);
    const std::vector<int> count = occurrence(roles);
    for (size_t k = 0; k < roles.size(); ++k) slots.push_back({finger, roles[k], count[k]});
  }
  return slots;
}

std::vector<FingerSlot> finger_slot_union(const std::vector<std::vector<FingerSlot>>& arms) {
  std::vector<FingerSlot> all;
  for (const std::vector<FingerSlot>& arm : arms) all.insert(all.end(), arm.begin(), arm.end());
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  return all;
}

std::vector<FingerJointPair> retarget_finger_joints(const Skeleton& query, const ArmRig& query_arm,
                                                    const Skeleton& source,
                                                    const ArmRig& source_arm) {
  const std::vector<FingerSlot> query_slots = finger_slots(query, query_arm);
  const std::vector<FingerSlot> source_slots = finger_slots(source, source_arm);
  const std::vector<int> query_joints = query_arm.finger_joints();
  const std::vector<int> source_joints = source_arm.finger_joints();
  std::vector<FingerJointPair> pairs;
  for (size_t k = 0; k < query_slots.size(); ++k) {
    FingerJointPair pair;
    pair.query_joint = query_joints[k];
    pair.finger = query_slots[k].finger;
    pair.phalanx = query_slots[k].phalanx;
    for (size_t s = 0; s < source_slots.size(); ++s) {
      if (source_slots[s] == query_slots[k]) pair.source_joint = source_joints[s];
    }
    pairs.push_back(pair);
  }
  return pairs;
}

std::string retarget_table(const Skeleton& query, const Skeleton& source,
                           const std::vector<FingerJointPair>& pairs) {
  std::string out;
  for (const FingerJointPair& pair : pairs) {
    out += query.joints[pair.query_joint].name + " <- ";
    out += pair.source_joint >= 0 ? source.joints[pair.source_joint].name : std::string("at rest");
    out += std::string(" (") + finger_name(pair.finger) + " " + phalanx_name(pair.phalanx) + ")\n";
  }
  return out;
}

}  // namespace motiondb
