#include "motiondb/gesture_instance.h"

#include <catch2/catch.hpp>

#include "motiondb/analysis.h"
#include "motiondb/eval/generator.h"
#include "motiondb/import.h"
#include "test_util.h"

namespace motiondb {
namespace {

Segment seg(Side hand, Phase phase, int first, int last, double d_first, double d_last) {
  Segment s;
  s.hand = hand;
  s.phase = phase;
  s.first_frame = first;
  s.last_frame = last;
  s.d_first = d_first;
  s.d_last = d_last;
  return s;
}

// Rest, out and back, rest: one hand's gesture over frames [first, last].
std::vector<Segment> one_gesture(Side hand, int n, int first, int last, double reach) {
  return {seg(hand, Phase::kP3, 0, first - 1, 0.02, 0.02),
          seg(hand, Phase::kP1, first, (first + last) / 2, 0.02, reach),
          seg(hand, Phase::kP5, (first + last) / 2 + 1, last, reach, 0.02),
          seg(hand, Phase::kP3, last + 1, n - 1, 0.02, 0.02)};
}

std::vector<Segment> idle(Side hand, int n) { return {seg(hand, Phase::kP3, 0, n - 1, 0.0, 0.0)}; }

using Hands = std::array<std::vector<Segment>, 2>;

TEST_CASE("instance hands round-trip their names", "[instance]") {
  for (InstanceHands h : {InstanceHands::kLeft, InstanceHands::kRight, InstanceHands::kBoth}) {
    CHECK(parse_instance_hands(instance_hands_name(h)).value() == h);
  }
  CHECK_FALSE(parse_instance_hands("neither").ok());
  CHECK(instance_has_hand(InstanceHands::kBoth, Side::kLeft));
  CHECK(instance_has_hand(InstanceHands::kRight, Side::kRight));
  CHECK_FALSE(instance_has_hand(InstanceHands::kRight, Side::kLeft));
}

TEST_CASE("a P3 near rest is a rest, a P3 held out is part of the gesture", "[instance]") {
  const SegmentationOptions o;
  CHECK(is_rest_segment(seg(Side::kLeft, Phase::kP3, 0, 9, 0.1, 0.2), o));
  CHECK_FALSE(is_rest_segment(seg(Side::kLeft, Phase::kP3, 0, 9, 0.1, 0.6), o));
  CHECK_FALSE(is_rest_segment(seg(Side::kLeft, Phase::kP1, 0, 9, 0.0, 0.0), o));
}

TEST_CASE("find_gesture_instances: one hand, two hands, a hold, a fidget", "[instance]") {
  const SegmentationOptions o;
  SECTION("one right-hand gesture; the idle left hand adds nothing") {
    const auto found = find_gesture_instances(
        {idle(Side::kLeft, 300), one_gesture(Side::kRight, 300, 50, 200, 0.6)}, o);
    REQUIRE(found.ok());
    REQUIRE(found.value().size() == 1);
    const GestureInstance& i = found.value()[0];
    CHECK(i.hands == InstanceHands::kRight);
    CHECK(i.first_frame == 50);
    CHECK(i.last_frame == 200);
    CHECK(i.segments == 2);
  }
  SECTION("overlapping stretches of both hands are one two-handed instance") {
    const auto found = find_gesture_instances({one_gesture(Side::kLeft, 300, 40, 150, 0.5),
                                               one_gesture(Side::kRight, 300, 100, 220, 0.5)},
                                              o);
    REQUIRE(found.ok());
    REQUIRE(found.value().size() == 1);
    CHECK(found.value()[0].hands == InstanceHands::kBoth);
    CHECK(found.value()[0].first_frame == 40);
    CHECK(found.value()[0].last_frame == 220);
    CHECK(found.value()[0].segments == 4);
  }
  SECTION("disjoint stretches stay apart") {
    const auto found = find_gesture_instances({one_gesture(Side::kLeft, 300, 20, 100, 0.5),
                                               one_gesture(Side::kRight, 300, 150, 250, 0.5)},
                                              o);
    REQUIRE(found.ok());
    REQUIRE(found.value().size() == 2);
    CHECK(found.value()[0].hands == InstanceHands::kLeft);
    CHECK(found.value()[1].hands == InstanceHands::kRight);
  }
  SECTION("a hold with the hand out does not split the gesture") {
    std::vector<Segment> right = {seg(Side::kRight, Phase::kP3, 0, 49, 0.0, 0.0),
                                  seg(Side::kRight, Phase::kP1, 50, 99, 0.0, 0.6),
                                  seg(Side::kRight, Phase::kP3, 100, 159, 0.6, 0.6),
                                  seg(Side::kRight, Phase::kP5, 160, 219, 0.6, 0.0),
                                  seg(Side::kRight, Phase::kP3, 220, 299, 0.0, 0.0)};
    const auto found = find_gesture_instances({idle(Side::kLeft, 300), right}, o);
    REQUIRE(found.ok());
    REQUIRE(found.value().size() == 1);
    CHECK(found.value()[0].last_frame == 219);
    CHECK(found.value()[0].segments == 3);
  }
  SECTION("a fidget that never leaves rest is no gesture; a take without rest is one instance") {
    const auto fidget = find_gesture_instances(
        {one_gesture(Side::kLeft, 300, 50, 100, 0.1), idle(Side::kRight, 300)}, o);
    REQUIRE(fidget.ok());
    CHECK(fidget.value().empty());
    const auto busy = find_gesture_instances(
        Hands{std::vector<Segment>{seg(Side::kLeft, Phase::kP1, 0, 99, 0.3, 0.8),
                                   seg(Side::kLeft, Phase::kP5, 100, 199, 0.8, 0.3)},
              {}},
        o);
    REQUIRE(busy.ok());
    REQUIRE(busy.value().size() == 1);
    CHECK(busy.value()[0].first_frame == 0);
    CHECK(busy.value()[0].last_frame == 199);
  }
  SECTION("segments out of order are refused") {
    const auto bad = find_gesture_instances(
        Hands{std::vector<Segment>{seg(Side::kLeft, Phase::kP1, 50, 99, 0, 1),
                                   seg(Side::kLeft, Phase::kP5, 90, 150, 1, 0)},
              {}},
        o);
    REQUIRE_FALSE(bad.ok());
    CHECK_THAT(bad.error().what(), Catch::Contains("left segment 1"));
  }
}

TEST_CASE("import stores each generated take's gesture instance, and segment recomputes them",
          "[instance][store]") {
  const auto dir = test::temp_dir("instances_store");
  GeneratorOptions generate;
  generate.variations = 1;
  REQUIRE(write_gesture_set(generate, dir / "takes").ok());
  auto store = Store::open(dir / "s.db");
  REQUIRE(store.ok());
  ImportOptions options;
  options.after_insert = segmenting_hook(SegmentationOptions());
  const auto files = collect_take_files({dir / "takes"});
  REQUIRE(files.ok());
  ImportSession session;
  const ImportReport report = import_files(store.value(), files.value(), options, &session);
  REQUIRE(report.failed == 0);
  const auto instances = store.value().list_gesture_instances();
  REQUIRE(instances.ok());
  // Every generated take holds one gesture between two rests.
  CHECK(instances.value().size() == files.value().size());
  for (const InstanceRecord& r : instances.value()) {
    INFO(r.take_name);
    CHECK(r.instance.segments >= 2);
    CHECK(r.instance.first_frame > 0);
  }
  const auto before = instances.value();
  REQUIRE(resegment_store(store.value(), SegmentationOptions()).ok());
  const auto again = store.value().list_gesture_instances();
  REQUIRE(again.ok());
  REQUIRE(again.value().size() == before.size());
  for (size_t i = 0; i < before.size(); ++i) {
    CHECK(again.value()[i].instance.first_frame == before[i].instance.first_frame);
    CHECK(again.value()[i].instance.hands == before[i].instance.hands);
    CHECK(again.value()[i].id > before[i].id);  // rows replaced
  }
  CHECK(store.value().list_gesture_instances(before.front().take_id).value().size() >= 1);
}

}  // namespace
}  // namespace motiondb
