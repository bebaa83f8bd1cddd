// The finger-accuracy protocol's reports (doc/finger_evaluation.md): the text tables, the JSON
// (through nlohmann::json, json_writer.h) and the evaluation table's rows.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <variant>
#include <vector>

#include "motiondb/eval/finger_evaluation.h"
#include "util/json_writer.h"

namespace motiondb {

namespace {

using json_writer::Json;
using json_writer::text;

std::string verdict(const FingerMetrics& m, double mean_pose_error) {
  const bool accurate = mean_pose_error > 0 && m.error_mean_deg <= mean_pose_error;
  const bool lively = m.liveliness >= 0.8 && m.liveliness <= 1.25;
  const bool smooth = m.seam_max_step_deg <= m.captured_max_step_deg;
  std::string out;
  out += accurate ? "acc" : "ACC-miss";
  out += lively ? " live" : " LIVE-miss";
  out += smooth ? " smooth" : " SEAM-miss";
  return out;
}

// The grouped measures of a method's JSON, in document order (doc/finger_evaluation.md): each
// group an object of its fields; counts stay integers.
using MetricMember = std::variant<int FingerMetrics::*, double FingerMetrics::*>;

struct MetricField {
  const char* key;
  MetricMember member;
};

struct MetricGroup {
  const char* key;
  std::vector<MetricField> fields;
};

const std::vector<MetricGroup>& metric_groups() {
  using M = FingerMetrics;
  static const std::vector<MetricGroup> groups = {
      {"error_deg",
       {{"mean", &M::error_mean_deg},
        {"p50", &M::error_p50_deg},
        {"p90", &M::error_p90_deg},
        {"p99", &M::error_p99_deg}}},
      {"tip_error_cm", {{"mean", &M::tip_error_mean_cm}, {"p90", &M::tip_error_p90_cm}}},
      {"liveliness",
       {{"ratio", &M::liveliness},
        {"output_rad_s", &M::output_speed_rad_s},
        {"captured_rad_s", &M::captured_speed_rad_s}}},
      {"smoothness",
       {{"seams", &M::seams},
        {"seam_max_step_deg", &M::seam_max_step_deg},
        {"output_max_step_deg", &M::output_max_step_deg},
        {"captured_max_step_deg", &M::captured_max_step_deg},
        {"seam_ratio", &M::seam_ratio}}},
      {"distribution",
       {{"speed_hellinger", &M::speed_hellinger},
        {"acceleration_hellinger", &M::acceleration_hellinger},
        {"jerk_ratio", &M::jerk_ratio}}},
  };
  return groups;
}

Json method_json(const FingerMethodResult& r) {
  const FingerMetrics& m = r.metrics;
  Json out;
  out["method"] = text(r.name);
  out["kind"] = text(r.kind);
  out["description"] = text(r.description);
  out["spec"] = text(r.spec);
  out["query_segments"] = r.query_segments;
  out["frames"] = m.frames;
  out["moving_joints"] = m.moving_joints;
  for (const MetricGroup& group : metric_groups()) {
    Json& object = out[group.key];
    for (const MetricField& field : group.fields) {
      object[field.key] = std::visit([&m](auto member) { return Json(m.*member); }, field.member);
    }
  }
  Json& per_phase = out["per_phase"] = Json::object();
  for (const auto& [phase, p] : r.per_phase) {
    Json& row = per_phase[phase_name(phase)];
    row["segments"] = p.segments;
    row["frames"] = p.frames;
    row["error_mean_deg"] = p.error_mean_deg;
  }
  out["seconds"] = r.seconds;
  return out;
}

Json settings_json(const FingerEvaluationOptions& o) {
  Json out;
  out["k"] = o.k;
  out["transition_weight"] = o.synthesis.transition_weight;
  out["consensus_weight"] = o.synthesis.consensus_weight;
  out["blend_seconds"] = o.synthesis.blend_seconds;
  out["time_warp"] = o.synthesis.time_warp;
  out["anchor_weight"] = o.synthesis.anchor_weight;
  out["anchor_confidence"] = o.synthesis.anchor_confidence;
  out["pose_average"] = o.synthesis.pose_average;
  out["motion_gain"] = o.synthesis.motion_gain;
  out["match_speed"] = o.synthesis.match_speed;
  out["rest_correction"] = o.synthesis.rest_correction;
  out["same_hand"] = o.same_hand;
  out["knn_k"] = o.knn_k;
  out["seed"] = o.seed;
  out["seam_radius_frames"] = o.metrics.seam_radius_frames;
  out["moving_threshold_rad"] = o.metrics.moving_threshold;
  return out;
}

Json methods_json(const std::vector<FingerMethodResult>& results) {
  Json out = Json::array();
  for (const FingerMethodResult& r : results) out.push_back(method_json(r));
  return out;
}

}  // namespace

std::string finger_method_json(const FingerMethodResult& r) {
  return json_writer::dump_spaced(method_json(r));
}

std::string finger_report_json(const FingerEvaluationReport& report) {
  Json out;
  out["protocol"] = "fingers";
  out["take"] = text(report.take);
  out["source"] = text(report.source);
  out["frames"] = report.frames;
  out["split_frame"] = report.split_frame;
  out["store_fraction"] = report.store_fraction;
  out["frame_time"] = report.frame_time;
  out["store_take_id"] = report.store_take_id;
  out["store_segments"] = report.store_segments;
  out["query_segments"] = report.query_segments;
  out["dataset_sha256"] = text(report.dataset_sha256);
  out["labelled_store"] = json_writer::optional_text(report.labelled_store);
  out["settings"] = settings_json(report.options);
  out["results"] = methods_json(report.results);
  out["sweep"] = methods_json(report.sweep);
  Json& notes = out["notes"] = Json::array();
  for (const std::string& note : report.notes) notes.push_back(text(note));
  return json_writer::dump_spaced(out) + "\n";
}

std::string finger_report_text(const FingerEvaluationReport& report) {
  std::ostringstream out;
  char line[512];
  if (report.split_frame == 0) {  // a whole take (evaluate_finger_take) or a total over takes
    std::snprintf(line, sizeof(line),
                  "finger accuracy: %s, queried whole: %d frames (%.1f s), %lld store segments, "
                  "%d query segments\n",
                  report.take.c_str(), report.frames, report.frames * report.frame_time,
                  static_cast<long long>(report.store_segments), report.query_segments);
  } else {
    std::snprintf(line, sizeof(line),
                  "finger accuracy: %s, store frames [0, %d), held out [%d, %d) (%.1f s), %lld "
                  "store segments, %d query segments\n",
                  report.take.c_str(), report.split_frame, report.split_frame, report.frames,
                  (report.frames - report.split_frame) * report.frame_time,
                  static_cast<long long>(report.store_segments), report.query_segments);
  }
  out << line;
  double mean_pose = 0;
  for (const FingerMethodResult& r : report.results) {
    if (r.name == "mean-pose") mean_pose = r.metrics.error_mean_deg;
  }
  out << "\nmethod            kind      err mean   p50    p90    p99  | tip cm mean  p90 | "
         "liveliness | speed H  jerk  | seam max  captured max  (ratio) | target\n";
  for (const FingerMethodResult& r : report.results) {
    const FingerMetrics& m = r.metrics;
    std::snprintf(
        line, sizeof(line),
        "%-17s %-8s  %7.2f %6.2f %6.2f %6.2f  | %6.2f %6.2f     | %6.3f     | %6.3f %5.2f  "
        "| %7.2f  %9.2f   (%5.2f)  | %s\n",
        r.name.c_str(), r.kind.c_str(), m.error_mean_deg, m.error_p50_deg, m.error_p90_deg,
        m.error_p99_deg, m.tip_error_mean_cm, m.tip_error_p90_cm, m.liveliness, m.speed_hellinger,
        m.jerk_ratio, m.seam_max_step_deg, m.captured_max_step_deg, m.seam_ratio,
        r.kind == "bound" ? "(bound, not a method)"
        : mean_pose > 0   ? verdict(m, mean_pose).c_str()
                          : "-");
    out << line;
  }
  if (!report.sweep.empty()) {
    out << "\nsynthesis sweep (the default model's candidates; target as above):\n";
    out << "setting                          err mean  liveliness  speed H  jerk  seam max | "
           "target\n";
    for (const FingerMethodResult& r : report.sweep) {
      const FingerMetrics& m = r.metrics;
      std::snprintf(line, sizeof(line), "%-32s %7.2f   %8.3f   %6.3f %5.2f  %7.2f | %s\n",
                    r.name.c_str(), m.error_mean_deg, m.liveliness, m.speed_hellinger, m.jerk_ratio,
                    m.seam_max_step_deg, mean_pose > 0 ? verdict(m, mean_pose).c_str() : "-");
      out << line;
    }
  }
  out << "\nerror by query phase (mean degrees; segments):\n";
  out << "method           ";
  for (int p = 1; p <= kNumPhases; ++p) {
    std::snprintf(line, sizeof(line), "  %-12s", phase_name(static_cast<Phase>(p)));
    out << line;
  }
  out << "\n";
  for (const FingerMethodResult& r : report.results) {
    std::snprintf(line, sizeof(line), "%-17s", r.name.c_str());
    out << line;
    for (int p = 1; p <= kNumPhases; ++p) {
      const auto it = r.per_phase.find(static_cast<Phase>(p));
      if (it == r.per_phase.end()) {
        std::snprintf(line, sizeof(line), "  %-12s", "-");
      } else {
        std::snprintf(line, sizeof(line), "  %6.2f (%3d)", it->second.error_mean_deg,
                      it->second.segments);
      }
      out << line;
    }
    out << "\n";
  }
  if (!report.results.empty()) {
    std::snprintf(line, sizeof(line),
                  "\n%d moving finger joints; captured mean finger speed %.3f rad/s; "
                  "target: error <= mean-pose, liveliness 0.8-1.25, seam max <= captured max\n",
                  report.results.front().metrics.moving_joints,
                  report.results.front().metrics.captured_speed_rad_s);
    out << line;
  }
  for (const std::string& note : report.notes) out << "note: " << note << "\n";
  return out.str();
}

std::vector<EvaluationRecord> finger_evaluation_records(const FingerEvaluationReport& report) {
  std::vector<EvaluationRecord> out;
  for (const FingerMethodResult& r : report.results) {
    EvaluationRecord record;
    record.protocol = "fingers";
    record.configuration = r.name;
    record.spec = r.spec;
    record.dataset_sha256 = report.dataset_sha256;
    record.segments = r.query_segments;
    record.result_json = finger_method_json(r);
    out.push_back(std::move(record));
  }
  return out;
}

}  // namespace motiondb
