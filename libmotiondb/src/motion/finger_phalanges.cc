// Which bone each finger-chain joint turns (hand_rig.h, Phalanx), from the chain's shape alone so
// that rigs with different names and chain lengths pair up joint by joint: ZEGGS
// `RightHandThumb1..4` (CMC, MCP, IP, zero-length tip) against GENEA `b_r_thumb0..3` (an extra
// carpal joint, CMC, MCP, IP). Counting from the distal end is what makes those two agree; a
// count from the wrist would pair ZEGGS's CMC with GENEA's carpal helper.
#include <algorithm>

#include "motiondb/hand_rig.h"

namespace motiondb {

namespace {

// A joint at the end of its chain whose rotation moves nothing: no child joint, and every End
// Site below it of zero length (relative to the joint's own offset, so units do not matter).
bool is_tip(const Skeleton& skeleton, int joint) {
  const double scale = std::max(skeleton.joints[joint].offset.norm(), 1e-12);
  for (int child : skeleton.children(joint)) {
    if (!skeleton.joints[child].end_site) return false;
    if (skeleton.joints[child].offset.norm() > 1e-6 * scale) return false;
  }
  return true;
}

}  // namespace

const char* phalanx_name(Phalanx phalanx) {
  switch (phalanx) {
    case Phalanx::kCarpal:
      return "carpal";
    case Phalanx::kMetacarpal:
      return "metacarpal";
    case Phalanx::kProximal:
      return "proximal";
    case Phalanx::kMiddle:
      return "middle";
    case Phalanx::kDistal:
      return "distal";
    case Phalanx::kTip:
      return "tip";
  }
  return "?";
}

std::vector<Phalanx> finger_phalanges(const Skeleton& skeleton, const ArmRig& arm, Finger finger) {
  const std::vector<int>& chain = arm.fingers[static_cast<int>(finger)];
  std::vector<Phalanx> out(chain.size(), Phalanx::kCarpal);
  if (chain.empty()) return out;
  size_t bones = chain.size();
  // A one-joint chain is never only a tip: its one joint turns the whole finger.
  if (bones > 1 && is_tip(skeleton, chain.back())) {
    out.back() = Phalanx::kTip;
    --bones;
  }
  std::vector<Phalanx> phalanges = {Phalanx::kProximal, Phalanx::kMiddle, Phalanx::kDistal};
  if (finger == Finger::kThumb) phalanges = {Phalanx::kProximal, Phalanx::kDistal};
  if (bones < phalanges.size()) {
    for (size_t k = 0; k < bones; ++k) out[k] = phalanges[k];
    return out;
  }
  const size_t first = bones - phalanges.size();
  for (size_t k = 0; k < phalanges.size(); ++k) out[first + k] = phalanges[k];
  if (first > 0) out[first - 1] = Phalanx::kMetacarpal;
  return out;
}

int finger_joint(const Skeleton& skeleton, const ArmRig& arm, Finger finger, Phalanx phalanx) {
  const std::vector<Phalanx> roles = finger_phalanges(skeleton, arm, finger);
  for (size_t k = 0; k < roles.size(); ++k) {
    if (roles[k] == phalanx) return arm.fingers[static_cast<int>(finger)][k];
  }
  return -1;
}

}  // namespace motiondb
