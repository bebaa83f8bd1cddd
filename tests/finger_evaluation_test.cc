#include "motiondb/eval/finger_evaluation.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "finger_test_util.h"
#include "motiondb/analysis.h"
#include "motiondb/bvh.h"
#include "motiondb/eval/generator.h"
#include "motiondb/hand_rig.h"
#include "motiondb/import.h"
#include "motiondb/sha256.h"
#include "test_util.h"

namespace {

using motiondb::FingerMetrics;
using motiondb::HandRig;
using motiondb::HandRotations;
using motiondb::Motion;
using motiondb::Side;

constexpr double kDeg = 180.0 / M_PI;

struct Case {
  Motion motion;
  HandRig rig;
};

Case random_case(int frames, std::uint32_t seed) {
  Case c;
  c.motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), frames, seed);
  c.rig = motiondb::find_hand_rig(c.motion.skeleton).value();
  REQUIRE(c.rig.has_fingers());
  return c;
}

FingerMetrics compare(const Case& c, const std::array<HandRotations, 2>& output,
                      const std::array<std::vector<int>, 2>& seams = {}) {
  auto metrics = motiondb::compare_finger_rotations(c.motion, c.rig, output, seams);
  REQUIRE(metrics.ok());
  return metrics.value();
}

}  // namespace

TEST_CASE("split_take keeps the first fraction and holds out the rest", "[finger_evaluation]") {
  const Case c = random_case(100, 3);
  auto split = motiondb::split_take(c.motion, 0.7);
  REQUIRE(split.ok());
  CHECK(split.value().split_frame == 70);
  CHECK(split.value().store_part.num_frames() == 70);
  CHECK(split.value().held_out.num_frames() == 30);
  CHECK(split.value().held_out.channels.row(0) == c.motion.channels.row(70));
  CHECK(split.value().store_part.channels.row(69) == c.motion.channels.row(69));
  CHECK_FALSE(motiondb::split_take(c.motion, 0.0).ok());
  CHECK_FALSE(motiondb::split_take(c.motion, 1.0).ok());
  CHECK_FALSE(motiondb::split_take(c.motion, 0.995).ok());  // held-out part of one frame
}

TEST_CASE("FingerEvaluationOptions::validate checks every option", "[finger_evaluation]") {
  CHECK(motiondb::FingerEvaluationOptions{}.validate().ok());
  const auto refused = [](const std::function<void(motiondb::FingerEvaluationOptions*)>& change,
                          const char* named) {
    motiondb::FingerEvaluationOptions options;
    change(&options);
    const motiondb::Status status = options.validate();
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().code() == motiondb::ErrorCode::kInvalidInput);
    CHECK_THAT(status.error().what(), Catch::Contains(named));
  };
  refused([](auto* o) { o->store_fraction = 1.5; }, "store_fraction");
  refused([](auto* o) { o->store_fraction = 0; }, "store_fraction");
  refused([](auto* o) { o->k = 0; }, "k must be");
  refused([](auto* o) { o->knn_k = 0; }, "neighbour");
  refused([](auto* o) { o->methods = {"mean-pose", "best"}; }, "unknown method 'best'");
  refused([](auto* o) { o->synthesis.time_warp = 2; }, "time_warp");
  refused([](auto* o) { o->spec.rbm.epochs = 0; }, "epochs");
}

TEST_CASE("geodesic_angle gives the angle of a known rotation", "[finger_evaluation]") {
  const double angle = GENERATE(1e-7, 0.01, 0.5, 2.0, 3.1);
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Quaterniond b =
      a * Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()));
  CHECK(motiondb::geodesic_angle(a, b) == Approx(angle).epsilon(1e-9));
  CHECK(motiondb::geodesic_angle(a, Eigen::Quaterniond(-a.coeffs())) == Approx(0).margin(1e-12));
}

TEST_CASE("identical finger motion has error 0 and liveliness 1", "[finger_evaluation]") {
  const Case c = random_case(60, 5);
  const auto truth = motiondb::finger_rotations(c.motion, c.rig);
  const FingerMetrics m = compare(c, truth, {{{}, {20, 40}}});
  CHECK(m.frames == 60);
  CHECK(m.moving_joints > 0);
  CHECK(m.error_mean_deg == Approx(0).margin(1e-9));
  CHECK(m.error_p99_deg == Approx(0).margin(1e-9));
  CHECK(m.tip_error_mean_cm == Approx(0).margin(1e-9));
  CHECK(m.liveliness == Approx(1.0).epsilon(1e-12));
  CHECK(m.captured_speed_rad_s > 0);
  CHECK(m.seams == 2);
  CHECK(m.seam_max_step_deg <= m.captured_max_step_deg);
  CHECK(m.output_max_step_deg == Approx(m.captured_max_step_deg));
  CHECK(m.speed_hellinger == Approx(0).margin(1e-6));
  CHECK(m.acceleration_hellinger == Approx(0).margin(1e-6));
  CHECK(m.jerk_ratio == Approx(1.0).epsilon(1e-9));
}

