// Tests of the Acclaim ASF/AMC reader: inline texts for each feature, a corpus of malformed files
// with the exact error each must produce, and the CMU subject 02 captures ([realdata]): frame
// counts, constant bone lengths, a golden FK table and an independent Acclaim FK.
#include "motiondb/asf_amc.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/kinematics.h"
#include "test_util.h"

namespace motiondb {
namespace {

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// A root with 6 dofs, a two-bone chain (upper > lower) and a dof-less bone (side).
const char* const kTinyAsf = R"(# a comment line
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.5
  angle deg
:documentation
  free text : with a colon
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name upper
    direction 1 0 0
    length 2
    axis 0 0 0 XYZ
    dof rx ry rz
    limits (-90 90)
           (-45.0 45.0) (0 10)
  end
  begin
    id 2
    name lower
    direction 0 1 0
    length 3
    axis 0 0 90 XYZ
    dof rz rx
    limits (-inf inf) (-10 10)
  end
  begin
    id 3
    name side
    direction 0 0 1
    length 1
    axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root upper side
    upper lower
  end
)";

AsfSkeleton parse_ok(const std::string& text) {
  auto result = parse_asf(text, "test.asf");
  if (!result.ok()) FAIL(result.error().to_string());
  return std::move(result).value();
}

Motion amc_ok(const std::string& text, const AsfSkeleton& asf) {
  auto result = parse_amc(text, "test.amc", asf);
  if (!result.ok()) FAIL(result.error().to_string());
  return std::move(result).value();
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

Eigen::Vector3d position(const Motion& motion, int frame, const std::string& joint) {
  const PoseTrack fk = forward_kinematics(motion);
  int index = motion.skeleton.find(joint);
  if (index < 0) {  // a tip: "<bone>_end"
    for (int j = 0; j < motion.skeleton.num_joints(); ++j) {
      if (motion.skeleton.joints[j].name == joint) index = j;
    }
  }
  REQUIRE(index >= 0);
  return fk.position(frame, index);
}

bool near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tolerance = 1e-9) {
  return (a - b).norm() <= tolerance;
}

Eigen::Quaterniond rot(int axis, double angle) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)));
}

TEST_CASE("parse_asf builds joints at bone starts, depth-first, with tips", "[asf]") {
  const AsfSkeleton asf = parse_ok(kTinyAsf);
  const Skeleton& s = asf.skeleton;
  REQUIRE(s.num_joints() == 6);
  const std::vector<std::string> names = {"root",      "upper", "lower",
                                          "lower_end", "side",  "side_end"};
  const std::vector<int> parents = {-1, 0, 1, 2, 0, 4};
  for (int j = 0; j < 6; ++j) {
    INFO("joint " << j);
    CHECK(s.joints[j].name == names[j]);
    CHECK(s.joints[j].parent == parents[j]);
    CHECK(s.joints[j].end_site == (j == 3 || j == 5));
  }
  CHECK(s.name == "tiny");
  CHECK(near(s.joints[1].offset, Eigen::Vector3d::Zero()));   // root child: at the root
  CHECK(near(s.joints[2].offset, Eigen::Vector3d(2, 0, 0)));  // parent's direction * length
  CHECK(near(s.joints[3].offset, Eigen::Vector3d(0, 3, 0)));  // tip: own direction * length
  CHECK(near(s.joints[5].offset, Eigen::Vector3d(0, 0, 1)));
  // Channels are the dofs reversed (first dof applied first); columns follow joint order.
  using C = ChannelType;
  CHECK(s.joints[0].channels == std::vector<C>{C::kZrotation, C::kYrotation, C::kXrotation,
                                               C::kZposition, C::kYposition, C::kXposition});
  CHECK(s.joints[1].channels == std::vector<C>{C::kZrotation, C::kYrotation, C::kXrotation});
  CHECK(s.joints[2].channels == std::vector<C>{C::kXrotation, C::kZrotation});
  CHECK(s.joints[4].channels.empty());
  CHECK(s.joints[1].first_channel == 6);
  CHECK(s.joints[2].first_channel == 9);
  CHECK(s.num_channels() == 11);
  CHECK(s.validate("tiny").ok());
}

TEST_CASE("parse_asf reads units: CMU length convention, angle deg or rad", "[asf]") {
  const AsfSkeleton deg = parse_ok(kTinyAsf);
  CHECK(deg.skeleton.metres_per_unit == Approx(0.0254 / 0.5));
  CHECK(deg.angles_in_degrees);
  CHECK(deg.skeleton.joints[2].axis.isApprox(rot(2, 90 * kDeg), 1e-12));

  const AsfSkeleton cmu = parse_ok(replace(kTinyAsf, "length 0.5", "length 0.45"));
  CHECK(cmu.skeleton.metres_per_unit == Approx(0.056444).margin(1e-6));  // CMU FAQ's factor

  std::string rad = replace(kTinyAsf, "angle deg", "angle rad");
  rad = replace(rad, "axis 0 0 90 XYZ", "axis 0 0 1.5707963267948966 XYZ");
  const AsfSkeleton radians = parse_ok(rad);
  CHECK_FALSE(radians.angles_in_degrees);
  CHECK(radians.skeleton.joints[2].axis.isApprox(rot(2, kPi / 2), 1e-12));
  CHECK(radians.limits[1][0].max == Approx(90.0));  // radians are taken as they are

  // Without :units the defaults are inches (length 1) and degrees.
  const std::string bare =
      ":root\n order RX\n:bonedata\n begin\n name a\n direction 1 0 0\n"
      " length 1\n axis 0 0 0 XYZ\n end\n:hierarchy\n begin\n root a\n end\n";
  const AsfSkeleton defaults = parse_ok(bare);
  CHECK(defaults.skeleton.metres_per_unit == Approx(0.0254));
  CHECK(defaults.angles_in_degrees);
}

