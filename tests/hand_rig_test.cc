#include "motiondb/hand_rig.h"

#include <catch2/catch.hpp>
#include <string>
#include <utility>
#include <vector>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"
#include "motiondb/kinematics.h"
#include "test_util.h"

namespace motiondb {
namespace {

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

// A skeleton from (name, parent name) pairs in depth-first order; "" is the root's parent and
// "<end>" makes an End Site. Offsets are 5 units along -X so that every joint has a bone.
Skeleton named_skeleton(const std::string& name,
                        const std::vector<std::pair<std::string, std::string>>& joints) {
  Skeleton skeleton;
  skeleton.name = name;
  int column = 0;
  for (const auto& [joint_name, parent_name] : joints) {
    Joint joint;
    joint.end_site = joint_name == "<end>";
    if (!joint.end_site) joint.name = joint_name;
    joint.parent = parent_name.empty() ? -1 : skeleton.find(parent_name);
    REQUIRE((parent_name.empty() || joint.parent >= 0));
    joint.offset = Eigen::Vector3d(-5, 0, 0);
    if (!joint.end_site) {
      joint.channels = {ChannelType::kZrotation, ChannelType::kYrotation, ChannelType::kXrotation};
    }
    joint.first_channel = column;
    column += static_cast<int>(joint.channels.size());
    skeleton.joints.push_back(joint);
  }
  REQUIRE(skeleton.validate(name).ok());
  return skeleton;
}

std::vector<std::string> names_of(const Skeleton& skeleton, const std::vector<int>& joints) {
  std::vector<std::string> out;
  for (int j : joints) out.push_back(j >= 0 ? skeleton.joints[j].name : std::string("<none>"));
  return out;
}

std::string name_of(const Skeleton& skeleton, int joint) {
  return joint >= 0 ? skeleton.joints[joint].name : std::string("<none>");
}

std::vector<std::string> numbered(const std::string& stem, int first, int last) {
  std::vector<std::string> out;
  for (int k = first; k <= last; ++k) out.push_back(stem + std::to_string(k));
  return out;
}

HandRig rig_of(const Skeleton& skeleton, const RigOverrides& overrides = {}) {
  Result<HandRig> rig = find_hand_rig(skeleton, overrides);
  REQUIRE(rig.ok());
  return rig.value();
}

// Every joint holds at most one role, and role() names exactly the rig's joints.
void check_roles_consistent(const Skeleton& skeleton, const HandRig& rig) {
  int with_role = 0;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (!rig.role(j).empty()) ++with_role;
  }
  int expected = 1;  // root
  for (const ArmRig& arm : rig.arms) {
    for (int j : {arm.shoulder, arm.elbow, arm.wrist}) expected += j >= 0 ? 1 : 0;
    expected += static_cast<int>(arm.finger_joints().size());
  }
  CHECK(with_role == expected);
  for (const ArmRig& arm : rig.arms) {
    for (int j : arm.finger_joints()) CHECK_FALSE(skeleton.joints[j].end_site);
  }
}

// The ZEGGS/Mixamo arm (with or without a prefix) as (name, parent) pairs.
std::vector<std::pair<std::string, std::string>> mixamo_like(const std::string& prefix,
                                                             bool with_end_joints) {
  std::vector<std::pair<std::string, std::string>> j = {{prefix + "Hips", ""},
                                                        {prefix + "Spine", prefix + "Hips"}};
  for (const std::string side : {"Right", "Left"}) {
    const std::string p = prefix + side;
    j.push_back({p + "Shoulder", prefix + "Spine"});
    j.push_back({p + "Arm", p + "Shoulder"});
    j.push_back({p + "ForeArm", p + "Arm"});
    j.push_back({p + "Hand", p + "ForeArm"});
    for (const std::string finger : {"Thumb", "Index", "Middle", "Ring", "Pinky"}) {
      std::string parent = p + "Hand";
      for (int k = 1; k <= 4; ++k) {
        const std::string name = p + "Hand" + finger + std::to_string(k);
        j.push_back({name, parent});
        parent = name;
      }
      j.push_back({"<end>", parent});
    }
    if (with_end_joints) {
      j.push_back({p + "ForeArmEnd", p + "Hand"});
      j.push_back({"<end>", p + "ForeArmEnd"});
      j.push_back({p + "ArmEnd", p + "ForeArm"});
      j.push_back({"<end>", p + "ArmEnd"});
    }
  }
  j.push_back({prefix + "RightUpLeg", prefix + "Hips"});
  j.push_back({prefix + "RightLeg", prefix + "RightUpLeg"});
  j.push_back({prefix + "RightFoot", prefix + "RightLeg"});
  return j;
}

void check_mixamo_like(const Skeleton& skeleton, const std::string& prefix) {
  const HandRig rig = rig_of(skeleton);
  CHECK(name_of(skeleton, rig.root) == prefix + "Hips");
  for (const std::string side : {"Right", "Left"}) {
    const ArmRig& arm = rig.arm(side == "Right" ? Side::kRight : Side::kLeft);
    const std::string p = prefix + side;
    CHECK(name_of(skeleton, arm.shoulder) == p + "Arm");
    CHECK(name_of(skeleton, arm.elbow) == p + "ForeArm");
    CHECK(name_of(skeleton, arm.wrist) == p + "Hand");
    CHECK(arm.has_arm());
    CHECK(arm.has_fingers());
    const char* fingers[] = {"Thumb", "Index", "Middle", "Ring", "Pinky"};
    for (int f = 0; f < kNumFingers; ++f) {
      CHECK(names_of(skeleton, arm.fingers[f]) == numbered(p + "Hand" + fingers[f], 1, 4));
    }
  }
  check_roles_consistent(skeleton, rig);
}

TEST_CASE("find_hand_rig maps the real ZEGGS skeleton", "[hand_rig][realdata]") {
  const Result<Motion> motion = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(motion.ok());
  const Skeleton& skeleton = motion.value().skeleton;
  check_mixamo_like(skeleton, "");
  const HandRig rig = rig_of(skeleton);
  // The RightForeArmEnd / RightArmEnd JOINTs (siblings of the finger chains) take no role.
  for (const char* name : {"RightForeArmEnd", "RightArmEnd", "LeftForeArmEnd", "LeftArmEnd"}) {
    const int j = skeleton.find(name);
    REQUIRE(j >= 0);
    CHECK(rig.role(j).empty());
  }
  CHECK(rig.arm(Side::kRight).finger_joints().size() == 20);
  CHECK(rig.arm(Side::kLeft).finger_joints().size() == 20);
}

TEST_CASE("find_hand_rig maps the real GENEA/TWH skeleton", "[hand_rig][realdata]") {
  const Result<Motion> motion = read_bvh(test::data_dir() / "genea2023_twh" / "sample1.bvh");
  REQUIRE(motion.ok());
  const Skeleton& skeleton = motion.value().skeleton;
  const HandRig rig = rig_of(skeleton);
  CHECK(name_of(skeleton, rig.root) == "b_root");
  for (const std::string s : {"r", "l"}) {
    const ArmRig& arm = rig.arm(s == "r" ? Side::kRight : Side::kLeft);
    const std::string p = "b_" + s + "_";
    CHECK(name_of(skeleton, arm.shoulder) == p + "arm");
    CHECK(name_of(skeleton, arm.elbow) == p + "forearm");
    CHECK(name_of(skeleton, arm.wrist) == p + "wrist");
    CHECK(names_of(skeleton, arm.fingers[0]) == numbered(p + "thumb", 0, 3));
    CHECK(names_of(skeleton, arm.fingers[1]) == numbered(p + "index", 1, 3));
    CHECK(names_of(skeleton, arm.fingers[2]) == numbered(p + "middle", 1, 3));
    CHECK(names_of(skeleton, arm.fingers[3]) == numbered(p + "ring", 1, 3));
    CHECK(names_of(skeleton, arm.fingers[4]) == numbered(p + "pinky", 1, 3));
    for (const std::string& helper : {"p_" + s + "_scap", p + "arm_twist", p + "wrist_twist"}) {
      const int j = skeleton.find(helper);
      REQUIRE(j >= 0);
      CHECK(rig.role(j).empty());
    }
  }
  check_roles_consistent(skeleton, rig);
}

TEST_CASE("find_hand_rig maps the real CMU skeleton with the wrist at the anatomical wrist",
          "[hand_rig][realdata]") {
  const Result<AsfSkeleton> asf = read_asf(test::data_dir() / "cmu_subject02" / "02.asf");
  REQUIRE(asf.ok());
  const Skeleton& skeleton = asf.value().skeleton;
  const HandRig rig = rig_of(skeleton);
  CHECK(name_of(skeleton, rig.root) == "root");
  const PoseTrack rest = rest_pose(skeleton);
  for (const std::string s : {"r", "l"}) {
    const ArmRig& arm = rig.arm(s == "r" ? Side::kRight : Side::kLeft);
    CHECK(name_of(skeleton, arm.shoulder) == s + "humerus");
    CHECK(name_of(skeleton, arm.elbow) == s + "radius");
    CHECK(name_of(skeleton, arm.wrist) == s + "wrist");
    CHECK(names_of(skeleton, arm.fingers[0]) == std::vector<std::string>{s + "thumb"});
    CHECK(names_of(skeleton, arm.fingers[2]) ==
          std::vector<std::string>{s + "hand", s + "fingers"});
    CHECK(arm.fingers[1].empty());
    CHECK(arm.has_fingers());
    // The forearm (elbow -> wrist) of an adult is about 0.8 of the upper arm (shoulder -> elbow);
    // the hand (wrist -> finger tips) about 0.6. A wrist one bone further down (rhand) would give
    // 1.0 and 0.26.
    const double upper = (rest.position(0, arm.elbow) - rest.position(0, arm.shoulder)).norm();
    const double fore = (rest.position(0, arm.wrist) - rest.position(0, arm.elbow)).norm();
    const int fingers_end = arm.fingers[2].back() + 1;
    REQUIRE(skeleton.joints[fingers_end].end_site);
    const double hand = (rest.position(0, fingers_end) - rest.position(0, arm.wrist)).norm();
    CHECK(fore / upper > 0.6);
    CHECK(fore / upper < 0.9);
    CHECK(hand / upper > 0.45);
    CHECK(hand / upper < 0.75);
  }
  check_roles_consistent(skeleton, rig);
}

TEST_CASE("find_hand_rig maps the real Bandai skeletons, which have no fingers",
          "[hand_rig][realdata]") {
  for (const char* file : {"bandai1_gestures/dataset-1_bow_angry_001.bvh",
                           "bandai2_gestures/dataset-2_wave-left-hand_normal_001.bvh"}) {
    INFO(file);
    const Result<Motion> motion = read_bvh(test::data_dir() / file);
    REQUIRE(motion.ok());
    const Skeleton& skeleton = motion.value().skeleton;
    const HandRig rig = rig_of(skeleton);
    CHECK(name_of(skeleton, rig.root) == "Hips");
    for (const std::string s : {"R", "L"}) {
      const ArmRig& arm = rig.arm(s == "R" ? Side::kRight : Side::kLeft);
      CHECK(name_of(skeleton, arm.shoulder) == "UpperArm_" + s);
      CHECK(name_of(skeleton, arm.elbow) == "LowerArm_" + s);
      CHECK(name_of(skeleton, arm.wrist) == "Hand_" + s);
      CHECK(arm.has_arm());
      CHECK_FALSE(arm.has_fingers());
      CHECK(arm.finger_joints().empty());
    }
    CHECK_FALSE(rig.has_fingers());
    CHECK(rig.role(skeleton.find("Shoulder_R")).empty());
  }
}

TEST_CASE("find_hand_rig maps ZEGGS-like names built in code", "[hand_rig]") {
  check_mixamo_like(named_skeleton("zeggs_like", mixamo_like("", true)), "");
}

TEST_CASE("find_hand_rig strips the mixamorig: prefix", "[hand_rig]") {
  check_mixamo_like(named_skeleton("mixamo", mixamo_like("mixamorig:", false)), "mixamorig:");
}

TEST_CASE("find_hand_rig puts Perception Neuron's InHand metacarpals first", "[hand_rig]") {
  std::vector<std::pair<std::string, std::string>> j = {{"Hips", ""}, {"Spine", "Hips"}};
  for (const std::string side : {"Right", "Left"}) {
    j.push_back({side + "Shoulder", "Spine"});
    j.push_back({side + "Arm", side + "Shoulder"});
    j.push_back({side + "ForeArm", side + "Arm"});
    j.push_back({side + "Hand", side + "ForeArm"});
    std::string parent = side + "Hand";
    for (int k = 1; k <= 3; ++k) {
      j.push_back({side + "HandThumb" + std::to_string(k), parent});
      parent = side + "HandThumb" + std::to_string(k);
    }
    j.push_back({"<end>", parent});
    for (const std::string finger : {"Index", "Middle", "Ring", "Pinky"}) {
      parent = side + "InHand" + finger;
      j.push_back({parent, side + "Hand"});
      for (int k = 1; k <= 3; ++k) {
        j.push_back({side + "Hand" + finger + std::to_string(k), parent});
        parent = side + "Hand" + finger + std::to_string(k);
      }
      j.push_back({"<end>", parent});
    }
  }
  const Skeleton skeleton = named_skeleton("perception_neuron", j);
  const HandRig rig = rig_of(skeleton);
  for (const std::string side : {"Right", "Left"}) {
    const ArmRig& arm = rig.arm(side == "Right" ? Side::kRight : Side::kLeft);
    CHECK(name_of(skeleton, arm.shoulder) == side + "Arm");
    CHECK(name_of(skeleton, arm.wrist) == side + "Hand");
    CHECK(names_of(skeleton, arm.fingers[0]) == numbered(side + "HandThumb", 1, 3));
    std::vector<std::string> index = {side + "InHandIndex"};
    for (const std::string& n : numbered(side + "HandIndex", 1, 3)) index.push_back(n);
    CHECK(names_of(skeleton, arm.fingers[1]) == index);
    CHECK(arm.fingers[4].size() == 4);
    CHECK(rig.role(skeleton.find(side + "InHandPinky")) ==
          std::string(side == "Right" ? "right" : "left") + ".pinky.1");
  }
  check_roles_consistent(skeleton, rig);
}

TEST_CASE("find_hand_rig reads other naming conventions", "[hand_rig]") {
  struct Case {
    const char* label;
    std::vector<std::pair<std::string, std::string>> joints;
    std::vector<std::string> expected;  // right shoulder, elbow, wrist, thumb.1, index.1
  };
  const std::vector<Case> cases = {
      {"3ds Max Biped",
       {{"Bip01", ""},
        {"Bip01 Pelvis", "Bip01"},
        {"Bip01 Spine", "Bip01 Pelvis"},
        {"Bip01 R Clavicle", "Bip01 Spine"},
        {"Bip01 R UpperArm", "Bip01 R Clavicle"},
        {"Bip01 R Forearm", "Bip01 R UpperArm"},
        {"Bip01 R Hand", "Bip01 R Forearm"},
        {"Bip01 R Finger0", "Bip01 R Hand"},
        {"Bip01 R Finger01", "Bip01 R Finger0"},
        {"Bip01 R Finger0Nub", "Bip01 R Finger01"},
        {"Bip01 R Finger1", "Bip01 R Hand"},
        {"Bip01 R Finger11", "Bip01 R Finger1"}},
       {"Bip01 R UpperArm", "Bip01 R Forearm", "Bip01 R Hand", "Bip01 R Finger0",
        "Bip01 R Finger1"}},
      {"Blender Rigify",
       {{"hips", ""},
        {"spine", "hips"},
        {"shoulder.R", "spine"},
        {"upper_arm.R", "shoulder.R"},
        {"forearm.R", "upper_arm.R"},
        {"hand.R", "forearm.R"},
        {"thumb.01.R", "hand.R"},
        {"palm.01.R", "hand.R"},
        {"f_index.01.R", "palm.01.R"},
        {"f_index.02.R", "f_index.01.R"}},
       {"upper_arm.R", "forearm.R", "hand.R", "thumb.01.R", "f_index.01.R"}},
      {"Kinect",
       {{"SpineBase", ""},
        {"SpineMid", "SpineBase"},
        {"ShoulderRight", "SpineMid"},
        {"ElbowRight", "ShoulderRight"},
        {"WristRight", "ElbowRight"},
        {"HandRight", "WristRight"},
        {"HandTipRight", "HandRight"},
        {"ThumbRight", "WristRight"}},
       {"ShoulderRight", "ElbowRight", "WristRight", "ThumbRight", "<none>"}},
      {"twist helpers and lower-case glued sides",
       {{"pelvis", ""},
        {"rclavicle", "pelvis"},
        {"rupperarm", "rclavicle"},
        {"rupperarm_twist", "rupperarm"},
        {"rlowerarm", "rupperarm_twist"},
        {"rlowerarm_roll", "rlowerarm"},
        {"rhand", "rlowerarm_roll"},
        {"rindex1", "rhand"},
        {"rindex2", "rindex1"},
        {"rindex_end", "rindex2"}},
       {"rupperarm", "rlowerarm", "rhand", "<none>", "rindex1"}},
  };
  for (const Case& c : cases) {
    INFO(c.label);
    const Skeleton skeleton = named_skeleton(c.label, c.joints);
    const HandRig rig = rig_of(skeleton);
    const ArmRig& arm = rig.arm(Side::kRight);
    const int thumb1 = arm.fingers[0].empty() ? -1 : arm.fingers[0][0];
    const int index1 = arm.fingers[1].empty() ? -1 : arm.fingers[1][0];
    CHECK(names_of(skeleton, {arm.shoulder, arm.elbow, arm.wrist, thumb1, index1}) == c.expected);
    CHECK_FALSE(rig.arm(Side::kLeft).has_arm());
    check_roles_consistent(skeleton, rig);
  }
}

TEST_CASE("find_hand_rig: the Biped thumb chain stops before its Nub", "[hand_rig]") {
  const Skeleton skeleton = named_skeleton("biped", {{"Bip01", ""},
                                                     {"Bip01 L UpperArm", "Bip01"},
                                                     {"Bip01 L Forearm", "Bip01 L UpperArm"},
                                                     {"Bip01 L Hand", "Bip01 L Forearm"},
                                                     {"Bip01 L Finger0", "Bip01 L Hand"},
                                                     {"Bip01 L Finger01", "Bip01 L Finger0"},
                                                     {"Bip01 L Finger02", "Bip01 L Finger01"},
                                                     {"Bip01 L Finger0Nub", "Bip01 L Finger02"},
                                                     {"Bip01 L Finger4", "Bip01 L Hand"}});
  const HandRig rig = rig_of(skeleton);
  const ArmRig& arm = rig.arm(Side::kLeft);
  CHECK(names_of(skeleton, arm.fingers[0]) ==
        std::vector<std::string>{"Bip01 L Finger0", "Bip01 L Finger01", "Bip01 L Finger02"});
  CHECK(names_of(skeleton, arm.fingers[4]) == std::vector<std::string>{"Bip01 L Finger4"});
}

TEST_CASE("find_hand_rig gives an empty rig for a skeleton without arms", "[hand_rig]") {
  const Skeleton skeleton =
      named_skeleton("legs", {{"Hips", ""}, {"RightUpLeg", "Hips"}, {"RightLeg", "RightUpLeg"}});
  const HandRig rig = rig_of(skeleton);
  CHECK_FALSE(rig.arm(Side::kRight).has_arm());
  CHECK_FALSE(rig.arm(Side::kLeft).has_arm());
  CHECK_FALSE(rig.has_fingers());
  CHECK(rig.role(0) == "root");
  CHECK(rig.role(1).empty());
  CHECK(rig.role(-1).empty());
  CHECK(rig.role(99).empty());

  const Result<HandRig> empty = find_hand_rig(Skeleton{});
  REQUIRE_FALSE(empty.ok());
  CHECK(empty.error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("find_hand_rig finds the root where the spine and the legs branch", "[hand_rig]") {
  const Skeleton skeleton = named_skeleton("world_root", {{"body_world", ""},
                                                          {"b_root", "body_world"},
                                                          {"b_spine0", "b_root"},
                                                          {"b_r_upleg", "b_root"},
                                                          {"b_l_upleg", "b_root"}});
  CHECK(rig_of(skeleton).root == 1);
}

TEST_CASE("HandRig::role names every role", "[hand_rig]") {
  const Skeleton skeleton = test::test_skeleton();
  const HandRig rig = rig_of(skeleton);
  CHECK(rig.role(skeleton.find("Hips")) == "root");
  CHECK(rig.role(skeleton.find("Spine")).empty());
  CHECK(rig.role(skeleton.find("RightArm")) == "right.shoulder");
  CHECK(rig.role(skeleton.find("RightForeArm")) == "right.elbow");
  CHECK(rig.role(skeleton.find("RightHand")) == "right.wrist");
  CHECK(rig.role(skeleton.find("LeftHandThumb1")) == "left.thumb.1");
  CHECK(rig.role(skeleton.find("LeftHandPinky3")) == "left.pinky.3");
  CHECK(rig.role(skeleton.find("RightHandMiddle2")) == "right.middle.2");
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (skeleton.joints[j].end_site) CHECK(rig.role(j).empty());
  }
  CHECK(std::string(side_name(Side::kLeft)) == "left");
  CHECK(std::string(side_name(Side::kRight)) == "right");
  const char* expected[] = {"thumb", "index", "middle", "ring", "pinky"};
  for (int f = 0; f < kNumFingers; ++f) {
    CHECK(std::string(finger_name(static_cast<Finger>(f))) == expected[f]);
  }
}

TEST_CASE("ArmRig::finger_joints lists the chains finger by finger", "[hand_rig]") {
  ArmRig arm;
  CHECK_FALSE(arm.has_fingers());
  CHECK_FALSE(arm.has_arm());
  arm.fingers[3] = {7, 8};
  arm.fingers[0] = {3};
  CHECK(arm.has_fingers());
  CHECK(arm.finger_joints() == std::vector<int>{3, 7, 8});
  arm.shoulder = 1;
  arm.elbow = 2;
  CHECK_FALSE(arm.has_arm());
  arm.wrist = 4;
  CHECK(arm.has_arm());
}

TEST_CASE("parse_rig_overrides reads joint/role lines", "[hand_rig]") {
  const std::string text =
      "# my rig\n"
      "\n"
      "Bip01 R Hand   right.wrist   # trailing comment\r\n"
      "\tPalmIndex right.index.1\n"
      "Junk none\n"
      "Pelvis root";
  const Result<RigOverrides> overrides = parse_rig_overrides(text, "rig.txt");
  REQUIRE(overrides.ok());
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"Bip01 R Hand", "right.wrist"},
      {"PalmIndex", "right.index.1"},
      {"Junk", "none"},
      {"Pelvis", "root"}};
  CHECK(overrides.value().assignments == expected);
  const Result<RigOverrides> empty = parse_rig_overrides("", "empty.txt");
  REQUIRE(empty.ok());
  CHECK(empty.value().assignments.empty());
}

