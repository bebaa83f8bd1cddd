#include "motiondb/finger_retarget.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"
#include "motiondb/finger_motion.h"
#include "motiondb/hand_rig.h"
#include "motiondb/kinematics.h"
#include "motiondb/segmentation.h"
#include "motiondb/synthesis.h"
#include "test_util.h"

namespace motiondb {
namespace {

// One finger chain of a synthetic right hand: joint names from the hand outwards, and the End
// Site's length (0: the last joint is a zero-length tip, as ZEGGS's `...4`).
struct ChainSpec {
  std::vector<std::string> names;
  double end_length = 1.5;
};

// A BVH body (Hips > Spine > both arms) whose right hand carries the given chains (thumb first)
// and whose left hand ends in an End Site. Offsets: fingers along -X, 3 units per bone.
std::string hand_bvh(const std::vector<ChainSpec>& chains) {
  std::string text =
      "HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\n"
      "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      "JOINT Spine\n{\nOFFSET 0 20 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n";
  const std::string rot = "CHANNELS 3 Zrotation Yrotation Xrotation\n";
  text += "JOINT LeftArm\n{\nOFFSET 15 20 0\n" + rot + "JOINT LeftForeArm\n{\nOFFSET 28 0 0\n" +
          rot + "JOINT LeftHand\n{\nOFFSET 25 0 0\n" + rot +
          "End Site\n{\nOFFSET 8 0 0\n}\n}\n}\n}\n";
  text += "JOINT RightArm\n{\nOFFSET -15 20 0\n" + rot + "JOINT RightForeArm\n{\nOFFSET -28 0 0\n" +
          rot + "JOINT RightHand\n{\nOFFSET -25 0 0\n" + rot;
  for (size_t f = 0; f < chains.size(); ++f) {
    const ChainSpec& chain = chains[f];
    for (size_t k = 0; k < chain.names.size(); ++k) {
      const double z = k == 0 ? 3.0 - 1.5 * static_cast<double>(f) : 0.0;
      text += "JOINT " + chain.names[k] + "\n{\nOFFSET " + (k == 0 ? "-8" : "-3") + " 0 " +
              std::to_string(z) + "\n" + rot;
    }
    text += "End Site\n{\nOFFSET " + std::to_string(-chain.end_length) + " 0 0\n}\n";
    for (size_t k = 0; k < chain.names.size(); ++k) text += "}\n";
  }
  text += "}\n}\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n";
  return text;
}

// The body of hand_bvh with `frames` frames of zeros.
Motion hand_motion(const std::vector<ChainSpec>& chains, const std::string& name, int frames) {
  std::string text = hand_bvh(chains);
  int channels = 0;
  for (size_t at = text.find("CHANNELS "); at != std::string::npos;
       at = text.find("CHANNELS ", at + 1)) {
    channels += text[at + 9] - '0';
  }
  text.replace(text.find("Frames: 1"), 9, "Frames: " + std::to_string(frames));
  return motiondb::test::parse_at_rest(text, frames, channels, name);
}

ChainSpec numbered(const std::string& base, int first, int last, double end_length = 1.5) {
  ChainSpec spec;
  for (int k = first; k <= last; ++k) spec.names.push_back(base + std::to_string(k));
  spec.end_length = end_length;
  return spec;
}

// ZEGGS-like: every finger 1..4, the 4th a zero-length tip.
std::vector<ChainSpec> zeggs_like() {
  std::vector<ChainSpec> chains;
  for (const char* finger : {"Thumb", "Index", "Middle", "Ring", "Pinky"}) {
    chains.push_back(numbered(std::string("RightHand") + finger, 1, 4, 0.0));
  }
  return chains;
}

// GENEA-like: thumb0..3, the others 1..3, End Sites of real length.
std::vector<ChainSpec> genea_like() {
  std::vector<ChainSpec> chains = {numbered("b_r_thumb", 0, 3)};
  for (const char* finger : {"index", "middle", "ring", "pinky"}) {
    chains.push_back(numbered(std::string("b_r_") + finger, 1, 3));
  }
  return chains;
}

using test::rig_of;

std::vector<std::string> phalanx_names(const Skeleton& skeleton, const ArmRig& arm, Finger finger) {
  std::vector<std::string> out;
  for (Phalanx p : finger_phalanges(skeleton, arm, finger)) out.push_back(phalanx_name(p));
  return out;
}

using Names = std::vector<std::string>;

// query joint name -> source joint name ("" at rest), for one side.
std::map<std::string, std::string> pairing(const Skeleton& query, const HandRig& query_rig,
                                           const Skeleton& source, const HandRig& source_rig,
                                           Side side) {
  std::map<std::string, std::string> out;
  for (const FingerJointPair& pair :
       retarget_finger_joints(query, query_rig.arm(side), source, source_rig.arm(side))) {
    out[query.joints[pair.query_joint].name] =
        pair.source_joint >= 0 ? source.joints[pair.source_joint].name : "";
  }
  return out;
}

TEST_CASE("phalanx_name names every phalanx", "[finger_retarget]") {
  CHECK(std::string(phalanx_name(Phalanx::kCarpal)) == "carpal");
  CHECK(std::string(phalanx_name(Phalanx::kMetacarpal)) == "metacarpal");
  CHECK(std::string(phalanx_name(Phalanx::kProximal)) == "proximal");
  CHECK(std::string(phalanx_name(Phalanx::kMiddle)) == "middle");
  CHECK(std::string(phalanx_name(Phalanx::kDistal)) == "distal");
  CHECK(std::string(phalanx_name(Phalanx::kTip)) == "tip");
}

TEST_CASE("finger_phalanges counts from the tip and drops zero-length tips", "[finger_retarget]") {
  const Motion zeggs = hand_motion(zeggs_like(), "zeggs_like.bvh", 1);
  const ArmRig zeggs_arm = rig_of(zeggs.skeleton).arm(Side::kRight);
  CHECK(phalanx_names(zeggs.skeleton, zeggs_arm, Finger::kThumb) ==
        Names{"metacarpal", "proximal", "distal", "tip"});
  CHECK(phalanx_names(zeggs.skeleton, zeggs_arm, Finger::kIndex) ==
        Names{"proximal", "middle", "distal", "tip"});

  const Motion genea = hand_motion(genea_like(), "genea_like.bvh", 1);
  const ArmRig genea_arm = rig_of(genea.skeleton).arm(Side::kRight);
  CHECK(phalanx_names(genea.skeleton, genea_arm, Finger::kThumb) ==
        Names{"carpal", "metacarpal", "proximal", "distal"});
  CHECK(phalanx_names(genea.skeleton, genea_arm, Finger::kPinky) ==
        Names{"proximal", "middle", "distal"});

  // Metacarpal + three phalanges (Perception Neuron's RightInHandIndex > RightHandIndex1..3).
  std::vector<ChainSpec> neuron = {numbered("RightHandThumb", 1, 3)};
  neuron.push_back(ChainSpec{
      {"RightInHandIndex", "RightHandIndex1", "RightHandIndex2", "RightHandIndex3"}, 1.5});
  const Motion pn = hand_motion(neuron, "neuron_like.bvh", 1);
  const ArmRig pn_arm = rig_of(pn.skeleton).arm(Side::kRight);
  CHECK(phalanx_names(pn.skeleton, pn_arm, Finger::kIndex) ==
        Names{"metacarpal", "proximal", "middle", "distal"});
  CHECK(phalanx_names(pn.skeleton, pn_arm, Finger::kThumb) ==
        Names{"metacarpal", "proximal", "distal"});
  CHECK(phalanx_names(pn.skeleton, pn_arm, Finger::kMiddle).empty());
  CHECK(phalanx_names(pn.skeleton, rig_of(pn.skeleton).arm(Side::kLeft), Finger::kIndex).empty());

  // Short chains are read from the knuckle outwards; a lone zero-length joint is not a tip.
  const Motion coarse = hand_motion(
      {numbered("RightHandThumb", 1, 1, 0.0), numbered("RightHandIndex", 1, 2)}, "coarse.bvh", 1);
  const ArmRig coarse_arm = rig_of(coarse.skeleton).arm(Side::kRight);
  CHECK(phalanx_names(coarse.skeleton, coarse_arm, Finger::kThumb) == Names{"proximal"});
  CHECK(phalanx_names(coarse.skeleton, coarse_arm, Finger::kIndex) == Names{"proximal", "middle"});
}

TEST_CASE("finger_joint finds a chain's joint by phalanx", "[finger_retarget]") {
  const Motion genea = hand_motion(genea_like(), "genea_like.bvh", 1);
  const ArmRig arm = rig_of(genea.skeleton).arm(Side::kRight);
  CHECK(genea.skeleton.joints[finger_joint(genea.skeleton, arm, Finger::kThumb, Phalanx::kProximal)]
            .name == "b_r_thumb2");
  CHECK(genea.skeleton.joints[finger_joint(genea.skeleton, arm, Finger::kIndex, Phalanx::kProximal)]
            .name == "b_r_index1");
  CHECK(finger_joint(genea.skeleton, arm, Finger::kIndex, Phalanx::kTip) == -1);
  CHECK(finger_joint(genea.skeleton, rig_of(genea.skeleton).arm(Side::kLeft), Finger::kThumb,
                     Phalanx::kProximal) == -1);
}

TEST_CASE("retarget_finger_joints pairs by finger and phalanx, not by name or chain place",
          "[finger_retarget]") {
  const Motion zeggs = hand_motion(zeggs_like(), "zeggs_like.bvh", 1);
  const Motion genea = hand_motion(genea_like(), "genea_like.bvh", 1);
  const HandRig zeggs_rig = rig_of(zeggs.skeleton);
  const HandRig genea_rig = rig_of(genea.skeleton);

  // GENEA query, ZEGGS source.
  const auto to_genea = pairing(genea.skeleton, genea_rig, zeggs.skeleton, zeggs_rig, Side::kRight);
  CHECK(to_genea.at("b_r_thumb0") == "");
  CHECK(to_genea.at("b_r_thumb1") == "RightHandThumb1");
  CHECK(to_genea.at("b_r_thumb2") == "RightHandThumb2");
  CHECK(to_genea.at("b_r_thumb3") == "RightHandThumb3");
  CHECK(to_genea.at("b_r_index1") == "RightHandIndex1");
  CHECK(to_genea.at("b_r_pinky3") == "RightHandPinky3");
  CHECK(to_genea.size() == 16);

  // ZEGGS query, GENEA source: the zero-length tips have no partner.
  const auto to_zeggs = pairing(zeggs.skeleton, zeggs_rig, genea.skeleton, genea_rig, Side::kRight);
  CHECK(to_zeggs.at("RightHandThumb1") == "b_r_thumb1");
  CHECK(to_zeggs.at("RightHandThumb4") == "");
  CHECK(to_zeggs.at("RightHandIndex4") == "");
  CHECK(to_zeggs.at("RightHandRing2") == "b_r_ring2");

  // The same rig pairs every joint with itself, tips included; a finger-less arm gives nothing.
  for (const FingerJointPair& pair :
       retarget_finger_joints(zeggs.skeleton, zeggs_rig.arm(Side::kRight), zeggs.skeleton,
                              zeggs_rig.arm(Side::kRight))) {
    CHECK(pair.source_joint == pair.query_joint);
  }
  CHECK(retarget_finger_joints(zeggs.skeleton, zeggs_rig.arm(Side::kLeft), genea.skeleton,
                               genea_rig.arm(Side::kRight))
            .empty());
  // A source without the finger leaves the query's at rest.
  const Motion thumb_only = hand_motion({numbered("RightHandThumb", 1, 3)}, "thumb.bvh", 1);
  for (const FingerJointPair& pair :
       retarget_finger_joints(genea.skeleton, genea_rig.arm(Side::kRight), thumb_only.skeleton,
                              rig_of(thumb_only.skeleton).arm(Side::kRight))) {
    CHECK((pair.source_joint >= 0) ==
          (pair.finger == Finger::kThumb && pair.phalanx != Phalanx::kCarpal));
  }
}

TEST_CASE("retarget_finger_joints pairs repeated carpal joints from the knuckle towards the wrist",
          "[finger_retarget]") {
  const Motion two = hand_motion({numbered("RightHandThumb", 0, 4)}, "two_carpal.bvh", 1);
  const Motion one = hand_motion({numbered("RightHandThumb", 1, 4)}, "one_carpal.bvh", 1);
  const auto pairs =
      pairing(two.skeleton, rig_of(two.skeleton), one.skeleton, rig_of(one.skeleton), Side::kRight);
  // two: carpal, carpal, metacarpal, proximal, distal; one: carpal, metacarpal, proximal, distal.
  CHECK(pairs.at("RightHandThumb0") == "");
  CHECK(pairs.at("RightHandThumb1") == "RightHandThumb1");
  CHECK(pairs.at("RightHandThumb2") == "RightHandThumb2");
  CHECK(pairs.at("RightHandThumb4") == "RightHandThumb4");
}

TEST_CASE("finger_slots name each finger joint by finger, phalanx and occurrence",
          "[finger_retarget]") {
  const Motion two = hand_motion({numbered("RightHandThumb", 0, 4)}, "two_carpal.bvh", 1);
  const HandRig rig = rig_of(two.skeleton);
  const std::vector<FingerSlot> slots = finger_slots(two.skeleton, rig.arm(Side::kRight));
  // carpal (nearer the wrist: occurrence 1), carpal (0), metacarpal, proximal, distal.
  REQUIRE(slots.size() == 5);
  CHECK(slots[0] == FingerSlot{Finger::kThumb, Phalanx::kCarpal, 1});
  CHECK(slots[1] == FingerSlot{Finger::kThumb, Phalanx::kCarpal, 0});
  CHECK(slots[2] == FingerSlot{Finger::kThumb, Phalanx::kMetacarpal, 0});
  CHECK(slots[4] == FingerSlot{Finger::kThumb, Phalanx::kDistal, 0});
  CHECK(std::is_sorted(slots.begin(), slots.end()));  // chain order is slot order
  CHECK(finger_slots(two.skeleton, rig.arm(Side::kLeft)).empty());
  CHECK_FALSE(slots[0] == slots[1]);
  CHECK(slots[0] < slots[1]);
  CHECK_FALSE(slots[1] < slots[0]);
}

TEST_CASE("finger_slot_union lays out the slots of several rigs once each, in chain order",
          "[finger_retarget]") {
  const Motion zeggs = hand_motion(zeggs_like(), "zeggs_like.bvh", 1);
  const Motion genea = hand_motion(genea_like(), "genea_like.bvh", 1);
  const std::vector<FingerSlot> z =
      finger_slots(zeggs.skeleton, rig_of(zeggs.skeleton).arm(Side::kRight));
  const std::vector<FingerSlot> g =
      finger_slots(genea.skeleton, rig_of(genea.skeleton).arm(Side::kRight));
  CHECK(finger_slot_union({z}) == z);  // one rig: its own slots and order
  CHECK(finger_slot_union({z, z, {}}) == z);
  const std::vector<FingerSlot> both = finger_slot_union({z, g});
  CHECK(both == finger_slot_union({g, z}));
  // GENEA adds the thumb's carpal, ZEGGS the zero-length tips: every slot of either, once.
  CHECK(std::is_sorted(both.begin(), both.end()));
  CHECK(std::adjacent_find(both.begin(), both.end()) == both.end());
  for (const FingerSlot& slot : z) CHECK(std::count(both.begin(), both.end(), slot) == 1);
  for (const FingerSlot& slot : g) CHECK(std::count(both.begin(), both.end(), slot) == 1);
  CHECK(both.front() == FingerSlot{Finger::kThumb, Phalanx::kCarpal, 0});
  CHECK(finger_slot_union({}).empty());
}

TEST_CASE("finger_descriptor with a slot layout compares two rigs by finger and phalanx",
          "[finger_retarget]") {
  Motion zeggs = hand_motion(zeggs_like(), "zeggs_like.bvh", 3);
  Motion genea = hand_motion(genea_like(), "genea_like.bvh", 3);
  const HandRig zeggs_rig = rig_of(zeggs.skeleton);
  const HandRig genea_rig = rig_of(genea.skeleton);
  // Bend both thumb knuckles (proximal) by the same 0.4 rad about their first channel's axis
  // (channels hold radians once parsed).
  auto bend = [](Motion& motion, const std::string& joint_name) {
    for (const Joint& joint : motion.skeleton.joints) {
      if (joint.name == joint_name) motion.channels.col(joint.first_channel).setConstant(0.4);
    }
  };
  bend(zeggs, "RightHandThumb2");
  bend(genea, "b_r_thumb2");
  const std::vector<FingerSlot> layout =
      finger_slot_union({finger_slots(zeggs.skeleton, zeggs_rig.arm(Side::kRight)),
                         finger_slots(genea.skeleton, genea_rig.arm(Side::kRight))});
  const Result<Eigen::VectorXd> dz =
      finger_descriptor(zeggs, zeggs_rig, Side::kRight, 0, 2, 2, &layout);
  const Result<Eigen::VectorXd> dg =
      finger_descriptor(genea, genea_rig, Side::kRight, 0, 2, 2, &layout);
  REQUIRE(dz.ok());
  REQUIRE(dg.ok());
  CHECK(dz.value().size() == 2 * 3 * static_cast<Eigen::Index>(layout.size()));
  CHECK(dz.value().size() == dg.value().size());
  CHECK(dz.value().norm() == Approx(std::sqrt(2.0) * 0.4).epsilon(1e-3));
  // The thumb knuckle is the second joint of the ZEGGS chain and the third of GENEA's.
  CHECK((dz.value() - dg.value()).norm() == Approx(0.0).margin(1e-9));
  // Without a layout each rig keeps its own joints (and lengths differ).
  const Result<Eigen::VectorXd> own = finger_descriptor(zeggs, zeggs_rig, Side::kRight, 0, 2, 2);
  REQUIRE(own.ok());
  CHECK(own.value().size() ==
        2 * 3 * static_cast<Eigen::Index>(zeggs_rig.arm(Side::kRight).finger_joints().size()));
  // With the one rig's own slots as the layout the descriptor is the same as without.
  const std::vector<FingerSlot> own_layout =
      finger_slots(zeggs.skeleton, zeggs_rig.arm(Side::kRight));
  const Result<Eigen::VectorXd> same =
      finger_descriptor(zeggs, zeggs_rig, Side::kRight, 0, 2, 2, &own_layout);
  REQUIRE(same.ok());
  CHECK(same.value() == own.value());
}

TEST_CASE("retarget_table writes one line per pair", "[finger_retarget]") {
  const Motion zeggs = hand_motion(zeggs_like(), "zeggs_like.bvh", 1);
  const Motion genea = hand_motion(genea_like(), "genea_like.bvh", 1);
  const std::vector<FingerJointPair> pairs =
      retarget_finger_joints(genea.skeleton, rig_of(genea.skeleton).arm(Side::kRight),
                             zeggs.skeleton, rig_of(zeggs.skeleton).arm(Side::kRight));
  const std::string table = retarget_table(genea.skeleton, zeggs.skeleton, pairs);
  CHECK(table.rfind("b_r_thumb0 <- at rest (thumb carpal)\n"
                    "b_r_thumb1 <- RightHandThumb1 (thumb metacarpal)\n",
                    0) == 0);
  CHECK(table.find("b_r_index3 <- RightHandIndex3 (index distal)\n") != std::string::npos);
  CHECK(std::count(table.begin(), table.end(), '\n') == 16);
}

// synthesize_fingers through the pairing: the source's thumb MCP turns the query's thumb MCP.
TEST_CASE("synthesize_fingers drives a GENEA-like thumb from a ZEGGS-like one by phalanx",
          "[finger_retarget][synthesis]") {
  Motion source = hand_motion(zeggs_like(), "zeggs_like.bvh", 12);
  const Motion query = hand_motion(genea_like(), "genea_like.bvh", 12);
  const HandRig source_rig = rig_of(source.skeleton);
  const HandRig query_rig = rig_of(query.skeleton);
  // Source: only the thumb's MCP (RightHandThumb2) bends, 0.5 rad about Z.
  const int mcp = source.skeleton.find("RightHandThumb2");
  for (int f = 0; f < source.num_frames(); ++f) {
    source.channels(f, source.skeleton.joints[mcp].first_channel) = 0.5;
  }
  std::array<std::vector<QuerySegmentMatches>, 2> matches;
  QuerySegmentMatches m;
  m.segment.hand = Side::kRight;
  m.segment.first_frame = 0;
  m.segment.last_frame = 11;
  FingerCandidate c;
  c.take_id = 3;
  c.hand = Side::kRight;
  c.first_frame = 0;
  c.last_frame = 11;
  m.candidates.push_back(c);
  matches[static_cast<int>(Side::kRight)].push_back(m);
  auto sources = [&](std::int64_t) -> Result<FingerSource> {
    return FingerSource{&source, &source_rig};
  };
  const Result<SynthesisResult> out =
      synthesize_fingers(query, query_rig, matches, sources, without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  auto angle_of = [&](const std::string& name) {
    const Joint& joint = motion.skeleton.joints[motion.skeleton.find(name)];
    const Eigen::Quaterniond q = joint_rotation(joint, motion.channels.row(5).data());
    return rotation_angle(q, Eigen::Quaterniond::Identity());
  };
  CHECK(angle_of("b_r_thumb2") == Approx(0.5).margin(1e-9));
  for (const char* still : {"b_r_thumb0", "b_r_thumb1", "b_r_thumb3", "b_r_index1"}) {
    INFO(still);
    CHECK(angle_of(still) < 1e-9);
  }
  // The right hand's own joints were written (the finger-less left one got attached chains).
  CHECK_FALSE(out.value().report.attached[static_cast<int>(Side::kRight)]);
  std::vector<std::string> written, own;
  for (int j : out.value().rig.arm(Side::kRight).finger_joints()) {
    written.push_back(motion.skeleton.joints[j].name);
  }
  for (int j : query_rig.arm(Side::kRight).finger_joints()) {
    own.push_back(query.skeleton.joints[j].name);
  }
  CHECK(written == own);
}

// ---------------------------------------------------------------------------------------------
// The shared rigs.

// Per query segment of each hand, up to three source segments of the same phase (same hand).
std::array<std::vector<QuerySegmentMatches>, 2> same_phase_matches(const Motion& query,
                                                                   const HandRig& query_rig,
                                                                   const Motion& source,
                                                                   const HandRig& source_rig) {
  std::array<std::vector<QuerySegmentMatches>, 2> matches;
  const PoseTrack query_poses = root_relative(forward_kinematics(query));
  const PoseTrack source_poses = root_relative(forward_kinematics(source));
  for (Side side : {Side::kLeft, Side::kRight}) {
    const Result<HandTrack> qt = extract_hand_track(query, query_poses, query_rig, side);
    const Result<HandTrack> st = extract_hand_track(source, source_poses, source_rig, side);
    REQUIRE(qt.ok());
    REQUIRE(st.ok());
    const Result<std::vector<Segment>> wanted = segment_hand(qt.value(), SegmentationOptions{});
    const Result<std::vector<Segment>> have = segment_hand(st.value(), SegmentationOptions{});
    REQUIRE(wanted.ok());
    REQUIRE(have.ok());
    for (size_t i = 0; i < wanted.value().size(); ++i) {
      QuerySegmentMatches m;
      m.segment = wanted.value()[i];
      for (const Segment& s : have.value()) {
        if (s.phase != m.segment.phase || m.candidates.size() >= 3) continue;
        FingerCandidate c;
        c.take_id = 1;
        c.hand = side;
        c.first_frame = s.first_frame;
        c.last_frame = s.last_frame;
        c.distance = 1.0 + static_cast<double>(m.candidates.size());
        m.candidates.push_back(c);
      }
      if (m.candidates.empty()) {
        FingerCandidate c;
        c.take_id = 1;
        c.hand = side;
        c.first_frame = have.value()[0].first_frame;
        c.last_frame = have.value()[0].last_frame;
        m.candidates.push_back(c);
      }
      matches[static_cast<int>(side)].push_back(m);
    }
  }
  return matches;
}

// Largest change of any rotation channel of `joint` over the take, radians.
double rotation_range(const Motion& motion, int joint) {
  const Joint& j = motion.skeleton.joints[joint];
  double range = 0;
  for (size_t c = 0; c < j.channels.size(); ++c) {
    if (!is_rotation(j.channels[c])) continue;
    const auto column = motion.channels.col(j.first_channel + static_cast<int>(c));
    range = std::max(range, column.maxCoeff() - column.minCoeff());
  }
  return range;
}

// Every channel of a joint outside `fingers` (and every position channel) is the query's, bit for
// bit.
void check_body_kept(const Motion& query, const Motion& out, const std::vector<int>& fingers) {
  REQUIRE(out.skeleton.num_joints() == query.skeleton.num_joints());
  REQUIRE(out.channels.rows() == query.channels.rows());
  REQUIRE(out.channels.cols() == query.channels.cols());
  long differing = 0;
  for (int j = 0; j < query.skeleton.num_joints(); ++j) {
    const Joint& joint = query.skeleton.joints[j];
    const bool finger = std::find(fingers.begin(), fingers.end(), j) != fingers.end();
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (finger && is_rotation(joint.channels[c])) continue;
      const int column = joint.first_channel + static_cast<int>(c);
      for (int f = 0; f < query.num_frames(); ++f) {
        if (std::memcmp(&out.channels(f, column), &query.channels(f, column), sizeof(double)) !=
            0) {
          ++differing;
        }
      }
    }
  }
  CHECK(differing == 0);
}

TEST_CASE("synthesize_fingers writes GENEA's own finger joints from ZEGGS by phalanx",
          "[finger_retarget][synthesis][realdata]") {
  const Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  const Result<Motion> genea = read_bvh(test::data_dir() / "genea2023_twh" / "sample1.bvh");
  REQUIRE(zeggs.ok());
  REQUIRE(genea.ok());
  const HandRig zr = rig_of(zeggs.value().skeleton), gr = rig_of(genea.value().skeleton);
  const auto matches = same_phase_matches(genea.value(), gr, zeggs.value(), zr);
  auto sources = [&](std::int64_t) -> Result<FingerSource> {
    return FingerSource{&zeggs.value(), &zr};
  };
  const Result<SynthesisResult> out =
      synthesize_fingers(genea.value(), gr, matches, sources, without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  CHECK_FALSE(out.value().report.attached[0]);
  CHECK_FALSE(out.value().report.attached[1]);
  std::vector<int> fingers = gr.arm(Side::kLeft).finger_joints();
  for (int j : gr.arm(Side::kRight).finger_joints()) fingers.push_back(j);
  check_body_kept(genea.value(), motion, fingers);
  for (const std::string p : {"b_r_", "b_l_"}) {
    INFO(p);
    // No ZEGGS partner: at rest. Partners: moving (ZEGGS's thumb MCP and index knuckle do).
    CHECK(rotation_range(motion, motion.skeleton.find(p + "thumb0")) < 1e-12);
    for (const char* moving : {"thumb2", "index1", "middle2"}) {
      INFO(moving);
      CHECK(rotation_range(motion, motion.skeleton.find(p + moving)) > 0.05);
    }
  }
  const Result<Motion> back = parse_bvh(write_bvh(motion), "genea_synth.bvh");
  REQUIRE(back.ok());
  CHECK(back.value().skeleton.num_joints() == genea.value().skeleton.num_joints());
  CHECK(back.value().num_frames() == genea.value().num_frames());
}

TEST_CASE("synthesize_fingers writes a CMU (ASF/AMC) query's thumb and mitten from ZEGGS",
          "[finger_retarget][synthesis][realdata]") {
  const Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(zeggs.ok());
  const Result<AsfSkeleton> asf = read_asf(test::data_dir() / "cmu_subject02" / "02.asf");
  REQUIRE(asf.ok());
  const Result<Motion> cmu =
      read_amc(test::data_dir() / "cmu_subject02" / "02_01.amc", asf.value());
  REQUIRE(cmu.ok());
  const HandRig zr = rig_of(zeggs.value().skeleton), cr = rig_of(cmu.value().skeleton);
  const auto matches = same_phase_matches(cmu.value(), cr, zeggs.value(), zr);
  auto sources = [&](std::int64_t) -> Result<FingerSource> {
    return FingerSource{&zeggs.value(), &zr};
  };
  const Result<SynthesisResult> out =
      synthesize_fingers(cmu.value(), cr, matches, sources, without_recentring());
  REQUIRE(out.ok());
  const Motion& motion = out.value().motion;
  std::vector<int> fingers = cr.arm(Side::kLeft).finger_joints();
  for (int j : cr.arm(Side::kRight).finger_joints()) fingers.push_back(j);
  check_body_kept(cmu.value(), motion, fingers);
  for (const char* joint : {"rthumb", "rhand", "rfingers", "lthumb", "lhand", "lfingers"}) {
    INFO(joint);
    CHECK(rotation_range(motion, motion.skeleton.find(joint)) > 0.02);
  }
  // As BVH (ASF axes turned into Euler channels, lengths in a unit BVH's guess recovers): same
  // joints, same frames, the same world motion within 0.1 mm.
  const Result<Motion> back = parse_bvh(write_bvh(motion), "cmu_synth.bvh");
  REQUIRE(back.ok());
  CHECK(back.value().num_frames() == cmu.value().num_frames());
  CHECK(back.value().skeleton.num_joints() == motion.skeleton.num_joints());
  const PoseTrack a = forward_kinematics(motion), b = forward_kinematics(back.value());
  double worst = 0;
  for (int f = 0; f < motion.num_frames(); f += 50) {
    for (int j = 0; j < motion.skeleton.num_joints(); ++j) {
      worst = std::max(worst, (a.position(f, j) * motion.skeleton.metres_per_unit -
                               b.position(f, j) * back.value().skeleton.metres_per_unit)
                                  .norm());
    }
  }
  CHECK(worst < 1e-4);
}

TEST_CASE("finger_phalanges and retarget_finger_joints on the ZEGGS, GENEA, CMU and Bandai rigs",
          "[finger_retarget][realdata]") {
  const Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(zeggs.ok());
  const Result<Motion> genea = read_bvh(test::data_dir() / "genea2023_twh" / "sample1.bvh");
  REQUIRE(genea.ok());
  const Result<AsfSkeleton> cmu = read_asf(test::data_dir() / "cmu_subject02" / "02.asf");
  REQUIRE(cmu.ok());
  const Result<Motion> bandai =
      read_bvh(test::data_dir() / "bandai2_gestures" / "dataset-2_wave-right-hand_normal_001.bvh");
  REQUIRE(bandai.ok());
  const Skeleton& z = zeggs.value().skeleton;
  const Skeleton& g = genea.value().skeleton;
  const Skeleton& c = cmu.value().skeleton;
  const HandRig zr = rig_of(z), gr = rig_of(g), cr = rig_of(c),
                br = rig_of(bandai.value().skeleton);
  for (Side side : {Side::kLeft, Side::kRight}) {
    INFO(side_name(side));
    CHECK(phalanx_names(z, zr.arm(side), Finger::kThumb) ==
          Names{"metacarpal", "proximal", "distal", "tip"});
    CHECK(phalanx_names(z, zr.arm(side), Finger::kIndex) ==
          Names{"proximal", "middle", "distal", "tip"});
    CHECK(phalanx_names(g, gr.arm(side), Finger::kThumb) ==
          Names{"carpal", "metacarpal", "proximal", "distal"});
    CHECK(phalanx_names(g, gr.arm(side), Finger::kRing) == Names{"proximal", "middle", "distal"});
    CHECK(phalanx_names(c, cr.arm(side), Finger::kThumb) == Names{"proximal"});
    CHECK(phalanx_names(c, cr.arm(side), Finger::kMiddle) == Names{"proximal", "middle"});
    CHECK(br.arm(side).finger_joints().empty());

    const std::string p = side == Side::kRight ? "b_r_" : "b_l_";
    const std::string zp = side == Side::kRight ? "RightHand" : "LeftHand";
    const auto to_genea = pairing(g, gr, z, zr, side);
    CHECK(to_genea.at(p + "thumb0") == "");
    CHECK(to_genea.at(p + "thumb2") == zp + "Thumb2");
    CHECK(to_genea.at(p + "middle3") == zp + "Middle3");
    const std::string cp = side == Side::kRight ? "r" : "l";
    const auto to_cmu = pairing(c, cr, z, zr, side);
    CHECK(to_cmu.at(cp + "thumb") == zp + "Thumb2");
    CHECK(to_cmu.at(cp + "hand") == zp + "Middle1");
    CHECK(to_cmu.at(cp + "fingers") == zp + "Middle2");
  }
}

}  // namespace
}  // namespace motiondb