TEST_CASE("parse_asf builds the axis C in the stated order, first letter applied first", "[asf]") {
  const AsfSkeleton xyz = parse_ok(replace(kTinyAsf, "axis 0 0 90 XYZ", "axis 10 20 30 XYZ"));
  const Eigen::Quaterniond expected_xyz = rot(2, 30 * kDeg) * rot(1, 20 * kDeg) * rot(0, 10 * kDeg);
  CHECK(xyz.skeleton.joints[2].axis.isApprox(expected_xyz, 1e-12));

  // The i-th angle goes with the i-th letter: Z=10, Y=20, X=30, Z applied first.
  const AsfSkeleton zyx = parse_ok(replace(kTinyAsf, "axis 0 0 90 XYZ", "axis 10 20 30 zyx"));
  const Eigen::Quaterniond expected_zyx = rot(0, 30 * kDeg) * rot(1, 20 * kDeg) * rot(2, 10 * kDeg);
  CHECK(zyx.skeleton.joints[2].axis.isApprox(expected_zyx, 1e-12));
  CHECK_FALSE(zyx.skeleton.joints[2].axis.isApprox(expected_xyz, 1e-6));

  // The root's C comes from `orientation` in the root's `axis` order.
  std::string root = replace(kTinyAsf, "orientation 0 0 0", "orientation 0 90 0");
  root = replace(root, "  axis XYZ\n", "  axis ZYX\n");
  CHECK(parse_ok(root).skeleton.joints[0].axis.isApprox(rot(1, 90 * kDeg), 1e-12));
}

TEST_CASE("parse_asf reads limits per dof, in radians, over several lines", "[asf]") {
  const AsfSkeleton asf = parse_ok(kTinyAsf);
  REQUIRE(asf.limits.size() == 6u);
  CHECK(asf.limits[0].empty());  // root
  REQUIRE(asf.limits[1].size() == 3u);
  CHECK(asf.limits[1][0].min == Approx(-kPi / 2));
  CHECK(asf.limits[1][0].max == Approx(kPi / 2));
  CHECK(asf.limits[1][1].min == Approx(-kPi / 4));
  CHECK(asf.limits[1][2].max == Approx(10 * kDeg));
  REQUIRE(asf.limits[2].size() == 2u);
  CHECK(std::isinf(asf.limits[2][0].min));
  CHECK(asf.limits[2][0].min < 0);
  CHECK(std::isinf(asf.limits[2][0].max));
  CHECK(asf.limits[2][1].max == Approx(10 * kDeg));
  CHECK(asf.limits[3].empty());  // tip
  CHECK(asf.limits[4].empty());  // no dofs

  // Translation limits stay in length units.
  const AsfSkeleton tx = parse_ok(replace(replace(kTinyAsf, "dof rz rx", "dof tx rx"),
                                          "(-inf inf) (-10 10)", "(-5 5) (-10 10)"));
  CHECK(tx.limits[2][0].max == Approx(5.0));
  CHECK(tx.limits[2][1].max == Approx(10 * kDeg));
}

TEST_CASE("parse_asf accepts CRLF, tabs, no final newline and bones defined out of order",
          "[asf]") {
  std::string text = kTinyAsf;
  std::string crlf;
  for (char c : text) {
    if (c == '\n')
      crlf += "\r\n";
    else if (c == ' ')
      crlf += '\t';
    else
      crlf += c;
  }
  crlf.resize(crlf.size() - 2);  // no final newline
  const AsfSkeleton asf = parse_ok(crlf);
  CHECK(asf.skeleton.num_joints() == 6);
  CHECK(asf.skeleton.joints[2].name == "lower");

  // `side` defined first, but the hierarchy lists upper first: joint order follows :hierarchy.
  const std::string reordered =
      ":root\n order RX\n:bonedata\n"
      " begin\n name side\n direction 0 0 1\n length 1\n end\n"
      " begin\n name lower\n direction 0 1 0\n length 3\n end\n"
      " begin\n name upper\n direction 1 0 0\n length 2\n end\n"
      ":hierarchy\n begin\n root upper\n root side\n upper lower\n end\n";
  const Skeleton s = parse_ok(reordered).skeleton;
  REQUIRE(s.num_joints() == 6);
  CHECK(s.joints[1].name == "upper");
  CHECK(s.joints[2].name == "lower");
  CHECK(s.joints[4].name == "side");
}

