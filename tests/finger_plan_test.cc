// finger_plan.h: which pieces of the query's frames synthesis plays from what, per hand.
#include "motiondb/finger_plan.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "test_util.h"

namespace motiondb {
namespace {

constexpr int kRight = static_cast<int>(Side::kRight);
constexpr int kLeft = static_cast<int>(Side::kLeft);

QueryMatch match(std::int64_t take, int first, int last, double distance) {
  QueryMatch m;
  m.take_id = take;
  m.hand = Side::kRight;
  m.first_frame = first;
  m.last_frame = last;
  m.distance = distance;
  return m;
}

QuerySegment query_segment(Phase phase, int first, int last, std::vector<QueryMatch> matches,
                           double d = 0.5) {
  QuerySegment s;
  s.segment.hand = Side::kRight;
  s.segment.phase = phase;
  s.segment.first_frame = first;
  s.segment.last_frame = last;
  s.segment.d_first = s.segment.d_last = d;
  s.matches = std::move(matches);
  return s;
}

InstanceMatch instance_match(std::int64_t take, int first, int last, double cost, int frames) {
  InstanceMatch m;
  m.take_id = take;
  m.hands = InstanceHands::kRight;
  m.first_frame = first;
  m.last_frame = last;
  m.cost = cost;
  for (int j = 0; j < frames; ++j) m.source_frames.push_back(first + j * 0.5);
  return m;
}

// The right hand of a 230-frame query: a gesture (0-29, also an instance), a rest (30-129) and a
// long moving segment (130-229). Store takes 1 and 2 are the generated set's, at its frame rate.
struct Fixture {
  test::GeneratedStore g = test::generated_store(1, true);
  double frame_time = g.takes[0].motion.frame_time;
  SegmentationOptions segmentation;
  QueryResult result;

  Fixture() {
    result.segments.push_back(query_segment(Phase::kP1, 0, 29, {match(1, 0, 29, 1)}));
    result.segments.push_back(
        query_segment(Phase::kP3, 30, 129, {match(1, 0, 19, 1), match(2, 0, 49, 2)}, 0.1));
    result.segments.push_back(query_segment(Phase::kP2, 130, 229, {match(1, 0, 19, 1)}));
    QueryInstance instance;
    instance.instance.hands = InstanceHands::kRight;
    instance.instance.first_frame = 0;
    instance.instance.last_frame = 29;
    instance.matches = {instance_match(2, 10, 25, 1.0, 30), instance_match(1, 0, 15, 1.75, 30),
                        instance_match(1, 0, 15, 3.0, 30)};
    result.instances.push_back(instance);
  }

