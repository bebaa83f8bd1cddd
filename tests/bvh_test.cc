#include "motiondb/bvh.h"

#include <catch2/catch.hpp>
#include <climits>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "motiondb/kinematics.h"
#include "test_util.h"

namespace motiondb {
namespace {

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

constexpr double kDeg = M_PI / 180.0;

// Lines are numbered for the error tests below.
const char kSmall[] =
    "HIERARCHY\n"                                                                 // 1
    "ROOT Hips\n"                                                                 // 2
    "{\n"                                                                         // 3
    "\tOFFSET 0 90 0\n"                                                           // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"  // 5
    "\tJOINT Spine\n"                                                             // 6
    "\t{\n"                                                                       // 7
    "\t\tOFFSET 0 10 0\n"                                                         // 8
    "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"                              // 9
    "\t\tEnd Site\n"                                                              // 10
    "\t\t{\n"                                                                     // 11
    "\t\t\tOFFSET 0 5 0\n"                                                        // 12
    "\t\t}\n"                                                                     // 13
    "\t}\n"                                                                       // 14
    "}\n"                                                                         // 15
    "MOTION\n"                                                                    // 16
    "Frames: 2\n"                                                                 // 17
    "Frame Time: 0.033333\n"                                                      // 18
    "0 90 0 0 0 0 0 0 0\n"                                                        // 19
    "1 91 1 10 20 30 5 -5 2.5\n";                                                 // 20

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  size_t at = 0;
  while ((at = text.find(from, at)) != std::string::npos) {
    text.replace(at, from.size(), to);
    at += to.size();
  }
  return text;
}

Motion parse_ok(std::string_view text, std::string_view name = "test.bvh",
                const BvhLimits& limits = {}) {
  Result<Motion> motion = parse_bvh(text, name, limits);
  if (!motion.ok()) FAIL(motion.error().to_string());
  return std::move(motion).value();
}

Error parse_error(std::string_view text, std::string_view name = "test.bvh",
                  const BvhLimits& limits = {}) {
  Result<Motion> motion = parse_bvh(text, name, limits);
  if (motion.ok()) FAIL("parse_bvh accepted input that must fail");
  return motion.error();
}

// Same skeleton (every field) and channels within tolerance.
void require_same_motion(const Motion& a, const Motion& b, double tolerance) {
  REQUIRE(a.skeleton.num_joints() == b.skeleton.num_joints());
  for (int i = 0; i < a.skeleton.num_joints(); ++i) {
    const Joint& x = a.skeleton.joints[i];
    const Joint& y = b.skeleton.joints[i];
    INFO("joint " << i << " " << x.name);
    CHECK(x.name == y.name);
    CHECK(x.parent == y.parent);
    CHECK(x.end_site == y.end_site);
    CHECK(x.channels == y.channels);
    CHECK(x.first_channel == y.first_channel);
    CHECK((x.offset - y.offset).cwiseAbs().maxCoeff() <= tolerance);
    CHECK(x.axis.coeffs() == y.axis.coeffs());
  }
  CHECK(a.skeleton.metres_per_unit == b.skeleton.metres_per_unit);
  CHECK(std::abs(a.frame_time - b.frame_time) <= 1e-12);
  REQUIRE(a.channels.rows() == b.channels.rows());
  REQUIRE(a.channels.cols() == b.channels.cols());
  if (a.channels.size() > 0) {
    CHECK((a.channels - b.channels).cwiseAbs().maxCoeff() <= tolerance);
  }
}

int count_named_joints(const Skeleton& skeleton) {
  int named = 0;
  for (const Joint& joint : skeleton.joints) named += joint.end_site ? 0 : 1;
  return named;
}

size_t count_occurrences(const std::string& text, const std::string& needle) {
  size_t count = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) {
    ++count;
  }
  return count;
}

}  // namespace