TEST_CASE("parse_amc: root position and rotations, first dof applied first", "[asf]") {
  const AsfSkeleton asf = parse_ok(kTinyAsf);
  auto frame = [&](const std::string& upper, const std::string& lower) {
    return amc_ok(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 0 0 0\nupper " + upper + "\nlower " +
                      lower + "\n",
                  asf);
  };
  const Eigen::Vector3d root(1, 2, 3);
  {
    const Motion m = frame("0 0 0", "0 0");
    CHECK(near(position(m, 0, "root"), root));
    CHECK(near(position(m, 0, "lower"), root + Eigen::Vector3d(2, 0, 0)));
    CHECK(near(position(m, 0, "lower_end"), root + Eigen::Vector3d(2, 3, 0)));
  }
  {  // rz 90 turns upper's direction +X into +Y.
    const Motion m = frame("0 0 90", "0 0");
    CHECK(near(position(m, 0, "lower"), root + Eigen::Vector3d(0, 2, 0)));
  }
  {  // rx 90 then ry 90 (Acclaim order): +X -> +X -> -Z. The other order would give +Y.
    const Motion m = frame("90 90 0", "0 0");
    CHECK(near(position(m, 0, "lower"), root + Eigen::Vector3d(0, 0, -2)));
  }
  // lower's C = Rz(90) maps its local +X onto world +Y, its direction: rx spins it in place.
  const Eigen::Vector3d lower = root + Eigen::Vector3d(2, 0, 0);
  CHECK(near(position(frame("0 0 0", "0 90"), 0, "lower_end"), lower + Eigen::Vector3d(0, 3, 0)));
  CHECK(near(position(frame("0 0 0", "90 0"), 0, "lower_end"), lower + Eigen::Vector3d(-3, 0, 0)));
  // dof rz rx: rz first, then rx, both about C's axes: +Y -> (C^-1) +X -> +Y -> +Z -> (C) +Z.
  CHECK(near(position(frame("0 0 0", "90 90"), 0, "lower_end"), lower + Eigen::Vector3d(0, 0, 3)));
}

TEST_CASE("parse_amc: radians vs degrees", "[asf]") {
  const AsfSkeleton asf = parse_ok(kTinyAsf);
  const std::string body = "1\nroot 0 0 0 0 0 0\nupper 0 0 ";
  const Motion degrees = amc_ok(":DEGREES\n" + body + "90\nlower 0 0\n", asf);
  const Motion radians = amc_ok(":RADIANS\n" + body + "1.5707963267948966\nlower 0 0\n", asf);
  const Motion by_asf = amc_ok(body + "90\nlower 0 0\n", asf);  // no keyword: the ASF's unit
  const int column = asf.skeleton.joints[1].first_channel;      // upper's rz channel
  CHECK(degrees.channels(0, column) == Approx(kPi / 2));
  CHECK(radians.channels(0, column) == Approx(kPi / 2));
  CHECK(by_asf.channels(0, column) == Approx(kPi / 2));

  const AsfSkeleton rad_asf = parse_ok(replace(kTinyAsf, "angle deg", "angle rad"));
  const Motion rad_default = amc_ok(body + "1.5\nlower 0 0\n", rad_asf);
  CHECK(rad_default.channels(0, column) == Approx(1.5));
  const Motion deg_override = amc_ok(":DEGREES\n" + body + "90\nlower 0 0\n", rad_asf);
  CHECK(deg_override.channels(0, column) == Approx(kPi / 2));
}

TEST_CASE("parse_amc: a bone absent from a frame is at rest in that frame", "[asf]") {
  const AsfSkeleton asf = parse_ok(kTinyAsf);
  // Not :FULLY-SPECIFIED: any subset, any order. Frame 2 lacks upper: its values are 0 there
  // (each AMC frame is a whole posture), not frame 1's values.
  const Motion m = amc_ok(
      ":DEGREES\n"
      "1\nlower 10 20\nupper 30 40 50\nroot 1 2 3 4 5 6\n"
      "2\nroot 7 8 9 0 0 0\n"
      "3\nupper 1 2 3\n",
      asf);
  REQUIRE(m.num_frames() == 3);
  const int up = asf.skeleton.joints[1].first_channel;
  const int low = asf.skeleton.joints[2].first_channel;
  CHECK(m.channels(0, up + 0) == Approx(50 * kDeg));   // rz: channels are the dofs reversed
  CHECK(m.channels(0, up + 2) == Approx(30 * kDeg));   // rx
  CHECK(m.channels(0, low + 0) == Approx(20 * kDeg));  // rx (dof order rz rx)
  CHECK(m.channels(0, low + 1) == Approx(10 * kDeg));  // rz
  for (int c = 0; c < 3; ++c) CHECK(m.channels(1, up + c) == 0.0);
  CHECK(m.channels(1, 5) == Approx(7.0));  // root TX (the last channel of the root)
  for (int c = 0; c < 6; ++c) CHECK(m.channels(2, c) == 0.0);  // root absent in frame 3

  // The same text declared :FULLY-SPECIFIED is refused at frame 2's end.
  auto full = parse_amc(
      ":FULLY-SPECIFIED\n1\nlower 1 2\nupper 3 4 5\nroot 1 2 3 4 5 6\n"
      "2\nroot 7 8 9 0 0 0\n3\nupper 1 2 3\nlower 1 2\nroot 0 0 0 0 0 0\n",
      "full.amc", asf);
  REQUIRE_FALSE(full.ok());
  CHECK_THAT(full.error().to_string(), StartsWith("full.amc:8: "));
  CHECK_THAT(full.error().to_string(), Contains("frame 2 (line 6) lacks bone 'upper'"));
}

