// instance_matching.h on a generated store of two variations per gesture: the take cache, the
// proposals the segment hits make, the alignment that ranks them, the whole query and its vote.
#include "motiondb/instance_matching.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "test_util.h"

namespace motiondb {
namespace {

struct Fixture {
  test::GeneratedStore g = test::generated_store(2, true);
  std::vector<InstanceRecord> instances = g.store.list_gesture_instances().value();
  std::vector<SegmentRecord> segments = g.store.list_segments(Scheme::kFivePhase).value();
  SegmentationOptions segmentation;

  // A hit of `query` (a query segment) on store segment `s` at `rank`.
  static ProposalHit hit(const Segment& query, const SegmentRecord& s, int rank) {
    ProposalHit h;
    h.segment = query;
    h.rank = rank;
    h.take_id = s.take_id;
    h.hand = s.segment.hand;
    h.first_frame = s.segment.first_frame;
    h.last_frame = s.segment.last_frame;
    return h;
  }
  // The store's five-phase segments of `take` and `hand` inside `instance`'s frames.
  std::vector<const SegmentRecord*> inside(const InstanceRecord& instance, Side hand) const {
    std::vector<const SegmentRecord*> out;
    for (const SegmentRecord& s : segments) {
      if (s.take_id == instance.take_id && s.segment.hand == hand &&
          s.segment.first_frame >= instance.instance.first_frame &&
          s.segment.last_frame <= instance.instance.last_frame && s.segment.phase != Phase::kP3) {
        out.push_back(&s);
      }
    }
    return out;
  }
  // A right-hand instance with at least two moving segments, and another take's of another
  // gesture.
  std::pair<const InstanceRecord*, const InstanceRecord*> two_gestures() const {
    const InstanceRecord* a = nullptr;
    for (const InstanceRecord& r : instances) {
      if (instance_has_hand(r.instance.hands, Side::kRight) &&
          inside(r, Side::kRight).size() >= 2) {
        a = &r;
        break;
      }
    }
    REQUIRE(a != nullptr);
    for (const InstanceRecord& r : instances) {
      if (r.take_id != a->take_id && r.gesture != a->gesture &&
          instance_has_hand(r.instance.hands, Side::kRight) &&
          inside(r, Side::kRight).size() >= 1) {
        return {a, &r};
      }
    }
    FAIL("no second gesture");
    return {a, a};
  }
};

TEST_CASE("TakeCache loads each take, its arm tracks and instances once", "[instances]") {
  Fixture f;
  TakeCache cache;
  const TakeId id = f.instances.front().take_id;
  const Result<const StoredTake*> first = cache.take(f.g.store, id);
  REQUIRE(first.ok());
  CHECK(cache.take(f.g.store, id).value() == first.value());
  CHECK(cache.size() == 1);
  const ArmTracks* tracks = cache.arm_tracks(f.g.store, id).value();
  CHECK(tracks->num_frames == first.value()->motion.num_frames());
  CHECK(tracks->arm(Side::kRight) != nullptr);
  const std::vector<InstanceRecord>* instances = cache.instances(f.g.store, id).value();
  CHECK(instances->size() == f.g.store.list_gesture_instances(id).value().size());
  CHECK(cache.instances(f.g.store, id).value() == instances);
  CHECK(cache.size() == 1);
  cache.clear();
  CHECK(cache.size() == 0);
  const Result<const StoredTake*> missing = cache.take(f.g.store, 12345);
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
}

TEST_CASE("propose_instances: hits vote 1/rank for the instance that owns them", "[instances]") {
  Fixture f;
  const auto [a, b] = f.two_gestures();
  // The query is take a itself: its own segments are the query segments.
  const std::vector<const SegmentRecord*> own = f.inside(*a, Side::kRight);
  const std::vector<const SegmentRecord*> other = f.inside(*b, Side::kRight);
  std::vector<ProposalHit> hits;
  for (const SegmentRecord* s : own) {
    hits.push_back(Fixture::hit(s->segment, *s, 1));         // itself, rank 1
    hits.push_back(Fixture::hit(s->segment, *other[0], 2));  // the other gesture, rank 2
  }
  TakeCache cache;
  const auto proposals = propose_instances(f.g.store, a->instance, hits, 8, &cache);
  REQUIRE(proposals.ok());
  REQUIRE(proposals.value().size() == 2);
  CHECK(proposals.value()[0].record->id == a->id);
  CHECK(proposals.value()[0].votes == Approx(static_cast<double>(own.size())));
  CHECK(proposals.value()[1].record->id == b->id);
  CHECK(proposals.value()[1].votes == Approx(0.5 * static_cast<double>(own.size())));
  CHECK(propose_instances(f.g.store, a->instance, hits, 1, &cache).value().size() == 1);

  // Hits of query segments outside the instance, or of a hand it does not have, do not vote.
  std::vector<ProposalHit> outside = hits;
  for (ProposalHit& h : outside) {
    h.segment.first_frame += a->instance.num_frames() + 1000;
    h.segment.last_frame += a->instance.num_frames() + 1000;
  }
  CHECK(propose_instances(f.g.store, a->instance, outside, 8, &cache).value().empty());
  GestureInstance left_only = a->instance;
  left_only.hands = InstanceHands::kLeft;
  CHECK(propose_instances(f.g.store, left_only, hits, 8, &cache).value().empty());
}

TEST_CASE("align_instance ranks a gesture's own instance first, on its own frames", "[instances]") {
  Fixture f;
  const auto [a, b] = f.two_gestures();
  TakeCache cache;
  const ArmTracks query = *cache.arm_tracks(f.g.store, a->take_id).value();
  const std::vector<InstanceProposal> candidates = {{b, 2.0}, {a, 1.0}};
  const auto matches =
      align_instance(f.g.store, query, a->instance, candidates, AlignmentOptions{}, 2, &cache);
  REQUIRE(matches.ok());
  REQUIRE(matches.value().size() == 2);
  const InstanceMatch& self = matches.value()[0];
  CHECK(self.instance_id == a->id);
  CHECK(self.rank == 1);
  CHECK(self.cost < 1e-9);
  CHECK(matches.value()[1].cost > self.cost);
  CHECK(self.gesture == a->gesture);
  REQUIRE(static_cast<int>(self.source_frames.size()) == a->instance.num_frames());
  for (size_t j = 0; j < self.source_frames.size(); ++j) {
    CHECK(self.source_frames[j] ==
          Approx(a->instance.first_frame + static_cast<double>(j)).margin(1));
  }
  // keep 1; the votes lower the rank cost, never the cost.
  const auto one =
      align_instance(f.g.store, query, a->instance, candidates, AlignmentOptions{}, 1, &cache, 0.5);
  REQUIRE(one.ok());
  REQUIRE(one.value().size() == 1);
  CHECK(one.value()[0].cost == Approx(self.cost).margin(1e-12));
  CHECK(matches.value()[1].rank_cost == matches.value()[1].cost);
  CHECK(align_instance(f.g.store, query, a->instance, {}, AlignmentOptions{}, 2, &cache)
            .value()
            .empty());
}

TEST_CASE("match_instances finds the query's instances and their matches in frame order",
          "[instances]") {
  Fixture f;
  const auto [a, b] = f.two_gestures();
  (void)b;
  TakeCache cache;
  const ArmTracks query = *cache.arm_tracks(f.g.store, a->take_id).value();
  std::array<std::vector<Segment>, 2> segments;
  std::vector<ProposalHit> hits;
  for (const SegmentRecord& s : f.segments) {
    if (s.take_id != a->take_id) continue;
    segments[static_cast<int>(s.segment.hand)].push_back(s.segment);
    hits.push_back(Fixture::hit(s.segment, s, 1));  // every segment finds itself
  }
  for (auto& hand : segments) {
    std::sort(hand.begin(), hand.end(),
              [](const Segment& x, const Segment& y) { return x.first_frame < y.first_frame; });
  }
  const auto found = match_instances(f.g.store, query, segments, hits, f.segmentation, {}, &cache);
  REQUIRE(found.ok());
  const std::vector<InstanceRecord> stored = f.g.store.list_gesture_instances(a->take_id).value();
  REQUIRE(found.value().size() == stored.size());
  for (size_t i = 0; i < stored.size(); ++i) {
    CHECK(found.value()[i].instance.first_frame == stored[i].instance.first_frame);
    REQUIRE_FALSE(found.value()[i].matches.empty());
    CHECK(found.value()[i].matches[0].instance_id == stored[i].id);
  }
  CHECK(instance_gesture_vote(found.value()) == a->gesture);

  InstanceMatchOptions bad;
  bad.matches = bad.proposals + 1;
  CHECK_FALSE(match_instances(f.g.store, query, segments, hits, f.segmentation, bad, &cache).ok());
}

TEST_CASE("instance_gesture_vote: the most frames win, ties alphabetical", "[instances]") {
  const auto instance = [](int frames, std::optional<std::string> gesture) {
    QueryInstance q;
    q.instance.first_frame = 0;
    q.instance.last_frame = frames - 1;
    if (gesture.has_value() || frames > 0) {
      InstanceMatch m;
      m.gesture = std::move(gesture);
      q.matches.push_back(m);
    }
    return q;
  };
  CHECK(instance_gesture_vote({}) == std::nullopt);
  CHECK(instance_gesture_vote({instance(10, std::nullopt)}) == std::nullopt);
  CHECK(instance_gesture_vote({instance(10, "wave"), instance(30, "ok"), instance(15, "wave")}) ==
        "ok");
  CHECK(instance_gesture_vote({instance(10, "wave"), instance(10, "point")}) == "point");
  QueryInstance unmatched;
  unmatched.instance.last_frame = 99;
  CHECK(instance_gesture_vote({unmatched, instance(5, "wave")}) == "wave");
}

TEST_CASE("check_instance_match_options names what is out of range", "[instances]") {
  CHECK(check_instance_match_options({}).ok());
  const auto refused = [](InstanceMatchOptions o, const std::string& what) {
    const Status s = check_instance_match_options(o);
    REQUIRE_FALSE(s.ok());
    CHECK(s.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(s.error().to_string(), Catch::Contains(what));
  };
  InstanceMatchOptions o;
  o.proposals = 0;
  refused(o, "proposals");
  o = {};
  o.vote_weight = 1;
  refused(o, "vote_weight");
  o = {};
  o.matches = 0;
  refused(o, "matches");
}

}  // namespace
}  // namespace motiondb
