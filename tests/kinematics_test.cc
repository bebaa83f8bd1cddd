#include "motiondb/kinematics.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "test_util.h"

namespace motiondb {
namespace {

double bone_length(const PoseTrack& track, const Skeleton& skeleton, int frame, int joint) {
  return (track.position(frame, joint) - track.position(frame, skeleton.joints[joint].parent))
      .norm();
}

TEST_CASE("FK keeps bone lengths constant over a random clip", "[kinematics][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 17u));
  INFO("seed " << seed);
  const Skeleton skeleton = test::test_skeleton();
  const Motion clip = test::random_motion(skeleton, 60, seed);
  const PoseTrack track = forward_kinematics(clip);
  for (int j = 1; j < skeleton.num_joints(); ++j) {
    if (skeleton.joints[j].channels.size() > 3 && j > 0) continue;  // translated joints stretch
    const double rest = skeleton.joints[j].offset.norm();
    for (int f = 0; f < clip.num_frames(); ++f)
      REQUIRE(bone_length(track, skeleton, f, j) == Approx(rest).epsilon(1e-12));
  }
}

TEST_CASE("zero rotations give the rest pose", "[kinematics]") {
  const Skeleton skeleton = test::test_skeleton();
  Motion motion = test::random_motion(skeleton, 1, 1);
  motion.channels.setZero();
  motion.channels(0, 0) = skeleton.joints[0].offset.x();
  motion.channels(0, 1) = skeleton.joints[0].offset.y();
  motion.channels(0, 2) = skeleton.joints[0].offset.z();
  const PoseTrack moving = forward_kinematics(motion);
  const PoseTrack rest = rest_pose(skeleton);
  REQUIRE(rest.num_frames == 1);
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    CHECK((moving.position(0, j) - rest.position(0, j)).norm() < 1e-12);
  }
  // At rest every joint's world position is the sum of offsets up the chain.
  const int tip = skeleton.find("RightHandIndex3");
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int j = tip; j >= 0; j = skeleton.joints[j].parent) sum += skeleton.joints[j].offset;
  CHECK((rest.position(0, tip) - sum).norm() < 1e-12);
}

TEST_CASE("a root translation moves every joint equally", "[kinematics]") {
  const Skeleton skeleton = test::test_skeleton();
  const Motion motion = test::random_motion(skeleton, 20, 5);
  Motion moved = motion;
  moved.channels.col(0).array() += 13.0;
  moved.channels.col(2).array() -= 4.0;
  const PoseTrack a = forward_kinematics(motion);
  const PoseTrack b = forward_kinematics(moved);
  for (size_t i = 0; i < a.positions.size(); ++i) {
    REQUIRE((b.positions[i] - a.positions[i] - Eigen::Vector3d(13, 0, -4)).norm() < 1e-9);
  }
}

TEST_CASE("FK of a two-joint chain matches a hand computation", "[kinematics]") {
  Skeleton skeleton;
  Joint root;
  root.name = "root";
  root.channels = {ChannelType::kYrotation};
  skeleton.joints.push_back(root);
  Joint child;
  child.name = "child";
  child.parent = 0;
  child.offset = {1, 0, 0};
  child.channels = {ChannelType::kZrotation};
  child.first_channel = 1;
  skeleton.joints.push_back(child);
  Joint tip;
  tip.parent = 1;
  tip.offset = {1, 0, 0};
  tip.end_site = true;
  tip.first_channel = 2;
  skeleton.joints.push_back(tip);
  Motion motion;
  motion.skeleton = skeleton;
  motion.channels.resize(1, 2);
  motion.channels << M_PI / 2, M_PI / 2;  // root yaw 90 deg: +X -> -Z; child bends up
  const PoseTrack track = forward_kinematics(motion);
  CHECK((track.position(0, 1) - Eigen::Vector3d(0, 0, -1)).norm() < 1e-12);
  CHECK((track.position(0, 2) - Eigen::Vector3d(0, 1, -1)).norm() < 1e-12);
}