TEST_CASE(
    "parse_amc: translation dofs displace the rest offset, frame numbers may start "
    "anywhere",
    "[asf]") {
  std::string text = replace(kTinyAsf, "position 0 0 0", "position 1 0 0");
  text = replace(text, "dof rz rx", "dof tx rz");
  const AsfSkeleton asf = parse_ok(text);
  const Motion m = amc_ok(":DEGREES\n41\nroot 2 0 0 0 0 0\nlower 0.5 0\n42\n", asf);
  REQUIRE(m.num_frames() == 2);
  CHECK(near(position(m, 0, "root"), Eigen::Vector3d(3, 0, 0)));     // :root position + TX
  CHECK(near(position(m, 0, "lower"), Eigen::Vector3d(5.5, 0, 0)));  // offset (2,0,0) + tx
  CHECK(near(position(m, 1, "root"), Eigen::Vector3d(1, 0, 0)));     // absent: the rest offset
  CHECK(near(position(m, 1, "lower"), Eigen::Vector3d(3, 0, 0)));
  CHECK(m.frame_time == Approx(1.0 / 120.0));
}

TEST_CASE("parse_amc keeps the frame time, refuses a bad one and a broken skeleton", "[asf]") {
  const AsfSkeleton asf = parse_ok(kTinyAsf);
  const std::string text = "1\nroot 0 0 0 0 0 0\n";
  auto motion = parse_amc(text, "t.amc", asf, 1.0 / 60.0);
  REQUIRE(motion.ok());
  CHECK(motion.value().frame_time == Approx(1.0 / 60.0));
  CHECK(motion.value().duration() == Approx(1.0 / 60.0));
  for (double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    auto refused = parse_amc(text, "t.amc", asf, bad);
    REQUIRE_FALSE(refused.ok());
    CHECK_THAT(refused.error().to_string(), Contains("frame time"));
  }
  AsfSkeleton broken = asf;
  broken.skeleton.joints[2].first_channel = 0;
  CHECK_FALSE(parse_amc(text, "t.amc", broken).ok());
}

TEST_CASE("ASF/AMC limits are checked before allocating", "[asf]") {
  // 10001 bones against the default limit of 10000.
  std::string big = ":root\n order RX\n:bonedata\n";
  for (int b = 0; b <= 10000; ++b) {
    big += " begin\n name b" + std::to_string(b) + "\n direction 1 0 0\n length 1\n end\n";
  }
  auto too_many = parse_asf(big, "big.asf");
  REQUIRE_FALSE(too_many.ok());
  CHECK(too_many.error().code() == ErrorCode::kLimitExceeded);
  CHECK_THAT(too_many.error().to_string(), StartsWith("big.asf:" + std::to_string(4 + 5 * 10000)));

  AsfLimits small;
  small.max_bones = 2;
  auto three = parse_asf(kTinyAsf, "tiny.asf", small);
  REQUIRE_FALSE(three.ok());
  CHECK(three.error().code() == ErrorCode::kLimitExceeded);
  CHECK_THAT(three.error().to_string(), StartsWith("tiny.asf:35: "));

  const AsfSkeleton asf = parse_ok(kTinyAsf);
  small.max_frames = 2;
  auto frames = parse_amc("1\n2\n3\n", "f.amc", asf, 1.0 / 120, small);
  REQUIRE_FALSE(frames.ok());
  CHECK(frames.error().code() == ErrorCode::kLimitExceeded);
  CHECK_THAT(frames.error().to_string(), StartsWith("f.amc:3: "));
  CHECK(parse_amc("1\n2\n", "f.amc", asf, 1.0 / 120, small).ok());
}

// The malformed files under tests/bad_input/{asf,amc}, the line each error must name and the text
// it must contain. Every file in those folders must be listed (except amc/base.asf, the skeleton
// of the AMC cases).
struct BadInput {
  const char* file;
  int line;
  const char* text;
  ErrorCode code = ErrorCode::kInvalidInput;
};

