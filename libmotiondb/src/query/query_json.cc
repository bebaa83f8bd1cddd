// The JSON of `motiondb query --format json` and `--format jsonl` (query.h), through
// nlohmann::json (json_writer.h).
#include "motiondb/query.h"
#include "util/json_writer.h"

namespace motiondb {

namespace {

using json_writer::Json;
using json_writer::text;

Json match_json(const QueryMatch& q) {
  Json out;
  out["rank"] = q.rank;
  out["distance"] = q.distance;
  out["segment_id"] = q.segment_id;
  out["take"] = text(q.take);
  out["take_id"] = q.take_id;
  out["gesture"] = json_writer::optional_text(q.gesture);
  out["phase"] = phase_name(q.phase);
  out["hand"] = side_name(q.hand);
  out["first_frame"] = q.first_frame;
  out["last_frame"] = q.last_frame;
  return out;
}

Json instance_match_json(const InstanceMatch& m) {
  Json out;
  out["rank"] = m.rank;
  out["cost"] = m.cost;
  out["votes"] = m.votes;
  out["instance_id"] = m.instance_id;
  out["take"] = text(m.take);
  out["take_id"] = m.take_id;
  out["gesture"] = json_writer::optional_text(m.gesture);
  out["hands"] = instance_hands_name(m.hands);
  out["first_frame"] = m.first_frame;
  out["last_frame"] = m.last_frame;
  return out;
}

// The members of a query's object: what `--format json` prints for one input and `--format
// jsonl` prints after "input" and "output" for each.
void add_result(const QueryResult& result, double frame_time, Json* out) {
  (*out)["frame_time"] = frame_time;
  Json& segments = (*out)["segments"] = Json::array();
  for (const QuerySegment& s : result.segments) {
    Json segment;
    segment["hand"] = side_name(s.segment.hand);
    segment["phase"] = phase_name(s.segment.phase);
    segment["first_frame"] = s.segment.first_frame;
    segment["last_frame"] = s.segment.last_frame;
    Json& matches = segment["matches"] = Json::array();
    for (const QueryMatch& q : s.matches) matches.push_back(match_json(q));
    if (!s.note.empty()) segment["note"] = text(s.note);
    segments.push_back(std::move(segment));
  }
  Json& instances = (*out)["instances"] = Json::array();
  for (const QueryInstance& i : result.instances) {
    Json instance;
    instance["hands"] = instance_hands_name(i.instance.hands);
    instance["first_frame"] = i.instance.first_frame;
    instance["last_frame"] = i.instance.last_frame;
    Json& matches = instance["matches"] = Json::array();
    for (const InstanceMatch& m : i.matches) matches.push_back(instance_match_json(m));
    instance["vote"] =
        i.matches.empty() ? Json(nullptr) : json_writer::optional_text(i.matches.front().gesture);
    instances.push_back(std::move(instance));
  }
  (*out)["segment_vote"] = json_writer::optional_text(result.segment_vote);
  (*out)["gesture_vote"] = json_writer::optional_text(result.gesture_vote);
  if (!result.note.empty()) (*out)["note"] = text(result.note);
}

}  // namespace

std::string query_result_json(const QueryResult& result, double frame_time) {
  Json out = Json::object();
  add_result(result, frame_time, &out);
  return json_writer::dump_spaced(out);
}

std::string batch_item_json(const BatchItem& item) {
  Json out;
  out["input"] = text(item.path.string());
  if (item.error) {
    out["error"] = text(item.error->to_string());
  } else {
    out["output"] = item.output.empty() ? Json(nullptr) : text(item.output.string());
    add_result(item.result, item.frame_time, &out);
  }
  return json_writer::dump_spaced(out);
}

}  // namespace motiondb
