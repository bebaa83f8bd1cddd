#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "motiondb/query.h"

namespace motiondb {
namespace {

QueryResult one_segment_result() {
  QueryResult result;
  QuerySegment segment;
  segment.segment.hand = Side::kLeft;
  segment.segment.phase = Phase::kP2;
  segment.segment.first_frame = 3;
  segment.segment.last_frame = 9;
  QueryMatch match;
  match.rank = 1;
  match.distance = 0.25;
  match.segment_id = 17;
  match.take_id = 4;
  match.take = "take\xff";  // not valid UTF-8
  match.phase = Phase::kP2;
  match.hand = Side::kRight;
  match.first_frame = 10;
  match.last_frame = 20;
  segment.matches.push_back(match);
  match.rank = 2;
  match.distance = std::numeric_limits<double>::quiet_NaN();
  match.gesture = "wave";
  segment.matches.push_back(match);
  result.segments.push_back(segment);
  QuerySegment empty;
  empty.segment.hand = Side::kRight;
  empty.note = "no index for P5";
  result.segments.push_back(empty);
  return result;
}

TEST_CASE("query_result_json: the members, valid UTF-8, NaN as null, spaced layout",
          "[query][json]") {
  const std::string json = query_result_json(one_segment_result(), 0.04);
  INFO(json);
  CHECK(json.rfind("{\"frame_time\": 0.04, \"segments\": [{\"hand\": \"left\", \"phase\": \"P2\", "
                   "\"first_frame\": 3, \"last_frame\": 9, \"matches\": [{\"rank\": 1, ",
                   0) == 0);
  CHECK(json.find('\n') == std::string::npos);
  REQUIRE(nlohmann::json::accept(json));
  const nlohmann::ordered_json doc = nlohmann::ordered_json::parse(json);
  CHECK(doc["frame_time"] == 0.04);
  const auto& matches = doc["segments"][0]["matches"];
  REQUIRE(matches.size() == 2);
  CHECK(matches[0]["distance"] == 0.25);
  CHECK(matches[0]["take"] == "take\xc3\xbf");  // the byte 0xff as U+00FF
  CHECK(matches[0]["gesture"].is_null());
  CHECK(matches[1]["distance"].is_null());
  CHECK(matches[1]["gesture"] == "wave");
  CHECK(matches[1]["segment_id"] == 17);
  CHECK(doc["segments"][0].count("note") == 0);
  CHECK(doc["segments"][1]["note"] == "no index for P5");
  CHECK(doc["segments"][1]["matches"].empty());
  CHECK(doc["gesture_vote"].is_null());
}

TEST_CASE("query_result_json: the instances with their matches and votes", "[query][json]") {
  QueryResult result = one_segment_result();
  QueryInstance matched;
  matched.instance.hands = InstanceHands::kBoth;
  matched.instance.first_frame = 10;
  matched.instance.last_frame = 90;
  InstanceMatch m;
  m.rank = 1;
  m.cost = 0.25;
  m.votes = 1.5;
  m.instance_id = 7;
  m.take = "wave_v2";
  m.take_id = 3;
  m.gesture = "wave";
  m.hands = InstanceHands::kRight;
  m.first_frame = 4;
  m.last_frame = 100;
  matched.matches.push_back(m);
  QueryInstance unmatched;
  unmatched.instance.first_frame = 120;
  unmatched.instance.last_frame = 140;
  result.instances = {matched, unmatched};
  result.segment_vote = "bye";
  result.gesture_vote = "wave";
  const nlohmann::ordered_json json = nlohmann::ordered_json::parse(query_result_json(result, 0.5));
  REQUIRE(json["instances"].size() == 2);
  const auto& first = json["instances"][0];
  CHECK(first["hands"] == "both");
  CHECK(first["first_frame"] == 10);
  CHECK(first["last_frame"] == 90);
  CHECK(first["vote"] == "wave");
  REQUIRE(first["matches"].size() == 1);
  CHECK(first["matches"][0]["instance_id"] == 7);
  CHECK(first["matches"][0]["cost"] == 0.25);
  CHECK(first["matches"][0]["votes"] == 1.5);
  CHECK(first["matches"][0]["hands"] == "right");
  CHECK(first["matches"][0]["take"] == "wave_v2");
  CHECK(first["matches"][0]["first_frame"] == 4);
  CHECK(json["instances"][1]["matches"].empty());
  CHECK(json["instances"][1]["vote"].is_null());
  CHECK(json["segment_vote"] == "bye");
  CHECK(json["gesture_vote"] == "wave");
}

TEST_CASE("batch_item_json: input and error, or input, output and the query", "[query][json]") {
  BatchItem failed;
  failed.path = "broken.bvh";
  failed.error = Error(ErrorCode::kInvalidInput, "broken.bvh:3", "bad line");
  const std::string error_json = batch_item_json(failed);
  INFO(error_json);
  CHECK(error_json ==
        "{\"input\": \"broken.bvh\", \"error\": \"" + failed.error->to_string() + "\"}");

  BatchItem answered;
  answered.path = "g/a.bvh";
  answered.result = one_segment_result();
  answered.result.gesture_vote = "wave";
  answered.frame_time = 0.5;
  const nlohmann::ordered_json no_output = nlohmann::ordered_json::parse(batch_item_json(answered));
  CHECK(no_output["input"] == "g/a.bvh");
  CHECK(no_output["output"].is_null());
  CHECK(no_output["frame_time"] == 0.5);
  CHECK(no_output["gesture_vote"] == "wave");
  CHECK(no_output.begin().key() == "input");
  answered.output = "out/a.bvh";
  const std::string json = batch_item_json(answered);
  CHECK(json.rfind("{\"input\": \"g/a.bvh\", \"output\": \"out/a.bvh\", \"frame_time\": 0.5, ",
                   0) == 0);
  CHECK(json.substr(json.size() - std::string(", \"gesture_vote\": \"wave\"}").size()) ==
        ", \"gesture_vote\": \"wave\"}");
}

}  // namespace
}  // namespace motiondb