const BadInput kBadInputs[] = {
    {"asf/bad_angle_unit.asf", 6, "unknown angle unit 'grad'"},
    {"asf/bad_axis_order.asf", 18, "bad axis order 'XXY'"},
    {"asf/binary_garbage.asf", 1, "expected a section keyword", ErrorCode::kInvalidInput},
    {"asf/bone_named_root.asf", 15, "may not be called 'root'"},
    {"asf/duplicate_bone.asf", 29, "duplicate bone name 'a' (first defined at line 15)"},
    {"asf/hierarchy_no_end.asf", 22, ":hierarchy block opened at line 21 has no 'end'"},
    {"asf/length_dof.asf", 19, "the length dof 'l' is not supported", ErrorCode::kUnsupported},
    {"asf/limit_min_gt_max.asf", 20, "minimum 30 is greater than maximum -30"},
    {"asf/limits_count.asf", 20, "limits: 2 pair(s) for 3 dof(s)"},
    {"asf/missing_end.asf", 19, "bone block opened at line 13 has no 'end'"},
    {"asf/missing_length.asf", 20, "bone 'b' has no 'length'"},
    {"asf/nan_direction.asf", 16, "value 2 is not a finite number: 'nan'"},
    {"asf/not_connected.asf", 22, "bone 'b' is not connected to the root"},
    {"asf/root_order_repeat.asf", 8, "root order repeats 'TX'"},
    {"asf/two_parents.asf", 30, "bone 'b' already has a parent (line 29)"},
    {"asf/unknown_hierarchy_bone.asf", 23, "unknown bone 'ghost' in :hierarchy"},
    {"asf/unknown_section.asf", 12, "unknown section ':bonedat'", ErrorCode::kUnsupported},
    {"asf/zero_length_unit.asf", 5, "length unit must be a positive number"},
    {"amc/data_before_frame.amc", 3, "bone data 'root' before the first frame number"},
    {"amc/degrees_and_radians.amc", 3, "both :DEGREES and :RADIANS"},
    {"amc/frame_line_extra.amc", 7, "a frame number line must hold only the number"},
    {"amc/frame_skip.amc", 11, "frame number 4 does not follow 2"},
    {"amc/huge_frame_number.amc", 3, "frame number '1099511627776' is beyond the limit",
     ErrorCode::kLimitExceeded},
    {"amc/keyword_after_frame.amc", 6, "':DEGREES' after the first frame"},
    {"amc/missing_frame_line.amc", 11, "bone 'root' appears twice in frame 2"},
    {"amc/nan_value.amc", 5, "bone 'upper': value 2 is not a finite number: 'nan'"},
    {"amc/no_frames.amc", 3, "no frames"},
    {"amc/overflow_value.amc", 4, "value 3 is not a finite number: '1e999'"},
    {"amc/tip_is_not_a_bone.amc", 7, "unknown bone 'lower_end'"},
    {"amc/truncated_fully_specified.amc", 13,
     "frame 3 (line 11) lacks bone 'lower' although the file is :FULLY-SPECIFIED"},
    {"amc/unknown_bone.amc", 7, "unknown bone 'elbow' (not in the ASF skeleton)"},
    {"amc/unknown_keyword.amc", 3, "unknown AMC keyword ':SAMPLES-PER-SECOND'",
     ErrorCode::kUnsupported},
    {"amc/values_for_dofless_bone.amc", 7, "bone 'side' has 1 value(s), the ASF declares 0"},
    {"amc/wrong_value_count.amc", 10, "bone 'lower' has 3 value(s), the ASF declares 2 dof(s)"},
};

TEST_CASE("malformed ASF/AMC files give file:line and a specific message", "[asf]") {
  const std::filesystem::path root = test::source_dir() / "bad_input";
  const auto base = read_asf(root / "amc" / "base.asf");
  REQUIRE(base.ok());
  for (const BadInput& bad : kBadInputs) {
    const std::filesystem::path path = root / bad.file;
    INFO(bad.file);
    REQUIRE(std::filesystem::exists(path));
    const std::string text = test::read_file(path);
    const std::string name = path.filename().string();
    const bool is_asf = path.extension() == ".asf";
    // Result<T>::ok() of either parser, and its error.
    auto failure = [](const auto& result) -> std::optional<Error> {
      if (result.ok()) return std::nullopt;
      return result.error();
    };
    const std::optional<Error> maybe =
        is_asf ? failure(parse_asf(text, name)) : failure(parse_amc(text, name, base.value()));
    REQUIRE(maybe.has_value());
    const Error& error = *maybe;
    CHECK_THAT(error.to_string(), StartsWith(name + ":" + std::to_string(bad.line) + ": "));
    CHECK_THAT(error.to_string(), Contains(bad.text));
    CHECK(error.code() == bad.code);
  }
}

TEST_CASE("every bad_input ASF/AMC fixture is listed with its expected error", "[asf]") {
  std::set<std::string> listed;
  for (const BadInput& bad : kBadInputs) listed.insert(bad.file);
  int files = 0;
  for (const char* folder : {"asf", "amc"}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(test::source_dir() / "bad_input" / folder)) {
      const std::string file = std::string(folder) + "/" + entry.path().filename().string();
      if (file == "amc/base.asf") continue;
      INFO(file);
      CHECK(listed.count(file) == 1);
      ++files;
    }
  }
  CHECK(files == static_cast<int>(listed.size()));
  CHECK(files >= 12);
}

TEST_CASE("parse_asf/parse_amc survive truncation at every byte of a valid file", "[asf]") {
  const std::string asf_text = kTinyAsf;
  for (size_t n = 0; n < asf_text.size(); ++n) {
    auto result = parse_asf(asf_text.substr(0, n), "cut.asf");
    if (!result.ok()) CHECK_THAT(result.error().to_string(), StartsWith("cut.asf:"));
  }
  const AsfSkeleton asf = parse_ok(kTinyAsf);
  const std::string amc_text =
      ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 4 5 6\nupper 1 2 3\nlower 4 5\n"
      "2\nroot 1 2 3 4 5 6\nupper 1 2 3\nlower 4 5\n";
  int accepted = 0;
  for (size_t n = 0; n < amc_text.size(); ++n) {
    auto result = parse_amc(amc_text.substr(0, n), "cut.amc", asf);
    if (result.ok()) {
      ++accepted;
    } else {
      CHECK_THAT(result.error().to_string(), StartsWith("cut.amc:"));
    }
  }
  // Only three cuts leave whole frames: after frame 1's last line (with or without its newline)
  // and before the final newline. Every other cut is refused with a located error.
  CHECK(accepted == 3);
}

