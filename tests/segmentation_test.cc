#include "motiondb/segmentation.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "test_util.h"

namespace motiondb {
namespace {

// A track whose wrist moves along +Z from rest by d(t) (arm length 1), shoulder fixed above.
HandTrack track_from_distance(const std::vector<double>& d, double dt) {
  HandTrack track;
  track.frame_time = dt;
  track.arm_length = 1.0;
  for (double value : d) {
    track.shoulder.emplace_back(0.2, 1.4, 0.0);
    track.elbow.emplace_back(0.2, 1.1, 0.5 * value);
    track.wrist.emplace_back(0.2, 0.8, value);
    for (auto* q : {&track.shoulder_orientation, &track.elbow_orientation, &track.wrist_orientation,
                    &track.shoulder_local, &track.elbow_local, &track.wrist_local}) {
      q->push_back(Eigen::Quaterniond::Identity());
    }
  }
  return track;
}

double min_jerk(double s) { return s * s * s * (10 - 15 * s + 6 * s * s); }

// rest, out (min-jerk), hold, back, rest: the paper's ideal gesture (Fig. 1).
std::vector<double> ideal_gesture(double dt) {
  std::vector<double> d;
  auto add = [&](double seconds, auto profile) {
    const int frames = static_cast<int>(std::lround(seconds / dt));
    for (int i = 0; i < frames; ++i) d.push_back(profile(static_cast<double>(i) / frames));
  };
  add(0.4, [](double) { return 0.0; });
  add(0.6, [](double s) { return 0.5 * min_jerk(s); });
  add(0.5, [](double) { return 0.5; });
  add(0.6, [](double s) { return 0.5 * (1 - min_jerk(s)); });
  add(0.4, [](double) { return 0.0; });
  return d;
}

TEST_CASE("phase names round-trip", "[segmentation]") {
  for (Phase phase :
       {Phase::kP1, Phase::kP2, Phase::kP3, Phase::kP4, Phase::kP5, Phase::kMotion, Phase::kHold}) {
    const Result<Phase> parsed = parse_phase(phase_name(phase));
    REQUIRE(parsed.ok());
    CHECK(parsed.value() == phase);
  }
  CHECK_FALSE(parse_phase("P6").ok());
  CHECK(std::string(scheme_name(Scheme::kFivePhase)) == "five_phase");
  CHECK(std::string(scheme_name(Scheme::kTwoPhase)) == "two_phase");
}

TEST_CASE("SegmentationOptions round-trip through text", "[segmentation]") {
  SegmentationOptions options;
  options.speed_prominence = 0.123;
  options.min_segment_seconds = 0.4;
  const Result<SegmentationOptions> parsed = SegmentationOptions::parse(options.to_string());
  REQUIRE(parsed.ok());
  CHECK(parsed.value().to_string() == options.to_string());
  CHECK(SegmentationOptions::parse("hold_speed=0.5").value().hold_speed == 0.5);
  REQUIRE_FALSE(SegmentationOptions::parse("colour=3").ok());
  CHECK(SegmentationOptions::parse("colour=3").error().what() == "unknown setting 'colour=3'");
  CHECK_FALSE(SegmentationOptions::parse("hold_speed=-1").ok());
  CHECK_FALSE(SegmentationOptions::parse("hold_speed=abc").ok());
}

TEST_CASE("find_extrema follows swings above the prominence", "[segmentation]") {
  std::vector<double> x;
  for (int t = 0; t < 400; ++t) x.push_back(std::sin(2 * M_PI * t / 100.0) + 0.01 * ((t * 7) % 3));
  const std::vector<int> extrema = find_extrema(x, 0.5);
  // Maxima near 25, 125, ...; minima near 75, 175, ...: each gives one or two cuts (the ends of
  // its near-flat top), every cut lies near one of them and each has at least one.
  std::vector<int> hits(8, 0);
  for (int e : extrema) {
    const int nearest = static_cast<int>(std::lround((e - 25) / 50.0));
    REQUIRE(nearest >= 0);
    REQUIRE(nearest < 8);
    CHECK(std::abs(e - (25 + 50 * nearest)) <= 5);
    ++hits[nearest];
  }
  for (int h : hits) CHECK(h >= 1);
  CHECK(find_extrema(x, 5.0).empty());
  CHECK(find_extrema({1.0, 2.0}, 0.1).empty());
}

TEST_CASE("find_extrema cuts both ends of a plateau", "[segmentation]") {
  std::vector<double> x(30, 0.0);
  for (int t = 10; t < 20; ++t) x[t] = 1.0;
  CHECK(find_extrema(x, 0.5) == std::vector<int>{9, 10, 19, 20});
}

TEST_CASE("classify_phase follows the paper's table and the documented open cases",
          "[segmentation]") {
  const SegmentationOptions o;
  CHECK(classify_phase(0.1, 0.5, 0.1, 0.9, 1.0, 0.0, o) == Phase::kP1);
  CHECK(classify_phase(0.1, 0.5, 0.9, 0.1, 1.0, 0.0, o) == Phase::kP2);
  CHECK(classify_phase(0.3, 0.3, 0.2, 0.2, 0.0, 0.0, o) == Phase::kP3);
  CHECK(classify_phase(0.5, 0.1, 0.1, 0.9, 1.0, 0.0, o) == Phase::kP4);
  CHECK(classify_phase(0.5, 0.1, 0.9, 0.1, 1.0, 0.0, o) == Phase::kP5);
  // d static, u changes: slow -> P3, fast -> sign of d.
  CHECK(classify_phase(0.3, 0.301, 0.0, 0.1, 0.05, 0.0, o) == Phase::kP3);
  CHECK(classify_phase(0.3, 0.301, 0.2, 0.9, 0.8, 0.0, o) == Phase::kP1);
  CHECK(classify_phase(0.3, 0.299, 0.9, 0.2, 0.8, 0.0, o) == Phase::kP5);
  // u static, d changes: the sign of u decides; a tie counts as not decreasing.
  CHECK(classify_phase(0.1, 0.5, 0.5, 0.5, 0.5, 0.0, o) == Phase::kP1);
  CHECK(classify_phase(0.5, 0.1, 0.5, 0.49, 0.5, 0.0, o) == Phase::kP5);
}

TEST_CASE("the ideal gesture segments into rest, P1, P2, hold, P4, P5, rest", "[segmentation]") {
  for (double fps : {30.0, 120.0}) {
    INFO("fps " << fps);
    const HandTrack track = track_from_distance(ideal_gesture(1.0 / fps), 1.0 / fps);
    const Result<std::vector<Segment>> segments = segment_hand(track, SegmentationOptions());
    REQUIRE(segments.ok());
    std::vector<Phase> phases;
    for (const Segment& s : segments.value()) phases.push_back(s.phase);
    CHECK(phases == std::vector<Phase>{Phase::kP3, Phase::kP1, Phase::kP2, Phase::kP3, Phase::kP4,
                                       Phase::kP5, Phase::kP3});
  }
}

TEST_CASE("two-phase segmentation separates motion from holds", "[segmentation]") {
  const double dt = 1.0 / 60.0;
  const HandTrack track = track_from_distance(ideal_gesture(dt), dt);
  const Result<std::vector<Segment>> segments = segment_two_phase(track, SegmentationOptions());
  REQUIRE(segments.ok());
  std::vector<Phase> phases;
  for (const Segment& s : segments.value()) phases.push_back(s.phase);
  CHECK(phases == std::vector<Phase>{Phase::kHold, Phase::kMotion, Phase::kHold, Phase::kMotion,
                                     Phase::kHold});
}

void check_tiling(const std::vector<Segment>& segments, int frames, int min_len) {
  REQUIRE_FALSE(segments.empty());
  CHECK(segments.front().first_frame == 0);
  CHECK(segments.back().last_frame == frames - 1);
  for (size_t i = 0; i < segments.size(); ++i) {
    CHECK(segments[i].last_frame >= segments[i].first_frame);
    if (segments.size() > 1) CHECK(segments[i].num_frames() >= min_len);
    if (i > 0) CHECK(segments[i].first_frame == segments[i - 1].last_frame + 1);
  }
}

TEST_CASE("segments tile random takes in order, without gaps or overlaps",
          "[segmentation][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 33u));
  INFO("seed " << seed);
  const Skeleton skeleton = test::test_skeleton();
  const Motion motion = test::random_motion(skeleton, 30 + static_cast<int>(seed * 13 % 300), seed);
  const PoseTrack poses = root_relative(forward_kinematics(motion));
  HandRig rig;
  rig.arms[1].shoulder = skeleton.find("RightArm");
  rig.arms[1].elbow = skeleton.find("RightForeArm");
  rig.arms[1].wrist = skeleton.find("RightHand");
  const Result<HandTrack> track = extract_hand_track(motion, poses, rig, Side::kRight);
  REQUIRE(track.ok());
  const SegmentationOptions options;
  const int min_len =
      static_cast<int>(std::lround(options.min_segment_seconds / motion.frame_time));
  check_tiling(segment_hand(track.value(), options).value(), motion.num_frames(), min_len);
  check_tiling(segment_two_phase(track.value(), options).value(), motion.num_frames(), min_len);
  // No left arm in this rig.
  const Result<HandTrack> left = extract_hand_track(motion, poses, rig, Side::kLeft);
  REQUIRE_FALSE(left.ok());
  CHECK(left.error().code() == ErrorCode::kNotFound);
}

TEST_CASE("wrist_signals: rest from the lowest frames, d and u in arm lengths", "[segmentation]") {
  const double dt = 0.01;
  const HandTrack track = track_from_distance(ideal_gesture(dt), dt);
  SegmentationOptions options;
  options.smoothing_seconds = 0;
  const WristSignals s = wrist_signals(track, options);
  CHECK((s.rest_position - Eigen::Vector3d(0.2, 0.8, 0.0)).norm() < 1e-12);
  CHECK(s.distance[100] == Approx(0.5));  // in the hold
  CHECK(*std::max_element(s.speed.begin(), s.speed.end()) ==
        Approx(0.5 * 1.875 / 0.6).epsilon(0.01));
}

TEST_CASE("issue 24: a frame time or setting outside its range is refused, never a crash",
          "[segmentation][issue24]") {
  // A kernel radius of 3 * smoothing_seconds / frame_time was allocated unbounded: a frame time of
  // 1e-12 s died with SIGSEGV in gaussian_smooth, smoothing_seconds = 1e9 likewise.
  HandTrack track = track_from_distance(ideal_gesture(1.0 / 60), 1.0 / 60);
  for (const double frame_time : {1e-12, 1e-9, 1e-6, 11.0, 1e300}) {
    INFO("frame time " << frame_time);
    track.frame_time = frame_time;
    const auto five = segment_hand(track, SegmentationOptions());
    REQUIRE_FALSE(five.ok());
    CHECK_THAT(five.error().what(), Catch::Contains("outside the physical range"));
    CHECK_FALSE(segment_two_phase(track, SegmentationOptions()).ok());
  }
  track.frame_time = 1.0 / 60;
  SegmentationOptions absurd;
  absurd.smoothing_seconds = 1e9;
  const auto refused = segment_hand(track, absurd);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().what() == "setting 'smoothing_seconds' must lie in [0, 2], got 1e+09");
  const auto parsed = SegmentationOptions::parse("smoothing_seconds=1e9");
  REQUIRE_FALSE(parsed.ok());
  CHECK(parsed.error().what() == "setting 'smoothing_seconds' must lie in [0, 2], got 1e+09");
  CHECK(SegmentationOptions::parse("hold_speed=-1").error().what() ==
        "setting 'hold_speed' must lie in [0, 100], got -1");
  CHECK_FALSE(SegmentationOptions::parse("static_speed=nan").ok());
  CHECK(SegmentationOptions().validate().ok());
  // The largest settings in range still run on a short take: the kernel is bounded by the take.
  SegmentationOptions widest;
  widest.smoothing_seconds = 2.0;
  widest.min_segment_seconds = 60.0;
  track.frame_time = kMinFrameTimeSeconds;
  const auto widest_segments = segment_hand(track, widest);
  REQUIRE(widest_segments.ok());
  CHECK(widest_segments.value().size() == 1);
  const WristSignals signals = wrist_signals(track, widest);
  CHECK(signals.distance.size() == track.wrist.size());
}

TEST_CASE("issue 25: a piece still over nearly all its frames is P3 whatever d does",
          "[segmentation][issue25]") {
  SegmentationOptions o;
  // d falls by 0.1 arm lengths (beyond distance_tolerance) while the wrist is still in 95% of it.
  CHECK(classify_phase(0.3, 0.2, 0.05, 0.2, 0.1, 0.95, o) == Phase::kP3);
  CHECK(classify_phase(0.3, 0.2, 0.05, 0.2, 0.1, 0.5, o) == Phase::kP4);
  o.still_fraction = 0;  // off
  CHECK(classify_phase(0.3, 0.2, 0.05, 0.2, 0.1, 1.0, o) == Phase::kP4);
}

TEST_CASE("bridge_glitches bridges short bursts and leaves motion and jumps alone",
          "[segmentation][issue25]") {
  const double dt = 1.0 / 30;
  std::vector<Eigen::Vector3d> line;
  for (int f = 0; f < 60; ++f) line.emplace_back(0.01 * f, 0, 0);  // 0.3 units/s
  SECTION("one displaced frame") {
    std::vector<Eigen::Vector3d> p = line;
    p[20].y() = 0.3;  // 9 units/s into it and out of it
    CHECK(bridge_glitches(&p, dt, 5.0, 2) == 1);
    CHECK((p[20] - line[20]).norm() < 1e-12);
  }
  SECTION("a burst of three frames, and one longer than max_frames") {
    std::vector<Eigen::Vector3d> p = line;
    for (int f = 30; f < 33; ++f) p[f].y() = 0.4;
    std::vector<Eigen::Vector3d> q = p;
    CHECK(bridge_glitches(&p, dt, 5.0, 3) == 3);
    for (int f = 30; f < 33; ++f) CHECK((p[f] - line[f]).norm() < 1e-12);
    CHECK(bridge_glitches(&q, dt, 5.0, 2) == 0);
  }
  SECTION("an end frame") {
    std::vector<Eigen::Vector3d> p = line;
    p[0].y() = 0.5;
    p[59].y() = -0.5;
    CHECK(bridge_glitches(&p, dt, 5.0, 2) == 2);
    CHECK(p[0] == line[1]);
    CHECK(p[59] == line[58]);
  }
  SECTION("fast motion and a jump stay") {
    std::vector<Eigen::Vector3d> p = line;
    for (int f = 10; f < 60; ++f) p[f].x() += 0.3 * std::min(f - 10, 10);  // 9 units/s, 10 steps
    for (int f = 40; f < 60; ++f) p[f].z() += 1.0;                         // one step of 30/s
    const std::vector<Eigen::Vector3d> before = p;
    CHECK(bridge_glitches(&p, dt, 5.0, 2) == 0);
    CHECK(p == before);
    CHECK(bridge_glitches(&p, dt, 0.0, 2) == 0);  // off
  }
}

TEST_CASE("runs_below joins close runs and reaches the ends", "[segmentation][issue25]") {
  //                           0  1  2  3  4  5  6  7  8  9 10 11 12 13
  const std::vector<double> x{0, 0, 9, 0, 0, 0, 0, 9, 9, 9, 0, 0, 0, 9};
  const auto runs = runs_below(x, 1.0, 3, 1);
  REQUIRE(runs.size() == 2);
  CHECK(runs[0].first == 3);
  CHECK(runs[0].last == 6);
  CHECK(runs[1].first == 10);
  CHECK(runs[1].last == 12);
  const auto joined = runs_below(x, 1.0, 2, 4);  // gaps under 4 frames join; ends within reach
  REQUIRE(joined.size() == 1);
  CHECK(joined[0].first == 0);
  CHECK(joined[0].last == 13);
  CHECK(runs_below(x, 1.0, 5, 1).empty());
}

// A gesture, then the arm hanging still for `rest_s` seconds while it sinks slowly by `sink` arm
// lengths (the GENEA clip of issue 25: one P5 segment of 687 frames before).
std::vector<double> gesture_then_drifting_rest(double dt, double rest_s, double sink) {
  std::vector<double> d = ideal_gesture(dt);
  d.resize(d.size() - static_cast<size_t>(std::lround(0.4 / dt)));  // drop its final rest
  const int frames = static_cast<int>(std::lround(rest_s / dt));
  for (int i = 0; i < frames; ++i)
    d.push_back(0.1 + sink * (1.0 - static_cast<double>(i) / frames));
  return d;
}

TEST_CASE("issue 25: a long rest is one P3 segment, cut off from the motion beside it",
          "[segmentation][issue25]") {
  const double dt = 1.0 / 30;
  HandTrack track = track_from_distance(gesture_then_drifting_rest(dt, 20.0, 0.1), dt);
  const auto segments = segment_hand(track, SegmentationOptions());
  REQUIRE(segments.ok());
  const Segment& rest = segments.value().back();
  CHECK(rest.phase == Phase::kP3);
  CHECK(rest.num_frames() >= std::lround(19.0 / dt));
  for (const Segment& s : segments.value()) {
    INFO(phase_name(s.phase) << " " << s.first_frame << ".." << s.last_frame);
    if (s.phase != Phase::kP3) CHECK(s.rest_frames == 0);
  }
  // The rules of before issue 25 label that rest as moving: the audit's count says so.
  const auto before =
      segment_hand(track, SegmentationOptions::parse("rest_seconds=0;still_fraction=0").value());
  REQUIRE(before.ok());
  int resting_in_moving = 0;
  for (const Segment& s : before.value()) {
    if (s.phase != Phase::kP3) resting_in_moving += s.rest_frames;
  }
  CHECK(resting_in_moving > std::lround(10.0 / dt));
}

TEST_CASE("issue 25: a one-frame capture glitch in a rest makes no segments",
          "[segmentation][issue25]") {
  const double dt = 1.0 / 30;
  std::vector<double> d(300, 0.05);
  HandTrack track = track_from_distance(d, dt);
  track.wrist[200].z() += 0.29;  // 8.6 arm lengths/s into the frame and out of it
  const auto segments = segment_hand(track, SegmentationOptions());
  REQUIRE(segments.ok());
  CHECK(segments.value().size() == 1);
  CHECK(segments.value().front().phase == Phase::kP3);
  CHECK(wrist_signals(track, SegmentationOptions()).glitch_frames == 1);
  SegmentationOptions raw;
  raw.glitch_speed = 0;
  CHECK(segment_hand(track, raw).value().size() > 1);
}

TEST_CASE("an empty track is refused", "[segmentation]") {
  const HandTrack empty;
  CHECK_FALSE(segment_hand(empty, SegmentationOptions()).ok());
  CHECK_FALSE(segment_two_phase(empty, SegmentationOptions()).ok());
}

}  // namespace
}  // namespace motiondb