TEST_CASE("parse_bvh reads a small file into the motion model", "[bvh]") {
  const Motion motion = parse_ok(kSmall);
  const Skeleton& skeleton = motion.skeleton;
  REQUIRE(skeleton.num_joints() == 3);
  REQUIRE(skeleton.num_channels() == 9);

  const Joint& hips = skeleton.joints[0];
  CHECK(hips.name == "Hips");
  CHECK(hips.parent == -1);
  CHECK(hips.first_channel == 0);
  CHECK(hips.offset == Eigen::Vector3d(0, 90, 0));
  CHECK(hips.channels == std::vector<ChannelType>{ChannelType::kXposition, ChannelType::kYposition,
                                                  ChannelType::kZposition, ChannelType::kZrotation,
                                                  ChannelType::kXrotation,
                                                  ChannelType::kYrotation});
  const Joint& spine = skeleton.joints[1];
  CHECK(spine.name == "Spine");
  CHECK(spine.parent == 0);
  CHECK(spine.first_channel == 6);
  CHECK(spine.channels == std::vector<ChannelType>{ChannelType::kZrotation, ChannelType::kXrotation,
                                                   ChannelType::kYrotation});
  const Joint& tip = skeleton.joints[2];
  CHECK(tip.end_site);
  CHECK(tip.name.empty());
  CHECK(tip.parent == 1);
  CHECK(tip.channels.empty());
  CHECK(tip.offset == Eigen::Vector3d(0, 5, 0));
  CHECK(skeleton.find("Spine") == 1);

  CHECK(motion.frame_time == 0.033333);
  REQUIRE(motion.num_frames() == 2);
  // Positions as written, rotations converted from degrees to radians.
  const double expected[9] = {1,         91,       1,         10 * kDeg, 20 * kDeg,
                              30 * kDeg, 5 * kDeg, -5 * kDeg, 2.5 * kDeg};
  for (int c = 0; c < 9; ++c) {
    INFO("column " << c);
    CHECK(motion.channels(0, c) == (c == 1 ? 90.0 : 0.0));
    CHECK(motion.channels(1, c) == Approx(expected[c]).epsilon(1e-15));
  }
  // Rest pose 105 units tall: centimetres.
  CHECK(skeleton.metres_per_unit == 0.01);
}

TEST_CASE("parse_bvh accepts any channel subset and order on any joint", "[bvh]") {
  const std::string text =
      "HIERARCHY\n"
      "ROOT Root\n{\n"
      "  OFFSET 1 2 3\n"
      "  CHANNELS 3 Yrotation Xrotation Zrotation\n"  // a root without positions
      "  JOINT Six\n  {\n"
      "    OFFSET 0 1 0\n"
      "    CHANNELS 6 Zrotation Xposition Yrotation Yposition Xrotation Zposition\n"
      "    JOINT One\n    {\n"
      "      OFFSET 0 1 0\n"
      "      CHANNELS 1 Xrotation\n"
      "      End Site\n      {\n        OFFSET 0 1 0\n      }\n"
      "    }\n"
      "    JOINT Zero\n    {\n"  // a real JOINT sibling of a chain, without channels
      "      OFFSET 1 0 0\n"
      "      CHANNELS 0\n"
      "    }\n"
      "    JOINT NoChannelsLine\n    {\n"
      "      OFFSET -1 0 0\n"
      "    }\n"
      "    JOINT Positions\n    {\n"
      "      OFFSET 0 0 1\n"
      "      CHANNELS 2 zposition XPOSITION\n"  // channel names are case-insensitive
      "    }\n"
      "  }\n"
      "}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.01\n"
      "1 2 3 4 5 6 7 8 9 10 11 12\n";
  const Motion motion = parse_ok(text);
  const Skeleton& skeleton = motion.skeleton;
  REQUIRE(skeleton.num_joints() == 7);
  REQUIRE(skeleton.num_channels() == 12);
  REQUIRE(motion.num_frames() == 1);

  const std::vector<std::string> names = {"Root",           "Six",      "One", "", "Zero",
                                          "NoChannelsLine", "Positions"};
  const std::vector<int> parents = {-1, 0, 1, 2, 1, 1, 1};
  const std::vector<int> first_channels = {0, 3, 9, 10, 10, 10, 10};
  const std::vector<size_t> channel_counts = {3, 6, 1, 0, 0, 0, 2};
  for (int i = 0; i < 7; ++i) {
    INFO("joint " << i);
    CHECK(skeleton.joints[i].name == names[i]);
    CHECK(skeleton.joints[i].parent == parents[i]);
    CHECK(skeleton.joints[i].end_site == (i == 3));
    CHECK(skeleton.joints[i].channels.size() == channel_counts[i]);
    if (!skeleton.joints[i].channels.empty()) {
      CHECK(skeleton.joints[i].first_channel == first_channels[i]);
    }
  }
  CHECK(skeleton.joints[1].channels ==
        std::vector<ChannelType>{ChannelType::kZrotation, ChannelType::kXposition,
                                 ChannelType::kYrotation, ChannelType::kYposition,
                                 ChannelType::kXrotation, ChannelType::kZposition});
  CHECK(skeleton.joints[6].channels ==
        std::vector<ChannelType>{ChannelType::kZposition, ChannelType::kXposition});
  // Every column converted according to its own channel type.
  const double expected[12] = {1 * kDeg, 2 * kDeg, 3 * kDeg, 4 * kDeg,  5,  6 * kDeg,
                               7,        8 * kDeg, 9,        10 * kDeg, 11, 12};
  for (int c = 0; c < 12; ++c) {
    INFO("column " << c);
    CHECK(motion.channels(0, c) == Approx(expected[c]).epsilon(1e-15));
  }
  // Rest-pose size 3 units: metres.
  CHECK(skeleton.metres_per_unit == 1.0);
}

