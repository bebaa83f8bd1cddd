#include "motiondb/motion.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "motiondb/kinematics.h"
#include "test_util.h"

namespace motiondb {
namespace {

TEST_CASE("channel names and axes", "[motion]") {
  CHECK(std::string(channel_name(ChannelType::kZrotation)) == "Zrotation");
  CHECK(std::string(channel_name(ChannelType::kXposition)) == "Xposition");
  CHECK(is_rotation(ChannelType::kYrotation));
  CHECK_FALSE(is_rotation(ChannelType::kYposition));
  CHECK(channel_axis(ChannelType::kZposition) == 2);
  CHECK(channel_axis(ChannelType::kXrotation) == 0);
}

TEST_CASE("Skeleton lookups and validation", "[motion]") {
  Skeleton skeleton = test::test_skeleton();
  REQUIRE(skeleton.validate("test").ok());
  CHECK(skeleton.find("Hips") == 0);
  CHECK(skeleton.find("RightHandIndex3") > 0);
  CHECK(skeleton.find("Nope") == -1);
  CHECK(skeleton.children(0) == std::vector<int>{1});
  CHECK(skeleton.num_channels() == 6 + 3 * (skeleton.num_joints() - 1 - 11));

  Skeleton duplicate = skeleton;
  duplicate.joints[2].name = "Spine";
  REQUIRE_FALSE(duplicate.validate("dup.bvh").ok());
  CHECK(duplicate.validate("dup.bvh").error().to_string() ==
        "dup.bvh: duplicate joint name 'Spine'");

  Skeleton bad_parent = skeleton;
  bad_parent.joints[3].parent = 7;
  CHECK_FALSE(bad_parent.validate("x").ok());

  Skeleton bad_column = skeleton;
  bad_column.joints[1].first_channel = 99;
  CHECK_FALSE(bad_column.validate("x").ok());
}

TEST_CASE("check_frame_time accepts 0.1 Hz to 100 kHz and names the rest", "[motion][issue24]") {
  CHECK(check_frame_time(1.0 / 120, "a.bvh:5").ok());
  CHECK(check_frame_time(kMinFrameTimeSeconds, "a").ok());
  CHECK(check_frame_time(kMaxFrameTimeSeconds, "a").ok());
  for (const double bad : {0.0, -1.0, 1e-12, 10.5, 1e300, std::nan(""), HUGE_VAL}) {
    INFO(bad);
    const Status status = check_frame_time(bad, "a.bvh:5");
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().where() == "a.bvh:5");
    CHECK(status.error().code() == ErrorCode::kInvalidInput);
  }
  CHECK(check_frame_time(1e-12, "a.bvh:5").error().to_string() ==
        "a.bvh:5: frame time 1e-12 s is outside the physical range [1e-05, 10] s (0.1 Hz to 100 "
        "kHz)");
}

TEST_CASE("joint_rotation composes channels in listed order", "[motion]") {
  Joint joint;
  joint.channels = {ChannelType::kZrotation, ChannelType::kXrotation, ChannelType::kYrotation};
  const double values[] = {0.3, -0.7, 1.1};
  const Eigen::Quaterniond expected = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitX()) *
                                      Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitY());
  CHECK(joint_rotation(joint, values).isApprox(expected, 1e-12));

  joint.axis = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  CHECK(joint_rotation(joint, values)
            .isApprox(joint.axis * expected * joint.axis.conjugate(), 1e-12));
}

TEST_CASE("joint_translation: position channels replace offset components", "[motion]") {
  Joint joint;
  joint.offset = {1, 2, 3};
  joint.first_channel = 1;
  joint.channels = {ChannelType::kYposition, ChannelType::kZrotation};
  const double values[] = {99, 7, 0.5};
  CHECK(joint_translation(joint, values).isApprox(Eigen::Vector3d(1, 7, 3)));
}

TEST_CASE("with_euler_channels keeps the world motion", "[motion][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 9u));
  INFO("seed " << seed);
  Skeleton skeleton = test::test_skeleton();
  // Give some joints a pre-rotation, as ASF bones have.
  skeleton.joints[4].axis =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()));
  skeleton.joints[5].axis = Eigen::Quaterniond(Eigen::AngleAxisd(-1.2, Eigen::Vector3d::UnitZ()));
  const Motion motion = test::random_motion(skeleton, 40, seed);
  for (const char* order : {"ZXY", "XYZ", "YZX"}) {
    const Motion converted = with_euler_channels(motion, order);
    REQUIRE(converted.skeleton.validate("converted").ok());
    const PoseTrack a = forward_kinematics(motion);
    const PoseTrack b = forward_kinematics(converted);
    for (size_t i = 0; i < a.positions.size(); ++i) {
      REQUIRE((a.positions[i] - b.positions[i]).norm() < 1e-9);
      REQUIRE(rotation_angle(a.orientations[i], b.orientations[i]) < 1e-7);
    }
    for (const Joint& joint : converted.skeleton.joints) CHECK(joint.axis.w() == 1.0);
  }
}

TEST_CASE("with_euler_channels keeps Euler tracks continuous", "[motion]") {
  Skeleton skeleton = test::test_skeleton();
  Motion motion = test::random_motion(skeleton, 200, 3);
  // Spin one joint steadily through several turns about Z.
  const int column = skeleton.joints[1].first_channel;
  for (int f = 0; f < motion.num_frames(); ++f) motion.channels(f, column) = 0.1 * f;
  const Motion converted = with_euler_channels(motion, "ZYX");
  for (int f = 1; f < converted.num_frames(); ++f) {
    const int start = converted.skeleton.joints[1].first_channel;
    for (int c = start; c < start + 3; ++c) {
      REQUIRE(std::abs(converted.channels(f, c) - converted.channels(f - 1, c)) < 0.5);
    }
  }
}

}  // namespace
}  // namespace motiondb
