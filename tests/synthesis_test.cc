#include "motiondb/synthesis.h"

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/hand_rig.h"
#include "motiondb/kinematics.h"
#include "motiondb/segmentation.h"
#include "test_util.h"

namespace motiondb {
namespace {

using Candidates = std::vector<FingerCandidate>;
using Matches = std::array<std::vector<QuerySegmentMatches>, 2>;

constexpr int kLeft = static_cast<int>(Side::kLeft);
constexpr int kRight = static_cast<int>(Side::kRight);

Side flip(Side side) { return side == Side::kLeft ? Side::kRight : Side::kLeft; }

HandRig rig_of(const Skeleton& skeleton) {
  Result<HandRig> rig = find_hand_rig(skeleton);
  REQUIRE(rig.ok());
  return rig.value();
}

// Takes by id, served to synthesize_fingers through its callback.
struct Takes {
  std::map<std::int64_t, std::pair<Motion, HandRig>> takes;

  void add(std::int64_t id, Motion motion) {
    HandRig rig = rig_of(motion.skeleton);
    takes[id] = {std::move(motion), std::move(rig)};
  }
  void add(std::int64_t id, Motion motion, HandRig rig) {
    takes[id] = {std::move(motion), std::move(rig)};
  }
  std::function<Result<FingerSource>(std::int64_t)> callback() const {
    return [this](std::int64_t id) -> Result<FingerSource> {
      const auto found = takes.find(id);
      if (found == takes.end()) {
        return Error(ErrorCode::kNotFound, "take " + std::to_string(id), "no such take");
      }
      return FingerSource{&found->second.first, &found->second.second};
    };
  }
};

FingerCandidate candidate(std::int64_t take, Side hand, int first, int last, double distance) {
  FingerCandidate c;
  c.take_id = take;
  c.hand = hand;
  c.first_frame = first;
  c.last_frame = last;
  c.distance = distance;
  return c;
}

QuerySegmentMatches segment(Side hand, int first, int last, Candidates candidates) {
  QuerySegmentMatches m;
  m.segment.hand = hand;
  m.segment.first_frame = first;
  m.segment.last_frame = last;
  m.candidates = std::move(candidates);
  return m;
}

int column_of(const Skeleton& skeleton, int joint, ChannelType type) {
  const Joint& j = skeleton.joints[joint];
  for (size_t c = 0; c < j.channels.size(); ++c) {
    if (j.channels[c] == type) return j.first_channel + static_cast<int>(c);
  }
  return -1;
}

// A motion of `frames` zero frames on the skeleton.
Motion still_motion(const Skeleton& skeleton, int frames, double frame_time) {
  Motion motion;
  motion.skeleton = skeleton;
  motion.frame_time = frame_time;
  motion.channels = ChannelMatrix::Zero(frames, skeleton.num_channels());
  return motion;
}

// Sets channel `type` of every finger joint of `side` to value(frame).
void set_fingers(Motion* motion, const HandRig& rig, Side side, ChannelType type,
                 const std::function<double(int)>& value) {
  for (int joint : rig.arm(side).finger_joints()) {
    const int column = column_of(motion->skeleton, joint, type);
    REQUIRE(column >= 0);
    for (int f = 0; f < motion->num_frames(); ++f) motion->channels(f, column) = value(f);
  }
}

// Geodesic angle between two rotations, accurate near zero (kinematics' rotation_angle uses acos,
// whose resolution there is about 1e-8 rad).
double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  Eigen::Vector4d qa = a.normalized().coeffs(), qb = b.normalized().coeffs();
  if (qa.dot(qb) < 0) qb = -qb;
  return 4.0 * std::atan2((qa - qb).norm(), (qa + qb).norm());
}

Eigen::Quaterniond local_rotation(const Motion& motion, int frame, int joint) {
  return joint_rotation(motion.skeleton.joints[joint], motion.channels.row(frame).data());
}

// Largest geodesic angle between consecutive frames' local rotations, over the given joints.
double largest_step(const Motion& motion, const std::vector<int>& joints) {
  double largest = 0;
  for (int joint : joints) {
    for (int f = 0; f + 1 < motion.num_frames(); ++f) {
      largest = std::max(largest, angle_between(local_rotation(motion, f, joint),
                                                local_rotation(motion, f + 1, joint)));
    }
  }
  return largest;
}

std::set<int> finger_set(const HandRig& rig) {
  std::set<int> out;
  for (int s = 0; s < 2; ++s) {
    for (int joint : rig.arms[s].finger_joints()) out.insert(joint);
  }
  return out;
}

// Named joints of a skeleton (End Sites excluded).
int named_joints(const Skeleton& skeleton) {
  int count = 0;
  for (const Joint& joint : skeleton.joints) count += joint.end_site ? 0 : 1;
  return count;
}

// Every channel of every joint named in `query` equals the query's, bit for bit.
void check_body_unchanged(const Motion& query, const Motion& out, const std::set<int>& fingers) {
  REQUIRE(out.num_frames() == query.num_frames());
  for (int j = 0; j < query.skeleton.num_joints(); ++j) {
    const Joint& joint = query.skeleton.joints[j];
    if (joint.end_site || joint.channels.empty() || fingers.count(j) > 0) continue;
    const int o = out.skeleton.find(joint.name);
    REQUIRE(o >= 0);
    const Joint& copy = out.skeleton.joints[o];
    REQUIRE(copy.channels == joint.channels);
    const int width = static_cast<int>(joint.channels.size());
    INFO(joint.name);
    CHECK((out.channels.middleCols(copy.first_channel, width).array() ==
           query.channels.middleCols(joint.first_channel, width).array())
              .all());
  }
}

// The Bandai layout built in code: every joint with 6 channels, hands ending in an End Site.
// T-pose offsets; or, with `collinear`, Bandai's own rest pose, where every bone lies on +-X (the
// posture is all in the rotation channels).
Skeleton bandai_like_skeleton(bool collinear = false) {
  Skeleton skeleton;
  skeleton.name = "bandai_like";
  skeleton.metres_per_unit = 0.01;
  int column = 0;
  const std::vector<ChannelType> six = {ChannelType::kXposition, ChannelType::kYposition,
                                        ChannelType::kZposition, ChannelType::kZrotation,
                                        ChannelType::kXrotation, ChannelType::kYrotation};
  auto add = [&](const std::string& name, int parent, Eigen::Vector3d offset) {
    Joint joint;
    joint.name = name;
    joint.parent = parent;
    joint.offset = offset;
    joint.channels = six;
    joint.first_channel = column;
    column += 6;
    skeleton.joints.push_back(joint);
    return skeleton.num_joints() - 1;
  };
  auto end_site = [&](int parent, Eigen::Vector3d offset) {
    Joint joint;
    joint.parent = parent;
    joint.offset = offset;
    joint.end_site = true;
    joint.first_channel = column;
    skeleton.joints.push_back(joint);
  };
  // Up the spine: +Y in a T-pose, +X in the collinear pose.
  auto up = [&](double length) {
    return collinear ? Eigen::Vector3d(length, 0, 0) : Eigen::Vector3d(0, length, 0);
  };
  const int root = add("joint_Root", -1, {0, 0, 0});
  const int hips = add("Hips", root, {0, 94, 0});
  const int spine = add("Spine", hips, up(16));
  const int chest = add("Chest", spine, up(9));
  const int neck = add("Neck", chest, up(16));
  end_site(add("Head", neck, up(6)), up(10));
  for (const std::string s : {"L", "R"}) {
    const double sign = s == "L" ? 1.0 : -1.0;
    const Eigen::Vector3d to_shoulder =
        collinear ? Eigen::Vector3d(13, 0, sign * 5) : Eigen::Vector3d(sign * 5, 13, 0);
    const int shoulder = add("Shoulder_" + s, chest, to_shoulder);
    const int upper = add("UpperArm_" + s, shoulder, {sign * 5, 0, 0});
    const int lower = add("LowerArm_" + s, upper, {sign * 24, 0, 0});
    end_site(add("Hand_" + s, lower, {sign * 22, 0, 0}), {0, 0, 0});
  }
  for (const std::string s : {"L", "R"}) {
    const double sign = s == "L" ? 1.0 : -1.0;
    const int upper = add("UpperLeg_" + s, hips, {sign * 9, -5, 0});
    const int lower = add("LowerLeg_" + s, upper, {0, -40, 0});
    end_site(add("Foot_" + s, lower, {0, -40, 0}), {0, -5, 10});
  }
  return skeleton;
}

// Root-relative direction from the wrist to a joint, frame 0.
Eigen::Vector3d direction_from_wrist(const Motion& motion, int wrist, int joint) {
  const PoseTrack poses = root_relative(forward_kinematics(motion));
  return (poses.position(0, joint) - poses.position(0, wrist)).normalized();
}

// ---------------------------------------------------------------------------------------------
// choose_candidates

TEST_CASE("choose_candidates picks the lower total cost path on a 3-segment example",
          "[synthesis]") {
  // Best matches alone (0, 0, 0) pay 4 + 4 at the seams; alternating (0, 1, 0) pays 1 + 1 + 1.
  const std::vector<std::vector<double>> match = {{0, 1}, {0, 1}, {0, 1}};
  Eigen::MatrixXd seam(2, 2);
  seam << 4, 1, 1, 4;
  const Result<CandidatePath> path = choose_candidates(match, {seam, seam}, 1.0);
  REQUIRE(path.ok());
  CHECK(path.value().chosen == std::vector<int>{0, 1, 0});
  CHECK(path.value().total_cost == Approx(3.0));

  const Result<CandidatePath> greedy = choose_candidates(match, {seam, seam}, 0.0);
  REQUIRE(greedy.ok());
  CHECK(greedy.value().chosen == std::vector<int>{0, 0, 0});
  CHECK(greedy.value().total_cost == 0.0);
}

TEST_CASE("choose_candidates prefers a worse match with a much better seam at high weight",
          "[synthesis]") {
  // Segment 1: candidate 0 matches best but its seams cost 5 on both sides; candidate 1 matches
  // worse (0.5) with seams of 0.
  const std::vector<std::vector<double>> match = {{0}, {0, 0.5}, {0}};
  Eigen::MatrixXd in(1, 2), out(2, 1);
  in << 5, 0;
  out << 5, 0;
  const Result<CandidatePath> low = choose_candidates(match, {in, out}, 0.01);
  const Result<CandidatePath> high = choose_candidates(match, {in, out}, 10.0);
  REQUIRE(low.ok());
  REQUIRE(high.ok());
  CHECK(low.value().chosen == std::vector<int>{0, 0, 0});
  CHECK(high.value().chosen == std::vector<int>{0, 1, 0});
  CHECK(high.value().total_cost == Approx(0.5));
}

TEST_CASE("choose_candidates equals brute force over all paths", "[synthesis][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 21u));
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> size(1, 4);
  std::uniform_real_distribution<double> value(0.0, 3.0);
  const int steps = size(rng);
  std::vector<std::vector<double>> match(steps);
  for (auto& costs : match) {
    costs.resize(size(rng));
    for (double& c : costs) c = value(rng);
  }
  std::vector<Eigen::MatrixXd> seams;
  for (int i = 0; i + 1 < steps; ++i) {
    Eigen::MatrixXd seam(match[i].size(), match[i + 1].size());
    for (Eigen::Index r = 0; r < seam.rows(); ++r) {
      for (Eigen::Index c = 0; c < seam.cols(); ++c) seam(r, c) = value(rng);
    }
    seams.push_back(seam);
  }
  const double weight = value(rng);
  double best = std::numeric_limits<double>::infinity();
  std::vector<int> index(steps, 0);
  while (true) {
    double cost = 0;
    for (int i = 0; i < steps; ++i) {
      cost += match[i][index[i]];
      if (i + 1 < steps) cost += weight * seams[i](index[i], index[i + 1]);
    }
    best = std::min(best, cost);
    int i = steps - 1;
    while (i >= 0 && ++index[i] == static_cast<int>(match[i].size())) index[i--] = 0;
    if (i < 0) break;
  }
  const Result<CandidatePath> path = choose_candidates(match, seams, weight);
  REQUIRE(path.ok());
  CHECK(path.value().total_cost == Approx(best).margin(1e-12));
  double recomputed = 0;
  for (int i = 0; i < steps; ++i) {
    recomputed += match[i][path.value().chosen[i]];
    if (i + 1 < steps) {
      recomputed += weight * seams[i](path.value().chosen[i], path.value().chosen[i + 1]);
    }
  }
  CHECK(recomputed == Approx(path.value().total_cost).margin(1e-12));
}

TEST_CASE("choose_candidates breaks ties towards the lower index and checks its input",
          "[synthesis]") {
  const Result<CandidatePath> tie =
      choose_candidates({{1, 1, 1}, {2, 2}}, {Eigen::MatrixXd::Zero(3, 2)}, 1.0);
  REQUIRE(tie.ok());
  CHECK(tie.value().chosen == std::vector<int>{0, 0});

  const Result<CandidatePath> none = choose_candidates({}, {}, 1.0);
  REQUIRE(none.ok());
  CHECK(none.value().chosen.empty());

  CHECK_FALSE(choose_candidates({{1}, {}}, {Eigen::MatrixXd::Zero(1, 0)}, 1.0).ok());
  CHECK_FALSE(choose_candidates({{1}, {1}}, {}, 1.0).ok());
  CHECK_FALSE(choose_candidates({{1}, {1}}, {Eigen::MatrixXd::Zero(2, 1)}, 1.0).ok());
  CHECK_FALSE(choose_candidates({{std::nan("")}}, {}, 1.0).ok());
  CHECK_FALSE(choose_candidates({{1}}, {}, -1.0).ok());
}

// ---------------------------------------------------------------------------------------------
// slerp_shortest

TEST_CASE("slerp_shortest gives midpoints, endpoints and the shorter arc", "[synthesis]") {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  const Eigen::Quaterniond b = a * Eigen::Quaterniond(Eigen::AngleAxisd(1.2, axis));
  const Eigen::Quaterniond mid = slerp_shortest(a, b, 0.5);
  CHECK(angle_between(mid, a * Eigen::Quaterniond(Eigen::AngleAxisd(0.6, axis))) < 1e-12);
  CHECK(angle_between(slerp_shortest(a, b, 0.0), a) < 1e-12);
  CHECK(angle_between(slerp_shortest(a, b, 1.0), b) < 1e-12);
  for (double t : {0.1, 0.25, 0.75, 0.9}) {
    CHECK(angle_between(a, slerp_shortest(a, b, t)) == Approx(1.2 * t).margin(1e-12));
  }

  // -b is the same rotation: the path must not go the long way round.
  Eigen::Quaterniond negated;
  negated.coeffs() = -b.coeffs();
  CHECK(angle_between(slerp_shortest(a, negated, 0.5), mid) < 1e-12);

  // A 300-degree rotation is reached the short way (60 degrees the other way).
  const Eigen::Quaterniond far(Eigen::AngleAxisd(5.0 * M_PI / 3.0, axis));
  const Eigen::Quaterniond half = slerp_shortest(Eigen::Quaterniond::Identity(), far, 0.5);
  CHECK(angle_between(Eigen::Quaterniond::Identity(), half) == Approx(M_PI / 6).margin(1e-12));

  // Nearly equal inputs stay finite and unit.
  const Eigen::Quaterniond near = a * Eigen::Quaterniond(Eigen::AngleAxisd(1e-13, axis));
  const Eigen::Quaterniond q = slerp_shortest(a, near, 0.5);
  CHECK(q.coeffs().allFinite());
  CHECK(q.norm() == Approx(1.0).margin(1e-15));
}

// ---------------------------------------------------------------------------------------------
// synthesize_fingers on synthetic takes

TEST_CASE("synthesize_fingers: time warp of a constant-speed rotation is exact", "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Motion source = still_motion(skeleton, 41, 1.0 / 30);
  set_fingers(&source, rig, Side::kRight, ChannelType::kZrotation, [](int f) { return 0.02 * f; });
  set_fingers(&source, rig, Side::kRight, ChannelType::kXrotation, [](int) { return 0.3; });
  Takes takes;
  takes.add(1, source);

  // 41 source frames onto 26 query frames: source frame 1.6 j at query frame j.
  const Motion query = still_motion(skeleton, 26, 1.0 / 30);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 25, {candidate(1, Side::kRight, 0, 40, 1)}));
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  double worst = 0;
  for (int joint : rig.arm(Side::kRight).finger_joints()) {
    const int z = column_of(skeleton, joint, ChannelType::kZrotation);
    const int y = column_of(skeleton, joint, ChannelType::kYrotation);
    const int x = column_of(skeleton, joint, ChannelType::kXrotation);
    for (int j = 0; j < 26; ++j) {
      worst = std::max(worst, std::abs(motion.channels(j, z) - 0.02 * 1.6 * j));
      worst = std::max(worst, std::abs(motion.channels(j, y)));
      worst = std::max(worst, std::abs(motion.channels(j, x) - 0.3));
    }
  }
  CHECK(worst < 1e-9);
  CHECK(out.value().report.chosen[kRight] == std::vector<int>{0});
}