TEST_CASE("parse_bvh guesses the length unit from the rest-pose size", "[bvh]") {
  // The bounding box includes the origin: kSmall spans 0..105 in Y. Scale its offsets to change
  // that size, or lay it along Z.
  auto scaled = [](double factor) {
    std::string text = kSmall;
    text = replace_all(text, "OFFSET 0 90 0", "OFFSET 0 " + std::to_string(90 * factor) + " 0");
    text = replace_all(text, "OFFSET 0 10 0", "OFFSET 0 " + std::to_string(10 * factor) + " 0");
    text = replace_all(text, "OFFSET 0 5 0", "OFFSET 0 " + std::to_string(5 * factor) + " 0");
    return text;
  };
  CHECK(parse_ok(scaled(0.01)).skeleton.metres_per_unit == 1.0);
  CHECK(parse_ok(scaled(20.0 / 105)).skeleton.metres_per_unit == 1.0);  // exactly 20: metres
  CHECK(parse_ok(scaled(21.0 / 105)).skeleton.metres_per_unit == 0.01);
  CHECK(parse_ok(scaled(1.0)).skeleton.metres_per_unit == 0.01);
  CHECK(parse_ok(scaled(10.0)).skeleton.metres_per_unit == 0.001);
  // Z-up: the same size along another axis gives the same guess.
  const std::string z_up =
      replace_all(replace_all(replace_all(kSmall, "OFFSET 0 90 0", "OFFSET 0 0 90"),
                              "OFFSET 0 10 0", "OFFSET 0 0 10"),
                  "OFFSET 0 5 0", "OFFSET 0 0 5");
  CHECK(parse_ok(z_up).skeleton.metres_per_unit == 0.01);
}

TEST_CASE("parse_bvh reads whitespace, line-ending and number-format variants identically",
          "[bvh]") {
  const Motion baseline = parse_ok(kSmall);
  const std::string small = kSmall;
  const std::map<std::string, std::string> variants = {
      {"CRLF", replace_all(small, "\n", "\r\n")},
      {"tabs", replace_all(small, " ", "\t")},
      {"spaces", replace_all(small, "\t", "    ")},
      {"no final newline", small.substr(0, small.size() - 1)},
      {"CRLF, no final newline", replace_all(small.substr(0, small.size() - 1), "\n", "\r\n")},
      {"blank lines", replace_all(replace_all(small, "MOTION\n", "\n\nMOTION\n"), "0 0 0 0\n",
                                  "0 0 0 0\n\n  \t\n") +
                          "\n\n"},
      {"Frames:<tab>", replace_all(small, "Frames: 2", "Frames:\t2")},
      {"Frames :", replace_all(small, "Frames: 2", "Frames :  2")},
      {"Frames:2", replace_all(small, "Frames: 2", "Frames:2")},
      {"Frame Time:<tab>", replace_all(small, "Frame Time: ", "Frame Time:\t")},
      {"Frame  Time :", replace_all(small, "Frame Time: ", "Frame \t Time :")},
      {"lower-case keywords",
       replace_all(replace_all(small, "Frame Time", "frame time"), "End Site", "end site")},
      {"Frame Time first", replace_all(small, "Frames: 2\nFrame Time: 0.033333\n",
                                       "Frame Time: 0.033333\nFrames: 2\n")},
      {"scientific notation", replace_all(small, "1 91 1 10 20 30 5 -5 2.5",
                                          "1e0 9.1E1 +1 1.0e+1 2e1 300e-1 0.5e1 -5 25e-1")},
      {"braces on the keyword line", replace_all(replace_all(small, "ROOT Hips\n{", "ROOT Hips {"),
                                                 "End Site\n\t\t{", "End Site{")},
      {"byte-order mark", "\xEF\xBB\xBF" + small},
      {"Frame Time in scientific notation", replace_all(small, "0.033333", "3.3333e-2")},
  };
  for (const auto& [name, text] : variants) {
    INFO("variant: " << name);
    const Result<Motion> motion = parse_bvh(text, "variant.bvh");
    REQUIRE(motion.ok());
    require_same_motion(motion.value(), baseline, 0.0);
  }
}