TEST_CASE("read_asf and read_amc read files and report missing ones", "[asf]") {
  const std::filesystem::path dir = test::temp_dir("asf_amc");
  {
    std::ofstream(dir / "tiny.asf") << kTinyAsf;
    std::ofstream(dir / "tiny.amc") << ":DEGREES\n1\nroot 1 2 3 0 0 0\n2\nroot 2 2 3 0 0 0\n";
  }
  auto asf = read_asf(dir / "tiny.asf");
  REQUIRE(asf.ok());
  CHECK(asf.value().skeleton.num_joints() == 6);
  auto motion = read_amc(dir / "tiny.amc", asf.value(), 1.0 / 30.0);
  REQUIRE(motion.ok());
  CHECK(motion.value().num_frames() == 2);
  CHECK(motion.value().frame_time == Approx(1.0 / 30.0));

  auto missing = read_asf(dir / "nope.asf");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK_THAT(missing.error().to_string(), Contains("nope.asf"));
  auto missing_amc = read_amc(dir / "nope.amc", asf.value());
  REQUIRE_FALSE(missing_amc.ok());
  CHECK(missing_amc.error().code() == ErrorCode::kNotFound);

  std::ofstream(dir / "bad.amc") << "1\nroot 1 2\n";
  auto bad = read_amc(dir / "bad.amc", asf.value());
  REQUIRE_FALSE(bad.ok());
  CHECK_THAT(bad.error().to_string(), StartsWith((dir / "bad.amc").string() + ":2: "));
}

// ---------------------------------------------------------------------------------------------
// Real captures: CMU subject 02.

std::filesystem::path cmu_dir() { return test::data_dir() / "cmu_subject02"; }

struct CmuTake {
  const char* file;
  int frames;
};
const CmuTake kCmuTakes[] = {{"02_01.amc", 343},  {"02_02.amc", 298},  {"02_03.amc", 173},
                             {"02_04.amc", 483},  {"02_05.amc", 1854}, {"02_06.amc", 2235},
                             {"02_07.amc", 2251}, {"02_08.amc", 1500}, {"02_09.amc", 1033},
                             {"02_10.amc", 2645}};

AsfSkeleton cmu_skeleton() {
  auto asf = read_asf(cmu_dir() / "02.asf");
  if (!asf.ok()) FAIL(asf.error().to_string());
  return std::move(asf).value();
}

Motion cmu_motion(const AsfSkeleton& asf, const char* file) {
  auto motion = read_amc(cmu_dir() / file, asf);
  if (!motion.ok()) FAIL(motion.error().to_string());
  return std::move(motion).value();
}

int joint_index(const Skeleton& skeleton, const std::string& name) {
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (skeleton.joints[j].name == name) return j;
  }
  FAIL("no joint " << name);
  return -1;
}

TEST_CASE("CMU 02.asf and all ten AMC takes parse with the README frame counts",
          "[asf][realdata]") {
  const AsfSkeleton asf = cmu_skeleton();
  const Skeleton& s = asf.skeleton;
  CHECK(s.num_joints() == 1 + 30 + 7);  // root, 30 bones, 7 leaf tips
  CHECK(s.num_channels() == 62);
  CHECK(s.metres_per_unit == Approx(0.056444).margin(1e-6));
  CHECK(asf.angles_in_degrees);
  CHECK(s.joints[s.find("lfemur")].channels.size() == 3u);
  CHECK(s.joints[s.find("lhipjoint")].channels.empty());
  REQUIRE(asf.limits[s.find("lfemur")].size() == 3u);
  CHECK(asf.limits[s.find("lfemur")][0].min == Approx(-160 * kDeg));
  for (const CmuTake& take : kCmuTakes) {
    INFO(take.file);
    const Motion motion = cmu_motion(asf, take.file);
    CHECK(motion.num_frames() == take.frames);
    CHECK(motion.frame_time == Approx(1.0 / 120.0));
    CHECK(motion.channels.allFinite());
  }
}

TEST_CASE("CMU subject 02: bone lengths stay constant over every take", "[asf][realdata]") {
  const AsfSkeleton asf = cmu_skeleton();
  const Skeleton& s = asf.skeleton;
  for (const CmuTake& take : kCmuTakes) {
    INFO(take.file);
    const Motion motion = cmu_motion(asf, take.file);
    const PoseTrack fk = forward_kinematics(motion);
    double worst = 0.0;
    for (int f = 0; f < fk.num_frames; ++f) {
      for (int j = 1; j < s.num_joints(); ++j) {
        const double length = (fk.position(f, j) - fk.position(f, s.joints[j].parent)).norm();
        worst = std::max(worst, std::abs(length - s.joints[j].offset.norm()));
      }
    }
    CHECK(worst < 1e-9);
  }
}

// The textbook Acclaim FK, written from the format description and not from the mapping in
// asf_amc.cc: per bone, a rest direction d and length l in world axes, an axis C (XYZ angles,
// X applied first: C = Rz Ry Rx), the dof rotation M (dofs in listed order, the first applied
// first); the bone's world rotation is W = W_parent C M C^-1 and its end is
// start + W l d, with start = the parent bone's end (the root position for the root's children).
struct TextbookBone {
  std::string parent = "root";
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  double length = 0;
  Eigen::Matrix3d c = Eigen::Matrix3d::Identity();
  std::vector<std::string> dofs;
};

