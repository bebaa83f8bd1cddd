#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <regex>
#include <string>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/eval/plot.h"
#include "motiondb/hand_rig.h"
#include "motiondb/kinematics.h"
#include "motiondb/segmentation.h"
#include "test_util.h"

namespace motiondb {
namespace {

using test::count_of;
using test::rig_of;

// A capture and a "synthesized" copy whose finger channels are another random motion's.
struct Pair {
  Motion captured, synthesized;
  HandRig captured_rig, synthesized_rig;
};

Pair make_pair_of_takes() {
  Pair p;
  p.captured = test::random_motion(test::test_skeleton(), 90, 31);
  p.synthesized = p.captured;
  const Motion other = test::random_motion(test::test_skeleton(), 90, 32);
  p.captured_rig = rig_of(p.captured.skeleton);
  p.synthesized_rig = p.captured_rig;
  for (int s = 0; s < 2; ++s) {
    for (int joint : p.captured_rig.arms[s].finger_joints()) {
      const Joint& j = p.captured.skeleton.joints[joint];
      p.synthesized.channels.middleCols(j.first_channel, 3) =
          other.channels.middleCols(j.first_channel, 3);
    }
  }
  return p;
}

TEST_CASE("joint_flexion_deg measures the bend of the bone, not its twist", "[plot]") {
  const Skeleton skeleton = test::test_skeleton();
  Motion motion;
  motion.skeleton = skeleton;
  motion.channels = ChannelMatrix::Zero(3, skeleton.num_channels());
  const int index1 = skeleton.find("RightHandIndex1");
  const int index3 = skeleton.find("RightHandIndex3");
  const int tip_column = skeleton.joints[index3].first_channel;
  const int column = skeleton.joints[index1].first_channel;  // Z, Y, X rotation
  // Frame 1: 0.6 rad about Z, across the bone (which points along -X): a 34.4 degree bend.
  motion.channels(1, column) = 0.6;
  // Frame 2: 0.6 rad about X, along the bone: a twist, no bend.
  motion.channels(2, column + 2) = 0.6;
  motion.channels(2, tip_column + 1) = 0.3;  // the distal joint bends about Y
  const std::vector<double> flexion = joint_flexion_deg(motion, index1);
  REQUIRE(flexion.size() == 3);
  CHECK(flexion[0] == Approx(0).margin(1e-12));
  CHECK(flexion[1] == Approx(0.6 * 180 / M_PI).epsilon(1e-9));
  CHECK(flexion[2] == Approx(0).margin(1e-9));
  CHECK(joint_flexion_deg(motion, index3)[2] == Approx(0.3 * 180 / M_PI).epsilon(1e-9));

  // A joint whose bone has no length: its whole rotation.
  Skeleton tipped = skeleton;
  tipped.joints[index3 + 1].offset.setZero();  // index3's End Site
  motion.skeleton = tipped;
  motion.channels(2, tip_column) = 0.2;
  motion.channels(2, tip_column + 1) = 0;
  CHECK(joint_flexion_deg(motion, index3)[2] == Approx(0.2 * 180 / M_PI).epsilon(1e-9));
}

TEST_CASE("finger_flexion_svg matches its golden structure", "[plot]") {
  const Pair p = make_pair_of_takes();
  const Result<std::string> svg =
      finger_flexion_svg(PlotTake{&p.captured, &p.captured_rig, "captured <1>.bvh"},
                         PlotTake{&p.synthesized, &p.synthesized_rig, "synthesized.bvh"});
  REQUIRE(svg.ok());
  CHECK(svg.value().rfind("<?xml", 0) == 0);
  CHECK(svg.value().find("captured &lt;1&gt;.bvh") != std::string::npos);
  const std::string structure = test::svg_structure(svg.value());
  // Default: right index, right thumb, left index, left thumb; the thumb's proximal joint is its
  // second (the first is the metacarpal).
  CHECK(count_of(structure, "g class=panel") == 4);
  CHECK(structure.find("data-finger=thumb data-phalanx=proximal "
                       "data-captured-joint=RightHandThumb2") != std::string::npos);
  CHECK(count_of(structure, "polyline class=captured") == 4);
  CHECK(count_of(structure, "polyline class=synthesized") == 4);
  CHECK(test::golden_difference("plot_fingers.structure.txt", structure) == "");

  // One point per frame.
  const std::regex points("class=\"captured\"[^>]*points=\"([^\"]*)\"");
  std::smatch m;
  REQUIRE(std::regex_search(svg.value(), m, points));
  const std::string list = m[1];
  CHECK(std::count(list.begin(), list.end(), ',') == 90);
}

TEST_CASE("finger_flexion_svg bands are the captured take's segments", "[plot]") {
  const Pair p = make_pair_of_takes();
  FingerPlotOptions options;
  options.joints = {"LeftHandIndex2"};
  const Result<std::string> svg =
      finger_flexion_svg(PlotTake{&p.captured, &p.captured_rig, "c.bvh"},
                         PlotTake{&p.synthesized, &p.synthesized_rig, "s.bvh"}, options);
  REQUIRE(svg.ok());
  const PoseTrack poses = root_relative(forward_kinematics(p.captured));
  const Result<HandTrack> track =
      extract_hand_track(p.captured, poses, p.captured_rig, Side::kLeft);
  REQUIRE(track.ok());
  const Result<std::vector<Segment>> segments = segment_hand(track.value(), SegmentationOptions{});
  REQUIRE(segments.ok());
  std::string expected;
  for (const Segment& s : segments.value()) {
    expected += std::string(phase_name(s.phase)) + " " + std::to_string(s.first_frame) + " " +
                std::to_string(s.last_frame) + "\n";
  }
  const std::regex band(
      "class=\"band\" data-hand=\"left\" data-phase=\"(P[1-5])\" data-first=\"(\\d+)\" "
      "data-last=\"(\\d+)\"");
  std::string plotted;
  for (auto it = std::sregex_iterator(svg.value().begin(), svg.value().end(), band);
       it != std::sregex_iterator(); ++it) {
    plotted += (*it)[1].str() + " " + (*it)[2].str() + " " + (*it)[3].str() + "\n";
  }
  CHECK(plotted == expected);
  CHECK(count_of(svg.value(), "class=\"panel\"") == 1);
  CHECK(svg.value().find("data-phalanx=\"middle\" data-captured-joint=\"LeftHandIndex2\"") !=
        std::string::npos);
}

TEST_CASE("finger_flexion_svg pairs joints by role and plots a take without them as none",
          "[plot]") {
  Pair p = make_pair_of_takes();
  // The synthesized take's right hand has no fingers (as if synthesis had none for it).
  p.synthesized_rig.arms[static_cast<int>(Side::kRight)].fingers = {};
  FingerPlotOptions options;
  options.joints = {"RightHandIndex1", "LeftHandPinky3"};
  const Result<std::string> svg =
      finger_flexion_svg(PlotTake{&p.captured, &p.captured_rig, "c.bvh"},
                         PlotTake{&p.synthesized, &p.synthesized_rig, "s.bvh"}, options);
  REQUIRE(svg.ok());
  const std::string structure = test::svg_structure(svg.value());
  CHECK(structure.find("data-captured-joint=RightHandIndex1 data-synthesized-joint=none") !=
        std::string::npos);
  CHECK(
      structure.find("data-captured-joint=LeftHandPinky3 data-synthesized-joint=LeftHandPinky3") !=
      std::string::npos);
  CHECK(count_of(structure, "polyline class=synthesized") == 1);
  CHECK(count_of(structure, "polyline class=captured") == 2);
}

TEST_CASE("finger_flexion_svg rejects bad input naming the take", "[plot]") {
  Pair p = make_pair_of_takes();
  const PlotTake captured{&p.captured, &p.captured_rig, "cap.bvh"};
  const PlotTake synthesized{&p.synthesized, &p.synthesized_rig, "syn.bvh"};
  auto error_of = [](const Result<std::string>& r) {
    REQUIRE_FALSE(r.ok());
    return r.error().to_string();
  };
  FingerPlotOptions options;
  options.joints = {"NoSuchJoint"};
  CHECK_THAT(error_of(finger_flexion_svg(captured, synthesized, options)),
             Catch::StartsWith("cap.bvh: no joint named 'NoSuchJoint' here or in syn.bvh"));
  options.joints = {"RightForeArm"};
  CHECK_THAT(error_of(finger_flexion_svg(captured, synthesized, options)),
             Catch::Contains("cap.bvh: joint 'RightForeArm' is not a finger joint (its rig role "
                             "is right.elbow)"));
  Motion shorter = p.synthesized;
  shorter.channels.conservativeResize(60, Eigen::NoChange);
  CHECK_THAT(
      error_of(finger_flexion_svg(captured, PlotTake{&shorter, &p.synthesized_rig, "short.bvh"})),
      Catch::StartsWith("short.bvh: has 60 frames") && Catch::Contains("cap.bvh has 90"));
  HandRig none = p.captured_rig;
  for (ArmRig& arm : none.arms) arm.fingers = {};
  CHECK_THAT(error_of(finger_flexion_svg(PlotTake{&p.captured, &none, "a.bvh"},
                                         PlotTake{&p.synthesized, &none, "b.bvh"})),
             Catch::StartsWith("a.bvh: neither it nor b.bvh has finger joints"));
}

TEST_CASE("finger_flexion_svg on a ZEGGS take against itself", "[plot][realdata]") {
  const Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  REQUIRE(zeggs.ok());
  const HandRig rig = rig_of(zeggs.value().skeleton);
  const Result<std::string> svg = finger_flexion_svg(PlotTake{&zeggs.value(), &rig, "z.bvh"},
                                                     PlotTake{&zeggs.value(), &rig, "z.bvh"});
  REQUIRE(svg.ok());
  const std::string structure = test::svg_structure(svg.value());
  CHECK(count_of(structure, "g class=panel") == 4);
  CHECK(structure.find("data-captured-joint=RightHandThumb2") != std::string::npos);
  CHECK(structure.find("data-captured-joint=LeftHandIndex1") != std::string::npos);
  CHECK(count_of(structure, "rect class=band") > 100);
  CHECK(svg.value().find("mean |difference| 0.0°") != std::string::npos);
}

}  // namespace
}  // namespace motiondb
