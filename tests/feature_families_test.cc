// The context and wrist_pose feature families (features.h, doc/features.md): values on synthetic
// tracks where they are known, the per-take lateral orientation, the overlap weighting of the other
// hand's features, and describe_take filling them.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <utility>

#include "motiondb/features.h"
#include "test_util.h"

namespace motiondb {
namespace {

// A track whose joints all stand still: shoulder at `shoulder`, wrist at `wrist`, identity
// orientations, `frames` frames.
HandTrack still_track(Side side, const Eigen::Vector3d& shoulder, const Eigen::Vector3d& wrist,
                      double arm_length, int frames) {
  HandTrack track;
  track.side = side;
  track.frame_time = 1.0 / 30.0;
  track.arm_length = arm_length;
  for (int t = 0; t < frames; ++t) {
    track.shoulder.push_back(shoulder);
    track.elbow.push_back((shoulder + wrist) / 2);
    track.wrist.push_back(wrist);
    for (auto* q : {&track.shoulder_orientation, &track.elbow_orientation, &track.wrist_orientation,
                    &track.shoulder_local, &track.elbow_local, &track.wrist_local}) {
      q->push_back(Eigen::Quaterniond::Identity());
    }
  }
  return track;
}

// A track with every joint moving smoothly and the wrist turning, reproducible from the seed.
HandTrack moving_track(Side side, double lateral, int frames, int seed) {
  HandTrack track = still_track(side, {lateral, 1.4, 0.0}, {lateral, 0.9, 0.1}, 0.6, frames);
  for (int t = 0; t < frames; ++t) {
    const double s = 0.1 * t + seed;
    track.shoulder[t] += Eigen::Vector3d(0.01 * std::sin(s), 0.02 * std::cos(s), 0.01 * s);
    track.elbow[t] += Eigen::Vector3d(0.1 * std::sin(1.3 * s), 0.05 * std::cos(s), 0.1);
    track.wrist[t] += Eigen::Vector3d(0.3 * std::sin(0.7 * s), 0.4 * std::cos(0.9 * s),
                                      0.2 * std::sin(1.1 * s + 1));
    track.wrist_orientation[t] =
        Eigen::AngleAxisd(0.8 * std::sin(0.5 * s), Eigen::Vector3d(1, 2, 3).normalized()) *
        Eigen::AngleAxisd(0.4 * s, Eigen::Vector3d::UnitY());
    track.elbow_orientation[t] = Eigen::AngleAxisd(0.3 * s, Eigen::Vector3d::UnitX());
    track.wrist_local[t] = Eigen::AngleAxisd(0.2 * std::sin(s), Eigen::Vector3d::UnitZ());
  }
  return track;
}

// The same track with the whole body turned by 180 degrees about Y in the root-relative frame:
// x and z negated, every orientation turned too.
HandTrack turned(const HandTrack& track) {
  HandTrack out = track;
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()));
  for (auto* v : {&out.shoulder, &out.elbow, &out.wrist}) {
    for (Eigen::Vector3d& p : *v) p = Eigen::Vector3d(-p.x(), p.y(), -p.z());
  }
  for (auto* v : {&out.shoulder_orientation, &out.elbow_orientation, &out.wrist_orientation}) {
    for (Eigen::Quaterniond& q : *v) q = turn * q;
  }
  return out;
}

Segment frames(Side hand, int first, int last) {
  Segment s;
  s.hand = hand;
  s.first_frame = first;
  s.last_frame = last;
  return s;
}