TEST_CASE("parse_bvh rejects every file of the bad-input corpus with its expected message",
          "[bvh]") {
  // Each tests/bad_input/bvh/NAME.bvh has NAME.expected with "line: N", "code: C", "text: T":
  // the error must print as "NAME.bvh:N: ..." containing T, with error code C.
  const std::map<std::string, ErrorCode> codes = {{"invalid_input", ErrorCode::kInvalidInput},
                                                  {"limit_exceeded", ErrorCode::kLimitExceeded},
                                                  {"unsupported", ErrorCode::kUnsupported}};
  const std::filesystem::path dir = test::source_dir() / "bad_input" / "bvh";
  int fixtures = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".bvh") continue;
    const std::string name = entry.path().filename().string();
    INFO("fixture " << name);
    std::filesystem::path expected_path = entry.path();
    expected_path.replace_extension(".expected");
    REQUIRE(std::filesystem::exists(expected_path));
    std::map<std::string, std::string> expected;
    std::istringstream lines(test::read_file(expected_path));
    for (std::string line; std::getline(lines, line);) {
      const size_t colon = line.find(": ");
      if (colon != std::string::npos) expected[line.substr(0, colon)] = line.substr(colon + 2);
    }
    REQUIRE(expected.count("line") == 1);
    REQUIRE(expected.count("text") == 1);
    REQUIRE(codes.count(expected["code"]) == 1);

    const Error error = parse_error(test::read_file(entry.path()), name);
    CHECK_THAT(error.to_string(), StartsWith(name + ":" + expected["line"] + ": "));
    CHECK_THAT(error.what(), Contains(expected["text"]));
    CHECK(error.where() == name + ":" + expected["line"]);
    CHECK(error.code() == codes.at(expected["code"]));
    ++fixtures;
  }
  CHECK(fixtures >= 20);
}

TEST_CASE("parse_bvh refuses more joints than BvhLimits::max_joints", "[bvh]") {
  std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n";
  for (int i = 0; i < 12; ++i) text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n}\n";
  text += "}\nMOTION\nFrames: 0\nFrame Time: 0.1\n";
  BvhLimits limits;
  limits.max_joints = 13;
  CHECK(parse_ok(text, "joints.bvh", limits).skeleton.num_joints() == 13);
  limits.max_joints = 10;
  const Error error = parse_error(text, "joints.bvh", limits);
  CHECK(error.code() == ErrorCode::kLimitExceeded);
  // Joint 11 (j9) is on line 5 + 9 * 4.
  CHECK_THAT(error.to_string(), StartsWith("joints.bvh:41: more than 10 joints"));
}