TEST_CASE("a frozen finger pose has liveliness 0", "[finger_evaluation]") {
  const Case c = random_case(60, 7);
  auto frozen = motiondb::finger_rotations(c.motion, c.rig);
  for (auto& hand : frozen) {
    for (auto& frame : hand) frame = hand.front();
  }
  const FingerMetrics m = compare(c, frozen);
  CHECK(m.liveliness == 0);
  CHECK(m.output_speed_rad_s == 0);
  CHECK(m.output_max_step_deg == 0);
  CHECK(m.error_mean_deg > 1);  // the captured fingers move away from frame 0
  CHECK(m.jerk_ratio == 0);
  CHECK(m.speed_hellinger > 0.8);  // every speed 0 against the captured spread
}

TEST_CASE("distribution measures: a jittery output scores badly, a slowed one in between",
          "[finger_evaluation]") {
  const Case c = random_case(80, 9);
  const auto truth = motiondb::finger_rotations(c.motion, c.rig);
  // Jitter: every other frame turned 0.3 rad about X.
  auto jittery = truth;
  const Eigen::Quaterniond kick(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  for (auto& hand : jittery) {
    for (size_t f = 1; f < hand.size(); f += 2) {
      for (auto& q : hand[f]) q = q * kick;
    }
  }
  // Slowed: each frame the rotation halfway between the first frame and the captured one.
  auto slowed = truth;
  for (int s = 0; s < 2; ++s) {
    for (size_t f = 0; f < slowed[s].size(); ++f) {
      for (size_t k = 0; k < slowed[s][f].size(); ++k) {
        slowed[s][f][k] = truth[s][0][k].slerp(0.5, truth[s][f][k]);
      }
    }
  }
  const FingerMetrics jitter = compare(c, jittery);
  const FingerMetrics slow = compare(c, slowed);
  CHECK(jitter.jerk_ratio > 2);
  CHECK(jitter.speed_hellinger > slow.speed_hellinger);
  CHECK(slow.speed_hellinger > 0.05);
  CHECK(slow.jerk_ratio < 1);
}

TEST_CASE("a known rotation offset gives its angle as the error", "[finger_evaluation]") {
  const Case c = random_case(40, 11);
  const double offset = 0.2;  // radians
  auto shifted = motiondb::finger_rotations(c.motion, c.rig);
  const Eigen::Quaterniond r(Eigen::AngleAxisd(offset, Eigen::Vector3d(0, 0.6, 0.8)));
  for (auto& hand : shifted) {
    for (auto& frame : hand) {
      for (auto& q : frame) q = q * r;
    }
  }
  const FingerMetrics m = compare(c, shifted);
  CHECK(m.error_mean_deg == Approx(offset * kDeg).epsilon(1e-9));
  CHECK(m.error_p50_deg == Approx(offset * kDeg).epsilon(1e-9));
  CHECK(m.error_p99_deg == Approx(offset * kDeg).epsilon(1e-9));
  CHECK(m.tip_error_mean_cm > 0.1);
  // A constant right-multiplied offset keeps every frame-to-frame rotation angle.
  CHECK(m.liveliness == Approx(1.0).epsilon(1e-9));
}

TEST_CASE("seam steps are the output's steps around the seams", "[finger_evaluation]") {
  const Case c = random_case(60, 13);
  auto jumped = motiondb::finger_rotations(c.motion, c.rig);
  const Eigen::Quaterniond r(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()));
  for (int f = 30; f < 60; ++f) {
    for (auto& q : jumped[static_cast<int>(Side::kRight)][f]) q = q * r;
  }
  const FingerMetrics with_seam = compare(c, jumped, {{{}, {30}}});
  CHECK(with_seam.seam_max_step_deg > 20);
  CHECK(with_seam.seam_ratio > 1);
  const FingerMetrics elsewhere = compare(c, jumped, {{{}, {10}}});
  CHECK(elsewhere.seam_max_step_deg < with_seam.seam_max_step_deg);
}

