// The whole-take finger protocols: one take queried whole against a store of others, leave one
// take out through scratch stores, and the totals over takes.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "finger_test_util.h"
#include "motiondb/analysis.h"
#include "motiondb/eval/finger_evaluation.h"
#include "motiondb/hand_rig.h"
#include "motiondb/sha256.h"
#include "test_util.h"

namespace {

using motiondb::FingerEvaluationReport;
using motiondb::FingerMethodResult;
using motiondb::Motion;

std::string sha_of(const std::string& name) {
  return motiondb::to_hex(motiondb::sha256("finger takes test " + name));
}

// Imports `take` as one segmented take from `path`.
void import_take(motiondb::Store& store, const Motion& take, const std::string& path) {
  const motiondb::HandRig rig = motiondb::find_hand_rig(take.skeleton).value();
  auto transaction = store.begin();
  REQUIRE(transaction.ok());
  const auto session = store.insert_import_session("test import");
  REQUIRE(session.ok());
  const auto skeleton = store.insert_skeleton(take.skeleton, rig);
  REQUIRE(skeleton.ok());
  motiondb::NewTake row;
  row.source_path = path;
  row.name = std::filesystem::path(path).stem().string();
  row.sha256 = sha_of(path);
  row.format = "bvh";
  row.has_fingers = true;
  const auto id = store.insert_take(session.value(), row, skeleton.value(), take);
  REQUIRE(id.ok());
  REQUIRE(motiondb::segment_stored_take(store, id.value(), take, rig, {}).ok());
  REQUIRE(transaction.value().commit().ok());
}

motiondb::FingerEvaluationOptions small_options() {
  motiondb::FingerEvaluationOptions options = motiondb::test::small_finger_options();
  options.methods = {"default", "mean-pose"};
  return options;
}

const FingerMethodResult& method(const FingerEvaluationReport& report, const std::string& name) {
  const auto it = std::find_if(report.results.begin(), report.results.end(),
                               [&](const FingerMethodResult& r) { return r.name == name; });
  REQUIRE(it != report.results.end());
  return *it;
}

FingerMethodResult result_with(const std::string& name, int frames, int joints, double error,
                               double output_speed, double captured_speed, double seam_max) {
  FingerMethodResult r;
  r.name = name;
  r.kind = "method";
  r.query_segments = 4;
  r.seconds = 1.5;
  r.metrics.frames = frames;
  r.metrics.moving_joints = joints;
  r.metrics.error_mean_deg = error;
  r.metrics.error_p50_deg = error;
  r.metrics.tip_error_mean_cm = error / 10;
  r.metrics.output_speed_rad_s = output_speed;
  r.metrics.captured_speed_rad_s = captured_speed;
  r.metrics.liveliness = output_speed / captured_speed;
  r.metrics.seams = 3;
  r.metrics.seam_max_step_deg = seam_max;
  r.metrics.captured_max_step_deg = 20;
  r.metrics.jerk_ratio = error / 100;
  r.per_phase[motiondb::Phase::kP1] = {2, frames / 2, error};
  return r;
}

}  // namespace

TEST_CASE("finger_totals pools the takes' measures per method", "[finger_evaluation]") {
  FingerEvaluationReport a, b;
  a.results = {result_with("default", 100, 10, 10.0, 1.0, 2.0, 5),
               result_with("only-in-a", 100, 10, 1.0, 1.0, 1.0, 1)};
  b.results = {result_with("default", 301, 20, 20.0, 3.0, 2.0, 25)};
  const std::vector<FingerMethodResult> total = motiondb::finger_totals({a, b});
  REQUIRE(total.size() == 1);  // only the methods every take reports
  const FingerMethodResult& t = total[0];
  CHECK(t.name == "default");
  CHECK(t.metrics.frames == 401);
  CHECK(t.query_segments == 8);
  CHECK(t.seconds == Approx(3.0));
  CHECK(t.metrics.seams == 6);
  // Weights frames x joints: 1000 and 6020.
  CHECK(t.metrics.error_mean_deg == Approx((1000 * 10.0 + 6020 * 20.0) / 7020));
  CHECK(t.metrics.tip_error_mean_cm == Approx(t.metrics.error_mean_deg / 10));
  CHECK(t.metrics.jerk_ratio == Approx(t.metrics.error_mean_deg / 100));
  // Steps x joints: 990 and 6000; liveliness is the pooled output speed over the pooled captured.
  const double output = (990 * 1.0 + 6000 * 3.0) / 6990;
  CHECK(t.metrics.liveliness == Approx(output / 2.0));
  CHECK(t.metrics.seam_max_step_deg == 25);
  CHECK(t.metrics.seam_ratio == Approx(25.0 / 20));
  CHECK(std::isnan(t.metrics.error_p50_deg));
  const auto& p1 = t.per_phase.at(motiondb::Phase::kP1);
  CHECK(p1.segments == 4);
  CHECK(p1.frames == 50 + 150);
  CHECK(p1.error_mean_deg == Approx((50 * 10.0 + 150 * 20.0) / 200));
  CHECK(motiondb::finger_totals({}).empty());
}