TEST_CASE("feature_defs: 133 features in three families, extra_feature_defs the last 64",
          "[features][families]") {
  const std::vector<FeatureDef>& defs = feature_defs();
  REQUIRE(defs.size() == static_cast<size_t>(kNumAllFeatures));
  REQUIRE(kNumAllFeatures == 133);
  std::set<std::string> names;
  for (int i = 0; i < kNumAllFeatures; ++i) {
    INFO("feature " << i << " " << defs[i].name);
    CHECK(defs[i].index == i);
    CHECK_FALSE(defs[i].unit.empty());
    CHECK_FALSE(defs[i].definition.empty());
    names.insert(defs[i].name);
    if (i < kNumFeatures) {
      CHECK(defs[i].family == "paper69");
    } else if (i < kNumFeatures + kNumContextFeatures) {
      CHECK(defs[i].family == "context");
      CHECK(defs[i].name.rfind("ctx_", 0) == 0);
    } else {
      CHECK(defs[i].family == "wrist_pose");
      CHECK(defs[i].name.rfind("pose_", 0) == 0);
    }
  }
  CHECK(names.size() == defs.size());
  // The paper's 69 keep their names; spot checks of the new ones.
  CHECK(defs[0].name == "wrist_path_length");
  CHECK(defs[68].name == "exp_wrist_height_distance");
  CHECK(defs[69].name == "ctx_other_wrist_path_length");
  CHECK(defs[69 + 21].name == "ctx_other_wrist_mean_height");
  CHECK(defs[92].name == "ctx_self_wrist_path_length");
  CHECK(defs[98].name == "ctx_self_wrist_lateral_range");
  CHECK(defs[99].name == "ctx_other_window_wrist_path_length");
  CHECK(defs[105].name == "ctx_other_window_wrist_lateral_range");
  CHECK(defs[106].name == "pose_first_wrist_lateral");
  CHECK(defs[115].name == "pose_middle_wrist_lateral");
  CHECK(defs[132].name == "pose_last_wrist_rot_z1");

  const std::vector<FeatureDef>& extra = extra_feature_defs();
  REQUIRE(extra.size() == static_cast<size_t>(kNumExtraFeatures));
  for (int i = 0; i < kNumExtraFeatures; ++i) {
    CHECK(extra[i].index == kNumFeatures + i);
    CHECK(extra[i].name == defs[kNumFeatures + i].name);
    CHECK(extra[i].family == defs[kNumFeatures + i].family);
  }
}

TEST_CASE("take_lateral_sign puts the right shoulder at positive x", "[features][families]") {
  const HandTrack right = still_track(Side::kRight, {-0.2, 1.4, 0}, {-0.2, 0.8, 0}, 0.6, 5);
  const HandTrack left = still_track(Side::kLeft, {0.2, 1.4, 0}, {0.2, 0.8, 0}, 0.6, 5);
  CHECK(take_lateral_sign(&left, &right) == -1.0);
  const HandTrack right_turned = turned(right);
  const HandTrack left_turned = turned(left);
  CHECK(take_lateral_sign(&left_turned, &right_turned) == 1.0);
  // One arm only: the left shoulder decides, at negative x.
  CHECK(take_lateral_sign(&left, nullptr) == -1.0);
  CHECK(take_lateral_sign(&left_turned, nullptr) == 1.0);
  CHECK(take_lateral_sign(nullptr, &right_turned) == 1.0);
  CHECK(take_lateral_sign(nullptr, nullptr) == 1.0);
  // The mean over the take decides, not the first frame.
  HandTrack crossing = right_turned;
  crossing.shoulder[0].x() = -5.0;
  CHECK(take_lateral_sign(nullptr, &crossing) == -1.0);
}

