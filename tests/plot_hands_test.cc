#include <catch2/catch.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"
#include "motiondb/eval/plot.h"
#include "motiondb/hand_rig.h"
#include "test_util.h"

namespace motiondb {
namespace {

using test::count_of;
using test::rig_of;

// The x coordinates of a polyline's points.
std::vector<double> xs_of(const std::string& points) {
  std::vector<double> xs;
  std::istringstream in(points);
  std::string pair;
  while (in >> pair) xs.push_back(std::stod(pair.substr(0, pair.find(','))));
  return xs;
}

TEST_CASE("hands_svg matches its golden structure", "[plot]") {
  const Motion captured = test::random_motion(test::test_skeleton(), 60, 41);
  const Motion synthesized = test::random_motion(test::test_skeleton(), 60, 42);
  const HandRig rig = rig_of(captured.skeleton);
  const Result<std::string> svg = hands_svg(
      {PlotTake{&captured, &rig, "captured.bvh"}, PlotTake{&synthesized, &rig, "synth.bvh"}},
      {0, 30, 59});
  REQUIRE(svg.ok());
  const std::string structure = test::svg_structure(svg.value());
  // 2 takes x 3 frames x 2 views x 2 hands, 5 fingers each.
  CHECK(count_of(structure, "g class=hand") == 24);
  CHECK(count_of(structure, "polyline class=finger") == 120);
  CHECK(count_of(structure, "circle class=wrist") == 24);
  CHECK(structure.find("g class=hand data-take=1 data-name=synth.bvh data-frame=59 "
                       "data-view=side data-hand=left data-fingers=5") != std::string::npos);
  CHECK(structure.find("polyline class=finger data-finger=pinky data-joints=3") !=
        std::string::npos);
  CHECK(test::golden_difference("plot_hands.structure.txt", structure) == "");
}

TEST_CASE("hands_svg front view shows the right hand on the viewer's left", "[plot]") {
  // At rest the test skeleton's right fingers point along -X (the character's right): in the
  // front view each right finger runs leftwards from the wrist, each left finger rightwards.
  Motion rest;
  rest.skeleton = test::test_skeleton();
  rest.channels = ChannelMatrix::Zero(1, rest.skeleton.num_channels());
  const HandRig rig = rig_of(rest.skeleton);
  const Result<std::string> svg = hands_svg({PlotTake{&rest, &rig, "rest.bvh"}}, {0});
  REQUIRE(svg.ok());
  for (const char* hand : {"right", "left"}) {
    INFO(hand);
    const std::regex group(std::string("data-view=\"front\" data-hand=\"") + hand +
                           "\"[^>]*>\\n<rect[^>]*/>\\n(?:<line[^>]*/>\\n)?<polyline[^>]*points=\""
                           "([^\"]*)\"");
    std::smatch m;
    REQUIRE(std::regex_search(svg.value(), m, group));
    const std::vector<double> xs = xs_of(m[1]);
    REQUIRE(xs.size() == 5);  // wrist, 3 joints, End Site
    if (std::string(hand) == "right") {
      CHECK(xs.back() < xs.front() - 10);
    } else {
      CHECK(xs.back() > xs.front() + 10);
    }
  }
}

TEST_CASE("hands_svg rejects bad input naming the take", "[plot]") {
  const Motion motion = test::random_motion(test::test_skeleton(), 20, 43);
  const HandRig rig = rig_of(motion.skeleton);
  auto error_of = [](const Result<std::string>& r) {
    REQUIRE_FALSE(r.ok());
    return r.error().to_string();
  };
  CHECK(error_of(hands_svg({PlotTake{&motion, &rig, "m.bvh"}}, {5, 20})) ==
        "m.bvh: frame 20 is outside the take (20 frames, 0..19)");
  CHECK(error_of(hands_svg({PlotTake{&motion, &rig, "m.bvh"}}, {})) == "m.bvh: no frames to draw");
  CHECK(error_of(hands_svg({}, {0})) == "hands_svg: no takes to draw");
  HandRig armless = rig;
  for (ArmRig& arm : armless.arms) arm = ArmRig{};
  CHECK_THAT(error_of(hands_svg({PlotTake{&motion, &armless, "a.bvh"}}, {0})),
             Catch::StartsWith("a.bvh: no wrist found on either side"));
}

TEST_CASE("hands_svg draws the shared rigs: ZEGGS, GENEA, CMU and finger-less Bandai",
          "[plot][realdata]") {
  const Result<Motion> zeggs = read_bvh(test::data_dir() / "zeggs" / "067_Speech_2_x_1_0.bvh");
  const Result<Motion> genea = read_bvh(test::data_dir() / "genea2023_twh" / "sample1.bvh");
  const Result<Motion> bandai =
      read_bvh(test::data_dir() / "bandai2_gestures" / "dataset-2_wave-right-hand_normal_001.bvh");
  const Result<AsfSkeleton> asf = read_asf(test::data_dir() / "cmu_subject02" / "02.asf");
  REQUIRE(zeggs.ok());
  REQUIRE(genea.ok());
  REQUIRE(bandai.ok());
  REQUIRE(asf.ok());
  const Result<Motion> cmu =
      read_amc(test::data_dir() / "cmu_subject02" / "02_01.amc", asf.value());
  REQUIRE(cmu.ok());
  const HandRig zr = rig_of(zeggs.value().skeleton), gr = rig_of(genea.value().skeleton);
  const HandRig br = rig_of(bandai.value().skeleton), cr = rig_of(cmu.value().skeleton);
  const Result<std::string> svg =
      hands_svg({PlotTake{&zeggs.value(), &zr, "zeggs"}, PlotTake{&genea.value(), &gr, "genea"},
                 PlotTake{&cmu.value(), &cr, "cmu"}, PlotTake{&bandai.value(), &br, "bandai"}},
                {0, 100});
  REQUIRE(svg.ok());
  const std::string structure = test::svg_structure(svg.value());
  CHECK(count_of(structure, "g class=hand") == 4 * 2 * 2 * 2);
  CHECK(count_of(structure,
                 "data-name=zeggs data-frame=100 data-view=front data-hand=right "
                 "data-fingers=5") == 1);
  CHECK(count_of(structure,
                 "data-name=cmu data-frame=0 data-view=side data-hand=left "
                 "data-fingers=2") == 1);
  CHECK(count_of(structure,
                 "data-name=bandai data-frame=0 data-view=front data-hand=right "
                 "data-fingers=0") == 1);
  // Per drawn hand: 5 ZEGGS and 5 GENEA chains, CMU thumb + mitten, no Bandai fingers.
  CHECK(count_of(structure, "polyline class=finger") == 2 * 2 * 2 * (5 + 5 + 2));
}

}  // namespace
}  // namespace motiondb
