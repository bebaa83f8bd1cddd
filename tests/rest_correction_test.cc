#include "motiondb/rest_correction.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/eval/finger_evaluation.h"
#include "motiondb/kinematics.h"
#include "motiondb/synthesis.h"
#include "test_util.h"

namespace motiondb {
namespace {

constexpr double kDeg = M_PI / 180.0;

// One synthetic hand: joint 0 the root, joint 1 the wrist, then each finger chain. A chain is
// given by its offsets: offsets[0] from the wrist to the chain's first joint, offsets[i] from
// joint i - 1 to joint i; with `end_site`, the last offset is an End Site's instead of a joint's.
struct Hand {
  Skeleton skeleton;
  ArmRig arm;
};

struct ChainOffsets {
  Finger finger = Finger::kIndex;
  std::vector<Eigen::Vector3d> offsets;
  bool end_site = true;
};

Hand make_hand(const std::vector<ChainOffsets>& chains) {
  Hand hand;
  Joint root;
  root.name = "root";
  hand.skeleton.joints.push_back(root);
  Joint wrist;
  wrist.name = "wrist";
  wrist.parent = 0;
  wrist.offset = Eigen::Vector3d(-50, 140, 0);
  hand.skeleton.joints.push_back(wrist);
  hand.arm.wrist = 1;
  for (const ChainOffsets& chain : chains) {
    int parent = 1;
    for (size_t k = 0; k < chain.offsets.size(); ++k) {
      Joint joint;
      joint.name = std::string(finger_name(chain.finger)) + std::to_string(k);
      joint.parent = parent;
      joint.offset = chain.offsets[k];
      joint.end_site = chain.end_site && k + 1 == chain.offsets.size();
      parent = hand.skeleton.num_joints();
      hand.skeleton.joints.push_back(joint);
      if (!joint.end_site) hand.arm.fingers[static_cast<int>(chain.finger)].push_back(parent);
    }
  }
  return hand;
}

// Pairs joint k of a's fingers with joint k of b's (the same chain shapes).
std::vector<FingerJointPair> pair_in_order(const Hand& query, const Hand& source) {
  const std::vector<int> q = query.arm.finger_joints();
  const std::vector<int> s = source.arm.finger_joints();
  std::vector<FingerJointPair> pairs;
  for (size_t k = 0; k < q.size(); ++k) {
    FingerJointPair pair;
    pair.query_joint = q[k];
    pair.source_joint = k < s.size() ? s[k] : -1;
    pairs.push_back(pair);
  }
  return pairs;
}

Eigen::Vector3d turned(const Eigen::Vector3d& v, double degrees, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(degrees * kDeg, axis.normalized()) * v;
}

// Rig A: a right hand, fingers along -X, thumb towards +Z. Rig B: the same first offsets
// (knuckle positions), every later bone bent by known angles (index curled 15, 30, 45 degrees about
// Z, thumb swung 25 degrees about Y and 10 about X per bone) and `scale` times as long.
Hand rig_a() {
  return make_hand({{Finger::kThumb, {{-3, 0, 3}, {-2, 0, 2}, {-2, 0, 2}, {-1.5, 0, 1.5}}},
                    {Finger::kIndex, {{-8, 0, 1}, {-3, 0, 0}, {-3, 0, 0}, {-2, 0, 0}}}});
}

Hand rig_b(double scale) {
  const Hand a = rig_a();
  std::vector<ChainOffsets> chains(2);
  chains[0].finger = Finger::kThumb;
  chains[1].finger = Finger::kIndex;
  const std::vector<int> thumb = {2, 3, 4, 5}, index = {6, 7, 8, 9};
  for (size_t k = 0; k < 4; ++k) {
    Eigen::Vector3d t = a.skeleton.joints[thumb[k]].offset;
    Eigen::Vector3d i = a.skeleton.joints[index[k]].offset;
    if (k > 0) {
      t = scale * turned(turned(t, 25.0 * static_cast<double>(k), Eigen::Vector3d::UnitY()),
                         10.0 * static_cast<double>(k), Eigen::Vector3d::UnitX());
      i = scale * turned(i, 15.0 * static_cast<double>(k), Eigen::Vector3d::UnitZ());
    }
    chains[0].offsets.push_back(t);
    chains[1].offsets.push_back(i);
  }
  return make_hand(chains);
}

// Wrist-relative positions of every joint under local rotations `local` (per finger joint, in
// finger_joints() order; other joints at rest); positions of joints outside the hand are zero.
std::vector<Eigen::Vector3d> hand_positions(const Hand& hand,
                                            const std::vector<Eigen::Quaterniond>& local) {
  const std::vector<int> fingers = hand.arm.finger_joints();
  std::vector<Eigen::Quaterniond> global(hand.skeleton.joints.size(),
                                         Eigen::Quaterniond::Identity());
  std::vector<Eigen::Vector3d> position(hand.skeleton.joints.size(), Eigen::Vector3d::Zero());
  for (int j = 2; j < hand.skeleton.num_joints(); ++j) {
    const Joint& joint = hand.skeleton.joints[j];
    position[j] = position[joint.parent] + global[joint.parent] * joint.offset;
    Eigen::Quaterniond own = Eigen::Quaterniond::Identity();
    for (size_t k = 0; k < fingers.size(); ++k) {
      if (fingers[k] == j) own = local[k];
    }
    global[j] = global[joint.parent] * own;
  }
  return position;
}

std::vector<Eigen::Quaterniond> random_pose(size_t joints, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> angle(-70, 70), axis(-1, 1);
  std::vector<Eigen::Quaterniond> pose;
  for (size_t k = 0; k < joints; ++k) {
    const Eigen::Vector3d a(axis(random), axis(random), axis(random));
    pose.emplace_back(Eigen::AngleAxisd(angle(random) * kDeg, a.normalized()));
  }
  return pose;
}

std::vector<Eigen::Quaterniond> carried(const std::vector<Eigen::Quaterniond>& pose,
                                        const std::vector<RestCorrection>& rest,
                                        const Eigen::Matrix3d& t) {
  std::vector<Eigen::Quaterniond> out;
  for (size_t k = 0; k < pose.size(); ++k) {
    const Eigen::Quaterniond q(Eigen::Matrix3d(t * pose[k].toRotationMatrix() * t.inverse()));
    out.push_back(rest[k].apply(q));
  }
  return out;
}

TEST_CASE("minimal_rotation turns one direction onto another, identity when parallel",
          "[rest_correction]") {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY();
  const std::optional<Eigen::Quaterniond> quarter = minimal_rotation(2 * x, 5 * y);
  REQUIRE(quarter);
  CHECK((*quarter * x - y).norm() < 1e-12);
  CHECK(std::abs(quarter->angularDistance(Eigen::Quaterniond::Identity()) - M_PI / 2) < 1e-12);
  // The smallest: its axis is perpendicular to both.
  CHECK(std::abs(quarter->vec().normalized().dot(Eigen::Vector3d::UnitZ()) - 1) < 1e-12);
  const std::optional<Eigen::Quaterniond> same = minimal_rotation(x, 3 * x);
  REQUIRE(same);
  CHECK(same->coeffs() == Eigen::Quaterniond::Identity().coeffs());
  CHECK_FALSE(minimal_rotation(x, -x));
  CHECK_FALSE(minimal_rotation(x, Eigen::Vector3d::Zero()));
  CHECK_FALSE(minimal_rotation(Eigen::Vector3d::Zero(), y));
  const Eigen::Vector3d a(1, 2, -0.5), b(-0.3, 0.2, 1.1);
  const std::optional<Eigen::Quaterniond> general = minimal_rotation(a, b);
  REQUIRE(general);
  CHECK((*general * a.normalized() - b.normalized()).norm() < 1e-12);
}

TEST_CASE("rest_bone is the offset to the chain's next joint, else to the End Site",
          "[rest_correction]") {
  const Hand a = rig_a();
  // Index chain: joints 6, 7, 8 and End Site 9.
  CHECK(rest_bone(a.skeleton, a.arm, 6) == Eigen::Vector3d(-3, 0, 0));
  CHECK(rest_bone(a.skeleton, a.arm, 8) == Eigen::Vector3d(-2, 0, 0));
  CHECK(rest_bone(a.skeleton, a.arm, -1) == Eigen::Vector3d::Zero());
  const Hand no_end = make_hand({{Finger::kIndex, {{-8, 0, 1}, {-3, 0, 0}}, false}});
  CHECK(rest_bone(no_end.skeleton, no_end.arm, 3) == Eigen::Vector3d::Zero());
}

TEST_CASE("same_rest_geometry compares parents, offsets and axes", "[rest_correction]") {
  const Hand a = rig_a();
  Hand renamed = rig_a();
  renamed.skeleton.joints[3].name = "other";
  CHECK(same_rest_geometry(a.skeleton, renamed.skeleton));
  CHECK_FALSE(same_rest_geometry(a.skeleton, rig_b(1.0).skeleton));
  Hand moved = rig_a();
  moved.skeleton.joints[4].offset.x() += 1e-12;
  CHECK_FALSE(same_rest_geometry(a.skeleton, moved.skeleton));
}

TEST_CASE("rest_corrections: a pose of rig A carried to a rig with bent rest bones points the same",
          "[rest_correction]") {
  const Hand a = rig_a();
  const Hand b = rig_b(1.2);
  const std::vector<FingerJointPair> pairs = pair_in_order(b, a);
  const Eigen::Matrix3d t = Eigen::Matrix3d::Identity();
  const std::vector<RestCorrection> rest =
      rest_corrections(b.skeleton, b.arm, a.skeleton, a.arm, pairs, t);
  REQUIRE(rest.size() == 6);
  CHECK_FALSE(rest[1].identity);
  // The angles corrected: the index's bones are bent 15, 30 and 45 degrees.
  const std::vector<double> angles =
      rest_bone_angles(b.skeleton, b.arm, a.skeleton, a.arm, pairs, t);
  CHECK(std::abs(angles[3] - 15) < 1e-9);
  CHECK(std::abs(angles[4] - 30) < 1e-9);
  CHECK(std::abs(angles[5] - 45) < 1e-9);
  for (unsigned seed : {1u, 2u, 3u}) {
    const std::vector<Eigen::Quaterniond> pose = random_pose(6, seed);
    const std::vector<Eigen::Vector3d> pa = hand_positions(a, pose);
    const std::vector<Eigen::Vector3d> pb = hand_positions(b, carried(pose, rest, t));
    const std::vector<Eigen::Vector3d> plain = hand_positions(b, pose);
    double worst = 0, uncorrected = 0;
    // Knuckles (the first joint of each chain) sit where the wrist's offsets put them; every
    // later joint and End Site relative to its knuckle scales with the bones.
    for (const auto& chain : std::vector<std::vector<int>>{{2, 3, 4, 5}, {6, 7, 8, 9}}) {
      for (int j : chain) {
        const Eigen::Vector3d want = 1.2 * (pa[j] - pa[chain[0]]);
        worst = std::max(worst, (pb[j] - pb[chain[0]] - want).norm());
        uncorrected = std::max(uncorrected, (plain[j] - plain[chain[0]] - want).norm());
      }
    }
    CHECK(worst < 1e-9);
    CHECK(uncorrected > 0.5);  // without the correction the fingers point elsewhere
  }
}

TEST_CASE("rest_corrections are the identity for equal rigs, bit for bit", "[rest_correction]") {
  const Hand a = rig_a();
  const Hand copy = rig_a();
  // Whatever the alignment: the same rest geometry needs no correction, mirrored or not.
  const Eigen::Matrix3d mirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  const std::vector<RestCorrection> rest =
      rest_corrections(copy.skeleton, copy.arm, a.skeleton, a.arm, pair_in_order(copy, a), mirror);
  const Eigen::Quaterniond q = random_pose(1, 7)[0];
  for (const RestCorrection& c : rest) {
    CHECK(c.identity);
    const Eigen::Quaterniond out = c.apply(q);
    CHECK(std::memcmp(out.coeffs().data(), q.coeffs().data(), 4 * sizeof(double)) == 0);
  }
  // Different skeletons whose finger bones are parallel (same directions, other lengths and
  // knuckles) also give exact identities.
  const Hand longer =
      make_hand({{Finger::kThumb, {{-4, 0, 3}, {-4, 0, 4}, {-1, 0, 1}, {-3, 0, 3}}},
                 {Finger::kIndex, {{-9, 0, 1}, {-2, 0, 0}, {-5, 0, 0}, {-1, 0, 0}}}});
  for (const RestCorrection& c :
       rest_corrections(longer.skeleton, longer.arm, a.skeleton, a.arm, pair_in_order(longer, a),
                        Eigen::Matrix3d::Identity())) {
    CHECK(c.identity);
  }
}

TEST_CASE("rest_corrections across mirrored hands", "[rest_correction]") {
  // The source is a left hand: rig B's bent hand reflected through the sagittal plane (x -> -x);
  // the query is rig A's right hand. T = the reflection.
  const Hand b = rig_b(1.0);
  Hand left = b;
  for (Joint& joint : left.skeleton.joints) joint.offset.x() = -joint.offset.x();
  const Eigen::Matrix3d t = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  const Hand a = rig_a();
  const std::vector<RestCorrection> rest =
      rest_corrections(a.skeleton, a.arm, left.skeleton, left.arm, pair_in_order(a, left), t);
  const std::vector<Eigen::Quaterniond> pose = random_pose(6, 11);
  const std::vector<Eigen::Vector3d> source = hand_positions(left, pose);
  const std::vector<Eigen::Vector3d> query = hand_positions(a, carried(pose, rest, t));
  double worst = 0;
  for (const auto& chain : std::vector<std::vector<int>>{{2, 3, 4, 5}, {6, 7, 8, 9}}) {
    for (size_t k = 0; k + 1 < chain.size(); ++k) {
      const Eigen::Vector3d want = t * (source[chain[k + 1]] - source[chain[k]]).normalized();
      worst = std::max(worst, ((query[chain[k + 1]] - query[chain[k]]).normalized() - want).norm());
    }
  }
  CHECK(worst < 1e-9);
}

TEST_CASE("rest_corrections: tips without a bone, antiparallel bones and unpaired joints",
          "[rest_correction]") {
  const Hand source =
      make_hand({{Finger::kIndex, {{-8, 0, 1}, {-3, 0, 0}, {-3, 0, 0}, {-2, 0, 0}}},
                 {Finger::kMiddle, {{-8, 0, 0}, {-3, 0, 0}, {-3, 0, 0}, {-2, 0, 0}}},
                 {Finger::kRing, {{-8, 0, -1}, {-3, 0, 0}, {-3, 0, 0}}, false}});
  // Index: bent, then a zero-length End Site. Middle: the second bone points back (antiparallel).
  // Ring: no End Site at all, and its first joint has no partner.
  const Hand query =
      make_hand({{Finger::kIndex, {{-8, 0, 1}, {-3, 1, 0}, {-3, 1.5, 0}, {0, 0, 0}}},
                 {Finger::kMiddle, {{-8, 0, 0}, {-3, 0.5, 0}, {3, 0, 0}, {-2, 0, 0}}},
                 {Finger::kRing, {{-8, 0, -1}, {-3, 0, 0.4}, {-3, 0, 0.8}}, false}});
  std::vector<FingerJointPair> pairs = pair_in_order(query, source);
  pairs[6].source_joint = -1;  // ring's first joint
  const std::vector<RestCorrection> rest = rest_corrections(
      query.skeleton, query.arm, source.skeleton, source.arm, pairs, Eigen::Matrix3d::Identity());
  REQUIRE(rest.size() == 9);
  // A joint's parent correction is its parent's own.
  CHECK(rest[1].parent.coeffs() == rest[0].joint.coeffs());
  CHECK(rest[0].parent.coeffs() == Eigen::Quaterniond::Identity().coeffs());
  // Index tip: zero-length End Site -> the parent's correction.
  CHECK_FALSE(rest[1].identity);
  CHECK(rest[2].joint.coeffs() == rest[2].parent.coeffs());
  // Middle's second joint points against the source's: the parent's correction.
  CHECK(rest[4].joint.coeffs() == rest[4].parent.coeffs());
  CHECK_FALSE(rest[4].identity);
  // Ring: the unpaired first joint passes the wrist's identity on, the last joint has no child.
  CHECK(rest[6].identity);
  CHECK_FALSE(rest[7].identity);
  CHECK(rest[7].parent.coeffs() == Eigen::Quaterniond::Identity().coeffs());
  const std::vector<double> angles = rest_bone_angles(
      query.skeleton, query.arm, source.skeleton, source.arm, pairs, Eigen::Matrix3d::Identity());
  CHECK(angles[2] < 0);
  CHECK(std::abs(angles[4] - 180) < 1e-9);
  CHECK(angles[6] < 0);
  CHECK(angles[8] < 0);
  CHECK(rest[8].joint.coeffs() == rest[7].joint.coeffs());
  // The corrections stay unit rotations and turn the query's rest bones onto the source's.
  for (size_t k : {0u, 1u, 3u, 5u}) {
    const Eigen::Vector3d from = rest_bone(query.skeleton, query.arm, pairs[k].query_joint);
    const Eigen::Vector3d to = rest_bone(source.skeleton, source.arm, pairs[k].source_joint);
    CHECK((rest[k].joint * from.normalized() - to.normalized()).norm() < 1e-12);
  }
}

// A BVH body whose right hand carries a thumb and an index finger of three joints each, with the
// offsets of `hand` (rig_a() / rig_b() layout: joints 2..5 thumb, 6..9 index), `frames` frames of
// zeros.
Motion body_with_hand(const Hand& hand, const std::string& name, int frames) {
  const std::string rot = "CHANNELS 3 Zrotation Yrotation Xrotation\n";
  auto offset = [&](int j) {
    const Eigen::Vector3d& o = hand.skeleton.joints[j].offset;
    char text[96];
    std::snprintf(text, sizeof text, "OFFSET %.17g %.17g %.17g\n", o.x(), o.y(), o.z());
    return std::string(text);
  };
  std::string text =
      "HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\n"
      "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      "JOINT Spine\n{\nOFFSET 0 20 0\n" +
      rot + "JOINT LeftArm\n{\nOFFSET 15 20 0\n" + rot + "JOINT LeftForeArm\n{\nOFFSET 28 0 0\n" +
      rot + "JOINT LeftHand\n{\nOFFSET 25 0 0\n" + rot + "End Site\n{\nOFFSET 8 0 0\n}\n}\n}\n}\n" +
      "JOINT RightArm\n{\nOFFSET -15 20 0\n" + rot + "JOINT RightForeArm\n{\nOFFSET -28 0 0\n" +
      rot + "JOINT RightHand\n{\nOFFSET -25 0 0\n" + rot;
  for (const auto& [base, first] :
       std::vector<std::pair<std::string, int>>{{"RightHandThumb", 2}, {"RightHandIndex", 6}}) {
    for (int k = 0; k < 3; ++k) {
      text += "JOINT " + base + std::to_string(k + 1) + "\n{\n" + offset(first + k) + rot;
    }
    text += "End Site\n{\n" + offset(first + 3) + "}\n}\n}\n}\n";
  }
  text += "}\n}\n}\n}\n}\nMOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.0333333\n";
  const int channels = 6 + 3 * 4 + 3 * 3 + 3 * 6;
  return motiondb::test::parse_at_rest(text, frames, channels, name);
}

// Wrist-relative direction of every finger bone (joint -> its chain's next joint or End Site) of
// the right hand in every frame, for local finger rotations per slot ([frame][slot]).
std::vector<std::vector<Eigen::Vector3d>> bone_directions(
    const Motion& motion, const HandRig& rig,
    const std::vector<std::vector<Eigen::Quaterniond>>& local) {
  const ArmRig& arm = rig.arm(Side::kRight);
  const std::vector<int> joints = arm.finger_joints();
  std::vector<std::vector<Eigen::Vector3d>> out;
  for (const std::vector<Eigen::Quaterniond>& frame : local) {
    std::vector<Eigen::Quaterniond> global(joints.size());
    std::vector<Eigen::Vector3d> bones;
    for (size_t k = 0; k < joints.size(); ++k) {
      const int parent = motion.skeleton.joints[joints[k]].parent;
      Eigen::Quaterniond up = Eigen::Quaterniond::Identity();
      for (size_t p = 0; p < k; ++p) {
        if (joints[p] == parent) up = global[p];
      }
      global[k] = up * frame[k];
      bones.push_back((global[k] * rest_bone(motion.skeleton, arm, joints[k])).normalized());
    }
    out.push_back(bones);
  }
  return out;
}

TEST_CASE("CandidateRotations carries a pose between rigs with bent rest fingers bone for bone",
          "[rest_correction][synthesis]") {
  const int frames = 12;
  Motion source = body_with_hand(rig_a(), "rig_a", frames);
  const Motion query = body_with_hand(rig_b(1.3), "rig_b", frames);
  const Result<HandRig> source_rig = find_hand_rig(source.skeleton);
  const Result<HandRig> query_rig = find_hand_rig(query.skeleton);
  REQUIRE(source_rig.ok());
  REQUIRE(query_rig.ok());
  std::mt19937 random(5);
  std::uniform_real_distribution<double> degrees(-40, 40);
  for (int j : source_rig.value().arm(Side::kRight).finger_joints()) {
    const Joint& joint = source.skeleton.joints[j];
    for (int c = 0; c < 3; ++c) {
      for (int f = 0; f < frames; ++f)
        source.channels(f, joint.first_channel + c) = degrees(random);
    }
  }
  const FingerSource stored{&source, &source_rig.value()};
  auto sources = [&](std::int64_t) -> Result<FingerSource> { return stored; };
  Segment segment;
  segment.hand = Side::kRight;
  segment.first_frame = 0;
  segment.last_frame = frames - 1;
  FingerCandidate candidate;
  candidate.take_id = 1;
  candidate.hand = Side::kRight;
  candidate.first_frame = 0;
  candidate.last_frame = frames - 1;
  const auto want =
      bone_directions(source, source_rig.value(), finger_rotations(source, source_rig.value())[1]);
  double corrected = 0, plain = 0;
  for (bool rest : {true, false}) {
    CandidateRotations carry(query, query_rig.value(), sources, 1.0, rest);
    const auto rotations = carry.rotations(segment, candidate);
    REQUIRE(rotations.ok());
    const auto got = bone_directions(query, query_rig.value(), rotations.value());
    REQUIRE(got.size() == want.size());
    double worst = 0;
    for (size_t f = 0; f < got.size(); ++f) {
      for (size_t k = 0; k < got[f].size(); ++k) {
        worst = std::max(worst, (got[f][k] - want[f][k]).norm());
      }
    }
    (rest ? corrected : plain) = worst;
  }
  CHECK(corrected < 1e-9);
  CHECK(plain > 0.1);
}

TEST_CASE("rest_corrections make the ZEGGS and GENEA rest finger bones point alike",
          "[rest_correction][realdata]") {
  const Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  const Result<Motion> genea = read_bvh(test::data_dir() / "genea2023_twh" / "sample1.bvh");
  REQUIRE(zeggs.ok());
  REQUIRE(genea.ok());
  const Result<HandRig> zr = find_hand_rig(zeggs.value().skeleton);
  const Result<HandRig> gr = find_hand_rig(genea.value().skeleton);
  REQUIRE(zr.ok());
  REQUIRE(gr.ok());
  const Skeleton& g = genea.value().skeleton;
  const Skeleton& z = zeggs.value().skeleton;
  for (Side side : {Side::kLeft, Side::kRight}) {
    const ArmRig& ga = gr.value().arm(side);
    const ArmRig& za = zr.value().arm(side);
    const std::vector<FingerJointPair> pairs = retarget_finger_joints(g, ga, z, za);
    const Eigen::Matrix3d t = Eigen::Matrix3d::Identity();
    const std::vector<double> before = rest_bone_angles(g, ga, z, za, pairs, t);
    const std::vector<RestCorrection> rest = rest_corrections(g, ga, z, za, pairs, t);
    double largest = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      largest = std::max(largest, before[k]);
      const Eigen::Vector3d from = rest_bone(g, ga, pairs[k].query_joint);
      if (before[k] < 0 || before[k] > 179) continue;
      const Eigen::Vector3d to = rest_bone(z, za, pairs[k].source_joint);
      CHECK((rest[k].joint * from.normalized() - to.normalized()).norm() < 1e-9);
    }
    CHECK(largest > 1);  // the two rest hands differ
  }
}

}  // namespace
}  // namespace motiondb