  Result<std::array<std::vector<QuerySegmentMatches>, 2>> plan(
      const InstanceCalibration& calibration, const FingerPlanOptions& options = {}) {
    TakeCache cache;
    return plan_fingers(g.store, result, frame_time, segmentation, calibration, options, &cache);
  }
};

InstanceCalibration calibrated(double median) {
  InstanceCalibration c;
  c.takes_queried = 2;
  c.instances = 4;
  c.median_cost = median;
  return c;
}

std::vector<std::pair<int, int>> spans(const std::vector<QuerySegmentMatches>& pieces) {
  std::vector<std::pair<int, int>> out;
  for (const QuerySegmentMatches& p : pieces) {
    out.emplace_back(p.segment.first_frame, p.segment.last_frame);
  }
  return out;
}

TEST_CASE("plan_fingers: a confident instance, a rest at its own speed, stretch bounded",
          "[finger_plan]") {
  Fixture f;
  const auto plan = f.plan(calibrated(1.0));
  REQUIRE(plan.ok());
  CHECK(plan.value()[kLeft].empty());
  const std::vector<QuerySegmentMatches>& right = plan.value()[kRight];
  // The instance covers the whole first segment; the rest is cut to its median candidate (50
  // frames); 100 frames with 20-frame candidates at most twice stretched: 3 pieces.
  CHECK(spans(right) == std::vector<std::pair<int, int>>{
                            {0, 29}, {30, 79}, {80, 129}, {130, 162}, {163, 195}, {196, 229}});

  // The instance piece: its usable matches, played along their paths, leaning by confidence.
  const QuerySegmentMatches& whole = right[0];
  REQUIRE(whole.candidates.size() == 2);  // cost 3 = 3 x the median: not used
  CHECK(whole.candidates[0].take_id == 2);
  CHECK(whole.candidates[0].anchor_weight == 0.0);
  // Halfway from confident (1.5) to usable (2): half of lean_max (0.45).
  CHECK(whole.candidates[1].anchor_weight == Approx(0.225));
  for (const FingerCandidate& c : whole.candidates) {
    CHECK(c.as_captured);
    CHECK(c.source_frames.size() == 30);
  }

  // Rest pieces: only the candidate long enough, one source frame per query frame, as captured.
  for (int p : {1, 2}) {
    REQUIRE(right[p].candidates.size() == 1);
    const FingerCandidate& c = right[p].candidates[0];
    CHECK(c.take_id == 2);
    CHECK(c.as_captured);
    REQUIRE(c.source_frames.size() == 50);
    CHECK(c.source_frames.front() == 0);
    CHECK(c.source_frames.back() == 49);
  }
  // Moving pieces are time-warped (no path) from the segment's own candidates.
  for (int p : {3, 4, 5}) {
    REQUIRE(right[p].candidates.size() == 1);
    CHECK(right[p].candidates[0].source_frames.empty());
    CHECK_FALSE(right[p].candidates[0].as_captured);
    CHECK(right[p].segment.phase == Phase::kP2);
  }
}

TEST_CASE("plan_fingers smooths an alignment path's steps, keeping a steady pace as it is",
          "[finger_plan]") {
  Fixture f;
  // A path that stands still for 10 frames, then jumps to twice the speed: the steps of a DTW path.
  std::vector<double> stepped;
  for (int j = 0; j < 30; ++j) stepped.push_back(j < 10 ? 10.0 : 10.0 + 2 * (j - 10) * 0.25);
  f.result.instances[0].matches[0].source_frames = stepped;
  FingerPlanOptions raw;
  raw.path_smoothing_seconds = 0;
  const auto as_aligned = f.plan(calibrated(1.0), raw);
  REQUIRE(as_aligned.ok());
  CHECK(as_aligned.value()[kRight][0].candidates[0].source_frames == stepped);

  const auto smoothed = f.plan(calibrated(1.0));
  REQUIRE(smoothed.ok());
  const std::vector<double>& path = smoothed.value()[kRight][0].candidates[0].source_frames;
  REQUIRE(path.size() == stepped.size());
  for (size_t j = 0; j < path.size(); ++j) {
    CHECK(path[j] >= 10);
    CHECK(path[j] <= 25);
    if (j > 0) CHECK(path[j] >= path[j - 1]);
  }
  // At the kink the pace changes gradually: half-way between standing and the new speed.
  CHECK(path[10] > stepped[10]);
  CHECK(path[11] - path[10] > 0.1);
  CHECK(path[11] - path[10] < 0.4);
  // A steady pace (the second match's path) is not changed at all, to its ends.
  const std::vector<double>& steady = smoothed.value()[kRight][0].candidates[1].source_frames;
  const std::vector<double>& given = f.result.instances[0].matches[1].source_frames;
  REQUIRE(steady.size() == given.size());
  for (size_t j = 0; j < steady.size(); ++j) CHECK(steady[j] == Approx(given[j]).margin(1e-9));
}

TEST_CASE("plan_fingers: without a calibration or confidence the segments play", "[finger_plan]") {
  Fixture f;
  for (const InstanceCalibration& calibration : {InstanceCalibration{}, calibrated(0.1)}) {
    const auto plan = f.plan(calibration);
    REQUIRE(plan.ok());
    const std::vector<QuerySegmentMatches>& right = plan.value()[kRight];
    REQUIRE(right.size() == 6);
    CHECK(right[0].segment.first_frame == 0);
    CHECK(right[0].segment.last_frame == 29);
    CHECK(right[0].candidates[0].source_frames.empty());
    CHECK(right[0].candidates[0].take_id == 1);
  }
  FingerPlanOptions segments_only;
  segments_only.whole_gestures = false;
  const auto plan = f.plan(calibrated(1.0), segments_only);
  REQUIRE(plan.ok());
  CHECK(plan.value()[kRight][0].candidates[0].source_frames.empty());
}

TEST_CASE("plan_fingers: an instance covering part of a segment leaves the rest to it",
          "[finger_plan]") {
  Fixture f;
  f.result.instances[0].instance.last_frame = 14;
  for (InstanceMatch& m : f.result.instances[0].matches) m.source_frames.resize(15);
  // A match whose store instance is of the other hand is never played for this one.
  f.result.instances[0].matches[0].hands = InstanceHands::kLeft;
  const auto plan = f.plan(calibrated(1.0));
  REQUIRE(plan.ok());
  const std::vector<QuerySegmentMatches>& right = plan.value()[kRight];
  REQUIRE(right.size() >= 2);
  CHECK(spans(right)[0] == std::pair<int, int>{0, 14});
  CHECK(spans(right)[1] == std::pair<int, int>{15, 29});
  REQUIRE(right[0].candidates.size() == 1);
  CHECK(right[0].candidates[0].take_id == 1);
  CHECK(right[1].candidates[0].source_frames.empty());
}

TEST_CASE("plan_fingers checks its options and the takes it reads", "[finger_plan]") {
  const auto bad = [](FingerPlanOptions o, const std::string& what) {
    const Status status = check_finger_plan_options(o);
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(status.error().to_string(), Catch::Contains(what));
  };
  CHECK(check_finger_plan_options({}).ok());
  FingerPlanOptions o;
  o.confident_ratio = 3;
  bad(o, "confident_ratio <= usable_ratio");
  o = {};
  o.lean_max = 1.5;
  bad(o, "lean_max");
  o = {};
  o.instance_candidates = 0;
  bad(o, "instance_candidates");
  o = {};
  o.max_stretch = 0.5;
  bad(o, "max_stretch");
  o = {};
  o.path_smoothing_seconds = -1;
  bad(o, "path_smoothing_seconds");

  Fixture f;
  FingerPlanOptions wrong;
  wrong.max_stretch = 0;
  CHECK_FALSE(f.plan(calibrated(1.0), wrong).ok());
  TakeCache cache;
  const auto no_time = plan_fingers(f.g.store, f.result, 0.0, f.segmentation, calibrated(1.0),
                                    FingerPlanOptions{}, &cache);
  REQUIRE_FALSE(no_time.ok());
  CHECK_THAT(no_time.error().to_string(), Catch::Contains("frame time must be positive"));
  f.result.segments[2].matches[0].take_id = 999;  // not in the store
  const auto missing = f.plan(calibrated(1.0));
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
}

}  // namespace
}  // namespace motiondb