TEST_CASE("parse_bvh parses deep nesting iteratively and refuses depth beyond the limit", "[bvh]") {
  auto nested = [](int depth) {
    std::string text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n";
    for (int i = 1; i < depth; ++i) {
      text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n";
    }
    text += std::string(static_cast<size_t>(depth), '}');
    text += "\nMOTION\nFrames: 1\nFrame Time: 0.1\n";
    for (int i = 0; i < depth; ++i) text += i == 0 ? "1" : " 1";
    return text + "\n";
  };
  // 100000 levels would overflow the stack of a recursive parser or writer.
  BvhLimits generous;
  generous.max_depth = 200000;
  generous.max_joints = 200000;
  const Motion deep = parse_ok(nested(100000), "deep.bvh", generous);
  CHECK(deep.skeleton.num_joints() == 100000);
  CHECK(deep.skeleton.joints.back().parent == 99998);
  require_same_motion(parse_ok(write_bvh(deep), "deep.bvh", generous), deep, 1e-9);

  CHECK(parse_ok(nested(1000)).skeleton.num_joints() == 1000);
  const Error error = parse_error(nested(1001), "deep.bvh");
  CHECK(error.code() == ErrorCode::kLimitExceeded);
  // Joint 1001 (j1000) opens on line 2 + 1000 * 4.
  CHECK_THAT(error.to_string(), StartsWith("deep.bvh:4002: joints nested more than 1000 deep"));
}

TEST_CASE("parse_bvh refuses a line longer than BvhLimits::max_line_bytes", "[bvh]") {
  const std::string huge_name(5u << 20, 'a');
  const std::string text = replace_all(kSmall, "JOINT Spine", "JOINT " + huge_name);
  const Error error = parse_error(text, "long.bvh");
  CHECK(error.code() == ErrorCode::kLimitExceeded);
  CHECK_THAT(error.to_string(), StartsWith("long.bvh:6: line is 5242887 bytes long"));
  CHECK(error.to_string().size() < 200);

  // The longest line of kSmall is the root's CHANNELS line: the limit is inclusive.
  const size_t longest =
      std::string("\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
          .size();
  BvhLimits limits;
  limits.max_line_bytes = static_cast<long>(longest);
  CHECK(parse_ok(kSmall, "limit.bvh", limits).num_frames() == 2);
  limits.max_line_bytes = static_cast<long>(longest) - 1;
  CHECK_THAT(parse_error(kSmall, "limit.bvh", limits).to_string(),
             StartsWith("limit.bvh:5: line is " + std::to_string(longest) + " bytes long"));
  limits.max_line_bytes = 80;
  const Error frame_error = parse_error(
      replace_all(kSmall, "0 90 0 0 0 0 0 0 0", "0 90 0 0 0 0 0 0 " + std::string(100, '0')),
      "limit.bvh", limits);
  CHECK_THAT(frame_error.to_string(), StartsWith("limit.bvh:19: line is 117 bytes long"));
}

TEST_CASE("parse_bvh does not allocate a declared frame count the input cannot hold", "[bvh]") {
  // 10^15 frames x 9 channels would be 72 PB; only the two lines present are parsed.
  BvhLimits limits;
  limits.max_frames = LONG_MAX;
  const Error error =
      parse_error(replace_all(kSmall, "Frames: 2", "Frames: 1000000000000000"), "big.bvh", limits);
  CHECK(error.code() == ErrorCode::kInvalidInput);
  CHECK(error.to_string() ==
        "big.bvh:17: MOTION declares 'Frames: 1000000000000000' but only 2 frame lines follow "
        "(the input ends at line 20)");
  // A bad value is still found at its line when the rows go to the scratch buffer.
  const Error value_error = parse_error(
      replace_all(replace_all(kSmall, "Frames: 2", "Frames: 1000000000000000"), "2.5", "x"),
      "big.bvh", limits);
  CHECK_THAT(value_error.to_string(), StartsWith("big.bvh:20: expected a number, found 'x'"));
}

TEST_CASE("read_bvh reads a file and names its path in errors", "[bvh]") {
  const std::filesystem::path dir = test::temp_dir("bvh_read");
  const std::filesystem::path path = dir / "small.bvh";
  std::ofstream(path, std::ios::binary) << kSmall;
  const Result<Motion> motion = read_bvh(path);
  REQUIRE(motion.ok());
  require_same_motion(motion.value(), parse_ok(kSmall), 0.0);

  const std::filesystem::path fixture =
      test::source_dir() / "bad_input" / "bvh" / "frames_fewer.bvh";
  const Result<Motion> bad = read_bvh(fixture);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where() == fixture.string() + ":17");

  const Result<Motion> missing = read_bvh(dir / "missing.bvh");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK(missing.error().where() == (dir / "missing.bvh").string());

  const Result<Motion> directory = read_bvh(dir);
  REQUIRE_FALSE(directory.ok());
  CHECK(directory.error().code() == ErrorCode::kIoError);
}

