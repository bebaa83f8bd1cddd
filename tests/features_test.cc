#include "motiondb/features.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "test_util.h"

namespace motiondb {
namespace {

// Wrist on a vertical circle of radius r around a point, at speed v; everything else still.
HandTrack circle_track(double r, double v, double dt, int frames) {
  HandTrack track;
  track.frame_time = dt;
  track.arm_length = 1.0;
  for (int t = 0; t < frames; ++t) {
    const double angle = v * t * dt / r;
    track.shoulder.emplace_back(0.0, 1.5, 0.0);
    track.elbow.emplace_back(0.0, 1.2, 0.2);
    track.wrist.emplace_back(0.0, 1.0 + r * std::sin(angle), 0.4 + r * std::cos(angle));
    for (auto* q : {&track.shoulder_orientation, &track.elbow_orientation, &track.wrist_orientation,
                    &track.shoulder_local, &track.elbow_local, &track.wrist_local}) {
      q->push_back(Eigen::Quaterniond::Identity());
    }
  }
  return track;
}

TEST_CASE("feature_defs: 69 named features, squares and exponentials", "[features]") {
  const std::vector<FeatureDef>& defs = feature_defs();
  REQUIRE(defs.size() >= static_cast<size_t>(kNumFeatures));  // the extra families follow
  std::set<std::string> names;
  for (int i = 0; i < kNumFeatures; ++i) {
    CHECK(defs[i].index == i);
    CHECK_FALSE(defs[i].definition.empty());
    CHECK(defs[i].family == "paper69");
    names.insert(defs[i].name);
  }
  CHECK(names.size() == static_cast<size_t>(kNumFeatures));
  CHECK(defs[0].name == "wrist_path_length");
  CHECK(defs[23].name == "sq_wrist_path_length");
  CHECK(defs[46].name == "exp_wrist_path_length");
}

TEST_CASE("a wrist on a circle: path length, mean speed, curvature", "[features]") {
  const double r = 0.3;
  const double v = 0.9;
  const double dt = 1.0 / 120.0;
  const int frames = 240;
  const HandTrack track = circle_track(r, v, dt, frames);
  // Interior segment and the whole take (whose ends use one-sided differences).
  for (auto [first, last] : {std::pair{40, 200}, std::pair{0, frames - 1}}) {
    INFO("frames " << first << ".." << last);
    Segment segment;
    segment.first_frame = first;
    segment.last_frame = last;
    const Result<FeatureVector> f = compute_features(track, segment);
    REQUIRE(f.ok());
    const double seconds = (last - first) * dt;
    CHECK(f.value()[0] == Approx(v * seconds).epsilon(1e-3));  // wrist path length
    CHECK(f.value()[9] == Approx(v).epsilon(1e-3));            // mean speed
    CHECK(f.value()[11] == Approx(v * v / r).epsilon(1e-3));   // mean |a| = v^2 / r
    CHECK(f.value()[19] == Approx(1.0 / r).epsilon(1e-3));     // curvature
    CHECK(f.value()[1] == Approx(0.0).margin(1e-12));          // the elbow does not move
    CHECK(f.value()[3] == Approx(0.0).margin(1e-12));          // nor does any orientation
    CHECK(f.value()[21] == Approx(-0.5).epsilon(0.05));        // mean height below the shoulder
    // Squares and exponentials.
    for (int i = 0; i < kNumBaseFeatures; ++i) {
      CHECK(f.value()[kNumBaseFeatures + i] == Approx(f.value()[i] * f.value()[i]));
      CHECK(f.value()[2 * kNumBaseFeatures + i] == Approx(std::exp(-f.value()[i])));
    }
  }
}

TEST_CASE("exponential features stay finite whatever the scale", "[features]") {
  // A tiny arm length makes every length feature huge.
  HandTrack track = circle_track(0.3, 50.0, 1.0 / 30.0, 60);
  track.arm_length = 1e-6;
  Segment segment;
  segment.last_frame = 59;
  const FeatureVector f = compute_features(track, segment).value();
  CHECK(f.allFinite());
  CHECK(f.maxCoeff() < 1e40);
}

TEST_CASE("compute_features refuses a segment outside the track", "[features]") {
  const HandTrack track = circle_track(0.3, 1.0, 0.01, 20);
  Segment segment;
  segment.first_frame = 5;
  segment.last_frame = 20;
  const Result<FeatureVector> f = compute_features(track, segment);
  REQUIRE_FALSE(f.ok());
  CHECK(f.error().what() == "segment frames 5..20 are outside the track's 20 frames");
}

TEST_CASE("jorg_features: wrist position and orientation at three frames", "[features]") {
  HandTrack track = circle_track(0.3, 1.0, 0.01, 21);
  track.wrist_orientation[20] = Eigen::Quaterniond(-0.5, 0.5, -0.5, 0.5);
  Segment segment;
  segment.first_frame = 0;
  segment.last_frame = 20;
  const Result<Eigen::VectorXd> f = jorg_features(track, segment);
  REQUIRE(f.ok());
  REQUIRE(f.value().size() == kNumJorgFeatures);
  CHECK((f.value().segment<3>(0) - (track.wrist[0] - track.shoulder[0])).norm() < 1e-12);
  CHECK((f.value().segment<3>(7) - (track.wrist[10] - track.shoulder[10])).norm() < 1e-12);
  CHECK(f.value()[3] == Approx(1.0));  // identity orientation
  // A quaternion with w < 0 is flipped to its w >= 0 twin.
  CHECK(f.value()[17] == Approx(0.5));
  CHECK(f.value()[18] == Approx(-0.5));
  segment.last_frame = 21;
  CHECK_FALSE(jorg_features(track, segment).ok());
}

using test::arm_rig;

std::vector<FeatureVector> take_features(const Motion& motion, Side side) {
  const HandRig rig = arm_rig(motion.skeleton);
  const PoseTrack poses = root_relative(forward_kinematics(motion));
  const HandTrack track = extract_hand_track(motion, poses, rig, side).value();
  const TrackDerivatives derivatives = track_derivatives(track);
  std::vector<FeatureVector> out;
  for (int first = 0; first + 20 <= motion.num_frames(); first += 20) {
    Segment segment;
    segment.first_frame = first;
    segment.last_frame = first + 19;
    out.push_back(compute_features(track, derivatives, segment).value());
  }
  return out;
}

void check_same(const std::vector<FeatureVector>& a, const std::vector<FeatureVector>& b) {
  REQUIRE(a.size() == b.size());
  for (size_t s = 0; s < a.size(); ++s) {
    for (int i = 0; i < kNumFeatures; ++i) {
      INFO("segment " << s << " feature " << feature_defs()[i].name);
      REQUIRE(a[s][i] == Approx(b[s][i]).epsilon(1e-6).margin(1e-9));
    }
  }
}

// The test skeleton with a root rotation order whose first (outermost) rotation is the heading, so
// that turning the whole take is adding to one channel.
Skeleton yaw_first_skeleton() {
  Skeleton skeleton = test::test_skeleton();
  skeleton.joints[0].channels = {ChannelType::kXposition, ChannelType::kYposition,
                                 ChannelType::kZposition, ChannelType::kYrotation,
                                 ChannelType::kXrotation, ChannelType::kZrotation};
  return skeleton;
}

TEST_CASE("features ignore a global translation and heading rotation", "[features][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 9u));
  INFO("seed " << seed);
  const Motion motion = test::random_motion(yaw_first_skeleton(), 100, seed);
  Motion moved = motion;
  const double yaw = 0.3 + seed;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (int f = 0; f < motion.num_frames(); ++f) {
    const Eigen::Vector3d p(motion.channels(f, 0), motion.channels(f, 1), motion.channels(f, 2));
    const Eigen::Vector3d q = turn * p + Eigen::Vector3d(120.0, 0.0, -45.0);
    moved.channels(f, 0) = q.x();
    moved.channels(f, 1) = q.y();
    moved.channels(f, 2) = q.z();
    moved.channels(f, 3) += yaw;
  }
  for (Side side : {Side::kLeft, Side::kRight})
    check_same(take_features(motion, side), take_features(moved, side));
}

TEST_CASE("a mirrored take's left-hand features equal the original's right-hand ones",
          "[features]") {
  const Skeleton skeleton = yaw_first_skeleton();
  const Motion motion = test::random_motion(skeleton, 100, 11);
  // Mirror x -> -x: swap Left*/Right* joints; x positions negate; Y and Z rotations negate.
  Motion mirrored = motion;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Joint& joint = skeleton.joints[j];
    if (joint.end_site) continue;
    std::string twin_name = joint.name;
    if (twin_name.rfind("Left", 0) == 0)
      twin_name = "Right" + twin_name.substr(4);
    else if (twin_name.rfind("Right", 0) == 0)
      twin_name = "Left" + twin_name.substr(5);
    const Joint& twin = skeleton.joints[skeleton.find(twin_name)];
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const ChannelType type = joint.channels[c];
      const bool negate = type == ChannelType::kXposition || type == ChannelType::kYrotation ||
                          type == ChannelType::kZrotation;
      mirrored.channels.col(joint.first_channel + static_cast<int>(c)) =
          (negate ? -1.0 : 1.0) * motion.channels.col(twin.first_channel + static_cast<int>(c));
    }
  }
  check_same(take_features(mirrored, Side::kLeft), take_features(motion, Side::kRight));
}

}  // namespace
}  // namespace motiondb
