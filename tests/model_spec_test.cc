// model_spec.h: a default ModelSpec is the default model, set() reads key=value, validate() holds
// every range check, the presets are the configurations of index, evaluate and the finger protocol.
// (Parsing stored specs, old ones included: model_test.cc and model_selection_test.cc.)
#include "motiondb/model_spec.h"

#include <catch2/catch.hpp>
#include <set>
#include <string>

namespace motiondb {
namespace {

TEST_CASE("a default ModelSpec is the default model", "[model]") {
  const ModelSpec spec;
  CHECK(spec.feature_set == FeatureSet::kExtended);
  CHECK(spec.use_rbm);
  CHECK(spec.rbm_inputs);
  CHECK(spec.triplet_rule == TripletRule::kNeighbours);
  CHECK(spec.prior == WeightPrior::kEuclidean);
  CHECK(spec.same_hand);
  CHECK(spec.inner_folds == 3);
  CHECK(spec.validate().ok());
  // The preset "full" changes nothing; the stored text reads back as the same spec.
  CHECK(apply_model_preset(spec, "full").value().to_string() == spec.to_string());
  CHECK(ModelSpec::parse(spec.to_string()).value().to_string() == spec.to_string());
}

TEST_CASE("ModelSpec::set changes the keys it names, checked, and nothing on failure", "[model]") {
  ModelSpec spec;
  REQUIRE(spec.set("hidden=32;c_grid=0.001,0.1;prior=zero").ok());
  CHECK(spec.rbm.hidden == 32);
  CHECK(spec.c_grid == std::vector<double>{0.001, 0.1});
  CHECK(spec.prior == WeightPrior::kZero);
  CHECK(spec.feature_set == FeatureSet::kExtended);  // untouched
  REQUIRE(spec.set("epochs=7").ok());
  CHECK(spec.rbm.epochs == 7);
  CHECK(spec.rbm.hidden == 32);
  CHECK(spec.set("").ok());

  const std::string before = spec.to_string();
  for (const char* bad : {"colour=3",
                          "hidden",
                          "hidden=abc",
                          "epochs=0",
                          "hidden=0",
                          "cd_k=0",
                          "batch_size=0",
                          "weight_learning_rate=0",
                          "bias_learning_rate=-1",
                          "momentum=1",
                          "weight_cost=-0.1",
                          "c=0",
                          "tolerance=0",
                          "max_iterations=0",
                          "max_triplets=0",
                          "min_phase_segments=0",
                          "feature_clip=-1",
                          "inner_folds=1",
                          "k_grid=1.5",
                          "c_grid=0.1,0.01",
                          "feature_set=jorg_wrist",
                          "hidden=32;epochs=0"}) {
    INFO(bad);
    const Status status = spec.set(bad);
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().code() == ErrorCode::kInvalidInput);
    CHECK(spec.to_string() == before);
  }
  CHECK_THAT(spec.set("colour=3").error().to_string(),
             Catch::Equals("model spec: unknown setting 'colour=3'"));
  CHECK_THAT(spec.set("epochs=0").error().what(), Catch::Contains("epochs"));
  // jorg_wrist is the equal-weight baseline's feature set.
  CHECK(spec.set("feature_set=jorg_wrist;use_rbm=0;learn_weights=0").ok());
}

TEST_CASE("the presets: one registry, each valid on the default model", "[model]") {
  std::set<std::string> names;
  std::vector<std::string> compared;
  for (const ModelPreset& preset : model_presets()) {
    INFO(preset.name);
    CHECK(names.insert(preset.name).second);
    CHECK(std::string(preset.summary).size() > 10);
    const Result<ModelSpec> spec = apply_model_preset(ModelSpec{}, preset.name);
    REQUIRE(spec.ok());
    CHECK(spec.value().validate().ok());
    if (preset.compared) compared.push_back(preset.name);
  }
  CHECK(compared == std::vector<std::string>{"full", "paper", "no-rbm", "jorg2012", "euclidean",
                                             "euclidean-extended"});
  const Result<ModelSpec> unknown = apply_model_preset(ModelSpec{}, "best");
  REQUIRE_FALSE(unknown.ok());
  CHECK_THAT(unknown.error().what(), Catch::StartsWith("unknown preset 'best' (full, paper, "));

  // finger-motion is what a spec stored before the learning keys existed means.
  const ModelSpec finger = apply_model_preset(ModelSpec{}, "finger-motion").value();
  const ModelSpec old = ModelSpec::parse("feature_set=paper69").value();
  CHECK(finger.triplet_rule == old.triplet_rule);
  CHECK(finger.prior == old.prior);
  CHECK(finger.rbm_inputs == old.rbm_inputs);
  CHECK(finger.same_hand == old.same_hand);
  CHECK(finger.inner_folds == old.inner_folds);
  CHECK(finger.feature_set == FeatureSet::kPaper69);
  // finger-neighbours puts back the default's metric over any base.
  const ModelSpec neighbours = apply_model_preset(finger, "finger-neighbours").value();
  ModelSpec expected;
  expected.triplet_rule = TripletRule::kFingerNeighbours;
  CHECK(neighbours.to_string() == expected.to_string());
  // A preset keeps what it does not name.
  ModelSpec base;
  base.rbm.hidden = 99;
  CHECK(apply_model_preset(base, "paper").value().rbm.hidden == 99);
  CHECK_FALSE(apply_model_preset(base, "paper").value().same_hand);
}

}  // namespace
}  // namespace motiondb