// Re-centring (SynthesisOptions::anchor_weight ..., issue 13). The source turns every right
// finger joint about Z at 0.02 rad per frame over 41 frames: its mean pose is 0.4 rad.
Motion turning_source(const Skeleton& skeleton, const HandRig& rig) {
  Motion source = still_motion(skeleton, 41, 1.0 / 30);
  set_fingers(&source, rig, Side::kRight, ChannelType::kZrotation, [](int f) { return 0.02 * f; });
  return source;
}

double largest_z_error(const Motion& motion, const HandRig& rig,
                       const std::function<double(int)>& expected) {
  double worst = 0;
  for (int joint : rig.arm(Side::kRight).finger_joints()) {
    const int z = column_of(motion.skeleton, joint, ChannelType::kZrotation);
    for (int j = 0; j < motion.num_frames(); ++j) {
      worst = std::max(worst, std::abs(motion.channels(j, z) - expected(j)));
    }
  }
  return worst;
}

TEST_CASE("re-centring: full anchor weight and no motion hold the source take's mean pose",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Takes takes;
  takes.add(1, turning_source(skeleton, rig));
  const Motion query = still_motion(skeleton, 11, 1.0 / 30);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 10, {candidate(1, Side::kRight, 0, 10, 1)}));
  SynthesisOptions options = without_recentring();
  options.anchor_weight = 1;
  options.motion_gain = 0;
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), options);
  REQUIRE(out.ok());
  CHECK(largest_z_error(out.value().motion, rig, [](int) { return 0.4; }) < 1e-9);
  CHECK(out.value().report.motion_gain[kRight] == 0);

  // Half the weight: halfway (on the arc) between the segment's mean (0.1) and the anchor.
  options.anchor_weight = 0.5;
  const Result<SynthesisResult> half =
      synthesize_fingers(query, rig, matches, takes.callback(), options);
  REQUIRE(half.ok());
  CHECK(largest_z_error(half.value().motion, rig, [](int) { return 0.25; }) < 1e-9);
}