TEST_CASE("root_relative removes root position and heading", "[kinematics][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 9u));
  const Skeleton skeleton = test::test_skeleton();
  const Motion motion = test::random_motion(skeleton, 30, seed);
  Motion turned = motion;
  // Turn the whole take about +Y by prepending a yaw: ZYX root order, so rotate the world instead.
  const double yaw = 0.9;
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()));
  PoseTrack world = forward_kinematics(motion);
  PoseTrack world_turned = world;
  for (size_t i = 0; i < world.positions.size(); ++i) {
    world_turned.positions[i] = turn * world.positions[i] + Eigen::Vector3d(50, 0, -20);
    world_turned.orientations[i] = turn * world.orientations[i];
  }
  const PoseTrack a = root_relative(world);
  const PoseTrack b = root_relative(world_turned);
  for (size_t i = 0; i < a.positions.size(); ++i) {
    REQUIRE((a.positions[i] - b.positions[i]).norm() < 1e-9);
    REQUIRE(rotation_angle(a.orientations[i], b.orientations[i]) < 1e-7);
  }
  // The root itself sits above the origin with zero heading.
  for (int f = 0; f < a.num_frames; ++f) {
    CHECK(std::hypot(a.position(f, 0).x(), a.position(f, 0).z()) < 1e-9);
    CHECK(std::abs(root_heading(a.orientation(f, 0))) < 1e-9);
  }
}

TEST_CASE("joint_closure adds the ancestors and the root", "[kinematics]") {
  const Skeleton skeleton = test::test_skeleton();
  const int leaf = skeleton.num_joints() - 1;
  const std::vector<char> mask = joint_closure(skeleton, {leaf, -1, skeleton.num_joints()});
  REQUIRE(mask.size() == static_cast<size_t>(skeleton.num_joints()));
  std::vector<char> expected(mask.size(), 0);
  expected[0] = 1;
  for (int j = leaf; j >= 0; j = skeleton.joints[j].parent) expected[j] = 1;
  CHECK(mask == expected);
  CHECK(std::count(mask.begin(), mask.end(), 1) < skeleton.num_joints());
  const std::vector<char> root_only = joint_closure(skeleton, {});
  CHECK(std::count(root_only.begin(), root_only.end(), 1) == 1);
  CHECK(root_only[0] == 1);
}

TEST_CASE("FK and root_relative of some joints are the full pass's bits at those joints",
          "[kinematics][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 9u));
  INFO("seed " << seed);
  const Skeleton skeleton = test::test_skeleton();
  const Motion clip = test::random_motion(skeleton, 40, seed);
  const PoseTrack world = forward_kinematics(clip);
  const PoseTrack relative = root_relative(world);
  const int leaf = skeleton.num_joints() - 1;
  const int other = static_cast<int>(seed) % skeleton.num_joints();
  const std::vector<char> wanted = joint_closure(skeleton, {leaf, other});
  PoseTrack some = forward_kinematics(clip, wanted);
  REQUIRE(some.num_frames == world.num_frames);
  REQUIRE(some.num_joints == world.num_joints);
  for (int f = 0; f < clip.num_frames(); ++f) {
    for (int j = 0; j < skeleton.num_joints(); ++j) {
      if (wanted[j] != 0) {
        REQUIRE(some.position(f, j) == world.position(f, j));  // exact, not approximate
        REQUIRE(some.orientation(f, j).coeffs() == world.orientation(f, j).coeffs());
      } else {
        REQUIRE(some.position(f, j) == Eigen::Vector3d::Zero());
        REQUIRE(some.orientation(f, j).coeffs() == Eigen::Quaterniond::Identity().coeffs());
      }
    }
  }
  root_relative_in_place(&some, wanted);
  for (int f = 0; f < clip.num_frames(); ++f) {
    for (int j = 0; j < skeleton.num_joints(); ++j) {
      if (wanted[j] == 0) continue;
      REQUIRE(some.position(f, j) == relative.position(f, j));
      REQUIRE(some.orientation(f, j).coeffs() == relative.orientation(f, j).coeffs());
    }
  }
  // Every joint wanted: the in-place pass is root_relative() itself.
  PoseTrack all = world;
  root_relative_in_place(&all, std::vector<char>(static_cast<size_t>(skeleton.num_joints()), 1));
  CHECK(all.positions == relative.positions);
  for (size_t i = 0; i < all.orientations.size(); ++i) {
    REQUIRE(all.orientations[i].coeffs() == relative.orientations[i].coeffs());
  }
}

TEST_CASE("root_heading of a pure yaw is the yaw, near-vertical forward falls back",
          "[kinematics]") {
  for (double yaw : {-2.5, -0.3, 0.0, 0.7, 3.0}) {
    CHECK(root_heading(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()))) ==
          Approx(yaw).margin(1e-12));
  }
  // Pitched 90 degrees forward: +Z points down; heading comes from +X.
  const Eigen::Quaterniond pitched(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  CHECK(root_heading(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY())) *
                     pitched) == Approx(0.4).margin(1e-9));
}