TEST_CASE("write_bvh then parse_bvh round-trips random motion", "[bvh][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 9u));
  INFO("seed " << seed);
  const Motion motion = test::random_motion(test::test_skeleton(), 90, seed);
  const std::string text = write_bvh(motion);
  Motion parsed = parse_ok(text, "random.bvh");
  parsed.skeleton.name = motion.skeleton.name;  // BVH carries no skeleton name
  require_same_motion(parsed, motion, 1e-6);
  // Deterministic: the same motion gives the same bytes, and writing the parsed copy too.
  CHECK(write_bvh(motion) == text);
  CHECK(write_bvh(parsed) == text);
}

TEST_CASE("write_bvh writes the standard layout", "[bvh]") {
  const std::string text = write_bvh(parse_ok(kSmall));
  CHECK(text ==
        "HIERARCHY\n"
        "ROOT Hips\n"
        "{\n"
        "\tOFFSET 0 90 0\n"
        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "\tJOINT Spine\n"
        "\t{\n"
        "\t\tOFFSET 0 10 0\n"
        "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
        "\t\tEnd Site\n"
        "\t\t{\n"
        "\t\t\tOFFSET 0 5 0\n"
        "\t\t}\n"
        "\t}\n"
        "}\n"
        "MOTION\n"
        "Frames: 2\n"
        "Frame Time: 0.033333\n"
        "0 90 0 0 0 0 0 0 0\n"
        "1 91 1 10 20 30 5 -5 2.5\n");
}

TEST_CASE("write_bvh converts joints with a non-identity axis to Euler channels", "[bvh]") {
  Motion motion = test::random_motion(test::test_skeleton(), 30, 7);
  const int arm = motion.skeleton.find("RightArm");
  const int hand = motion.skeleton.find("RightHand");
  REQUIRE(arm > 0);
  REQUIRE(hand > 0);
  motion.skeleton.joints[arm].axis = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
  motion.skeleton.joints[hand].axis = Eigen::AngleAxisd(-1.2, Eigen::Vector3d::UnitX());

  const Motion parsed = parse_ok(write_bvh(motion), "axis.bvh");
  const Motion euler = with_euler_channels(motion);
  Motion expected = euler;
  expected.skeleton.name.clear();
  require_same_motion(parsed, expected, 1e-6);
  // Same world motion as the original.
  const PoseTrack a = forward_kinematics(motion);
  const PoseTrack b = forward_kinematics(parsed);
  REQUIRE(a.positions.size() == b.positions.size());
  double worst = 0;
  for (size_t i = 0; i < a.positions.size(); ++i) {
    worst = std::max(worst, (a.positions[i] - b.positions[i]).norm());
  }
  CHECK(worst < 1e-6);
}

TEST_CASE("write_bvh writes lengths in a unit that parse_bvh guesses back", "[bvh]") {
  const Motion base = test::random_motion(test::test_skeleton(), 10, 3);
  // {metres_per_unit of the motion, unit parse_bvh must come back with}
  const std::vector<std::pair<double, double>> cases = {
      {0.01, 0.01},    // centimetres, kept
      {0.0254, 0.01},  // inches: written as centimetres
      {0.0564, 0.01},  // CMU ASF units: centimetres
      {0.0001, 1.0},   // a 1.7 cm skeleton: written in metres
      {0.5, 0.001},    // an 85 m giant: millimetres
  };
  for (const auto& [unit, written] : cases) {
    INFO("metres_per_unit " << unit);
    Motion motion = base;
    motion.skeleton.metres_per_unit = unit;
    const Motion parsed = parse_ok(write_bvh(motion), "unit.bvh");
    CHECK(parsed.skeleton.metres_per_unit == written);
    const double scale = unit / written;
    for (int i = 0; i < motion.skeleton.num_joints(); ++i) {
      CHECK((parsed.skeleton.joints[i].offset - motion.skeleton.joints[i].offset * scale)
                .cwiseAbs()
                .maxCoeff() < 1e-6);
    }
    // Hips Xposition scales, Hips Zrotation does not.
    CHECK(parsed.channels(4, 0) == Approx(motion.channels(4, 0) * scale).margin(1e-6));
    CHECK(parsed.channels(4, 3) == Approx(motion.channels(4, 3)).margin(1e-9));
  }
}