TEST_CASE("re-centring: motion_gain scales the motion about the segment's own mean",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Takes takes;
  takes.add(1, turning_source(skeleton, rig));
  const Motion query = still_motion(skeleton, 21, 1.0 / 30);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 20, {candidate(1, Side::kRight, 0, 20, 1)}));
  SynthesisOptions options = without_recentring();
  options.motion_gain = 2;
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), options);
  REQUIRE(out.ok());
  // Segment mean 0.2 rad; out(j) = 0.2 + 2 (0.02 j - 0.2).
  CHECK(largest_z_error(out.value().motion, rig, [](int j) { return 0.2 + 2 * (0.02 * j - 0.2); }) <
        1e-9);

  // Without re-centring the candidate plays as it is.
  const Result<SynthesisResult> plain =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(plain.ok());
  CHECK(largest_z_error(plain.value().motion, rig, [](int j) { return 0.02 * j; }) < 1e-12);
  CHECK(plain.value().report.motion_gain[kRight] == 1);
}

TEST_CASE("re-centring: match_speed chooses the gain that gives the sources' finger speed",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Takes takes;
  takes.add(1, turning_source(skeleton, rig));
  // The whole take onto 41 query frames: at gain 1 the output moves exactly as fast as the source.
  const Motion query = still_motion(skeleton, 41, 1.0 / 30);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 40, {candidate(1, Side::kRight, 0, 40, 1)}));
  for (const double wanted : {1.0, 0.5, 1.5}) {
    SynthesisOptions options = without_recentring();
    options.match_speed = wanted;
    const Result<SynthesisResult> out =
        synthesize_fingers(query, rig, matches, takes.callback(), options);
    REQUIRE(out.ok());
    CHECK(out.value().report.motion_gain[kRight] == Approx(wanted).epsilon(1e-6));
    CHECK(out.value().report.motion_gain[kLeft] == 1);  // no segments
  }
}

// FingerCandidate::source_frames, anchor_weight and as_captured (finger_plan.h's pieces).
TEST_CASE("synthesize_fingers plays source_frames frame by frame", "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Takes takes;
  takes.add(1, turning_source(skeleton, rig));  // 0.02 rad per frame over 41 frames
  // Query frames 0..10 play source frames 2j (twice the speed), then 20.5 at query frame 10.
  const Motion query = still_motion(skeleton, 11, 1.0 / 30);
  FingerCandidate c = candidate(1, Side::kRight, 0, 40, 1);
  for (int j = 0; j < 10; ++j) c.source_frames.push_back(2.0 * j);
  c.source_frames.push_back(20.5);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 10, {c}));
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  CHECK(largest_z_error(out.value().motion, rig,
                        [](int j) { return j < 10 ? 0.04 * j : 0.02 * 20.5; }) < 1e-9);

  // Two pieces, cut without a blend: the first along its path (to source frame 10), the second
  // time-warped.
  const Motion longer = still_motion(skeleton, 31, 1.0 / 30);
  FingerCandidate first = candidate(1, Side::kRight, 0, 40, 1);
  for (int j = 0; j <= 15; ++j) first.source_frames.push_back(j * 10.0 / 15);
  Matches two;
  two[kRight].push_back(segment(Side::kRight, 0, 15, {first}));
  two[kRight].push_back(segment(Side::kRight, 16, 30, {candidate(1, Side::kRight, 20, 34, 1)}));
  SynthesisOptions no_blend = without_recentring();
  no_blend.blend_seconds = 0;
  const Result<SynthesisResult> cut =
      synthesize_fingers(longer, rig, two, takes.callback(), no_blend);
  REQUIRE(cut.ok());
  CHECK(largest_z_error(cut.value().motion, rig, [](int j) {
          return j <= 15 ? 0.02 * j * 10.0 / 15 : 0.02 * (20 + (j - 16));
        }) < 1e-9);
}

TEST_CASE("a candidate's anchor_weight and as_captured override the synthesis options",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Takes takes;
  takes.add(1, turning_source(skeleton, rig));  // mean pose 0.4 rad
  const Motion query = still_motion(skeleton, 11, 1.0 / 30);
  SynthesisOptions options = without_recentring();
  options.anchor_weight = 1;  // every candidate held at the take's mean pose ...
  options.motion_gain = 0;
  FingerCandidate c = candidate(1, Side::kRight, 0, 10, 1);
  Matches held;
  held[kRight].push_back(segment(Side::kRight, 0, 10, {c}));
  const Result<SynthesisResult> mean =
      synthesize_fingers(query, rig, held, takes.callback(), options);
  REQUIRE(mean.ok());
  CHECK(largest_z_error(mean.value().motion, rig, [](int) { return 0.4; }) < 1e-9);

  // ... but this one leans on the anchor not at all and keeps its motion: as captured.
  c.anchor_weight = 0.0;
  c.as_captured = true;
  Matches captured;
  captured[kRight].push_back(segment(Side::kRight, 0, 10, {c}));
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, captured, takes.callback(), options);
  REQUIRE(out.ok());
  CHECK(largest_z_error(out.value().motion, rig, [](int j) { return 0.02 * j; }) < 1e-9);

  // Half its own weight, no gain: halfway between its segment mean (0.1) and the anchor (0.4).
  c.anchor_weight = 0.5;
  c.as_captured = false;
  Matches half;
  half[kRight].push_back(segment(Side::kRight, 0, 10, {c}));
  const Result<SynthesisResult> leaned =
      synthesize_fingers(query, rig, half, takes.callback(), options);
  REQUIRE(leaned.ok());
  CHECK(largest_z_error(leaned.value().motion, rig, [](int) { return 0.25; }) < 1e-9);
}

