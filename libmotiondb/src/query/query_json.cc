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
  (*out)["gesture_vote"] = json_writer::optional_text(result.gesture_vote);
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