Eigen::Matrix3d axis_matrix(char axis, double degrees) {
  const int i = axis == 'x' ? 0 : axis == 'y' ? 1 : 2;
  return Eigen::AngleAxisd(degrees * kDeg, Eigen::Vector3d::Unit(i)).toRotationMatrix();
}

std::map<std::string, TextbookBone> read_textbook_asf(const std::string& text) {
  std::map<std::string, TextbookBone> bones;
  std::istringstream in(text);
  std::string line, current;
  bool bonedata = false, hierarchy = false;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    if (!(words >> key)) continue;
    if (key == ":bonedata") bonedata = true;
    if (key == ":hierarchy") hierarchy = true;
    if (!bonedata) continue;
    if (hierarchy) {
      if (key == "begin" || key == "end" || key[0] == ':') continue;
      std::string child;
      while (words >> child) bones[child].parent = key;
      continue;
    }
    if (key == "name") words >> current;
    if (key == "direction") {
      words >> bones[current].direction.x() >> bones[current].direction.y() >>
          bones[current].direction.z();
    }
    if (key == "length") words >> bones[current].length;
    if (key == "axis") {
      double ax, ay, az;
      words >> ax >> ay >> az;
      bones[current].c = axis_matrix('z', az) * axis_matrix('y', ay) * axis_matrix('x', ax);
    }
    if (key == "dof") {
      std::string dof;
      while (words >> dof) bones[current].dofs.push_back(dof);
    }
  }
  return bones;
}

// Bone ends (and "root" = the root position) of frame `frame` (0-based) of an AMC text.
std::map<std::string, Eigen::Vector3d> textbook_fk(const std::map<std::string, TextbookBone>& bones,
                                                   const std::string& amc, int frame) {
  std::map<std::string, std::vector<double>> values;
  std::istringstream in(amc);
  std::string line;
  int current = -1;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    if (!(words >> key) || key[0] == '#' || key[0] == ':') continue;
    if (std::isdigit(static_cast<unsigned char>(key[0]))) {
      ++current;
      continue;
    }
    if (current != frame) continue;
    double v;
    while (words >> v) values[key].push_back(v);
  }
  const std::vector<double>& r = values.at("root");  // TX TY TZ RX RY RZ
  std::map<std::string, Eigen::Matrix3d> world;
  std::map<std::string, Eigen::Vector3d> end;
  world["root"] = axis_matrix('z', r[5]) * axis_matrix('y', r[4]) * axis_matrix('x', r[3]);
  end["root"] = Eigen::Vector3d(r[0], r[1], r[2]);
  // Parents before children: repeat until every bone is placed.
  while (end.size() < bones.size() + 1) {
    for (const auto& [name, bone] : bones) {
      if (end.count(name) || !end.count(bone.parent)) continue;
      Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
      for (size_t k = 0; k < bone.dofs.size(); ++k) {
        m = axis_matrix(bone.dofs[k][1], values.at(name).at(k)) * m;
      }
      world[name] = world[bone.parent] * bone.c * m * bone.c.transpose();
      end[name] = end[bone.parent] + world[name] * (bone.length * bone.direction);
    }
  }
  return end;
}

TEST_CASE("CMU subject 02: our FK equals the textbook Acclaim FK", "[asf][realdata]") {
  const AsfSkeleton asf = cmu_skeleton();
  const Skeleton& s = asf.skeleton;
  const auto bones = read_textbook_asf(test::read_file(cmu_dir() / "02.asf"));
  REQUIRE(bones.size() == 30u);
  for (const char* file : {"02_01.amc", "02_07.amc"}) {
    const std::string amc = test::read_file(cmu_dir() / file);
    const Motion motion = cmu_motion(asf, file);
    const PoseTrack fk = forward_kinematics(motion);
    for (int frame : {0, 100, 172}) {
      INFO(file << " frame " << frame);
      const auto end = textbook_fk(bones, amc, frame);
      for (const auto& entry : bones) {
        const auto& name = entry.first;  // not a structured binding: the lambda below uses it
        const auto& bone = entry.second;
        INFO(name);
        // Our joint of a bone sits at its start, the parent bone's end; a tip at its own end.
        CHECK(near(fk.position(frame, s.find(name)), end.at(bone.parent), 1e-9));
        if (std::count_if(bones.begin(), bones.end(),
                          [&](const auto& b) { return b.second.parent == name; }) == 0) {
          CHECK(near(fk.position(frame, joint_index(s, name + "_end")), end.at(name), 1e-9));
        }
      }
    }
  }
}