TEST_CASE("evaluate_finger_take queries a whole take against the store's other takes",
          "[finger_evaluation]") {
  const auto dir = motiondb::test::temp_dir("finger_take");
  auto store = motiondb::Store::open(dir / "takes.db");
  REQUIRE(store.ok());
  import_take(store.value(), motiondb::test::joined_finger_take(1), "/data/first.bvh");
  const Motion query = motiondb::test::joined_finger_take(2);
  const motiondb::FingerEvaluationOptions options = small_options();

  auto report = motiondb::evaluate_finger_take(store.value(), query, "second", "/data/second.bvh",
                                               sha_of("/data/second.bvh"), options);
  REQUIRE(report.ok());
  const FingerEvaluationReport& r = report.value();
  CHECK(r.split_frame == 0);
  CHECK(r.store_fraction == 0);
  CHECK(r.store_take_id == 0);
  CHECK(r.query_segments > 0);
  REQUIRE(r.results.size() == 2);
  for (const FingerMethodResult& m : r.results) CHECK(m.metrics.frames == query.num_frames());
  CHECK(method(r, "mean-pose").metrics.liveliness == 0);
  CHECK(method(r, "default").metrics.liveliness > 0);
  CHECK(store.value().list_takes().value().size() == 1);  // nothing written

  // The take's own bytes, or its path, in the store: refused.
  auto same_bytes = motiondb::evaluate_finger_take(store.value(), query, "again", "/other.bvh",
                                                   sha_of("/data/first.bvh"), options);
  REQUIRE_FALSE(same_bytes.ok());
  CHECK_THAT(same_bytes.error().what(), Catch::Contains("has the bytes of"));
  auto same_path = motiondb::evaluate_finger_take(store.value(), query, "first", "/data/first.bvh",
                                                  sha_of("x"), options);
  REQUIRE_FALSE(same_path.ok());
  CHECK_THAT(same_path.error().what(), Catch::Contains("--allow-other-takes"));

  // A store without segments has nothing to answer with.
  auto empty = motiondb::Store::open(dir / "empty.db");
  REQUIRE(empty.ok());
  auto nothing = motiondb::evaluate_finger_take(empty.value(), query, "second", "/s.bvh",
                                                sha_of("s"), options);
  REQUIRE_FALSE(nothing.ok());
  CHECK(nothing.error().code() == motiondb::ErrorCode::kInvalidInput);
}

TEST_CASE("evaluate_fingers_loto holds out each finger take and leaves no scratch store",
          "[finger_evaluation]") {
  const auto dir = motiondb::test::temp_dir("finger_loto");
  const auto scratch = dir / "scratch";
  std::filesystem::create_directories(scratch);
  auto store = motiondb::Store::open(dir / "loto.db");
  REQUIRE(store.ok());
  const Motion first = motiondb::test::joined_finger_take(1);
  const Motion second = motiondb::test::joined_finger_take(2);
  import_take(store.value(), first, "/data/first.bvh");
  const motiondb::FingerEvaluationOptions options = small_options();
  auto one_take = motiondb::evaluate_fingers_loto(store.value(), options, scratch);
  REQUIRE_FALSE(one_take.ok());
  CHECK_THAT(one_take.error().what(), Catch::Contains("at least two"));
  import_take(store.value(), second, "/data/second.bvh");

  std::vector<std::string> heard;
  auto report =
      motiondb::evaluate_fingers_loto(store.value(), options, scratch, nullptr,
                                      [&](const std::string& line) { heard.push_back(line); });
  REQUIRE(report.ok());
  const motiondb::FingerTakesReport& r = report.value();
  CHECK(r.protocol == "fingers-loto");
  REQUIRE(r.takes.size() == 2);
  CHECK(heard == std::vector<std::string>{"take 1/2: first", "take 2/2: second"});
  CHECK(r.takes[0].take == "first");
  CHECK(r.takes[0].frames == first.num_frames());
  CHECK(r.takes[1].frames == second.num_frames());
  CHECK(std::filesystem::is_empty(scratch));
  CHECK(store.value().list_takes().value().size() == 2);

  // Each fold's store is the other take only: the same as querying against a store of just it.
  auto only_second = motiondb::Store::open(dir / "only_second.db");
  REQUIRE(only_second.ok());
  import_take(only_second.value(), second, "/data/second.bvh");
  auto direct = motiondb::evaluate_finger_take(
      only_second.value(), first, "first", "/data/first.bvh", sha_of("/data/first.bvh"), options);
  REQUIRE(direct.ok());
  CHECK(method(r.takes[0], "mean-pose").metrics.error_mean_deg ==
        Approx(method(direct.value(), "mean-pose").metrics.error_mean_deg));
  CHECK(method(r.takes[0], "default").metrics.error_mean_deg ==
        Approx(method(direct.value(), "default").metrics.error_mean_deg));

  REQUIRE(r.total.size() == 2);
  CHECK(r.total[0].metrics.frames == first.num_frames() + second.num_frames());
  const nlohmann::json doc = nlohmann::json::parse(motiondb::finger_takes_json(r));
  CHECK(doc["protocol"] == "fingers-loto");
  CHECK(doc["takes"].size() == 2);
  CHECK(doc["takes"][1]["take"] == "second");
  CHECK(doc["total"][0]["method"] == "default");
  CHECK(doc["total"][0]["error_deg"]["p50"].is_null());
  const std::string text = motiondb::finger_takes_text(r);
  CHECK_THAT(text, Catch::Contains("fingers-loto, take 2 of 2"));
  CHECK_THAT(text, Catch::Contains("total over 2 takes"));
}
