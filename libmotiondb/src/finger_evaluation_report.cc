// The finger-accuracy protocol's reports (doc/finger_evaluation.md, "Output"): the text tables,
// the JSON and the evaluation table's rows.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "motiondb/finger_evaluation.h"

namespace motiondb {

namespace {

std::string json_text(const std::string& text) {
  std::string out = "\"";
  for (unsigned char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
      out += buffer;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

std::string number(double value) {
  if (!std::isfinite(value)) return "null";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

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

}  // namespace

std::string finger_method_json(const FingerMethodResult& r) {
  const FingerMetrics& m = r.metrics;
  std::ostringstream out;
  out << "{\"method\": " << json_text(r.name) << ", \"kind\": " << json_text(r.kind)
      << ", \"description\": " << json_text(r.description) << ", \"spec\": " << json_text(r.spec)
      << ", \"query_segments\": " << r.query_segments << ", \"frames\": " << m.frames
      << ", \"moving_joints\": " << m.moving_joints
      << ", \"error_deg\": {\"mean\": " << number(m.error_mean_deg)
      << ", \"p50\": " << number(m.error_p50_deg) << ", \"p90\": " << number(m.error_p90_deg)
      << ", \"p99\": " << number(m.error_p99_deg)
      << "}, \"tip_error_cm\": {\"mean\": " << number(m.tip_error_mean_cm)
      << ", \"p90\": " << number(m.tip_error_p90_cm)
      << "}, \"liveliness\": {\"ratio\": " << number(m.liveliness)
      << ", \"output_rad_s\": " << number(m.output_speed_rad_s)
      << ", \"captured_rad_s\": " << number(m.captured_speed_rad_s)
      << "}, \"smoothness\": {\"seams\": " << m.seams
      << ", \"seam_max_step_deg\": " << number(m.seam_max_step_deg)
      << ", \"output_max_step_deg\": " << number(m.output_max_step_deg)
      << ", \"captured_max_step_deg\": " << number(m.captured_max_step_deg)
      << ", \"seam_ratio\": " << number(m.seam_ratio) << "}, \"distribution\": {"
      << "\"speed_hellinger\": " << number(m.speed_hellinger)
      << ", \"acceleration_hellinger\": " << number(m.acceleration_hellinger)
      << ", \"jerk_ratio\": " << number(m.jerk_ratio) << "}, \"per_phase\": {";
  bool first = true;
  for (const auto& [phase, p] : r.per_phase) {
    out << (first ? "" : ", ") << "\"" << phase_name(phase) << "\": {\"segments\": " << p.segments
        << ", \"frames\": " << p.frames << ", \"error_mean_deg\": " << number(p.error_mean_deg)
        << "}";
    first = false;
  }
  out << "}, \"seconds\": " << number(r.seconds) << "}";
  return out.str();
}

std::string finger_report_json(const FingerEvaluationReport& report) {
  std::ostringstream out;
  const FingerEvaluationOptions& o = report.options;
  out << "{\"protocol\": \"fingers\", \"take\": " << json_text(report.take)
      << ", \"source\": " << json_text(report.source) << ", \"frames\": " << report.frames
      << ", \"split_frame\": " << report.split_frame
      << ", \"store_fraction\": " << number(report.store_fraction)
      << ", \"frame_time\": " << number(report.frame_time)
      << ", \"store_take_id\": " << report.store_take_id
      << ", \"store_segments\": " << report.store_segments
      << ", \"query_segments\": " << report.query_segments
      << ", \"dataset_sha256\": " << json_text(report.dataset_sha256) << ", \"labelled_store\": "
      << (report.labelled_store ? json_text(*report.labelled_store) : std::string("null"))
      << ", \"settings\": {\"k\": " << o.k
      << ", \"transition_weight\": " << number(o.synthesis.transition_weight)
      << ", \"blend_seconds\": " << number(o.synthesis.blend_seconds)
      << ", \"time_warp\": " << number(o.synthesis.time_warp)
      << ", \"anchor_weight\": " << number(o.synthesis.anchor_weight)
      << ", \"anchor_confidence\": " << number(o.synthesis.anchor_confidence)
      << ", \"pose_average\": " << o.synthesis.pose_average
      << ", \"motion_gain\": " << number(o.synthesis.motion_gain)
      << ", \"match_speed\": " << number(o.synthesis.match_speed)
      << ", \"same_hand\": " << (o.same_hand ? "true" : "false") << ", \"knn_k\": " << o.knn_k
      << ", \"seed\": " << o.seed << ", \"seam_radius_frames\": " << o.metrics.seam_radius_frames
      << ", \"moving_threshold_rad\": " << number(o.metrics.moving_threshold)
      << "}, \"results\": [";
  for (size_t i = 0; i < report.results.size(); ++i) {
    out << (i ? ", " : "") << finger_method_json(report.results[i]);
  }
  out << "], \"sweep\": [";
  for (size_t i = 0; i < report.sweep.size(); ++i) {
    out << (i ? ", " : "") << finger_method_json(report.sweep[i]);
  }
  out << "], \"notes\": [";
  for (size_t i = 0; i < report.notes.size(); ++i) {
    out << (i ? ", " : "") << json_text(report.notes[i]);
  }
  out << "]}\n";
  return out.str();
}

std::string finger_report_text(const FingerEvaluationReport& report) {
  std::ostringstream out;
  char line[512];
  std::snprintf(line, sizeof(line),
                "finger accuracy: %s, store frames [0, %d), held out [%d, %d) (%.1f s), %lld store "
                "segments, %d query segments\n",
                report.take.c_str(), report.split_frame, report.split_frame, report.frames,
                (report.frames - report.split_frame) * report.frame_time,
                static_cast<long long>(report.store_segments), report.query_segments);
  out << line;
  double mean_pose = 0;
  for (const FingerMethodResult& r : report.results) {
    if (r.name == "mean-pose") mean_pose = r.metrics.error_mean_deg;
  }
  out << "\nmethod            kind      err mean   p50    p90    p99  | tip cm mean  p90 | "
         "liveliness | speed H  jerk  | seam max  captured max  (ratio) | target\n";
  for (const FingerMethodResult& r : report.results) {
    const FingerMetrics& m = r.metrics;
    std::snprintf(line, sizeof(line),
                  "%-17s %-8s  %7.2f %6.2f %6.2f %6.2f  | %6.2f %6.2f     | %6.3f     | %6.3f %5.2f  "
                  "| %7.2f  %9.2f   (%5.2f)  | %s\n",
                  r.name.c_str(), r.kind.c_str(), m.error_mean_deg, m.error_p50_deg,
                  m.error_p90_deg, m.error_p99_deg, m.tip_error_mean_cm, m.tip_error_p90_cm,
                  m.liveliness, m.speed_hellinger, m.jerk_ratio, m.seam_max_step_deg, m.captured_max_step_deg, m.seam_ratio,
                  r.kind == "bound" ? "(bound, not a method)"
                  : mean_pose > 0   ? verdict(m, mean_pose).c_str()
                                    : "-");
    out << line;
  }
  if (!report.sweep.empty()) {
    out << "\nsynthesis sweep (the default model's candidates; target as above):\n";
    out << "setting                          err mean  liveliness  speed H  jerk  seam max | target\n";
    for (const FingerMethodResult& r : report.sweep) {
      const FingerMetrics& m = r.metrics;
      std::snprintf(line, sizeof(line), "%-32s %7.2f   %8.3f   %6.3f %5.2f  %7.2f | %s\n",
                    r.name.c_str(), m.error_mean_deg, m.liveliness, m.speed_hellinger,
                    m.jerk_ratio, m.seam_max_step_deg,
                    mean_pose > 0 ? verdict(m, mean_pose).c_str() : "-");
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