TEST_CASE("hand_context of a still hand: zero path, displacement and ranges",
          "[features][families]") {
  // Wrist 0.4 below, 0.2 lateral of and 0.3 in front of the shoulder, arm length 2.
  const HandTrack track = still_track(Side::kRight, {1.0, 3.0, -1.0}, {1.2, 2.6, -0.7}, 2.0, 20);
  const Result<HandContextVector> c = hand_context(track, 3, 15, 1.0);
  REQUIRE(c.ok());
  CHECK(c.value()[0] == 0.0);           // path length
  CHECK(c.value()[1] == Approx(-0.2));  // mean height
  CHECK(c.value()[2] == Approx(0.1));   // mean lateral
  CHECK(c.value()[3] == Approx(0.15));  // mean forward
  CHECK(c.value()[4] == 0.0);           // displacement
  CHECK(c.value()[5] == 0.0);           // height range
  CHECK(c.value()[6] == 0.0);           // lateral range
  const Result<HandContextVector> flipped = hand_context(track, 3, 15, -1.0);
  REQUIRE(flipped.ok());
  CHECK(flipped.value()[1] == Approx(-0.2));  // height does not turn
  CHECK(flipped.value()[2] == Approx(-0.1));
  CHECK(flipped.value()[3] == Approx(-0.15));
  // Outside the track.
  CHECK(hand_context(track, 3, 20, 1.0).error().code() == ErrorCode::kInvalidInput);
  CHECK(hand_context(track, -1, 5, 1.0).error().code() == ErrorCode::kInvalidInput);
  CHECK(hand_context(track, 6, 5, 1.0).error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("hand_context of a hand moved by a known lateral offset", "[features][families]") {
  // Frames 0..10: the wrist moves linearly by +0.5 in x (arm length 1), then stays.
  HandTrack track = still_track(Side::kLeft, {0.0, 1.5, 0.0}, {0.1, 1.0, 0.2}, 1.0, 16);
  for (int t = 0; t < 16; ++t) track.wrist[t].x() += 0.05 * std::min(t, 10);
  const Result<HandContextVector> c = hand_context(track, 0, 10, 1.0);
  REQUIRE(c.ok());
  CHECK(c.value()[0] == Approx(0.5));   // path length
  CHECK(c.value()[1] == Approx(-0.5));  // mean height
  CHECK(c.value()[2] == Approx(0.35));  // mean lateral: 0.1 + mean of 0..0.5
  CHECK(c.value()[3] == Approx(0.2));
  CHECK(c.value()[4] == Approx(0.5));  // displacement
  CHECK(c.value()[5] == Approx(0.0).margin(1e-12));
  CHECK(c.value()[6] == Approx(0.5));  // lateral range
  // Over the still tail only: nothing moves.
  const HandContextVector tail = hand_context(track, 10, 15, 1.0).value();
  CHECK(tail[0] == Approx(0.0).margin(1e-12));
  CHECK(tail[2] == Approx(0.6));
  CHECK(tail[6] == Approx(0.0).margin(1e-12));
  // Moving there and back: path length 1, displacement 0.
  HandTrack back = still_track(Side::kLeft, {0.0, 1.5, 0.0}, {0.1, 1.0, 0.2}, 1.0, 21);
  for (int t = 0; t <= 20; ++t) back.wrist[t].x() += 0.05 * (t <= 10 ? t : 20 - t);
  const HandContextVector round_trip = hand_context(back, 0, 20, 1.0).value();
  CHECK(round_trip[0] == Approx(1.0));
  CHECK(round_trip[4] == Approx(0.0).margin(1e-12));
  CHECK(round_trip[6] == Approx(0.5));
}

TEST_CASE("hand_context replaces non-finite values by 0", "[features][families]") {
  HandTrack track = still_track(Side::kRight, {0, 1.5, 0}, {0, 1, 0}, 1.0, 5);
  track.wrist[2].x() = std::numeric_limits<double>::infinity();
  const HandContextVector c = hand_context(track, 0, 4, 1.0).value();
  for (int i = 0; i < kNumHandContextValues; ++i) CHECK(std::isfinite(c[i]));
  CHECK(c[1] == Approx(-0.5));  // the height stays finite and right
}

TEST_CASE("wrist_pose_features: shoulder-relative position and two rotation columns",
          "[features][families]") {
  HandTrack track = moving_track(Side::kRight, -0.2, 31, 3);
  const Segment segment = frames(Side::kRight, 4, 25);
  for (const double sign : {1.0, -1.0}) {
    INFO("sign " << sign);
    const Result<WristPoseFeatureVector> f = wrist_pose_features(track, segment, sign);
    REQUIRE(f.ok());
    int i = 0;
    for (const int frame : {4, 14, 25}) {
      const Eigen::Vector3d p = (track.wrist[frame] - track.shoulder[frame]) / track.arm_length;
      CHECK(f.value()[i] == Approx(sign * p.x()));
      CHECK(f.value()[i + 1] == Approx(p.y()));
      CHECK(f.value()[i + 2] == Approx(sign * p.z()));
      const Eigen::Vector3d c0 = f.value().segment<3>(i + 3);
      const Eigen::Vector3d c1 = f.value().segment<3>(i + 6);
      CHECK(c0.norm() == Approx(1.0));
      CHECK(c1.norm() == Approx(1.0));
      CHECK(c0.dot(c1) == Approx(0.0).margin(1e-12));
      const Eigen::Matrix3d r = track.wrist_orientation[frame].toRotationMatrix();
      CHECK(c0.y() == Approx(r(1, 0)));
      CHECK(c0.x() == Approx(sign * r(0, 0)));
      CHECK(c1.z() == Approx(sign * r(2, 1)));
      i += 9;
    }
  }
  // Identity orientation: columns (1, 0, 0) and (0, 1, 0); a quaternion and its negative agree
  // (continuous, unlike the quaternion itself).
  const HandTrack still = still_track(Side::kRight, {0, 1.5, 0}, {0, 1, 0}, 1.0, 3);
  const WristPoseFeatureVector id =
      wrist_pose_features(still, frames(Side::kRight, 0, 2), 1.0).value();
  CHECK(id.segment<6>(3) == (Eigen::Matrix<double, 6, 1>() << 1, 0, 0, 0, 1, 0).finished());
  HandTrack negated = track;
  for (Eigen::Quaterniond& q : negated.wrist_orientation) q.coeffs() *= -1.0;
  CHECK((wrist_pose_features(negated, segment, 1.0).value() -
         wrist_pose_features(track, segment, 1.0).value())
            .norm() == Approx(0.0).margin(1e-12));
  CHECK(wrist_pose_features(track, frames(Side::kRight, 4, 31), 1.0).error().code() ==
        ErrorCode::kInvalidInput);
  // Non-finite values become 0, the rest stays.
  HandTrack broken = track;
  broken.wrist[14].y() = std::numeric_limits<double>::quiet_NaN();
  const WristPoseFeatureVector repaired = wrist_pose_features(broken, segment, 1.0).value();
  CHECK(repaired[9 + 1] == 0.0);  // middle frame's height
  CHECK(repaired[9] == wrist_pose_features(track, segment, 1.0).value()[9]);
  CHECK(repaired.allFinite());
}

DescribedSegment described(Scheme scheme, Side hand, int first, int last, double value) {
  DescribedSegment d;
  d.scheme = scheme;
  d.segment = frames(hand, first, last);
  d.features.setConstant(-7.0);  // squares and exponentials: must not enter the mean
  d.features.head<kNumBaseFeatures>().setConstant(value);
  d.features[0] = 10 * value;
  return d;
}

TEST_CASE("overlap_weighted_base_features weights the other hand's segments by overlap",
          "[features][families]") {
  const std::vector<DescribedSegment> segments = {
      described(Scheme::kFivePhase, Side::kLeft, 0, 9, 1.0),
      described(Scheme::kFivePhase, Side::kLeft, 10, 19, 3.0),
      described(Scheme::kFivePhase, Side::kLeft, 20, 29, 8.0),
      described(Scheme::kTwoPhase, Side::kLeft, 0, 29, 100.0),   // other scheme
      described(Scheme::kFivePhase, Side::kRight, 0, 29, 50.0),  // other hand
  };
  // [5, 14]: 5 frames of each of the first two.
  BaseFeatureVector m =
      overlap_weighted_base_features(segments, Scheme::kFivePhase, Side::kLeft, 5, 14);
  CHECK(m[1] == Approx(2.0));
  CHECK(m[22] == Approx(2.0));
  CHECK(m[0] == Approx(20.0));
  // [8, 19]: 2 frames of the first, 10 of the second.
  m = overlap_weighted_base_features(segments, Scheme::kFivePhase, Side::kLeft, 8, 19);
  CHECK(m[5] == Approx((2 * 1.0 + 10 * 3.0) / 12));
  // One frame of the third.
  m = overlap_weighted_base_features(segments, Scheme::kFivePhase, Side::kLeft, 20, 20);
  CHECK(m[5] == Approx(8.0));
  // The other scheme and hand are read only when asked for.
  m = overlap_weighted_base_features(segments, Scheme::kTwoPhase, Side::kLeft, 8, 19);
  CHECK(m[5] == Approx(100.0));
  m = overlap_weighted_base_features(segments, Scheme::kFivePhase, Side::kRight, 8, 19);
  CHECK(m[5] == Approx(50.0));
  // Nothing overlaps: zeros.
  CHECK(overlap_weighted_base_features(segments, Scheme::kFivePhase, Side::kLeft, 30, 40).isZero());
  CHECK(overlap_weighted_base_features({}, Scheme::kFivePhase, Side::kLeft, 0, 5).isZero());
}

TEST_CASE("context_features: other hand's features, then this hand's and the other's context",
          "[features][families]") {
  const HandTrack right = moving_track(Side::kRight, -0.2, 40, 1);
  const HandTrack left = moving_track(Side::kLeft, 0.2, 40, 2);
  const Segment segment = frames(Side::kRight, 5, 30);
  BaseFeatureVector base;
  for (int i = 0; i < kNumBaseFeatures; ++i) base[i] = 0.5 * i;
  const Result<ContextFeatureVector> c = context_features(right, &left, segment, base, -1.0);
  REQUIRE(c.ok());
  const ContextFeatureVector cv = c.value();
  const HandContextVector self = hand_context(right, 5, 30, -1.0).value();
  const HandContextVector other = hand_context(left, 5, 30, -1.0).value();
  CHECK(cv.head<kNumBaseFeatures>() == base);
  CHECK(cv.segment<kNumHandContextValues>(kNumBaseFeatures) == self);
  CHECK(cv.tail<kNumHandContextValues>() == other);
  CHECK_FALSE(self.isApprox(other));
  // One arm: the other's values are zeros.
  const ContextFeatureVector alone =
      context_features(right, nullptr, segment, BaseFeatureVector::Zero(), -1.0).value();
  CHECK(alone.head<kNumBaseFeatures>().isZero());
  CHECK(alone.tail<kNumHandContextValues>().isZero());
  CHECK(alone.segment<kNumHandContextValues>(kNumBaseFeatures) == self);
  // Non-finite inputs become 0; a segment outside either track is refused.
  base[3] = std::nan("");
  CHECK(context_features(right, &left, segment, base, -1.0).value()[3] == 0.0);
  HandTrack short_left = left;
  for (auto* v : {&short_left.shoulder, &short_left.elbow, &short_left.wrist}) v->resize(20);
  CHECK(context_features(right, &short_left, segment, base, -1.0).error().code() ==
        ErrorCode::kInvalidInput);
  CHECK(context_features(right, &left, frames(Side::kRight, 5, 40), base, -1.0).error().code() ==
        ErrorCode::kInvalidInput);
}

TEST_CASE("a body turned by 180 degrees about Y gives the same extra features",
          "[features][families][property]") {
  const int seed = GENERATE(1, 2, 3);
  const HandTrack right = moving_track(Side::kRight, -0.2, 50, seed);
  const HandTrack left = moving_track(Side::kLeft, 0.2, 50, seed + 10);
  const HandTrack right2 = turned(right);
  const HandTrack left2 = turned(left);
  const double sign = take_lateral_sign(&left, &right);
  const double sign2 = take_lateral_sign(&left2, &right2);
  CHECK(sign == -sign2);
  const Segment segment = frames(Side::kRight, 7, 41);
  const auto close = [](const auto& a, const auto& b) {
    INFO("a " << a.transpose() << "\nb " << b.transpose());
    CHECK((a - b).norm() == Approx(0.0).margin(1e-10));
  };
  close(hand_context(left, 7, 41, sign).value(), hand_context(left2, 7, 41, sign2).value());
  close(wrist_pose_features(right, segment, sign).value(),
        wrist_pose_features(right2, segment, sign2).value());
  const BaseFeatureVector base = BaseFeatureVector::Constant(0.25);
  close(context_features(right, &left, segment, base, sign).value(),
        context_features(right2, &left2, segment, base, sign2).value());
  // The paper's 69 do not depend on the turn either.
  close(compute_features(right, segment).value(), compute_features(right2, segment).value());
  // Without the per-take orientation the wrist pose would differ.
  CHECK((wrist_pose_features(right, segment, 1.0).value() -
         wrist_pose_features(right2, segment, 1.0).value())
            .norm() > 0.1);
}

using test::arm_rig;

TEST_CASE("describe_take fills the extra features of every segment of both schemes",
          "[features][families]") {
  const Skeleton skeleton = test::test_skeleton();
  const Motion motion = test::random_motion(skeleton, 150, 5);
  const HandRig rig = arm_rig(skeleton);
  const std::vector<DescribedSegment> all =
      describe_take(motion, rig, SegmentationOptions()).value();
  REQUIRE_FALSE(all.empty());
  const PoseTrack poses = root_relative(forward_kinematics(motion));
  const HandTrack left = extract_hand_track(motion, poses, rig, Side::kLeft).value();
  const HandTrack right = extract_hand_track(motion, poses, rig, Side::kRight).value();
  const double sign = take_lateral_sign(&left, &right);
  CHECK(sign == -1.0);                 // the test skeleton's right arm is at -x
  std::set<std::pair<int, int>> seen;  // (scheme, hand)
  for (const DescribedSegment& s : all) {
    seen.insert({static_cast<int>(s.scheme), static_cast<int>(s.segment.hand)});
    const HandTrack& self = s.segment.hand == Side::kLeft ? left : right;
    const HandTrack& other = s.segment.hand == Side::kLeft ? right : left;
    const BaseFeatureVector other_base = overlap_weighted_base_features(
        all, s.scheme, other.side, s.segment.first_frame, s.segment.last_frame);
    CHECK_FALSE(other_base.isZero());
    ExtraFeatureVector expected;
    expected << context_features(self, &other, s.segment, other_base, sign).value(),
        wrist_pose_features(self, s.segment, sign).value();
    CHECK((s.extra - expected).norm() == 0.0);
  }
  CHECK(seen.size() == 4);

  // A rig with one arm: the other hand's part is zeros, the rest is filled.
  HandRig one_arm = rig;
  one_arm.arms[static_cast<int>(Side::kLeft)] = ArmRig();
  const std::vector<DescribedSegment> alone =
      describe_take(motion, one_arm, SegmentationOptions()).value();
  REQUIRE_FALSE(alone.empty());
  for (const DescribedSegment& s : alone) {
    CHECK(s.segment.hand == Side::kRight);
    CHECK(s.extra.head<kNumBaseFeatures>().isZero());
    CHECK(
        s.extra.segment<kNumHandContextValues>(kNumBaseFeatures + kNumHandContextValues).isZero());
    CHECK_FALSE(s.extra.segment<kNumHandContextValues>(kNumBaseFeatures).isZero());
    CHECK_FALSE(s.extra.tail<kNumWristPoseFeatures>().isZero());
  }
}

// The test skeleton with the spine's yaw outermost and the hips turning only about Y, so that
// adding pi to the spine's yaw turns the whole upper body by 180 degrees about the vertical
// through the root: a rig whose arms face the other way from its root's heading.
TEST_CASE("describe_take: an upper body facing the other way gives the same features",
          "[features][families]") {
  Skeleton skeleton = test::test_skeleton();
  const int spine = skeleton.find("Spine");
  skeleton.joints[spine].channels = {ChannelType::kYrotation, ChannelType::kZrotation,
                                     ChannelType::kXrotation};
  Motion motion = test::random_motion(skeleton, 150, 9);
  const Joint& hips = skeleton.joints[0];
  for (size_t c = 0; c < hips.channels.size(); ++c) {
    if (hips.channels[c] == ChannelType::kZrotation || hips.channels[c] == ChannelType::kXrotation)
      motion.channels.col(hips.first_channel + static_cast<int>(c)).setZero();
  }
  Motion flipped = motion;
  flipped.channels.col(skeleton.joints[spine].first_channel).array() += M_PI;
  const HandRig rig = arm_rig(skeleton);
  const std::vector<DescribedSegment> a = describe_take(motion, rig, SegmentationOptions()).value();
  const std::vector<DescribedSegment> b =
      describe_take(flipped, rig, SegmentationOptions()).value();
  REQUIRE(a.size() == b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    INFO("segment " << i);
    REQUIRE(a[i].segment.first_frame == b[i].segment.first_frame);
    REQUIRE(a[i].segment.last_frame == b[i].segment.last_frame);
    // Relative: derivative features reach 1e3 and differ by rounding in the last digits.
    CHECK((a[i].features - b[i].features).norm() <= 1e-9 * (1.0 + a[i].features.norm()));
    CHECK((a[i].extra - b[i].extra).norm() <= 1e-9 * (1.0 + a[i].extra.norm()));
  }
}

}  // namespace
}  // namespace motiondb