TEST_CASE("compare_finger_rotations refuses mismatched layouts and seams", "[finger_evaluation]") {
  const Case c = random_case(30, 17);
  auto truth = motiondb::finger_rotations(c.motion, c.rig);
  auto short_output = truth;
  short_output[1].pop_back();
  CHECK_FALSE(motiondb::compare_finger_rotations(c.motion, c.rig, short_output, {}).ok());
  auto fewer_joints = truth;
  fewer_joints[1][3].pop_back();
  CHECK_FALSE(motiondb::compare_finger_rotations(c.motion, c.rig, fewer_joints, {}).ok());
  CHECK_FALSE(motiondb::compare_finger_rotations(c.motion, c.rig, truth, {{{}, {0}}}).ok());
  CHECK_FALSE(motiondb::compare_finger_rotations(c.motion, c.rig, truth, {{{}, {30}}}).ok());
  Motion still = c.motion;
  still.channels.setZero();
  const auto still_truth = motiondb::finger_rotations(still, c.rig);
  auto none = motiondb::compare_finger_rotations(still, c.rig, still_truth, {});
  REQUIRE_FALSE(none.ok());
  CHECK(none.error().what().find("no finger joint moves") != std::string::npos);
}

namespace {

// Four generated takes at 30 fps (variation `variation`), one after the other, make one take
// with finger motion.
Motion joined_take(int variation = 1) { return motiondb::test::joined_finger_take(variation); }

motiondb::FingerEvaluationOptions small_options() { return motiondb::test::small_finger_options(); }

}  // namespace

TEST_CASE("pareto_front keeps the points nothing beats on error and liveliness",
          "[finger_evaluation]") {
  // (liveliness, error): 0 (0.9, 10) and 1 (1.0, 12) are on the front; 2 (0.5, 11) loses to 0;
  // 3 (1.3, 9) is on it (most accurate); 4 (0.7, 10) loses to 0 (same error, farther from 1).
  const std::vector<std::pair<double, double>> points = {
      {0.9, 10}, {1.0, 12}, {0.5, 11}, {1.3, 9}, {0.7, 10}};
  CHECK(motiondb::pareto_front(points) == std::vector<int>{0, 1, 3});
  CHECK(motiondb::pareto_front({}).empty());
}

TEST_CASE("the synthesis sweep and the trade-off SVG", "[finger_evaluation]") {
  const auto grid = motiondb::synthesis_sweep(motiondb::SynthesisOptions{});
  REQUIRE(grid.size() == 42);
  CHECK(grid.front().name == "anchor 0.0, gain 0.0");
  std::set<std::string> names;
  for (const auto& setting : grid) names.insert(setting.name);
  CHECK(names.size() == grid.size());

  const Motion take = joined_take();
  const auto dir = motiondb::test::temp_dir("finger_sweep");
  auto store = motiondb::Store::open(dir / "fingers.db");
  REQUIRE(store.ok());
  motiondb::FingerEvaluationOptions options = small_options();
  options.methods = {"default", "mean-pose"};
  options.sweep = {grid[0], grid[4]};  // anchor 0 gain 0; anchor 0 match speed 1.0
  const std::string sha = motiondb::to_hex(motiondb::sha256("generated"));
  auto report =
      motiondb::evaluate_fingers(store.value(), take, "generated", "generated.bvh", sha, options);
  REQUIRE(report.ok());
  const auto& r = report.value();
  REQUIRE(r.sweep.size() == 2);
  CHECK(r.sweep[0].kind == "setting");
  CHECK(r.sweep[0].name == grid[0].name);
  CHECK(r.sweep[0].metrics.liveliness < r.sweep[1].metrics.liveliness);
  CHECK(motiondb::finger_report_json(r).find("\"sweep\": [{\"method\": \"anchor 0.0, gain 0.0\"") !=
        std::string::npos);
  CHECK(motiondb::finger_report_text(r).find("synthesis sweep") != std::string::npos);

  const std::string svg = motiondb::finger_tradeoff_svg(r);
  auto count = [&svg](const std::string& what) {
    size_t n = 0;
    for (size_t at = svg.find(what); at != std::string::npos; at = svg.find(what, at + 1)) ++n;
    return n;
  };
  CHECK(svg.rfind("<svg", 0) == 0);
  CHECK(count("<circle class=\"setting\"") == 2);
  CHECK(count("<circle class=\"method\"") == 1);  // default; the mean pose is the square
  CHECK(count("class=\"reference mean-pose\"") == 1);
  CHECK(count("class=\"reference captured\"") == 1);
  CHECK(count("<polyline class=\"front\"") == 1);
  CHECK(count("class=\"target\"") == 1);
  CHECK(svg.find("</svg>") != std::string::npos);
}

