#include "motiondb/eval/evaluation_shots.h"

#include <catch2/catch.hpp>

#include "motiondb/analysis.h"
#include "motiondb/eval/generator.h"
#include "motiondb/import.h"
#include "test_util.h"

namespace motiondb {
namespace {

// A labelled store of the default gesture set, three variations each: groups v1, v2, v3.
Store labelled_store(const std::string& name) {
  const auto dir = test::temp_dir(name);
  GeneratorOptions generate;
  generate.variations = 3;
  generate.fps = 60;
  REQUIRE(write_gesture_set(generate, dir / "takes").ok());
  Store store = Store::open(dir / "s.db").value();
  ImportOptions options;
  options.after_insert = segmenting_hook(SegmentationOptions());
  options.labels = read_label_csv(dir / "takes" / "labels.csv").value();
  ImportSession session;
  const ImportReport report =
      import_files(store, collect_take_files({dir / "takes"}).value(), options, &session);
  REQUIRE(report.failed == 0);
  return store;
}

ModelSpec small_spec() {
  ModelSpec spec;
  spec.rbm.hidden = 16;
  spec.rbm.epochs = 2;
  spec.inner_folds = 0;
  return spec;
}

TEST_CASE("evaluate_shots queries each group's one-shot store with the other groups' takes",
          "[evaluation][shots]") {
  const Store store = labelled_store("shots_eval");
  ShotsOptions options;
  options.group_pattern = "_v([0-9]+)$";
  int folds_done = 0;
  options.on_fold = [&](int done, int total) {
    folds_done = done;
    CHECK(total == 15);  // 3 folds x 5 configurations
  };
  const auto report = evaluate_shots(store, shots_configurations(small_spec()), options);
  REQUIRE(report.ok());
  CHECK(folds_done == 15);
  const EvaluationReport& r = report.value();
  CHECK(r.protocol == Protocol::kShots);
  REQUIRE(r.configurations.size() == 5);
  const std::vector<std::string> names = {"full", "segment-knn", "jorg2012", "euclidean",
                                          "instances-unweighted"};
  for (size_t i = 0; i < names.size(); ++i) {
    const ConfigurationResult& c = r.configurations[i];
    INFO(c.name);
    CHECK(c.name == names[i]);
    CHECK(c.folds == 3);
    CHECK(c.protocol == Protocol::kShots);
    // 8 gestures x 2 other groups per fold x 3 folds.
    CHECK(c.takes.count == 48);
    CHECK(c.per_gesture_takes.size() == 8);
  }
  const ConfigurationResult& full = r.configurations[0];
  CHECK(full.segments.count > 0);
  CHECK(full.segments.count == r.configurations[1].segments.count);  // the same retrieval
  CHECK(r.configurations[4].segments.count == 0);                    // no segment search
  // One capture per gesture of the generated set still tells them apart far better than chance
  // (1/8; measured 0.54 and 0.60).
  CHECK(full.takes.accuracy() > 0.3);
  CHECK(r.configurations[4].takes.accuracy() > 0.3);
  // The report is the other protocols' JSON.
  CHECK_THAT(report_json(r), Catch::Contains("\"protocol\":\"shots\""));
}

TEST_CASE("evaluate_shots refuses what it cannot run", "[evaluation][shots]") {
  const Store store = labelled_store("shots_refusals");
  const auto configurations = shots_configurations(small_spec());
  ShotsOptions options;
  CHECK_THAT(evaluate_shots(store, configurations, options).error().what(),
             Catch::Contains("--group-pattern"));
  options.group_pattern = "_v([0-9]+)$";
  options.shots = 0;
  CHECK_THAT(evaluate_shots(store, configurations, options).error().what(),
             Catch::Contains("--shots must be at least 1"));
  options.shots = 1;
  options.group_pattern = "(_v)[0-9]+$";  // one group
  CHECK_THAT(evaluate_shots(store, configurations, options).error().what(),
             Catch::Contains("at least two groups"));
  options.group_pattern = "_v([0-9]+)$";
  options.instances.vote_weight = 1.0;
  CHECK_THAT(evaluate_shots(store, configurations, options).error().what(),
             Catch::Contains("vote_weight"));
  CHECK(make_folds(load_evaluation_data(store, FeatureSet::kPaper69, Scheme::kFivePhase).value(),
                   Protocol::kShots)
            .error()
            .code() == ErrorCode::kInvalidInput);
  CHECK(parse_protocol("shots").value() == Protocol::kShots);
  CHECK(std::string(protocol_name(Protocol::kShots)) == "shots");
}

}  // namespace
}  // namespace motiondb