TEST_CASE("re-centring options are checked and the default is the recommended synthesis",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Takes takes;
  takes.add(1, turning_source(skeleton, rig));
  const Motion query = still_motion(skeleton, 11, 1.0 / 30);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 10, {candidate(1, Side::kRight, 0, 10, 1)}));
  auto refused = [&](const std::function<void(SynthesisOptions*)>& change, const char* field) {
    SynthesisOptions options = without_recentring();
    change(&options);
    const Result<SynthesisResult> out =
        synthesize_fingers(query, rig, matches, takes.callback(), options);
    REQUIRE_FALSE(out.ok());
    CHECK(out.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(out.error().to_string(), Catch::Contains(field));
  };
  refused([](SynthesisOptions* o) { o->anchor_weight = 1.5; }, "anchor_weight");
  refused([](SynthesisOptions* o) { o->anchor_confidence = -1; }, "anchor_confidence");
  refused([](SynthesisOptions* o) { o->pose_average = 0; }, "pose_average");
  refused([](SynthesisOptions* o) { o->motion_gain = -0.5; }, "motion_gain");
  refused([](SynthesisOptions* o) { o->match_speed = std::nan(""); }, "match_speed");

  // The default is the recommended synthesis; without_recentring changes re-centring alone.
  const SynthesisOptions recommended;
  const SynthesisOptions plain = without_recentring();
  CHECK(recommended.anchor_weight == 0.6);
  CHECK(recommended.match_speed == 1.0);
  CHECK(plain.anchor_weight == 0);
  CHECK(plain.anchor_confidence == 0);
  CHECK(plain.motion_gain == 1);
  CHECK(plain.match_speed == 0);
  CHECK(recommended.pose_average == plain.pose_average);
  CHECK(recommended.transition_weight == plain.transition_weight);
  CHECK(recommended.blend_seconds == plain.blend_seconds);
  CHECK(recommended.time_warp == plain.time_warp);
  CHECK(recommended.rest_correction == plain.rest_correction);
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), recommended);
  REQUIRE(out.ok());
}

TEST_CASE("synthesize_fingers warps a 120 fps source into a 30 fps query by duration",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  const double omega = 1.2;  // rad/s
  Motion source = still_motion(skeleton, 241, 1.0 / 120);
  set_fingers(&source, rig, Side::kLeft, ChannelType::kZrotation,
              [&](int f) { return omega * f / 120.0; });
  Takes takes;
  takes.add(7, source);

  // Source frames 0..120 (1 s at 120 fps) onto query frames 0..30 (1 s at 30 fps): the finger
  // turns at omega in query time too.
  const Motion query = still_motion(skeleton, 31, 1.0 / 30);
  Matches matches;
  matches[kLeft].push_back(segment(Side::kLeft, 0, 30, {candidate(7, Side::kLeft, 0, 120, 0)}));
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  double worst = 0;
  for (int joint : rig.arm(Side::kLeft).finger_joints()) {
    const int z = column_of(skeleton, joint, ChannelType::kZrotation);
    for (int j = 0; j <= 30; ++j) {
      worst = std::max(worst, std::abs(out.value().motion.channels(j, z) - omega * j / 30.0));
    }
  }
  CHECK(worst < 1e-9);
}

namespace {

// Take 1: 90 still frames whose right fingers are at 0 for frames 0..29, curled (0.8) for
// 30..59 and at 0 again for 60..89.
Takes curled_in_the_middle(const Skeleton& skeleton) {
  Motion source = still_motion(skeleton, 90, 1.0 / 30);
  set_fingers(&source, rig_of(skeleton), Side::kRight, ChannelType::kZrotation,
              [](int f) { return f >= 30 && f < 60 ? 0.8 : 0.0; });
  Takes takes;
  takes.add(1, std::move(source));
  return takes;
}

}  // namespace

TEST_CASE("synthesize_fingers: the seam cost steers the choice with transition_weight",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  const Takes takes = curled_in_the_middle(skeleton);
  const Motion query = still_motion(skeleton, 60, 1.0 / 30);
  // Middle segment: candidate 0 matches better (1 vs 2) but is curled, so both of its seams
  // jump; candidate 1 continues the neighbours' pose.
  Matches matches;
  matches[kRight] = {
      segment(Side::kRight, 0, 19, {candidate(1, Side::kRight, 0, 29, 1)}),
      segment(Side::kRight, 20, 39,
              {candidate(1, Side::kRight, 30, 59, 1), candidate(1, Side::kRight, 0, 29, 2)}),
      segment(Side::kRight, 40, 59, {candidate(1, Side::kRight, 60, 89, 1)})};
  SynthesisOptions options = without_recentring();
  options.transition_weight = 0.1;
  const Result<SynthesisResult> low =
      synthesize_fingers(query, rig, matches, takes.callback(), options);
  options.transition_weight = 1.0;
  const Result<SynthesisResult> high =
      synthesize_fingers(query, rig, matches, takes.callback(), options);
  REQUIRE(low.ok());
  REQUIRE(high.ok());
  CHECK(low.value().report.chosen[kRight] == std::vector<int>{0, 0, 0});
  CHECK(high.value().report.chosen[kRight] == std::vector<int>{0, 1, 0});
  CHECK(high.value().report.chosen[kLeft].empty());
  // Normalized: match costs by their median (1), seam costs by theirs (half of 15 joints * 0.8).
  CHECK(high.value().report.match_cost_scale[kRight] == Approx(1.0));
  CHECK(high.value().report.seam_cost_scale[kRight] == Approx(0.5 * 15 * 0.8));
  CHECK(high.value().report.total_cost == Approx(4.0));
  CHECK(low.value().report.total_cost == Approx(3.0 + 0.1 * 4));
}

TEST_CASE("synthesize_fingers: consensus_weight prefers the candidate the others agree with",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  const Takes takes = curled_in_the_middle(skeleton);
  const Motion query = still_motion(skeleton, 30, 1.0 / 30);
  // Candidate 0 matches best (distance 1) but is curled; 1 and 2 (distance 2) are flat, as each
  // other. Normalized match costs 0.5, 1, 1; disagreement (mean pose distance to the others, over
  // its median) 2, 1, 1. So candidate 0 wins while 0.5 + 2 w < 1 + w, i.e. w < 0.5.
  Matches matches;
  matches[kRight] = {
      segment(Side::kRight, 0, 29,
              {candidate(1, Side::kRight, 30, 59, 1), candidate(1, Side::kRight, 0, 29, 2),
               candidate(1, Side::kRight, 60, 89, 2)})};
  SynthesisOptions options = without_recentring();
  for (const auto& [weight, chosen] : {std::pair{0.0, 0}, {0.25, 0}, {1.0, 1}, {4.0, 1}}) {
    INFO("consensus_weight " << weight);
    options.consensus_weight = weight;
    const Result<SynthesisResult> result =
        synthesize_fingers(query, rig, matches, takes.callback(), options);
    REQUIRE(result.ok());
    CHECK(result.value().report.chosen[kRight] == std::vector<int>{chosen});
  }
  for (const double bad : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    options.consensus_weight = bad;
    const Result<SynthesisResult> result =
        synthesize_fingers(query, rig, matches, takes.callback(), options);
    REQUIRE_FALSE(result.ok());
    CHECK_THAT(result.error().what(), Catch::Matchers::Contains("consensus_weight"));
    const Status checked = options.validate();
    REQUIRE_FALSE(checked.ok());
    CHECK(checked.error().code() == ErrorCode::kInvalidInput);
  }
  options.consensus_weight = 0.5;
  CHECK(options.validate().ok());
  CHECK(SynthesisOptions{}.validate().ok());
}

TEST_CASE("synthesize_fingers: blending keeps seam steps within the sources' own steps",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  // Curl up over frames 0..29 (smoothstep), hold 1.0, uncurl over 70..99, hold 0, curl to 0.9
  // over 140..169, hold 0.9.
  auto ramp = [](double from, double to, double x) {
    x = std::clamp(x, 0.0, 1.0);
    return from + (to - from) * x * x * (3 - 2 * x);
  };
  auto curl = [&](int f) {
    if (f < 30) return ramp(0, 1, f / 29.0);
    if (f < 70) return 1.0;
    if (f < 100) return ramp(1, 0, (f - 70) / 29.0);
    if (f < 140) return 0.0;
    if (f < 170) return ramp(0, 0.9, (f - 140) / 29.0);
    return 0.9;
  };
  Motion source = still_motion(skeleton, 210, 1.0 / 30);
  set_fingers(&source, rig, Side::kRight, ChannelType::kZrotation, curl);
  Takes takes;
  takes.add(1, source);
  const std::vector<int> fingers = rig.arm(Side::kRight).finger_joints();
  const double source_step = largest_step(source, fingers);

  // Two segments of 35 frames each at the source's speed: the end of the first curl + its hold
  // at 1.0, then the hold at 0.9. The seam jumps by 0.1 rad per joint.
  const Motion query = still_motion(skeleton, 70, 1.0 / 30);
  Matches matches;
  matches[kRight] = {segment(Side::kRight, 0, 34, {candidate(1, Side::kRight, 20, 54, 0)}),
                     segment(Side::kRight, 35, 69, {candidate(1, Side::kRight, 175, 209, 0)})};
  SynthesisOptions options = without_recentring();
  options.blend_seconds = 0;
  const Result<SynthesisResult> cut =
      synthesize_fingers(query, rig, matches, takes.callback(), options);
  options.blend_seconds = 0.3;
  const Result<SynthesisResult> blended =
      synthesize_fingers(query, rig, matches, takes.callback(), options);
  REQUIRE(cut.ok());
  REQUIRE(blended.ok());
  INFO("largest step in the source " << source_step);
  CHECK(largest_step(cut.value().motion, fingers) > source_step);
  CHECK(largest_step(blended.value().motion, fingers) <= source_step);
  // Away from the seam the blend changes nothing.
  const int z = column_of(skeleton, fingers[0], ChannelType::kZrotation);
  CHECK(blended.value().motion.channels(10, z) == Approx(curl(30)).margin(1e-12));
  CHECK(blended.value().motion.channels(60, z) == Approx(0.9).margin(1e-12));
}