TEST_CASE("evaluate_fingers runs every method on a split of generated takes",
          "[finger_evaluation]") {
  const Motion take = joined_take();
  const auto dir = motiondb::test::temp_dir("finger_evaluation");
  auto store = motiondb::Store::open(dir / "fingers.db");
  REQUIRE(store.ok());
  motiondb::FingerEvaluationOptions options = small_options();
  const std::string sha = motiondb::to_hex(motiondb::sha256("generated"));
  auto report =
      motiondb::evaluate_fingers(store.value(), take, "generated", "generated.bvh", sha, options);
  REQUIRE(report.ok());
  const auto& r = report.value();
  CHECK(r.split_frame == static_cast<int>(std::lround(0.7 * take.num_frames())));
  CHECK(r.query_segments > 0);
  CHECK(r.store_segments > 0);
  REQUIRE(r.results.size() == 12);  // every method but the transfer (no labelled store)
  // The transfer's skip (and finger-neighbours' choice of C and k per phase, where the store part
  // has two ten-second blocks to hold out).
  REQUIRE_FALSE(r.notes.empty());
  CHECK(std::count_if(r.notes.begin(), r.notes.end(), [](const std::string& note) {
          return note.find("transfer: skipped") != std::string::npos;
        }) == 1);
  for (const std::string& note : r.notes) {
    if (note.rfind("finger-neighbours P", 0) == 0) CHECK_THAT(note, Catch::Contains("finger loss"));
  }
  for (const auto& method : r.results) {
    INFO(method.name);
    CHECK(std::isfinite(method.metrics.error_mean_deg));
    CHECK(method.metrics.error_mean_deg >= 0);
    CHECK(method.metrics.error_p50_deg <= method.metrics.error_p90_deg);
    CHECK(method.metrics.error_p90_deg <= method.metrics.error_p99_deg);
    CHECK(method.metrics.frames == take.num_frames() - r.split_frame);
    CHECK_FALSE(method.per_phase.empty());
  }
  CHECK(r.results[0].name == "default");
  CHECK(r.results[1].name == "segment-path");
  CHECK(r.results[2].name == "oracle-all");
  CHECK(r.results[3].name == "oracle-top-k");
  CHECK(r.results[4].name == "finger-neighbours");
  CHECK(r.results[5].name == "finger-rerank");
  CHECK(r.results[6].name == "finger-motion");
  CHECK(r.results[8].name == "mean-pose");
  CHECK(r.results[8].metrics.liveliness == 0);
  CHECK(r.results[0].metrics.liveliness > 0);
  CHECK(r.results[0].metrics.seams > 0);
  CHECK(r.results[1].metrics.seams > 0);
  // The default plans pieces of its own, the segment path plays one piece per segment (or more):
  // the same model's retrieval either way.
  CHECK(r.results[0].spec == r.results[1].spec);
  CHECK(r.results[0].spec == r.results[6].spec);  // the same model, re-centred or not
  CHECK(r.results[5].spec == r.results[0].spec);  // the same top k, re-ranked
  CHECK(std::count_if(r.notes.begin(), r.notes.end(), [](const std::string& note) {
          return note.rfind("default: calibration ", 0) == 0;
        }) == 1);
  // The re-ranker reports what it learned and how it does on the store's own segments.
  CHECK(std::count_if(r.notes.begin(), r.notes.end(), [](const std::string& note) {
          return note.rfind("finger-rerank weights", 0) == 0;
        }) == 1);
  CHECK(std::count_if(r.notes.begin(), r.notes.end(), [](const std::string& note) {
          return note.rfind("finger-rerank store self-queries", 0) == 0 &&
                 note.find("by the ranker") != std::string::npos;
        }) == 1);
  // The bounds: the best of every candidate beats the best of the top k, which beats the
  // ranking's own first choices played the same way (finger-motion, no re-centring).
  CHECK(r.results[2].kind == "bound");
  CHECK(r.results[3].kind == "bound");
  CHECK(r.results[2].metrics.error_mean_deg <= r.results[3].metrics.error_mean_deg + 1e-9);
  CHECK(r.results[3].metrics.error_mean_deg <= r.results[6].metrics.error_mean_deg + 1e-9);

  const auto records = motiondb::finger_evaluation_records(r);
  REQUIRE(records.size() == r.results.size());
  CHECK(records[0].protocol == "fingers");
  CHECK(records[0].configuration == "default");
  CHECK(motiondb::finger_report_json(r).find("\"method\": \"frame-knn\"") != std::string::npos);
  const nlohmann::json settings =
      nlohmann::json::parse(motiondb::finger_report_json(r))["settings"];
  CHECK(settings["rest_correction"] == options.synthesis.rest_correction);
  CHECK(settings["match_speed"] == options.synthesis.match_speed);
  CHECK(motiondb::finger_report_text(r).find("random-segment") != std::string::npos);

  // A second run finds the split already in the store and adds no take.
  options.methods = {"mean-pose"};
  auto again =
      motiondb::evaluate_fingers(store.value(), take, "generated", "generated.bvh", sha, options);
  REQUIRE(again.ok());
  CHECK(again.value().store_take_id == r.store_take_id);
  CHECK(store.value().list_takes().value().size() == 1);
  CHECK(again.value().results.size() == 1);
  CHECK(again.value().results[0].metrics.error_mean_deg ==
        Approx(r.results[8].metrics.error_mean_deg));

  options.methods = {"no-such-method"};
  CHECK_FALSE(
      motiondb::evaluate_fingers(store.value(), take, "generated", "generated.bvh", sha, options)
          .ok());
}