TEST_CASE("write_bvh keeps unusual structures parseable", "[bvh]") {
  Motion motion = parse_ok(kSmall);
  // An unnamed joint, a name with spaces, an end site joint that kept channels.
  Joint leaf;
  leaf.parent = 1;
  leaf.offset = Eigen::Vector3d(1, 0, 0);
  leaf.first_channel = 9;
  leaf.channels = {ChannelType::kYrotation};
  motion.skeleton.joints[1].name = "Upper Spine";
  motion.skeleton.joints.push_back(leaf);
  motion.channels.conservativeResize(Eigen::NoChange, 10);
  motion.channels.col(9).setConstant(0.25);
  const Motion parsed = parse_ok(write_bvh(motion), "odd.bvh");
  REQUIRE(parsed.skeleton.num_joints() == 4);
  CHECK(parsed.skeleton.joints[1].name == "Upper_Spine");
  CHECK(parsed.skeleton.joints[3].name == "joint3");
  CHECK(parsed.skeleton.joints[3].parent == 1);
  CHECK((parsed.channels.col(9).array() - 0.25).abs().maxCoeff() < 1e-9);

  Motion empty = parse_ok(replace_all(replace_all(kSmall, "Frames: 2", "Frames: 0"),
                                      "0 90 0 0 0 0 0 0 0\n1 91 1 10 20 30 5 -5 2.5\n", ""));
  CHECK(empty.num_frames() == 0);
  require_same_motion(parse_ok(write_bvh(empty)), empty, 0.0);
}

TEST_CASE("save_bvh writes through a temporary file and reports failures", "[bvh]") {
  const std::filesystem::path dir = test::temp_dir("bvh_save");
  const std::filesystem::path path = dir / "out.bvh";
  const Motion motion = test::random_motion(test::test_skeleton(), 20, 11);
  std::ofstream(path) << "old contents";
  const Status saved = save_bvh(motion, path);
  REQUIRE(saved.ok());
  CHECK(test::read_file(path) == write_bvh(motion));
  CHECK_FALSE(std::filesystem::exists(dir / "out.bvh.tmp"));

  const Status no_dir = save_bvh(motion, dir / "no_such_dir" / "out.bvh");
  REQUIRE_FALSE(no_dir.ok());
  CHECK(no_dir.error().code() == ErrorCode::kIoError);
  CHECK_THAT(no_dir.error().where(), Contains("no_such_dir"));

  Motion bad = motion;
  bad.channels(3, 4) = std::nan("");
  const Status not_finite = save_bvh(bad, dir / "bad.bvh");
  REQUIRE_FALSE(not_finite.ok());
  CHECK(not_finite.error().code() == ErrorCode::kInvalidInput);
  CHECK(not_finite.error().where() == (dir / "bad.bvh").string());
  CHECK_FALSE(std::filesystem::exists(dir / "bad.bvh"));
  CHECK_FALSE(std::filesystem::exists(dir / "bad.bvh.tmp"));

  Motion narrow = motion;
  narrow.channels.conservativeResize(Eigen::NoChange, motion.channels.cols() - 1);
  CHECK_FALSE(save_bvh(narrow, dir / "narrow.bvh").ok());
}

// ---------------------------------------------------------------------------------------------
// Real captures (../shared/data)