TEST_CASE("synthesize_fingers leaves body channels unchanged bit for bit", "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  const Motion query = test::random_motion(skeleton, 60, 11);
  Takes takes;
  takes.add(1, test::random_motion(skeleton, 80, 12));
  takes.add(2, test::random_motion(skeleton, 50, 13));
  Matches matches;
  for (Side side : {Side::kLeft, Side::kRight}) {
    matches[static_cast<int>(side)] = {
        segment(side, 0, 19, {candidate(1, side, 0, 30, 1), candidate(2, side, 5, 20, 2)}),
        segment(side, 20, 44, {candidate(2, side, 10, 49, 1), candidate(1, flip(side), 40, 60, 1)}),
        segment(side, 45, 59, {candidate(1, side, 60, 79, 3)})};
  }
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  CHECK(motion.skeleton.num_joints() == skeleton.num_joints());
  CHECK(motion.frame_time == query.frame_time);
  check_body_unchanged(query, motion, finger_set(rig));
  // The finger channels were replaced.
  const int column =
      column_of(skeleton, rig.arm(Side::kRight).fingers[1][0], ChannelType::kZrotation);
  CHECK_FALSE((motion.channels.col(column).array() == query.channels.col(column).array()).all());
  // And the written BVH reads back with the same counts.
  const Result<Motion> reparsed = parse_bvh(write_bvh(motion), "synthesized.bvh");
  REQUIRE(reparsed.ok());
  CHECK(reparsed.value().num_frames() == 60);
  CHECK(reparsed.value().skeleton.num_joints() == skeleton.num_joints());
}

TEST_CASE("synthesize_fingers mirrors a candidate from the other hand", "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Motion source = still_motion(skeleton, 10, 1.0 / 30);
  set_fingers(&source, rig, Side::kLeft, ChannelType::kZrotation, [](int) { return 0.5; });
  set_fingers(&source, rig, Side::kLeft, ChannelType::kYrotation, [](int) { return -0.25; });
  set_fingers(&source, rig, Side::kLeft, ChannelType::kXrotation, [](int) { return 0.2; });
  Takes takes;
  takes.add(3, source);
  const Motion query = still_motion(skeleton, 10, 1.0 / 30);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 9, {candidate(3, Side::kLeft, 0, 9, 0)}));
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  // The test skeleton is symmetric about x = 0: reflecting x -> -x turns Rz(a) Ry(b) Rx(c) into
  // Rz(-a) Ry(-b) Rx(c).
  for (int joint : rig.arm(Side::kRight).finger_joints()) {
    const Eigen::Quaterniond expected = Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitZ()) *
                                        Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitY()) *
                                        Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX());
    CHECK(angle_between(local_rotation(out.value().motion, 4, joint), expected) < 1e-9);
  }
}