namespace {

// A file imported with `motiondb import`'s library call, as a user would import it before running
// the protocol on the same store.
void import_file(motiondb::Store& store, const std::filesystem::path& path) {
  motiondb::ImportOptions options;
  options.after_insert = motiondb::segmenting_hook({});
  motiondb::ImportSession session;
  const motiondb::ImportReport imported = motiondb::import_files(store, {path}, options, &session);
  REQUIRE(imported.failed == 0);
  REQUIRE(imported.imported == 1);
}

struct TakeFile {
  Motion motion;  // as parsed back from the file
  std::string source;
  std::string sha256;
};

TakeFile write_take(const Motion& motion, const std::filesystem::path& path) {
  REQUIRE(motiondb::save_bvh(motion, path).ok());
  const std::string bytes = motiondb::test::read_file(path);
  auto parsed = motiondb::parse_bvh(bytes, path.string());
  REQUIRE(parsed.ok());
  return {parsed.value(), std::filesystem::weakly_canonical(path).string(),
          motiondb::to_hex(motiondb::sha256(bytes))};
}

}  // namespace

TEST_CASE("issue 16: evaluate_fingers refuses a store that already holds the held-out frames",
          "[finger_evaluation]") {
  const auto dir = motiondb::test::temp_dir("finger_evaluation_contaminated");
  const TakeFile file = write_take(joined_take(), dir / "take.bvh");
  motiondb::FingerEvaluationOptions options = small_options();
  options.methods = {"mean-pose"};

  SECTION("the whole take, imported first") {
    auto store = motiondb::Store::open(dir / "whole.db");
    REQUIRE(store.ok());
    import_file(store.value(), dir / "take.bvh");
    auto report = motiondb::evaluate_fingers(store.value(), file.motion, "take", file.source,
                                             file.sha256, options);
    REQUIRE_FALSE(report.ok());
    CHECK(report.error().code() == motiondb::ErrorCode::kInvalidInput);
    CHECK_THAT(report.error().to_string(),
               Catch::Contains("take 1 'take' has the bytes of") &&
                   Catch::Contains("already holds the held-out frames"));
    options.allow_other_takes = true;  // identical bytes are never other data
    CHECK_FALSE(motiondb::evaluate_fingers(store.value(), file.motion, "take", file.source,
                                           file.sha256, options)
                    .ok());
    CHECK(store.value().list_takes().value().size() == 1);  // refused before writing
  }

  SECTION("another split of the same file") {
    auto store = motiondb::Store::open(dir / "split.db");
    REQUIRE(store.ok());
    options.store_fraction = 0.8;  // holds frames 70-80%, which the 0.7 split holds out
    REQUIRE(motiondb::evaluate_fingers(store.value(), file.motion, "take", file.source, file.sha256,
                                       options)
                .ok());
    options.store_fraction = 0.7;
    auto refused = motiondb::evaluate_fingers(store.value(), file.motion, "take", file.source,
                                              file.sha256, options);
    REQUIRE_FALSE(refused.ok());
    CHECK_THAT(refused.error().to_string(),
               Catch::Contains("take 1 'take[0,") &&
                   Catch::Contains("was imported from " + file.source) &&
                   Catch::Contains("--allow-other-takes"));
    CHECK(store.value().list_takes().value().size() == 1);
    // The same split again is its own store part: reused, not refused.
    options.store_fraction = 0.8;
    CHECK(motiondb::evaluate_fingers(store.value(), file.motion, "take", file.source, file.sha256,
                                     options)
              .ok());
    // Declared other data: runs, and the report says so.
    options.store_fraction = 0.7;
    options.allow_other_takes = true;
    auto allowed = motiondb::evaluate_fingers(store.value(), file.motion, "take", file.source,
                                              file.sha256, options);
    REQUIRE(allowed.ok());
    REQUIRE(allowed.value().notes.size() == 1);
    CHECK_THAT(allowed.value().notes[0],
               Catch::Contains("take 1 'take[0,") && Catch::Contains("--allow-other-takes"));
    CHECK_THAT(motiondb::finger_report_text(allowed.value()),
               Catch::Contains("note: store: take 1"));
    CHECK(store.value().list_takes().value().size() == 2);
  }

  SECTION("a take of another file is other data, named in the notes") {
    auto store = motiondb::Store::open(dir / "other.db");
    REQUIRE(store.ok());
    write_take(joined_take(2), dir / "other.bvh");
    import_file(store.value(), dir / "other.bvh");
    auto report = motiondb::evaluate_fingers(store.value(), file.motion, "take", file.source,
                                             file.sha256, options);
    REQUIRE(report.ok());
    REQUIRE(report.value().notes.size() == 1);
    CHECK_THAT(report.value().notes[0],
               Catch::Contains("also holds take 1 'other' from other sources"));
  }
}