// Golden FK table: frames x joints x world xyz in metres, generated once by this implementation
// (MOTIONDB_UPDATE_GOLDEN=1 rewrites it) and reviewed for plausibility; compared at 1e-6 m.
TEST_CASE("CMU 02_01 FK matches the golden table", "[asf][realdata]") {
  const AsfSkeleton asf = cmu_skeleton();
  const Skeleton& s = asf.skeleton;
  const Motion motion = cmu_motion(asf, "02_01.amc");
  const PoseTrack fk = forward_kinematics(motion);
  const std::filesystem::path golden = test::source_dir() / "golden" / "cmu_02_01.fk.tsv";
  const int frames[] = {0, 100, 200, 342};

  const char* update = std::getenv("MOTIONDB_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    std::filesystem::create_directories(golden.parent_path());
    std::ofstream out(golden);
    out << "# CMU subject 02, 02_01.amc (walk): world joint positions in metres, Y up.\n"
        << "# Generated by tests/asf_amc_test.cc with MOTIONDB_UPDATE_GOLDEN=1.\n"
        << "frame\tjoint\tx\ty\tz\n";
    for (int f : frames) {
      for (int j = 0; j < s.num_joints(); ++j) {
        const Eigen::Vector3d p = fk.position(f, j) * s.metres_per_unit;
        char row[160];
        std::snprintf(row, sizeof(row), "%d\t%s\t%.9f\t%.9f\t%.9f\n", f, s.joints[j].name.c_str(),
                      p.x(), p.y(), p.z());
        out << row;
      }
    }
    WARN("rewrote " << golden.string());
  }

  std::istringstream in(test::read_file(golden));
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("frame\t", 0) == 0) continue;
    std::istringstream fields(line);
    int f = 0;
    std::string joint;
    Eigen::Vector3d expected;
    REQUIRE(
        static_cast<bool>(fields >> f >> joint >> expected.x() >> expected.y() >> expected.z()));
    INFO("frame " << f << " joint " << joint);
    REQUIRE(f < motion.num_frames());
    const Eigen::Vector3d actual = fk.position(f, joint_index(s, joint)) * s.metres_per_unit;
    CHECK((actual - expected).cwiseAbs().maxCoeff() <= 1e-6);
    ++rows;
  }
  CHECK(rows == 4 * s.num_joints());
}

TEST_CASE("CMU subject 02 poses are plausible for a standing person", "[asf][realdata]") {
  const AsfSkeleton asf = cmu_skeleton();
  const Skeleton& s = asf.skeleton;
  const double m = s.metres_per_unit;
  // Rest pose: left/right mirror images in x (within 2 cm), head above the root.
  const PoseTrack rest = rest_pose(s);
  for (const char* bone :
       {"femur", "tibia", "foot", "toes", "humerus", "radius", "wrist", "hand"}) {
    INFO(bone);
    const Eigen::Vector3d l = rest.position(0, s.find(std::string("l") + bone)) * m;
    const Eigen::Vector3d r = rest.position(0, s.find(std::string("r") + bone)) * m;
    CHECK(std::abs(l.x() + r.x()) < 0.02);
    CHECK(std::abs(l.y() - r.y()) < 0.02);
    CHECK(l.x() > 0.05);  // the subject's left is +X
  }
  // Walking: head 1.4-1.9 m up, root 0.8-1.1 m, toes within 15 cm of the floor (y = 0).
  const Motion motion = cmu_motion(asf, "02_01.amc");
  const PoseTrack fk = forward_kinematics(motion);
  for (int f = 0; f < fk.num_frames; f += 20) {
    INFO("frame " << f);
    const double head = fk.position(f, joint_index(s, "head_end")).y() * m;
    const double root = fk.position(f, 0).y() * m;
    const double toes = std::min(fk.position(f, joint_index(s, "ltoes_end")).y(),
                                 fk.position(f, joint_index(s, "rtoes_end")).y()) *
                        m;
    CHECK(head > 1.4);
    CHECK(head < 1.9);
    CHECK(root > 0.8);
    CHECK(root < 1.1);
    CHECK(std::abs(toes) < 0.15);
  }
}

TEST_CASE("CMU 02_01 through write_bvh and parse_bvh keeps every world joint position",
          "[asf][bvh][realdata]") {
  const AsfSkeleton asf = cmu_skeleton();
  const Motion motion = cmu_motion(asf, "02_01.amc");
  const std::string text = write_bvh(motion);
  auto bvh = parse_bvh(text, "02_01.bvh");
  if (!bvh.ok()) FAIL(bvh.error().to_string());
  const Motion& back = bvh.value();
  REQUIRE(back.num_frames() == motion.num_frames());
  REQUIRE(back.skeleton.num_joints() == motion.skeleton.num_joints());
  CHECK(back.frame_time == Approx(motion.frame_time));
  // BVH has no length unit: write_bvh may rescale (to centimetres here), so compare in metres.
  const PoseTrack a = forward_kinematics(motion);
  const PoseTrack b = forward_kinematics(back);
  const double unit_a = motion.skeleton.metres_per_unit;
  const double unit_b = back.skeleton.metres_per_unit;
  double worst = 0.0;
  for (size_t i = 0; i < a.positions.size(); ++i) {
    const Eigen::Vector3d pa = a.positions[i] * unit_a;
    const Eigen::Vector3d pb = b.positions[i] * unit_b;
    worst = std::max(worst, (pa - pb).norm() / std::max(1.0, pa.norm()));
  }
  INFO("worst relative position difference " << worst);
  CHECK(worst <= 1e-6);
  for (int j = 0; j < motion.skeleton.num_joints(); ++j) {
    if (!motion.skeleton.joints[j].end_site) {
      CHECK(back.skeleton.joints[j].name == motion.skeleton.joints[j].name);
    }
  }
}

}  // namespace
}  // namespace motiondb