TEST_CASE("synthesize_fingers keeps query finger joints without a source counterpart at rest",
          "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Motion source = still_motion(skeleton, 20, 1.0 / 30);
  set_fingers(&source, rig, Side::kRight, ChannelType::kZrotation, [](int) { return 0.4; });
  HandRig short_rig = rig;  // the source's chains stop after two joints
  for (auto& chain : short_rig.arms[kRight].fingers) chain.resize(2);
  Takes takes;
  takes.add(1, source, short_rig);
  const Motion query = test::random_motion(skeleton, 20, 5);
  Matches matches;
  matches[kRight].push_back(segment(Side::kRight, 0, 19, {candidate(1, Side::kRight, 0, 19, 0)}));
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  // Joints pair by phalanx (finger_retarget.h): the truncated source fingers are proximal,
  // middle (the thumb: proximal, distal), so the query's distal joint (the thumb's metacarpal)
  // has no counterpart.
  const Eigen::Quaterniond bent(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  for (int f = 0; f < kNumFingers; ++f) {
    const std::vector<int>& chain = rig.arm(Side::kRight).fingers[f];
    REQUIRE(chain.size() == 3);
    const size_t still = f == static_cast<int>(Finger::kThumb) ? 0 : 2;
    for (size_t k = 0; k < 3; ++k) {
      const Eigen::Quaterniond expected = k == still ? Eigen::Quaterniond::Identity() : bent;
      CHECK(angle_between(local_rotation(out.value().motion, 7, chain[k]), expected) < 1e-9);
    }
  }
  // The left hand had no segments: its fingers are the query's.
  for (int joint : rig.arm(Side::kLeft).finger_joints()) {
    CHECK(angle_between(local_rotation(out.value().motion, 7, joint),
                        local_rotation(query, 7, joint)) == 0.0);
  }
}

TEST_CASE("synthesize_fingers attaches finger chains to a finger-less skeleton", "[synthesis]") {
  const Skeleton bandai = bandai_like_skeleton();
  REQUIRE(bandai.validate("bandai_like").ok());
  const HandRig query_rig = rig_of(bandai);
  REQUIRE_FALSE(query_rig.has_fingers());
  REQUIRE(query_rig.arm(Side::kRight).has_arm());
  const Motion query = test::random_motion(bandai, 40, 3);

  const Skeleton source_skeleton = test::test_skeleton();
  Takes takes;
  takes.add(1, test::random_motion(source_skeleton, 90, 4));
  const HandRig& source_rig = takes.takes[1].second;

  // Right hand only: the left one is attached too, at rest, from the same take's left hand.
  Matches matches;
  matches[kRight] = {segment(Side::kRight, 0, 14, {candidate(1, Side::kRight, 0, 20, 0.5)}),
                     segment(Side::kRight, 15, 39, {candidate(1, Side::kRight, 40, 80, 0.7)})};
  const Result<SynthesisResult> out =
      synthesize_fingers(query, query_rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  const SynthesisResult& result = out.value();
  const Skeleton& skeleton = result.motion.skeleton;
  CHECK(result.report.attached[kLeft]);
  CHECK(result.report.attached[kRight]);
  REQUIRE(skeleton.validate("attached").ok());
  REQUIRE(result.motion.channels.cols() == skeleton.num_channels());

  // Two End Sites (under the hands) go; per hand 5 chains of 3 joints with an End Site each come.
  CHECK(skeleton.num_joints() == bandai.num_joints() - 2 + 2 * (15 + 5));
  CHECK(named_joints(skeleton) == named_joints(bandai) + 30);
  for (const std::string s : {"L", "R"}) {
    const int hand = skeleton.find("Hand_" + s);
    REQUIRE(hand >= 0);
    for (int child : skeleton.children(hand)) CHECK_FALSE(skeleton.joints[child].end_site);
    CHECK(skeleton.children(hand).size() == 5);
  }
  const int index1 = skeleton.find("RightHandIndex1");
  REQUIRE(index1 >= 0);
  CHECK(skeleton.joints[index1].parent == skeleton.find("Hand_R"));

  // The rig of the result names the new chains.
  const ArmRig& right = result.rig.arm(Side::kRight);
  CHECK(right.wrist == skeleton.find("Hand_R"));
  REQUIRE(right.fingers[1].size() == 3);
  CHECK(right.fingers[1][0] == index1);
  CHECK(result.rig.arm(Side::kLeft).finger_joints().size() == 15);

  // Offsets scaled by the forearm ratio (22 here against the test skeleton's 25), and the hand
  // still points along the forearm.
  const int source_index1 = source_skeleton.find("RightHandIndex1");
  CHECK(skeleton.joints[index1].offset.norm() ==
        Approx(source_skeleton.joints[source_index1].offset.norm() * 22.0 / 25.0));
  const PoseTrack rest = rest_pose(skeleton);
  const int middle3 = skeleton.find("RightHandMiddle3");
  const int wrist = skeleton.find("Hand_R");
  const int elbow = skeleton.find("LowerArm_R");
  const Eigen::Vector3d forearm = rest.position(0, wrist) - rest.position(0, elbow);
  const Eigen::Vector3d hand = rest.position(0, middle3) - rest.position(0, wrist);
  CHECK(hand.normalized().dot(forearm.normalized()) > 0.9);

  // Body unchanged; right fingers move; left fingers at rest.
  check_body_unchanged(query, result.motion, {});
  bool moves = false;
  for (int joint : right.finger_joints()) {
    const int z = column_of(skeleton, joint, ChannelType::kZrotation);
    moves |=
        result.motion.channels.col(z).maxCoeff() - result.motion.channels.col(z).minCoeff() > 0.1;
  }
  CHECK(moves);
  for (int joint : result.rig.arm(Side::kLeft).finger_joints()) {
    const Joint& j = skeleton.joints[joint];
    CHECK(result.motion.channels.middleCols(j.first_channel, 3).isZero(0.0));
  }

  // Same right-hand motion as the test skeleton's fingers: the two hands' rest frames agree.
  const int source_middle1 = source_skeleton.find("RightHandMiddle1");
  const Motion& source = takes.takes[1].first;
  CHECK(angle_between(local_rotation(result.motion, 0, skeleton.find("RightHandMiddle1")),
                      local_rotation(source, 0, source_middle1)) < 1e-9);
  (void)source_rig;

  // It writes and reads back as BVH with the same counts, and the rules find the fingers.
  const Result<Motion> reparsed = parse_bvh(write_bvh(result.motion), "attached.bvh");
  REQUIRE(reparsed.ok());
  CHECK(reparsed.value().skeleton.num_joints() == skeleton.num_joints());
  CHECK(reparsed.value().num_frames() == 40);
  const HandRig reparsed_rig = rig_of(reparsed.value().skeleton);
  CHECK(reparsed_rig.arm(Side::kLeft).finger_joints().size() == 15);
  CHECK(reparsed_rig.arm(Side::kRight).finger_joints().size() == 15);
}

TEST_CASE("synthesize_fingers gives attached joints unique names", "[synthesis]") {
  // The query already has a (non-finger) joint called RightHandThumb1, under its head.
  Skeleton bandai = bandai_like_skeleton();
  Joint extra;
  extra.name = "RightHandThumb1";
  extra.parent = bandai.find("Head");
  extra.offset = Eigen::Vector3d(0, 5, 0);
  extra.channels = {ChannelType::kZrotation, ChannelType::kXrotation, ChannelType::kYrotation};
  extra.first_channel = bandai.num_channels();
  bandai.joints.push_back(extra);
  REQUIRE(bandai.validate("bandai_like + extra").ok());
  const HandRig query_rig = rig_of(bandai);
  REQUIRE_FALSE(query_rig.arm(Side::kRight).has_fingers());
  const Motion query = test::random_motion(bandai, 20, 8);
  Takes takes;
  takes.add(1, test::random_motion(test::test_skeleton(), 30, 9));
  Matches matches;
  matches[kRight] = {segment(Side::kRight, 0, 19, {candidate(1, Side::kRight, 0, 29, 0)})};
  const Result<SynthesisResult> out =
      synthesize_fingers(query, query_rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  const Skeleton& skeleton = out.value().motion.skeleton;
  REQUIRE(skeleton.validate("attached").ok());
  const int renamed = skeleton.find("RightHandThumb1_2");
  REQUIRE(renamed >= 0);
  CHECK(skeleton.joints[renamed].parent == skeleton.find("Hand_R"));
  CHECK(out.value().rig.arm(Side::kRight).fingers[0].front() == renamed);
  CHECK(skeleton.joints[skeleton.find("RightHandThumb1")].parent == skeleton.find("Head"));
  check_body_unchanged(query, out.value().motion, {});
}

TEST_CASE("synthesize_fingers takes the hand's twist from the takes when the rest pose lacks it",
          "[synthesis]") {
  // Bandai's rest pose has every bone on +-X, so it cannot say which way the palm faces. Here the
  // query's right hand frame is turned by a half turn about the forearm against the source's (the
  // left one is not); both takes hold their hands in the same world orientation otherwise (the
  // source in its T-pose, the query with its arms along +-X). The attached fingers must then
  // point where the source's do.
  const Skeleton bandai = bandai_like_skeleton(/*collinear=*/true);
  const HandRig query_rig = rig_of(bandai);
  Motion query = still_motion(bandai, 12, 1.0 / 30);
  // Every joint of this skeleton has 6 channels: positions must equal the offsets.
  for (const Joint& joint : bandai.joints) {
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (is_rotation(joint.channels[c])) continue;
      query.channels.col(joint.first_channel + static_cast<int>(c))
          .setConstant(joint.offset[channel_axis(joint.channels[c])]);
    }
  }
  const int right_hand_x = column_of(bandai, bandai.find("Hand_R"), ChannelType::kXrotation);
  query.channels.col(right_hand_x).setConstant(M_PI);

  const Skeleton source_skeleton = test::test_skeleton();
  const HandRig source_rig = rig_of(source_skeleton);
  Motion source = still_motion(source_skeleton, 12, 1.0 / 30);
  for (const Joint& joint : source_skeleton.joints) {  // root position = its offset
    if (joint.parent < 0) {
      for (int axis = 0; axis < 3; ++axis)
        source.channels.col(axis).setConstant(joint.offset[axis]);
    }
  }
  for (Side side : {Side::kLeft, Side::kRight}) {
    set_fingers(&source, source_rig, side, ChannelType::kZrotation, [](int) { return 0.3; });
  }
  Takes takes;
  takes.add(1, source, source_rig);
  Matches matches;
  for (Side side : {Side::kLeft, Side::kRight}) {
    matches[static_cast<int>(side)] = {segment(side, 0, 11, {candidate(1, side, 0, 11, 0)})};
  }
  const Result<SynthesisResult> out =
      synthesize_fingers(query, query_rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  for (const std::string side : {"Left", "Right"}) {
    const std::string s = side == "Left" ? "L" : "R";
    INFO(side);
    for (const std::string finger : {"Thumb3", "Middle3"}) {
      const Eigen::Vector3d got = direction_from_wrist(
          motion, motion.skeleton.find("Hand_" + s), motion.skeleton.find(side + "Hand" + finger));
      const Eigen::Vector3d want =
          direction_from_wrist(source, source_skeleton.find(side + "Hand"),
                               source_skeleton.find(side + "Hand" + finger));
      INFO(finger << " got " << got.transpose() << " want " << want.transpose());
      CHECK(got.dot(want) > 1 - 1e-9);
    }
  }
}

TEST_CASE("synthesize_fingers rejects bad input with the place named", "[synthesis]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  Takes takes;
  takes.add(1, test::random_motion(skeleton, 30, 1));
  const Motion query = test::random_motion(skeleton, 40, 2);
  auto run = [&](const Matches& matches, const SynthesisOptions& options = {}) {
    return synthesize_fingers(query, rig, matches, takes.callback(), options);
  };
  const Candidates good = {candidate(1, Side::kRight, 0, 10, 1)};

  Matches overlapping;
  overlapping[kRight] = {segment(Side::kRight, 0, 20, good), segment(Side::kRight, 20, 39, good)};
  Result<SynthesisResult> out = run(overlapping);
  REQUIRE_FALSE(out.ok());
  CHECK(out.error().code() == ErrorCode::kInvalidInput);
  CHECK_THAT(out.error().to_string(), Catch::Contains("right hand, query segment 1"));

  Matches outside;
  outside[kLeft] = {segment(Side::kLeft, 0, 40, {candidate(1, Side::kLeft, 0, 10, 1)})};
  CHECK_FALSE(run(outside).ok());

  Matches wrong_hand;
  wrong_hand[kLeft] = {segment(Side::kRight, 0, 39, good)};
  CHECK_FALSE(run(wrong_hand).ok());

  Matches no_candidates;
  no_candidates[kRight] = {segment(Side::kRight, 0, 39, {})};
  CHECK_FALSE(run(no_candidates).ok());

  FingerCandidate short_path = candidate(1, Side::kRight, 0, 20, 1);
  short_path.source_frames = {0, 1, 2};
  Matches wrong_path;
  wrong_path[kRight] = {segment(Side::kRight, 0, 39, {short_path})};
  out = run(wrong_path);
  REQUIRE_FALSE(out.ok());
  CHECK_THAT(out.error().to_string(), Catch::Contains("3 source frames for a segment of 40"));

  FingerCandidate outside_path = candidate(1, Side::kRight, 0, 20, 1);
  outside_path.source_frames = {0, 25};
  Matches path_outside;
  path_outside[kRight] = {segment(Side::kRight, 0, 1, {outside_path})};
  out = run(path_outside);
  REQUIRE_FALSE(out.ok());
  CHECK_THAT(out.error().to_string(), Catch::Contains("source frame 25 lies outside"));

  FingerCandidate over_anchor = candidate(1, Side::kRight, 0, 20, 1);
  over_anchor.anchor_weight = 1.5;
  Matches bad_anchor;
  bad_anchor[kRight] = {segment(Side::kRight, 0, 39, {over_anchor})};
  out = run(bad_anchor);
  REQUIRE_FALSE(out.ok());
  CHECK_THAT(out.error().to_string(), Catch::Contains("anchor_weight must be in [0, 1]"));

  Matches past_take;
  past_take[kRight] = {segment(Side::kRight, 0, 39, {candidate(1, Side::kRight, 0, 30, 1)})};
  out = run(past_take);
  REQUIRE_FALSE(out.ok());
  CHECK_THAT(out.error().to_string(), Catch::Contains("candidate 0"));
  CHECK_THAT(out.error().to_string(), Catch::Contains("30 frames"));

  Matches negative;
  negative[kRight] = {segment(Side::kRight, 0, 39, {candidate(1, Side::kRight, 0, 10, -1)})};
  CHECK_FALSE(run(negative).ok());

  Matches unknown;
  unknown[kRight] = {segment(Side::kRight, 0, 39, {candidate(99, Side::kRight, 0, 10, 1)})};
  out = run(unknown);
  REQUIRE_FALSE(out.ok());
  CHECK(out.error().code() == ErrorCode::kNotFound);

  Matches fine;
  fine[kRight] = {segment(Side::kRight, 0, 39, good)};
  SynthesisOptions bad_options = without_recentring();
  bad_options.transition_weight = -1;
  CHECK_FALSE(run(fine, bad_options).ok());
  bad_options = {};
  bad_options.blend_seconds = std::nan("");
  CHECK_FALSE(run(fine, bad_options).ok());
  CHECK(run(fine).ok());

  Motion broken = query;
  broken.channels.resize(40, 3);
  CHECK_FALSE(synthesize_fingers(broken, rig, fine, takes.callback(), without_recentring()).ok());
  HandRig bad_rig = rig;
  bad_rig.arms[kRight].fingers[0].push_back(1000);
  CHECK_FALSE(
      synthesize_fingers(query, bad_rig, fine, takes.callback(), without_recentring()).ok());
}

// ---------------------------------------------------------------------------------------------
// Real captures

std::vector<Segment> segments_of(const Motion& motion, const HandRig& rig, Side side) {
  const PoseTrack poses = root_relative(forward_kinematics(motion));
  Result<HandTrack> track = extract_hand_track(motion, poses, rig, side);
  REQUIRE(track.ok());
  Result<std::vector<Segment>> segments = segment_hand(track.value(), SegmentationOptions{});
  REQUIRE(segments.ok());
  return segments.value();
}

Motion frames_of(const Motion& motion, int first, int count) {
  Motion out;
  out.skeleton = motion.skeleton;
  out.frame_time = motion.frame_time;
  out.channels = motion.channels.middleRows(first, count);
  return out;
}

// Hand-picked candidates: for query segment i, three source segments of the same phase (taken in
// turn, so consecutive query segments get different ones) with distances 1, 1.5, 2.
Matches pick_candidates(const std::array<std::vector<Segment>, 2>& query_segments,
                        const std::array<std::vector<Segment>, 2>& source_segments,
                        std::int64_t take) {
  Matches matches;
  for (int s = 0; s < 2; ++s) {
    for (size_t i = 0; i < query_segments[s].size(); ++i) {
      const Segment& q = query_segments[s][i];
      std::vector<const Segment*> same;
      for (const Segment& c : source_segments[s]) {
        if (c.phase == q.phase) same.push_back(&c);
      }
      if (same.empty()) {
        for (const Segment& c : source_segments[s]) same.push_back(&c);
      }
      Candidates candidates;
      for (size_t k = 0; k < 3 && k < same.size(); ++k) {
        const Segment& c = *same[(i * 3 + k * 7) % same.size()];
        candidates.push_back(candidate(take, c.hand, c.first_frame, c.last_frame,
                                       1.0 + 0.5 * static_cast<double>(k)));
      }
      QuerySegmentMatches m;
      m.segment = q;
      m.candidates = candidates;
      matches[s].push_back(m);
    }
  }
  return matches;
}

double channel_range(const Motion& motion, int column) {
  return motion.channels.col(column).maxCoeff() - motion.channels.col(column).minCoeff();
}

struct ZeggsCase {
  Motion source, query;
  HandRig rig;
  Matches matches;
};

ZeggsCase zeggs_case() {
  Result<Motion> take = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(take.ok());
  ZeggsCase z;
  const int frames = take.value().num_frames();
  const int split = frames * 7 / 10;
  z.source = frames_of(take.value(), 0, split);
  z.query = frames_of(take.value(), split, frames - split);
  z.rig = rig_of(z.source.skeleton);
  std::array<std::vector<Segment>, 2> query_segments, source_segments;
  for (Side side : {Side::kLeft, Side::kRight}) {
    query_segments[static_cast<int>(side)] = segments_of(z.query, z.rig, side);
    source_segments[static_cast<int>(side)] = segments_of(z.source, z.rig, side);
  }
  z.matches = pick_candidates(query_segments, source_segments, 1);
  return z;
}

TEST_CASE("synthesize_fingers on ZEGGS: first 70% as source, last 30% as query",
          "[synthesis][realdata]") {
  ZeggsCase z = zeggs_case();
  Takes takes;
  takes.add(1, z.source, z.rig);
  for (int s = 0; s < 2; ++s) REQUIRE(z.matches[s].size() >= 3);
  const Result<SynthesisResult> out =
      synthesize_fingers(z.query, z.rig, z.matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  check_body_unchanged(z.query, motion, finger_set(z.rig));
  for (int s = 0; s < 2; ++s) {
    CHECK(out.value().report.chosen[s].size() == z.matches[s].size());
    CHECK_FALSE(out.value().report.attached[s]);
  }

  // Finger channels are not constant: most moving source joints move in the output too.
  int moving_source = 0, moving_output = 0;
  for (int joint : finger_set(z.rig)) {
    const Joint& j = motion.skeleton.joints[joint];
    for (size_t c = 0; c < j.channels.size(); ++c) {
      const int column = j.first_channel + static_cast<int>(c);
      moving_source += channel_range(z.source, column) > 1.0 * M_PI / 180 ? 1 : 0;
      moving_output += channel_range(motion, column) > 1.0 * M_PI / 180 ? 1 : 0;
    }
  }
  INFO("moving finger channels: source " << moving_source << ", output " << moving_output);
  CHECK(moving_output > moving_source / 2);

  // No pops: the largest frame-to-frame finger step stays within twice the source's.
  const std::set<int> finger_joints = finger_set(z.rig);
  const std::vector<int> fingers(finger_joints.begin(), finger_joints.end());
  CHECK(largest_step(motion, fingers) <= 2.0 * largest_step(z.source, fingers));

  const std::string text = write_bvh(motion);
  const Result<Motion> reparsed = parse_bvh(text, "zeggs_synth.bvh");
  REQUIRE(reparsed.ok());
  CHECK(reparsed.value().num_frames() == z.query.num_frames());
  CHECK(reparsed.value().skeleton.num_joints() == z.query.skeleton.num_joints());
  CHECK((reparsed.value().channels - motion.channels).cwiseAbs().maxCoeff() < 1e-6);
}

TEST_CASE("synthesize_fingers on ZEGGS reproduces the take from its own frames",
          "[synthesis][realdata]") {
  // Source = the whole take; query = its last 30%; every query segment's only candidate is the
  // same frames of the source. Warps are then identities and both sides of every blend agree, so
  // the output's finger rotations are the original ones.
  Result<Motion> take = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(take.ok());
  const int frames = take.value().num_frames();
  const int split = frames * 7 / 10;
  const Motion query = frames_of(take.value(), split, frames - split);
  const HandRig rig = rig_of(query.skeleton);
  Takes takes;
  takes.add(5, take.value(), rig);
  Matches matches;
  for (Side side : {Side::kLeft, Side::kRight}) {
    for (const Segment& s : segments_of(query, rig, side)) {
      QuerySegmentMatches m;
      m.segment = s;
      m.candidates = {candidate(5, side, s.first_frame + split, s.last_frame + split, 0)};
      matches[static_cast<int>(side)].push_back(m);
    }
  }
  const Result<SynthesisResult> out =
      synthesize_fingers(query, rig, matches, takes.callback(), without_recentring());
  REQUIRE(out.ok());
  double worst = 0;
  for (int joint : finger_set(rig)) {
    for (int f = 0; f < query.num_frames(); ++f) {
      worst = std::max(worst, angle_between(local_rotation(out.value().motion, f, joint),
                                            local_rotation(query, f, joint)));
    }
  }
  CHECK(worst < 1e-9);
}

TEST_CASE("synthesize_fingers gives a Bandai take ZEGGS fingers", "[synthesis][realdata]") {
  Result<Motion> bandai =
      read_bvh(test::data_dir() / "bandai2_gestures" / "dataset-2_wave-right-hand_normal_001.bvh");
  REQUIRE(bandai.ok());
  Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(zeggs.ok());
  const HandRig query_rig = rig_of(bandai.value().skeleton);
  const HandRig source_rig = rig_of(zeggs.value().skeleton);
  Takes takes;
  takes.add(2, zeggs.value(), source_rig);
  std::array<std::vector<Segment>, 2> query_segments, source_segments;
  for (Side side : {Side::kLeft, Side::kRight}) {
    query_segments[static_cast<int>(side)] = segments_of(bandai.value(), query_rig, side);
    source_segments[static_cast<int>(side)] = segments_of(zeggs.value(), source_rig, side);
  }
  const Matches matches = pick_candidates(query_segments, source_segments, 2);
  const Result<SynthesisResult> out = synthesize_fingers(bandai.value(), query_rig, matches,
                                                         takes.callback(), without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  REQUIRE(motion.skeleton.validate("bandai + fingers").ok());
  CHECK(named_joints(motion.skeleton) == named_joints(bandai.value().skeleton) + 40);
  check_body_unchanged(bandai.value(), motion, {});
  int moving = 0;
  for (int joint : out.value().rig.arm(Side::kRight).finger_joints()) {
    const Joint& j = motion.skeleton.joints[joint];
    for (size_t c = 0; c < j.channels.size(); ++c) {
      moving += channel_range(motion, j.first_channel + static_cast<int>(c)) > 0.02 ? 1 : 0;
    }
  }
  CHECK(moving > 10);

  // The attached hand is about as long, relative to the forearm, as ZEGGS's.
  const PoseTrack rest = rest_pose(motion.skeleton);
  const ArmRig& arm = out.value().rig.arm(Side::kRight);
  const double forearm = (rest.position(0, arm.wrist) - rest.position(0, arm.elbow)).norm();
  const double hand =
      (rest.position(0, arm.fingers[2].back()) - rest.position(0, arm.wrist)).norm();
  const PoseTrack source_rest = rest_pose(zeggs.value().skeleton);
  const ArmRig& source_arm = source_rig.arm(Side::kRight);
  const double source_ratio =
      (source_rest.position(0, source_arm.fingers[2].back()) -
       source_rest.position(0, source_arm.wrist))
          .norm() /
      (source_rest.position(0, source_arm.wrist) - source_rest.position(0, source_arm.elbow))
          .norm();
  CHECK(hand / forearm == Approx(source_ratio).epsilon(1e-9));

  const Result<Motion> reparsed = parse_bvh(write_bvh(motion), "bandai_synth.bvh");
  REQUIRE(reparsed.ok());
  CHECK(reparsed.value().num_frames() == bandai.value().num_frames());
  CHECK(reparsed.value().skeleton.num_joints() == motion.skeleton.num_joints());
}

TEST_CASE("synthesize_fingers aligns ZEGGS hands to Bandai the same way for every Bandai take",
          "[synthesis][realdata]") {
  // Bandai's rest pose leaves the twist about the forearm to the takes' hanging hands; the choice
  // must not depend on which gesture the take shows.
  Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(zeggs.ok());
  const HandRig source_rig = rig_of(zeggs.value().skeleton);
  Takes takes;
  takes.add(2, zeggs.value(), source_rig);
  std::vector<Eigen::Vector3d> first_thumb[2];
  for (const char* file : {"bandai1_gestures/dataset-1_bow_angry_001.bvh",
                           "bandai1_gestures/dataset-1_guide_normal_001.bvh",
                           "bandai1_gestures/dataset-1_byebye_happy_001.bvh",
                           "bandai2_gestures/dataset-2_wave-left-hand_normal_001.bvh",
                           "bandai2_gestures/dataset-2_wave-right-hand_normal_001.bvh",
                           "bandai2_gestures/dataset-2_raise-up-both-hands_normal_001.bvh"}) {
    INFO(file);
    Result<Motion> bandai = read_bvh(test::data_dir() / file);
    REQUIRE(bandai.ok());
    const HandRig query_rig = rig_of(bandai.value().skeleton);
    Matches matches;
    for (Side side : {Side::kLeft, Side::kRight}) {
      const int n = bandai.value().num_frames();
      matches[static_cast<int>(side)] = {segment(side, 0, n - 1, {candidate(2, side, 0, 60, 0)})};
    }
    const Result<SynthesisResult> out = synthesize_fingers(bandai.value(), query_rig, matches,
                                                           takes.callback(), without_recentring());
    REQUIRE(out.ok());
    for (int s = 0; s < 2; ++s) {
      const int thumb = out.value().rig.arms[s].fingers[0].front();
      first_thumb[s].push_back(out.value().motion.skeleton.joints[thumb].offset.normalized());
    }
  }
  for (int s = 0; s < 2; ++s) {
    for (const Eigen::Vector3d& offset : first_thumb[s]) {
      CHECK(offset.dot(first_thumb[s].front()) > 1 - 1e-9);
    }
  }
}

// Hidden (run explicitly with '[.synthesis_speed]'): seconds of output motion per second of
// compute on the ZEGGS case. Timing is not asserted in the normal suite.
TEST_CASE("synthesize_fingers speed on ZEGGS", "[.synthesis_speed]") {
  ZeggsCase z = zeggs_case();
  Takes takes;
  takes.add(1, z.source, z.rig);
  const int repeats = 20;
  const auto start = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r) {
    const Result<SynthesisResult> out =
        synthesize_fingers(z.query, z.rig, z.matches, takes.callback(), without_recentring());
    REQUIRE(out.ok());
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / repeats;
  const double real_time = z.query.duration() / seconds;
  WARN("synthesis of " << z.query.duration() << " s of motion (" << z.matches[0].size() << " + "
                       << z.matches[1].size() << " segments, 3 candidates each) took "
                       << seconds * 1000 << " ms: " << real_time << "x real time");
  CHECK(real_time >= 100);

  // With attachment: a Bandai take given ZEGGS fingers (includes the hanging-hand statistics,
  // one forward kinematics pass over each take).
  Result<Motion> bandai =
      read_bvh(test::data_dir() / "bandai2_gestures" / "dataset-2_wave-right-hand_normal_001.bvh");
  REQUIRE(bandai.ok());
  const HandRig bandai_rig = rig_of(bandai.value().skeleton);
  Takes zeggs;
  zeggs.add(2, z.source, z.rig);
  Matches matches;
  for (Side side : {Side::kLeft, Side::kRight}) {
    for (const Segment& s : segments_of(bandai.value(), bandai_rig, side)) {
      QuerySegmentMatches m;
      m.segment = s;
      for (int k = 0; k < 3; ++k) {
        m.candidates.push_back(candidate(2, side, 100 * k, 100 * k + s.num_frames(), 1.0 + k));
      }
      matches[static_cast<int>(side)].push_back(m);
    }
  }
  const auto start_attach = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r) {
    const Result<SynthesisResult> out = synthesize_fingers(bandai.value(), bandai_rig, matches,
                                                           zeggs.callback(), without_recentring());
    REQUIRE(out.ok());
  }
  const double attach_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_attach).count() /
      repeats;
  WARN("attaching ZEGGS fingers to "
       << bandai.value().duration() << " s of Bandai motion took " << attach_seconds * 1000
       << " ms: " << bandai.value().duration() / attach_seconds << "x real time");
  CHECK(bandai.value().duration() / attach_seconds >= 100);
}

}  // namespace
}  // namespace motiondb
