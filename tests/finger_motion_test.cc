// finger_motion.h: finger-space triplets and the finger descriptor of a segment.
#include "motiondb/finger_motion.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "test_util.h"

namespace motiondb {
namespace {

TEST_CASE("finger triplets order segments by finger motion", "[model]") {
  std::vector<Eigen::VectorXd> descriptors;
  for (int i = 0; i < 30; ++i) descriptors.push_back(Eigen::VectorXd::Constant(3, i * 1.0));
  descriptors.push_back(Eigen::VectorXd());  // no fingers: in no triplet
  const std::vector<Triplet> triplets = finger_triplets(descriptors, FingerTripletOptions());
  REQUIRE_FALSE(triplets.empty());
  for (const Triplet& t : triplets) {
    CHECK(std::abs(t.f - t.r) < std::abs(t.g - t.r));
    CHECK(t.r != 30);
    CHECK(t.f != 30);
    CHECK(t.g != 30);
  }
  CHECK(finger_triplets(descriptors, FingerTripletOptions()) == triplets);  // deterministic
}

TEST_CASE("finger_descriptor samples the hand's finger rotations", "[model]") {
  const Skeleton skeleton = test::test_skeleton();
  const Motion motion = test::random_motion(skeleton, 40, 3);
  const HandRig rig = find_hand_rig(skeleton).value();
  const Result<Eigen::VectorXd> d = finger_descriptor(motion, rig, Side::kRight, 5, 30, 4);
  REQUIRE(d.ok());
  CHECK(d.value().size() ==
        4 * 3 * static_cast<Eigen::Index>(rig.arm(Side::kRight).finger_joints().size()));
  CHECK_FALSE(finger_descriptor(motion, rig, Side::kRight, 5, 40, 4).ok());
  HandRig no_fingers = rig;
  for (auto& chain : no_fingers.arms[1].fingers) chain.clear();
  CHECK(finger_descriptor(motion, no_fingers, Side::kRight, 0, 10).error().code() ==
        ErrorCode::kNotFound);
}

}  // namespace
}  // namespace motiondb