TEST_CASE("the mean-pose baseline is the mean finger pose of the store part",
          "[finger_evaluation]") {
  // Computed here from the split's first part, independently of the store: the chordal mean
  // (sign-aligned sum of quaternions, normalized) per finger joint over the store frames.
  const Motion take = joined_take();
  const HandRig rig = motiondb::find_hand_rig(take.skeleton).value();
  auto store = motiondb::Store::open(motiondb::test::temp_dir("finger_mean_pose") / "mean.db");
  REQUIRE(store.ok());
  motiondb::FingerEvaluationOptions options = small_options();
  options.methods = {"mean-pose"};
  const std::string sha = motiondb::to_hex(motiondb::sha256("mean pose"));
  auto report = motiondb::evaluate_fingers(store.value(), take, "take", "take.bvh", sha, options);
  REQUIRE(report.ok());
  REQUIRE(report.value().results.size() == 1);
  const FingerMetrics& reported = report.value().results[0].metrics;

  const motiondb::TakeSplit split = motiondb::split_take(take, options.store_fraction).value();
  auto error_of_mean_over = [&](const Motion& part) {
    const auto rotations = motiondb::finger_rotations(part, rig);
    std::array<HandRotations, 2> output;
    for (int s = 0; s < 2; ++s) {
      const size_t joints = rig.arms[s].finger_joints().size();
      std::vector<Eigen::Quaterniond> mean(joints);
      for (size_t k = 0; k < joints; ++k) {
        Eigen::Vector4d sum = Eigen::Vector4d::Zero();
        for (const auto& frame : rotations[s]) {
          const Eigen::Vector4d c = frame[k].coeffs();
          sum += c.dot(sum) < 0 ? Eigen::Vector4d(-c) : c;
        }
        mean[k].coeffs() = sum.normalized();
      }
      output[s].assign(static_cast<size_t>(split.held_out.num_frames()), mean);
    }
    return compare(Case{split.held_out, rig}, output).error_mean_deg;
  };
  const double store_part = error_of_mean_over(split.store_part);
  const double whole_take = error_of_mean_over(take);
  INFO("store part " << store_part << " deg, whole take " << whole_take << " deg");
  CHECK(reported.error_mean_deg == Approx(store_part).epsilon(1e-6));
  // The check can tell: the mean over the whole take (held-out frames included) scores otherwise.
  CHECK(std::abs(whole_take - store_part) > 1e-3);
  CHECK(reported.liveliness == 0);
}