TEST_CASE("parse_rig_overrides reports bad lines with file:line", "[hand_rig]") {
  struct Case {
    const char* text;
    const char* prefix;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"A right.wrist\nlonely\n", "rig.txt:2: ", "expected `joint_name role`"},
      {"# c\n\nA right.wirst\n", "rig.txt:3: ", "unknown rig role 'right.wirst'"},
      {"A middle.wrist\n", "rig.txt:1: ", "unknown rig role"},
      {"A right.index.0\n", "rig.txt:1: ", "unknown rig role"},
      {"A right.index.x\n", "rig.txt:1: ", "unknown rig role"},
      {"A right.index.99\n", "rig.txt:1: ", "unknown rig role"},
      {"A right.index\n", "rig.txt:1: ", "unknown rig role"},
      {"A right.wrist\nA left.wrist\n", "rig.txt:2: ", "already assigned at line 1"},
      {"A right.wrist\nB none\nC right.wrist\n",
       "rig.txt:3: ", "role right.wrist is already given to 'A' at line 1"},
  };
  for (const Case& c : cases) {
    INFO(c.text);
    const Result<RigOverrides> overrides = parse_rig_overrides(c.text, "rig.txt");
    REQUIRE_FALSE(overrides.ok());
    CHECK(overrides.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(overrides.error().to_string(), StartsWith(c.prefix));
    CHECK_THAT(overrides.error().to_string(), Contains(c.message));
  }
  // Two joints may both be "none".
  CHECK(parse_rig_overrides("A none\nB none\n", "rig.txt").ok());
}

