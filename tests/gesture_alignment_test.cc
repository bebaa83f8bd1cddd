#include "motiondb/gesture_alignment.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "motiondb/eval/generator.h"
#include "test_util.h"

namespace motiondb {
namespace {

// One column: a bump of `width` samples starting at `at`, in a sequence of `n` samples.
Eigen::MatrixXf bump(int n, int at, int width, float height = 1.0f) {
  Eigen::MatrixXf m = Eigen::MatrixXf::Zero(n, 1);
  for (int i = 0; i < width && at + i < n; ++i) {
    m(at + i, 0) =
        height * std::sin(3.14159265f * static_cast<float>(i) / static_cast<float>(width));
  }
  return m;
}

TEST_CASE("align_subsequence finds the query inside a longer store sequence", "[alignment]") {
  const Eigen::MatrixXf query = bump(20, 0, 20);
  const Eigen::MatrixXf store = bump(100, 55, 20);
  const auto a = align_subsequence(query, store);
  REQUIRE(a.has_value());
  CHECK(a->cost < 1e-6);
  CHECK(a->store_first == 55);
  CHECK(a->store_last == 74);
  REQUIRE(a->path.size() == 20);
  CHECK(a->path.front() == std::make_pair(0, 55));
  CHECK(a->path.back() == std::make_pair(19, 74));
}

TEST_CASE("align_subsequence stretches up to twice, no more", "[alignment]") {
  const Eigen::MatrixXf query = bump(21, 0, 21);
  SECTION("a store gesture at half speed") {
    const Eigen::MatrixXf store = bump(60, 10, 41);
    const auto a = align_subsequence(query, store);
    REQUIRE(a.has_value());
    CHECK(a->cost < 0.05);
    CHECK(a->store_last - a->store_first >= 36);
    for (size_t k = 1; k < a->path.size(); ++k) {
      CHECK(a->path[k].first >= a->path[k - 1].first);
      CHECK(a->path[k].second >= a->path[k - 1].second);
    }
  }
  SECTION("a store shorter than half the query has no alignment") {
    CHECK_FALSE(align_subsequence(query, bump(9, 0, 9)).has_value());
    CHECK(align_subsequence(query, bump(11, 0, 11)).has_value());
  }
  SECTION("empty and mismatched inputs") {
    CHECK_FALSE(align_subsequence(Eigen::MatrixXf(0, 1), query).has_value());
    CHECK_FALSE(align_subsequence(query, Eigen::MatrixXf::Zero(30, 2)).has_value());
  }
}

TEST_CASE("align_subsequence's cost is the mean distance along the path", "[alignment]") {
  const Eigen::MatrixXf query = Eigen::MatrixXf::Constant(10, 1, 1.0f);
  const Eigen::MatrixXf store = Eigen::MatrixXf::Constant(10, 1, 3.0f);
  const auto a = align_subsequence(query, store);
  REQUIRE(a.has_value());
  CHECK(a->cost == Approx(2.0));
  // A better-matching store part wins over a worse one.
  Eigen::MatrixXf two(30, 1);
  two << Eigen::MatrixXf::Constant(10, 1, 3.0f), Eigen::MatrixXf::Constant(10, 1, 9.0f),
      Eigen::MatrixXf::Constant(10, 1, 1.5f);
  const auto b = align_subsequence(query, two);
  REQUIRE(b.has_value());
  CHECK(b->store_first >= 20);
  CHECK(b->cost == Approx(0.5));
}

TEST_CASE("aligned_frames maps every query frame onto the store monotonically", "[alignment]") {
  DescriptorSequence query;
  query.rows = bump(11, 0, 11);
  for (int k = 0; k < 11; ++k) query.frames.push_back(100 + 2.0 * k);  // frames 100..120
  DescriptorSequence store;
  store.rows = bump(30, 5, 21);
  for (int k = 0; k < 30; ++k) store.frames.push_back(4.0 * k);  // frames 0..116
  const auto a = align_subsequence(query.rows, store.rows);
  REQUIRE(a.has_value());
  const std::vector<double> frames = aligned_frames(*a, query, store);
  REQUIRE(frames.size() == 21);
  CHECK(frames.front() == Approx(store.frames[a->store_first]));
  CHECK(frames.back() == Approx(store.frames[a->store_last]));
  for (size_t k = 1; k < frames.size(); ++k) CHECK(frames[k] >= frames[k - 1]);
}

TEST_CASE("instance descriptors: a take against itself costs nothing, another gesture more",
          "[alignment]") {
  GeneratorOptions generate;
  const auto ok1 = generate_take(generate, 3, 1);
  const auto ok2 = generate_take(generate, 3, 2);
  const auto wipe = generate_take(generate, 7, 1);
  REQUIRE(ok1.ok());
  REQUIRE(ok2.ok());
  REQUIRE(wipe.ok());
  const auto tracks = [](const GeneratedTake& t) {
    return extract_arm_tracks(t.motion, test::rig_of(t.motion.skeleton)).value();
  };
  const AlignmentOptions options;
  const ArmTracks a = tracks(ok1.value());
  const auto whole = [&](const ArmTracks& t) {
    return instance_descriptors(t, 0, t.num_frames - 1, options).value();
  };
  const DescriptorSequence da = whole(a);
  CHECK(da.rows.cols() == kDescriptorWidth);
  CHECK(da.num_samples() ==
        std::lround((a.num_frames - 1) * a.frame_time * options.sample_rate) + 1);
  CHECK(da.frames.front() == 0);
  CHECK(da.frames.back() == a.num_frames - 1);
  const auto self = align_subsequence(da.rows, da.rows);
  REQUIRE(self.has_value());
  CHECK(self->cost < 1e-6);
  const auto same_gesture = align_subsequence(da.rows, whole(tracks(ok2.value())).rows);
  const auto other_gesture = align_subsequence(da.rows, whole(tracks(wipe.value())).rows);
  REQUIRE(same_gesture.has_value());
  REQUIRE(other_gesture.has_value());
  CHECK(same_gesture->cost < other_gesture->cost);
  // Bad frames and options are refused.
  CHECK_FALSE(instance_descriptors(a, 10, a.num_frames, options).ok());
  AlignmentOptions off = options;
  off.position_weight = off.orientation_weight = off.velocity_weight = 0;
  CHECK_FALSE(instance_descriptors(a, 0, 10, off).ok());
  CHECK_FALSE(check_alignment_options(off).ok());
}

}  // namespace
}  // namespace motiondb
