// Finger joints paired by finger and phalanx (finger_retarget.h). Carpal joints, the only role a
// chain can hold more than once, are counted from the metacarpal towards the wrist so that the
// one next to the metacarpal pairs first.
#include "motiondb/finger_retarget.h"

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

std::vector<FingerJointPair> retarget_finger_joints(const Skeleton& query, const ArmRig& query_arm,
                                                    const Skeleton& source,
                                                    const ArmRig& source_arm) {
  std::vector<FingerJointPair> pairs;
  for (int f = 0; f < kNumFingers; ++f) {
    const Finger finger = static_cast<Finger>(f);
    const std::vector<Phalanx> query_roles = finger_phalanges(query, query_arm, finger);
    const std::vector<Phalanx> source_roles = finger_phalanges(source, source_arm, finger);
    const std::vector<int> query_count = occurrence(query_roles);
    const std::vector<int> source_count = occurrence(source_roles);
    for (size_t k = 0; k < query_roles.size(); ++k) {
      FingerJointPair pair;
      pair.query_joint = query_arm.fingers[f][k];
      pair.finger = finger;
      pair.phalanx = query_roles[k];
      for (size_t s = 0; s < source_roles.size(); ++s) {
        if (source_roles[s] == query_roles[k] && source_count[s] == query_count[k]) {
          pair.source_joint = source_arm.fingers[f][s];
        }
      }
      pairs.push_back(pair);
    }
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