RigOverrides overrides_of(const std::string& text) {
  Result<RigOverrides> parsed = parse_rig_overrides(text, "test_overrides");
  REQUIRE(parsed.ok());
  return parsed.value();
}

TEST_CASE("find_hand_rig applies overrides over the rules", "[hand_rig]") {
  // Names the rules cannot read: the overrides give the arm, the rules then find the fingers.
  const Skeleton odd = named_skeleton("odd", {{"Pelvis", ""},
                                              {"Bone_007", "Pelvis"},
                                              {"Bone_008", "Bone_007"},
                                              {"Bone_009", "Bone_008"},
                                              {"Knuckle", "Bone_009"},
                                              {"Bone_009_index1", "Knuckle"},
                                              {"Bone_009_index2", "Bone_009_index1"},
                                              {"Bone_009_thumb1", "Bone_009"},
                                              {"Extra", "Bone_009"}});
  CHECK_FALSE(rig_of(odd).arm(Side::kRight).has_arm());
  const HandRig rig = rig_of(odd, overrides_of("Bone_007 right.shoulder\n"
                                               "Bone_008 right.elbow\n"
                                               "Bone_009 right.wrist\n"));
  const ArmRig& arm = rig.arm(Side::kRight);
  CHECK(names_of(odd, {arm.shoulder, arm.elbow, arm.wrist}) ==
        std::vector<std::string>{"Bone_007", "Bone_008", "Bone_009"});
  CHECK(names_of(odd, arm.fingers[1]) ==
        std::vector<std::string>{"Bone_009_index1", "Bone_009_index2"});
  CHECK(names_of(odd, arm.fingers[0]) == std::vector<std::string>{"Bone_009_thumb1"});
  CHECK(rig.role(odd.find("Extra")).empty());
  CHECK(rig.role(odd.find("Knuckle")).empty());
  const HandRig with_knuckle = rig_of(odd, overrides_of("Bone_009 right.wrist\n"
                                                        "Knuckle right.index.1\n"));
  CHECK(names_of(odd, with_knuckle.arm(Side::kRight).fingers[1]) ==
        std::vector<std::string>{"Knuckle", "Bone_009_index1", "Bone_009_index2"});
  CHECK_FALSE(rig.arm(Side::kLeft).has_arm());

  // "Extra" is not below Bone_009_thumb1, so the thumb chain override is refused.
  CHECK(rig_of(odd, overrides_of("Bone_009 right.wrist\n")).arm(Side::kRight).fingers[0].size() ==
        1);
  const Result<HandRig> bad_chain = find_hand_rig(
      odd, overrides_of("Bone_008 right.elbow\nBone_009 right.wrist\nExtra right.thumb.2\n"));
  REQUIRE_FALSE(bad_chain.ok());
  CHECK_THAT(bad_chain.error().to_string(), StartsWith("skeleton 'odd': "));
  CHECK_THAT(bad_chain.error().to_string(), Contains("'Extra' (right.thumb.2) is not below"));

  // On a ZEGGS-like skeleton: drop the tips, move the wrist role, re-root, insert a metacarpal.
  const Skeleton zeggs = named_skeleton("zeggs_like", mixamo_like("", true));
  std::string drop_tips;
  for (const std::string f : {"Thumb", "Index", "Middle", "Ring", "Pinky"}) {
    drop_tips += "RightHand" + f + "4 none\n";
  }
  const HandRig dropped = rig_of(zeggs, overrides_of(drop_tips + "Spine root\n"));
  CHECK(dropped.arm(Side::kRight).finger_joints().size() == 15);
  CHECK(dropped.arm(Side::kLeft).finger_joints().size() == 20);
  CHECK(dropped.role(zeggs.find("RightHandIndex4")).empty());
  CHECK(dropped.root == zeggs.find("Spine"));

  // RightForeArmEnd hangs off the hand beside the fingers: no metacarpal of the index finger.
  const Result<HandRig> not_metacarpal =
      find_hand_rig(zeggs, overrides_of("RightForeArmEnd right.index.1\n"));
  REQUIRE_FALSE(not_metacarpal.ok());
  CHECK_THAT(not_metacarpal.error().to_string(),
             Contains("'RightHandIndex1' (right.index.2) is not below 'RightForeArmEnd'"));
}

TEST_CASE("find_hand_rig refuses overrides that do not fit the skeleton", "[hand_rig]") {
  const Skeleton skeleton = test::test_skeleton();
  struct Case {
    RigOverrides overrides;
    const char* message;
  };
  const std::vector<Case> cases = {
      {{{{"NoSuchJoint", "right.wrist"}}}, "names joint 'NoSuchJoint'"},
      {{{{"RightHand", "right.palm"}}}, "unknown rig role 'right.palm'"},
      {{{{"Spine", "left.index.5"}}}, "at left.index.5 but left.index has only 3 joints"},
  };
  for (const Case& c : cases) {
    INFO(c.message);
    const Result<HandRig> rig = find_hand_rig(skeleton, c.overrides);
    REQUIRE_FALSE(rig.ok());
    CHECK(rig.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(rig.error().to_string(), StartsWith("skeleton 'test_skeleton': "));
    CHECK_THAT(rig.error().to_string(), Contains(c.message));
  }
}

}  // namespace
}  // namespace motiondb