TEST_CASE("differentiate: exact on quadratics, including the ends", "[kinematics]") {
  std::vector<double> x;
  const double dt = 0.1;
  for (int t = 0; t < 10; ++t) x.push_back(3.0 * (t * dt) * (t * dt) - 2.0 * t * dt + 1.0);
  const std::vector<double> d = differentiate(x, dt);
  for (int t = 0; t < 10; ++t) CHECK(d[t] == Approx(6.0 * t * dt - 2.0).margin(1e-9));
  CHECK(differentiate(std::vector<double>{5.0}, dt) == std::vector<double>{0.0});
  CHECK(differentiate(std::vector<double>{1.0, 2.0}, 0.5) == std::vector<double>{2.0, 2.0});
  std::vector<Eigen::Vector3d> p;
  for (int t = 0; t < 5; ++t) p.emplace_back(t * 1.0, 2.0 * t, -t * 1.0);
  for (const Eigen::Vector3d& v : differentiate(p, 1.0))
    CHECK((v - Eigen::Vector3d(1, 2, -1)).norm() < 1e-12);
}

TEST_CASE("angular_velocity of a constant spin", "[kinematics]") {
  std::vector<Eigen::Quaterniond> track;
  const double rate = 2.0;
  const double dt = 0.01;
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 0).normalized();
  for (int t = 0; t < 50; ++t) track.emplace_back(Eigen::AngleAxisd(rate * t * dt, axis));
  for (const Eigen::Vector3d& w : angular_velocity(track, dt))
    CHECK((w - rate * axis).norm() < 1e-9);
  CHECK(rotation_angle(track[0], track[10]) == Approx(rate * 10 * dt));
  CHECK(rotation_angle(track[5], Eigen::Quaterniond(-track[5].coeffs())) ==
        Approx(0.0).margin(1e-7));
}

TEST_CASE("rotation_angle keeps its resolution near zero and reaches pi", "[kinematics]") {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -1, 2).normalized();
  const Eigen::Quaterniond base(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 0, 0)));
  for (double angle : {1e-12, 1e-9, 1e-6, 0.25, 3.0}) {
    INFO(angle);
    const Eigen::Quaterniond turned = base * Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis));
    CHECK(rotation_angle(base, turned) == Approx(angle).epsilon(1e-6).margin(1e-15));
    CHECK(rotation_angle(turned, base) == Approx(angle).epsilon(1e-6).margin(1e-15));
  }
  CHECK(rotation_angle(base, base) == 0.0);
  const Eigen::Quaterniond half_turn(Eigen::AngleAxisd(M_PI, axis));
  CHECK(rotation_angle(Eigen::Quaterniond::Identity(), half_turn) == Approx(M_PI));
  // Unnormalized inputs are normalized first.
  Eigen::Quaterniond scaled = base;
  scaled.coeffs() *= 3.0;
  CHECK(rotation_angle(scaled, base) == Approx(0.0).margin(1e-15));
}

TEST_CASE("mean_rotation: the chordal mean, signs aligned, weighted, identity when empty",
          "[kinematics]") {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.2, axis));
  const Eigen::Quaterniond b(Eigen::AngleAxisd(0.4, axis));
  // The same rotation with its sign flipped counts as that rotation.
  const Eigen::Quaterniond b_flipped(-b.w(), -b.x(), -b.y(), -b.z());
  const Eigen::Quaterniond mean = mean_rotation({a, b_flipped});
  CHECK(rotation_angle(mean, Eigen::Quaterniond(Eigen::AngleAxisd(0.3, axis))) < 1e-12);
  // Weights pull the mean towards the heavier rotation; equal weights match the unweighted mean.
  CHECK(rotation_angle(mean_rotation({a, b}, {1.0, 1.0}), mean) < 1e-12);
  CHECK(rotation_angle(mean_rotation({a, b}, {0.0, 1.0}), b) < 1e-12);
  CHECK(rotation_angle(mean_rotation({a, b}, {3.0, 1.0}), a) <
        rotation_angle(mean_rotation({a, b}, {3.0, 1.0}), b));
  CHECK(mean_rotation({}).coeffs() == Eigen::Quaterniond::Identity().coeffs());
  CHECK(mean_rotation({a, b}, {0.0, 0.0}).coeffs() == Eigen::Quaterniond::Identity().coeffs());
}

}  // namespace
}  // namespace motiondb
