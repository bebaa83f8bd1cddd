#include "motiondb/eval/generator.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/hand_rig.h"
#include "motiondb/kinematics.h"
#include "motiondb/labels.h"
#include "test_util.h"

namespace motiondb {
namespace {

using Catch::Matchers::Contains;

const std::vector<GeneratedTake>& default_set() {
  static const std::vector<GeneratedTake> takes = generate_gesture_set(GeneratorOptions{});
  return takes;
}

using test::rig_of;

// The side that gestures (the right one of a two-handed take).
Side active_side(const GeneratedTake& take) {
  return take.hands == "left" ? Side::kLeft : Side::kRight;
}

const GeneratedPhase& phase_of(const GeneratedTake& take, const std::string& name) {
  for (const GeneratedPhase& p : take.phases) {
    if (p.name == name) return p;
  }
  FAIL("take " << take.name << " has no phase " << name);
  return take.phases.front();
}

// Per-take measurements of the gesturing hand, root-relative, in centimetres.
struct TakeStats {
  double mean_wrist_height = 0;  // over the stroke
  double stroke_path = 0;        // wrist path length over the stroke
  double stroke_extent = 0;      // diagonal of the wrist's bounding box over the stroke
  double hold_thumb_index = 0;   // mean thumb tip - index tip distance during the hold
  double hold_index_reach = 0;   // mean (index tip - middle tip) distance from the wrist, hold
  double hold_spread = 0;        // mean index tip - pinky tip distance, hold
  double hold_palm_up = 0;       // mean vertical component of the palm normal, hold
  double stroke_speed = 0, hold_speed = 0;  // mean middle finger tip speeds (cm/s)
};

TakeStats stats_of(const GeneratedTake& take) {
  const HandRig rig = rig_of(take.motion.skeleton);
  const ArmRig& arm = rig.arm(active_side(take));
  const PoseTrack world = forward_kinematics(take.motion);
  const PoseTrack pose = root_relative(world);
  auto tip = [&](int finger) { return arm.fingers[finger].back() + 1; };  // the End Site
  REQUIRE(take.motion.skeleton.joints[tip(1)].end_site);
  TakeStats s;
  const GeneratedPhase& stroke = phase_of(take, "stroke");
  const GeneratedPhase& hold = phase_of(take, "hold");
  const double fps = 1.0 / take.motion.frame_time;
  Eigen::AlignedBox3d box;
  double tip_path = 0;
  for (int f = stroke.first_frame; f <= stroke.last_frame; ++f) {
    s.mean_wrist_height += pose.position(f, arm.wrist).y();
    box.extend(pose.position(f, arm.wrist));
    if (f > stroke.first_frame) {
      s.stroke_path += (pose.position(f, arm.wrist) - pose.position(f - 1, arm.wrist)).norm();
      tip_path += (pose.position(f, tip(2)) - pose.position(f - 1, tip(2))).norm();
    }
  }
  s.mean_wrist_height /= stroke.last_frame - stroke.first_frame + 1;
  s.stroke_extent = box.diagonal().norm();
  s.stroke_speed = tip_path * fps / (stroke.last_frame - stroke.first_frame);
  double hold_path = 0;
  for (int f = hold.first_frame; f <= hold.last_frame; ++f) {
    const Eigen::Vector3d wrist = world.position(f, arm.wrist);
    s.hold_thumb_index += (world.position(f, tip(0)) - world.position(f, tip(1))).norm();
    s.hold_index_reach +=
        (world.position(f, tip(1)) - wrist).norm() - (world.position(f, tip(2)) - wrist).norm();
    s.hold_spread += (world.position(f, tip(1)) - world.position(f, tip(4))).norm();
    s.hold_palm_up += (world.orientation(f, arm.wrist) * Eigen::Vector3d(0, -1, 0)).y();
    if (f > hold.first_frame) {
      hold_path += (pose.position(f, tip(2)) - pose.position(f - 1, tip(2))).norm();
    }
  }
  const int n = hold.last_frame - hold.first_frame + 1;
  s.hold_thumb_index /= n;
  s.hold_index_reach /= n;
  s.hold_spread /= n;
  s.hold_palm_up /= n;
  s.hold_speed = hold_path * fps / (n - 1);
  return s;
}

const std::map<std::string, std::vector<TakeStats>>& stats_by_gesture() {
  static const std::map<std::string, std::vector<TakeStats>> stats = [] {
    std::map<std::string, std::vector<TakeStats>> out;
    for (const GeneratedTake& take : default_set()) out[take.gesture].push_back(stats_of(take));
    return out;
  }();
  return stats;
}

template <class F>
double gesture_mean(const std::string& gesture, F field) {
  double sum = 0;
  for (const TakeStats& s : stats_by_gesture().at(gesture)) sum += field(s);
  return sum / static_cast<double>(stats_by_gesture().at(gesture).size());
}

TEST_CASE("gesture_types lists the eight gesture types", "[generator]") {
  const std::vector<std::string> expected = {"attention",         "big",   "doubt-shrug", "ok",
                                             "palm-presentation", "small", "turn",        "wipe"};
  CHECK(gesture_types() == expected);
}

TEST_CASE("generate_gesture_set gives 8 gestures x 8 labelled variations", "[generator]") {
  const std::vector<GeneratedTake>& takes = default_set();
  REQUIRE(takes.size() == 64);
  std::set<std::string> names;
  std::map<std::string, int> per_gesture;
  std::map<std::string, int> hands;
  for (size_t i = 0; i < takes.size(); ++i) {
    const GeneratedTake& take = takes[i];
    INFO(take.name);
    CHECK(take.gesture == gesture_types()[i / 8]);
    CHECK(take.variation == static_cast<int>(i % 8) + 1);
    CHECK(take.name == take.gesture + "_v" + std::to_string(take.variation));
    names.insert(take.name);
    ++per_gesture[take.gesture];
    ++hands[take.hands];
    CHECK(take.motion.frame_time == Approx(1.0 / 120));
    CHECK(take.motion.duration() >= 3.0 - 1e-9);
    CHECK(take.motion.duration() <= 6.0 + 1e-9);
    CHECK(take.motion.skeleton.validate(take.name).ok());
    CHECK(take.motion.channels.cols() == take.motion.skeleton.num_channels());
    CHECK(take.motion.channels.allFinite());
  }
  CHECK(names.size() == 64);
  for (const std::string& g : gesture_types()) CHECK(per_gesture[g] == 8);
  // One-handed takes with either hand, and two-handed ones.
  CHECK(hands["left"] > 4);
  CHECK(hands["right"] > 4);
  CHECK(hands["both"] > 4);
  CHECK(hands.size() == 3);
  for (const GeneratedTake& take : takes) {
    if (take.gesture == "doubt-shrug") CHECK(take.hands == "both");
    if (take.gesture == "ok" || take.gesture == "small") CHECK(take.hands != "both");
  }
}

TEST_CASE("generate_gesture_set is deterministic in its seed", "[generator]") {
  GeneratorOptions options;
  options.variations = 2;
  const std::vector<GeneratedTake> a = generate_gesture_set(options);
  const std::vector<GeneratedTake> b = generate_gesture_set(options);
  options.seed = 2;
  const std::vector<GeneratedTake> c = generate_gesture_set(options);
  REQUIRE(a.size() == 16);
  REQUIRE(b.size() == 16);
  REQUIRE(c.size() == 16);
  int differ = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    INFO(a[i].name);
    CHECK(write_bvh(a[i].motion) == write_bvh(b[i].motion));
    CHECK(a[i].hands == b[i].hands);
    const bool same_shape = a[i].motion.channels.rows() == c[i].motion.channels.rows();
    if (!same_shape || a[i].motion.channels != c[i].motion.channels) ++differ;
  }
  CHECK(differ == 16);
}

TEST_CASE("generate_take does not depend on the number of variations", "[generator]") {
  GeneratorOptions options;
  options.variations = 3;
  const Result<GeneratedTake> take = generate_take(options, 3, 3);
  REQUIRE(take.ok());
  CHECK(take.value().name == "ok_v3");
  const GeneratedTake& in_set = default_set()[3 * 8 + 2];
  CHECK(in_set.name == "ok_v3");
  CHECK(take.value().motion.channels == in_set.motion.channels);
}

TEST_CASE("generated takes have both hands' finger chains, and they move", "[generator]") {
  const Skeleton skeleton = gesture_skeleton();
  CHECK(skeleton.validate("gesture_skeleton").ok());
  const HandRig rig = rig_of(skeleton);
  for (Side side : {Side::kLeft, Side::kRight}) {
    const ArmRig& arm = rig.arm(side);
    REQUIRE(arm.has_arm());
    for (int f = 0; f < kNumFingers; ++f) CHECK(arm.fingers[f].size() == 3);
  }
  CHECK(skeleton.joints[rig.arm(Side::kRight).wrist].name == "RightHand");

  // Over the set, every finger joint of both hands turns by more than 20 degrees somewhere, and
  // the gesturing hand's fingers move more than the idle hand's in one-handed takes.
  std::map<int, double> largest;  // joint -> largest rotation from its first-frame rotation
  int more_active = 0, one_handed = 0;
  for (const GeneratedTake& take : default_set()) {
    const PoseTrack world = forward_kinematics(take.motion);
    std::map<Side, double> motion_by_side;
    for (Side side : {Side::kLeft, Side::kRight}) {
      const ArmRig& arm = rig.arm(side);
      for (int j : arm.finger_joints()) {
        const int parent = take.motion.skeleton.joints[j].parent;
        auto local = [&](int f) {
          return world.orientation(f, parent).conjugate() * world.orientation(f, j);
        };
        const Eigen::Quaterniond first = local(0);
        for (int f = 0; f < take.motion.num_frames(); f += 4) {
          const double angle = rotation_angle(first, local(f));
          largest[j] = std::max(largest[j], angle);
          motion_by_side[side] = std::max(motion_by_side[side], angle);
        }
      }
    }
    if (take.hands != "both") {
      ++one_handed;
      const Side active = active_side(take);
      const Side idle = active == Side::kLeft ? Side::kRight : Side::kLeft;
      if (motion_by_side[active] > motion_by_side[idle]) ++more_active;
    }
  }
  for (Side side : {Side::kLeft, Side::kRight}) {
    for (int j : rig.arm(side).finger_joints()) {
      INFO(skeleton.joints[j].name);
      CHECK(largest[j] > 20 * M_PI / 180);
    }
  }
  CHECK(more_active == one_handed);
}

TEST_CASE("generated takes keep every bone length", "[generator][property]") {
  for (const GeneratedTake& take : default_set()) {
    INFO(take.name);
    const PoseTrack world = forward_kinematics(take.motion);
    const Skeleton& skeleton = take.motion.skeleton;
    double worst = 0;
    for (int f = 0; f < take.motion.num_frames(); ++f) {
      for (int j = 1; j < skeleton.num_joints(); ++j) {
        const double length =
            (world.position(f, j) - world.position(f, skeleton.joints[j].parent)).norm();
        worst = std::max(worst, std::abs(length - skeleton.joints[j].offset.norm()));
      }
    }
    CHECK(worst < 1e-9);
  }
}

TEST_CASE("generated rotation channels are continuous", "[generator][property]") {
  // No Euler flips, IK snaps or thumb snaps: at 120 fps no rotation channel steps by more than
  // 8 degrees (about 1000 degrees per second) from one frame to the next.
  for (const GeneratedTake& take : default_set()) {
    INFO(take.name);
    const ChannelMatrix& c = take.motion.channels;
    double worst = 0;
    for (const Joint& joint : take.motion.skeleton.joints) {
      for (size_t k = 0; k < joint.channels.size(); ++k) {
        if (!is_rotation(joint.channels[k])) continue;
        const int col = joint.first_channel + static_cast<int>(k);
        for (int f = 1; f < c.rows(); ++f)
          worst = std::max(worst, std::abs(c(f, col) - c(f - 1, col)));
      }
    }
    CHECK(worst < 8 * M_PI / 180);
  }
}

TEST_CASE("generated gesture phases tile each take in order", "[generator]") {
  const std::vector<std::string> order = {"rest", "preparation", "stroke",
                                          "hold", "retraction",  "rest"};
  for (const GeneratedTake& take : default_set()) {
    INFO(take.name);
    REQUIRE(take.phases.size() == order.size());
    int next = 0;
    for (size_t i = 0; i < take.phases.size(); ++i) {
      CHECK(take.phases[i].name == order[i]);
      CHECK(take.phases[i].first_frame == next);
      CHECK(take.phases[i].last_frame >= take.phases[i].first_frame + 10);
      next = take.phases[i].last_frame + 1;
    }
    CHECK(next == take.motion.num_frames());
  }
  // The hand moves during the stroke and nearly stops in the hold.
  for (const auto& [gesture, stats] : stats_by_gesture()) {
    for (const TakeStats& s : stats) {
      INFO(gesture);
      CHECK(s.stroke_speed > 2 * s.hold_speed);
    }
  }
}

TEST_CASE("each gesture type has its own arm trajectory", "[generator]") {
  auto height = [](const TakeStats& s) { return s.mean_wrist_height; };
  auto path = [](const TakeStats& s) { return s.stroke_path; };
  auto extent = [](const TakeStats& s) { return s.stroke_extent; };
  // attention raises the hand; doubt-shrug keeps it low; wipe and big sweep far, small barely.
  CHECK(gesture_mean("attention", height) > gesture_mean("doubt-shrug", height) + 10);
  CHECK(gesture_mean("attention", height) > gesture_mean("ok", height) + 5);
  CHECK(gesture_mean("wipe", extent) > 3 * gesture_mean("small", extent));
  CHECK(gesture_mean("big", extent) > 3 * gesture_mean("small", extent));
  CHECK(gesture_mean("wipe", path) > 2 * gesture_mean("small", path));
  std::vector<double> heights;
  for (const std::string& g : gesture_types()) heights.push_back(gesture_mean(g, height));
  CHECK(*std::max_element(heights.begin(), heights.end()) -
            *std::min_element(heights.begin(), heights.end()) >
        10);
  // ... but variations overlap: no take of one type is a copy of another's height and path.
  std::set<std::pair<long, long>> seen;
  for (const auto& [gesture, stats] : stats_by_gesture()) {
    for (const TakeStats& s : stats) {
      CHECK(seen.insert({std::lround(s.mean_wrist_height * 100), std::lround(s.stroke_path * 100)})
                .second);
    }
  }
}

TEST_CASE("each gesture type has its own hand shape", "[generator]") {
  for (const auto& [gesture, stats] : stats_by_gesture()) {
    for (const TakeStats& s : stats) {
      INFO(gesture);
      if (gesture == "ok") CHECK(s.hold_thumb_index < 1.0);     // thumb-index ring (cm)
      if (gesture == "small") CHECK(s.hold_thumb_index < 3.0);  // pinch
      if (gesture == "big" || gesture == "palm-presentation" || gesture == "wipe") {
        CHECK(s.hold_thumb_index > 8.0);
      }
      if (gesture == "attention") CHECK(s.hold_index_reach > 3.0);  // index raised
      if (gesture == "wipe") CHECK(s.hold_palm_up < -0.6);          // palm down
      if (gesture == "palm-presentation") CHECK(s.hold_palm_up > 0.6);
      if (gesture == "doubt-shrug") CHECK(s.hold_palm_up > 0.3);
    }
  }
  auto spread = [](const TakeStats& s) { return s.hold_spread; };
  CHECK(gesture_mean("big", spread) > gesture_mean("wipe", spread) + 2);
}

TEST_CASE("generator options change what they say", "[generator]") {
  GeneratorOptions still;
  still.noise = 0;
  still.random_placement = false;
  const Result<GeneratedTake> take = generate_take(still, 7, 1);
  REQUIRE(take.ok());
  const Motion& m = take.value().motion;
  // No placement: the root starts at the origin facing +Z; no noise: the first rest is still.
  CHECK(std::abs(m.channels(0, 0)) < 1e-9);
  CHECK(std::abs(m.channels(0, 2)) < 1e-9);
  CHECK(std::abs(root_heading(forward_kinematics(m).orientation(0, 0))) < 1e-9);
  const int rest_end = take.value().phases[0].last_frame;
  CHECK((m.channels.row(rest_end) - m.channels.row(0)).cwiseAbs().maxCoeff() < 1e-9);

  const GeneratedTake& noisy = default_set()[7 * 8];
  const int noisy_rest_end = noisy.phases[0].last_frame;
  CHECK((noisy.motion.channels.row(noisy_rest_end) - noisy.motion.channels.row(0))
            .cwiseAbs()
            .maxCoeff() > 1e-3);

  GeneratorOptions slow;
  slow.fps = 30;
  const Result<GeneratedTake> coarse = generate_take(slow, 7, 1);
  REQUIRE(coarse.ok());
  CHECK(coarse.value().motion.frame_time == Approx(1.0 / 30));
  CHECK(coarse.value().motion.duration() == Approx(noisy.motion.duration()).margin(0.05));
}

TEST_CASE("generator refuses options outside their ranges", "[generator]") {
  struct Case {
    GeneratorOptions options;
    const char* field;
  };
  std::vector<Case> cases(6);
  cases[0].options.variations = 0;
  cases[0].field = "variations";
  cases[1].options.variations = 1001;
  cases[1].field = "variations";
  cases[2].options.fps = 0;
  cases[2].field = "fps";
  cases[3].options.fps = std::numeric_limits<double>::quiet_NaN();
  cases[3].field = "fps";
  cases[4].options.noise = -1;
  cases[4].field = "noise";
  cases[5].options.noise = std::numeric_limits<double>::infinity();
  cases[5].field = "noise";
  for (const Case& c : cases) {
    INFO(c.field);
    const Status status = validate_generator_options(c.options);
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(status.error().to_string(), Contains(c.field));
    CHECK(generate_gesture_set(c.options).empty());
    CHECK_FALSE(generate_take(c.options, 0, 1).ok());
    const std::filesystem::path dir = test::temp_dir("generator_bad") / "out";
    CHECK_FALSE(write_gesture_set(c.options, dir).ok());
    CHECK_FALSE(std::filesystem::exists(dir));
  }
  CHECK(validate_generator_options(GeneratorOptions{}).ok());
  CHECK_FALSE(generate_take(GeneratorOptions{}, -1, 1).ok());
  CHECK_FALSE(generate_take(GeneratorOptions{}, 8, 1).ok());
  CHECK_FALSE(generate_take(GeneratorOptions{}, 0, 0).ok());
}

TEST_CASE("write_gesture_set writes BVH files that re-parse, and labels.csv", "[generator]") {
  GeneratorOptions options;
  options.variations = 1;
  const std::filesystem::path dir = test::temp_dir("generator_write") / "set";
  REQUIRE(write_gesture_set(options, dir).ok());
  const std::vector<GeneratedTake> takes = generate_gesture_set(options);
  REQUIRE(takes.size() == 8);

  const Result<LabelTable> labels = read_label_csv(dir / "labels.csv");
  REQUIRE(labels.ok());
  REQUIRE(labels.value().rows.size() == 8);
  for (const GeneratedTake& take : takes) {
    INFO(take.name);
    const std::filesystem::path file = dir / (take.name + ".bvh");
    const std::optional<std::size_t> row = labels.value().find(file);
    REQUIRE(row.has_value());
    CHECK(labels.value().rows[*row].gesture == take.gesture);

    const Result<Motion> back = read_bvh(file);
    REQUIRE(back.ok());
    const Motion& m = back.value();
    REQUIRE(m.skeleton.num_joints() == take.motion.skeleton.num_joints());
    for (int j = 0; j < m.skeleton.num_joints(); ++j) {
      CHECK(m.skeleton.joints[j].name == take.motion.skeleton.joints[j].name);
    }
    CHECK(m.frame_time == Approx(take.motion.frame_time).epsilon(1e-6));
    REQUIRE(m.channels.rows() == take.motion.channels.rows());
    REQUIRE(m.channels.cols() == take.motion.channels.cols());
    CHECK((m.channels - take.motion.channels).cwiseAbs().maxCoeff() < 1e-6);
    CHECK(rig_of(m.skeleton).arm(Side::kLeft).finger_joints().size() == 15);
  }

  const std::string phases = test::read_file(dir / "phases.csv");
  CHECK_THAT(phases, Contains("file,hands,phase,first_frame,last_frame\n"));
  CHECK_THAT(phases, Contains("ok_v1.bvh," + takes[3].hands + ",stroke,"));
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    CHECK(entry.path().extension() != ".tmp");
  }

  // Same options, same bytes; and a second run over the first is fine.
  const std::filesystem::path again = test::temp_dir("generator_write") / "set";
  REQUIRE(write_gesture_set(options, again).ok());
  REQUIRE(write_gesture_set(options, again).ok());
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    INFO(entry.path().filename());
    CHECK(test::read_file(entry.path()) == test::read_file(again / entry.path().filename()));
  }
}

TEST_CASE("write_gesture_set reports a directory it cannot create", "[generator]") {
  const std::filesystem::path base = test::temp_dir("generator_blocked");
  { std::ofstream(base / "file") << "not a directory"; }
  GeneratorOptions options;
  options.variations = 1;
  const Status status = write_gesture_set(options, base / "file" / "set");
  REQUIRE_FALSE(status.ok());
  CHECK(status.error().code() == ErrorCode::kIoError);
  CHECK_THAT(status.error().to_string(), Contains("file"));
}

}  // namespace
}  // namespace motiondb