namespace {

struct SharedFile {
  std::string path;
  int named_joints;
  int channels;
  int frames;
  double frame_time;
};

std::vector<std::filesystem::path> shared_bvh_files() {
  std::vector<std::filesystem::path> files;
  for (const char* folder : {"zeggs", "genea2023_twh", "bandai1_gestures", "bandai2_gestures"}) {
    const std::filesystem::path dir = test::data_dir() / folder;
    if (!std::filesystem::is_directory(dir)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().extension() == ".bvh") files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

TEST_CASE("parse_bvh reads the shared captures with their documented sizes", "[bvh][realdata]") {
  // Counts from ../shared/data/README.md. "Joints" are ROOT/JOINT entries; End Sites are extra
  // joints in the model (end_site = true), counted separately against the file's "End Site"s.
  const std::vector<SharedFile> files = {
      {"zeggs/067_Speech_2_x_1_0.bvh", 75, 228, 2065, 1.0 / 30.0},
      {"genea2023_twh/sample1.bvh", 83, 498, 759, 0.03333},
  };
  for (const SharedFile& file : files) {
    INFO(file.path);
    const std::string text = test::read_file(test::data_dir() / file.path);
    REQUIRE_FALSE(text.empty());
    const Motion motion = parse_ok(text, file.path);
    CHECK(count_named_joints(motion.skeleton) == file.named_joints);
    CHECK(static_cast<size_t>(motion.skeleton.num_joints() - file.named_joints) ==
          count_occurrences(text, "End Site"));
    CHECK(motion.skeleton.num_channels() == file.channels);
    CHECK(motion.num_frames() == file.frames);
    CHECK(motion.frame_time == Approx(file.frame_time).epsilon(1e-6));
    CHECK(motion.skeleton.metres_per_unit == 0.01);
  }

  // ZEGGS: RightForeArmEnd is a real JOINT with channels, a sibling of the finger chains.
  const Motion zeggs = parse_ok(test::read_file(test::data_dir() / files[0].path));
  const int fore_arm_end = zeggs.skeleton.find("RightForeArmEnd");
  const int thumb = zeggs.skeleton.find("RightHandThumb1");
  REQUIRE(fore_arm_end > 0);
  REQUIRE(thumb > 0);
  CHECK(zeggs.skeleton.joints[fore_arm_end].channels.size() == 3);
  CHECK(zeggs.skeleton.joints[fore_arm_end].parent == zeggs.skeleton.joints[thumb].parent);
  // GENEA/TWH: six channels on every joint.
  const Motion genea = parse_ok(test::read_file(test::data_dir() / files[1].path));
  for (const Joint& joint : genea.skeleton.joints) {
    CHECK(joint.channels.size() == (joint.end_site ? 0u : 6u));
  }

  // Bandai: README says 21 joints but lists 22 names (joint_Root, Hips, ... Toes_R); 22 it is.
  int bandai = 0;
  for (const std::filesystem::path& path : shared_bvh_files()) {
    if (path.string().find("bandai") == std::string::npos) continue;
    INFO(path.string());
    const Result<Motion> motion = read_bvh(path);
    REQUIRE(motion.ok());
    CHECK(count_named_joints(motion.value().skeleton) == 22);
    CHECK(motion.value().skeleton.num_channels() == 22 * 6);
    CHECK(motion.value().skeleton.find("Hand_L") > 0);
    CHECK(motion.value().num_frames() > 0);
    CHECK(motion.value().frame_time == Approx(1.0 / 30.0).epsilon(1e-5));
    CHECK(motion.value().skeleton.metres_per_unit == 0.01);
    ++bandai;
  }
  CHECK(bandai == 43 + 168);
}

TEST_CASE("write_bvh round-trips every shared BVH within 1e-6", "[bvh][realdata]") {
  const std::vector<std::filesystem::path> files = shared_bvh_files();
  REQUIRE(files.size() >= 4);
  for (const std::filesystem::path& path : files) {
    INFO(path.string());
    const Result<Motion> motion = read_bvh(path);
    REQUIRE(motion.ok());
    const std::string text = write_bvh(motion.value());
    require_same_motion(parse_ok(text, "written.bvh"), motion.value(), 1e-6);
  }
}

TEST_CASE("CRLF and tab variants of a shared file parse identically", "[bvh][realdata]") {
  const std::filesystem::path path =
      test::data_dir() / "bandai1_gestures" / "dataset-1_bow_angry_001.bvh";
  const std::string text = test::read_file(path);
  REQUIRE_FALSE(text.empty());
  const Motion baseline = parse_ok(text);
  std::string trimmed = text;
  while (!trimmed.empty() && (trimmed.back() == '\n' || trimmed.back() == '\r')) trimmed.pop_back();
  for (const std::string& variant :
       {replace_all(text, "\n", "\r\n"), replace_all(text, " ", "\t"), trimmed,
        replace_all(replace_all(trimmed, " ", "\t"), "\n", "\r\n")}) {
    require_same_motion(parse_ok(variant), baseline, 0.0);
  }
}

}  // namespace motiondb
