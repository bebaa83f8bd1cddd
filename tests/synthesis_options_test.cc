// SynthesisOptions (synthesis.h): the default is the recommended synthesis, to_string and set
// read each other, validate holds every range, without_recentring changes re-centring alone.
#include <catch2/catch.hpp>
#include <string>

#include "motiondb/synthesis.h"

namespace motiondb {
namespace {

TEST_CASE("SynthesisOptions: text in the shortest form, read back by set", "[synthesis]") {
  const SynthesisOptions defaults;
  CHECK(defaults.to_string() ==
        "transition_weight=1;consensus_weight=0;blend_seconds=0.2;time_warp=1;anchor_weight=0.6;"
        "anchor_confidence=0;pose_average=1;motion_gain=1;match_speed=1;rest_correction=1");
  SynthesisOptions changed;
  REQUIRE(changed.set("blend_seconds=0.1;pose_average=3;rest_correction=0").ok());
  CHECK(changed.blend_seconds == 0.1);
  CHECK(changed.pose_average == 3);
  CHECK_FALSE(changed.rest_correction);
  CHECK(changed.anchor_weight == 0.6);  // untouched
  SynthesisOptions back;
  REQUIRE(back.set(changed.to_string()).ok());
  CHECK(back.to_string() == changed.to_string());

  for (const char* bad :
       {"blend=1", "anchor_weight", "anchor_weight=x", "anchor_weight=1.5", "pose_average=1.5",
        "pose_average=0", "rest_correction=2", "motion_gain=5", "time_warp=-1",
        "consensus_weight=-1", "match_speed=nan", "blend_seconds=0.1;time_warp=2"}) {
    INFO(bad);
    SynthesisOptions options;
    const Status status = options.set(bad);
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().code() == ErrorCode::kInvalidInput);
    CHECK(options.to_string() == defaults.to_string());
  }
  SynthesisOptions options;
  CHECK_THAT(options.set("blend=1").error().to_string(),
             Catch::Equals("synthesis options: unknown setting 'blend=1'"));
  CHECK_THAT(options.set("pose_average=1.5").error().what(),
             Catch::Contains("'pose_average' needs a whole number"));
}

TEST_CASE("without_recentring plays candidates as they are and keeps the rest", "[synthesis]") {
  SynthesisOptions options;
  REQUIRE(options.set("blend_seconds=0.3;anchor_confidence=2;pose_average=4;motion_gain=2").ok());
  const SynthesisOptions plain = without_recentring(options);
  CHECK(plain.to_string() ==
        "transition_weight=1;consensus_weight=0;blend_seconds=0.3;time_warp=1;anchor_weight=0;"
        "anchor_confidence=0;pose_average=1;motion_gain=1;match_speed=0;rest_correction=1");
  CHECK(without_recentring().validate().ok());
}

}  // namespace
}  // namespace motiondb
