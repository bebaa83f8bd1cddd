// The whole-take finger protocols (doc/finger_evaluation.md, "Whole takes"): totals over several
// query takes, and leave one take out over a store of finger takes through scratch stores.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <system_error>

#include "finger_evaluation_internal.h"
#include "motiondb/analysis.h"
#include "motiondb/eval/finger_evaluation.h"

namespace motiondb {

namespace {

using finger_evaluation_internal::same_path;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Weighted sums of one method's measures over takes.
struct Pool {
  FingerMethodResult total;
  double weight = 0;       // frames x moving joints
  double step_weight = 0;  // steps x moving joints
  double error = 0, tip = 0, speed_h = 0, acceleration_h = 0, jerk = 0;
  double output_speed = 0, captured_speed = 0;
  std::map<Phase, double> phase_error;  // error x frames; the frames are in total.per_phase
  int takes = 0;
};

void add(const FingerMethodResult& r, Pool* pool) {
  const FingerMetrics& m = r.metrics;
  FingerMetrics& t = pool->total.metrics;
  if (pool->takes == 0) {
    pool->total.name = r.name;
    pool->total.kind = r.kind;
    pool->total.description = r.description;
    pool->total.spec = r.spec;
  }
  ++pool->takes;
  const double w = static_cast<double>(m.frames) * m.moving_joints;
  const double sw = static_cast<double>(std::max(0, m.frames - 1)) * m.moving_joints;
  pool->weight += w;
  pool->step_weight += sw;
  pool->error += w * m.error_mean_deg;
  pool->tip += w * m.tip_error_mean_cm;
  pool->speed_h += w * m.speed_hellinger;
  pool->acceleration_h += w * m.acceleration_hellinger;
  pool->jerk += w * m.jerk_ratio;
  pool->output_speed += sw * m.output_speed_rad_s;
  pool->captured_speed += sw * m.captured_speed_rad_s;
  t.frames += m.frames;
  t.moving_joints = std::max(t.moving_joints, m.moving_joints);
  t.seams += m.seams;
  t.seam_max_step_deg = std::max(t.seam_max_step_deg, m.seam_max_step_deg);
  t.output_max_step_deg = std::max(t.output_max_step_deg, m.output_max_step_deg);
  t.captured_max_step_deg = std::max(t.captured_max_step_deg, m.captured_max_step_deg);
  pool->total.query_segments += r.query_segments;
  pool->total.seconds += r.seconds;
  for (const auto& [phase, p] : r.per_phase) {
    pool->phase_error[phase] += p.error_mean_deg * p.frames;
    pool->total.per_phase[phase].segments += p.segments;
    pool->total.per_phase[phase].frames += p.frames;
  }
}

FingerMethodResult finish(Pool pool) {
  FingerMethodResult out = std::move(pool.total);
  FingerMetrics& t = out.metrics;
  const auto mean = [&](double sum, double weight) { return weight > 0 ? sum / weight : kNaN; };
  t.error_mean_deg = mean(pool.error, pool.weight);
  t.error_p50_deg = t.error_p90_deg = t.error_p99_deg = kNaN;
  t.tip_error_mean_cm = mean(pool.tip, pool.weight);
  t.tip_error_p90_cm = kNaN;
  t.speed_hellinger = mean(pool.speed_h, pool.weight);
  t.acceleration_hellinger = mean(pool.acceleration_h, pool.weight);
  t.jerk_ratio = mean(pool.jerk, pool.weight);
  t.output_speed_rad_s = mean(pool.output_speed, pool.step_weight);
  t.captured_speed_rad_s = mean(pool.captured_speed, pool.step_weight);
  t.liveliness = t.captured_speed_rad_s > 0 ? t.output_speed_rad_s / t.captured_speed_rad_s : 0;
  t.seam_ratio = t.captured_max_step_deg > 0 ? t.seam_max_step_deg / t.captured_max_step_deg : 0;
  for (auto& [phase, p] : out.per_phase) {
    p.error_mean_deg = p.frames > 0 ? pool.phase_error[phase] / p.frames : kNaN;
  }
  return out;
}

// Removes a scratch store's files when it goes out of scope, whatever happened.
class ScratchFile {
 public:
  explicit ScratchFile(std::filesystem::path path) : path_(std::move(path)) { remove(); }
  ~ScratchFile() { remove(); }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  void remove() const {
    std::error_code ec;
    for (const char* suffix : {"", "-wal", "-shm", "-journal"}) {
      std::filesystem::remove(path_.string() + suffix, ec);
    }
  }
  std::filesystem::path path_;
};

// The store's takes but `held` (and any with its bytes or source path), re-imported into
// `scratch` and segmented with `segmentation`, in one transaction.
Status copy_other_takes(const Store& store, const std::vector<TakeRecord>& takes,
                        const TakeRecord& held, const SegmentationOptions& segmentation,
                        Store& scratch) {
  MOTIONDB_TRY(Transaction transaction, scratch.begin());
  MOTIONDB_TRY(const SessionId session,
               scratch.insert_import_session(
                   "motiondb evaluate-fingers --loto: " + store.path().string() + " without take " +
                   std::to_string(held.id) + " '" + held.name + "'"));
  for (const TakeRecord& t : takes) {
    if (t.id == held.id || t.sha256 == held.sha256 || same_path(t.source_path, held.source_path)) {
      continue;
    }
    MOTIONDB_TRY(const StoredTake take, store.load_take(t.id));
    MOTIONDB_TRY(const SkeletonId skeleton,
                 scratch.insert_skeleton(take.motion.skeleton, take.rig));
    NewTake row;
    row.source_path = t.source_path;
    row.name = t.name;
    row.sha256 = t.sha256;
    row.format = t.format;
    row.skeleton_source = t.skeleton_source;
    row.gesture = t.gesture;
    row.has_fingers = t.has_fingers;
    MOTIONDB_TRY(const TakeId id, scratch.insert_take(session, row, skeleton, take.motion));
    MOTIONDB_TRY_STATUS(segment_stored_take(scratch, id, take.motion, take.rig, segmentation));
  }
  return transaction.commit();
}

}  // namespace

std::vector<FingerMethodResult> finger_totals(const std::vector<FingerEvaluationReport>& takes) {
  std::vector<FingerMethodResult> out;
  if (takes.empty()) return out;
  for (const FingerMethodResult& first : takes.front().results) {
    Pool pool;
    for (const FingerEvaluationReport& take : takes) {
      const auto it =
          std::find_if(take.results.begin(), take.results.end(),
                       [&](const FingerMethodResult& r) { return r.name == first.name; });
      if (it != take.results.end()) add(*it, &pool);
    }
    if (pool.takes == static_cast<int>(takes.size())) out.push_back(finish(std::move(pool)));
  }
  return out;
}

Result<FingerTakesReport> evaluate_fingers_loto(
    const Store& store, const FingerEvaluationOptions& options,
    const std::filesystem::path& scratch_dir, const Store* labelled,
    const std::function<void(const std::string&)>& progress) {
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, store.list_takes());
  MOTIONDB_TRY(const std::optional<std::string> settings, store.segmentation_settings());
  std::vector<TakeRecord> finger;
  for (const TakeRecord& t : takes) {
    if (t.has_fingers) finger.push_back(t);
  }
  if (finger.size() < 2 || !settings) {
    return Error(ErrorCode::kInvalidInput, store.path().string(),
                 "leave one take out needs at least two segmented takes with moving fingers; "
                 "the store has " +
                     std::to_string(finger.size()));
  }
  MOTIONDB_TRY(const SegmentationOptions segmentation, SegmentationOptions::parse(*settings));
  FingerTakesReport report;
  report.protocol = "fingers-loto";
  for (size_t i = 0; i < finger.size(); ++i) {
    const TakeRecord& held = finger[i];
    if (progress) {
      progress("take " + std::to_string(i + 1) + "/" + std::to_string(finger.size()) + ": " +
               held.name);
    }
    const ScratchFile scratch_file(scratch_dir /
                                   ("motiondb-fingers-loto-" + std::to_string(::getpid()) + "-" +
                                    std::to_string(held.id) + ".db"));
    MOTIONDB_TRY(Store scratch, Store::open(scratch_file.path()));
    MOTIONDB_TRY_STATUS(copy_other_takes(store, takes, held, segmentation, scratch));
    MOTIONDB_TRY(const StoredTake query, store.load_take(held.id));
    MOTIONDB_TRY(FingerEvaluationReport take_report,
                 evaluate_finger_take(scratch, query.motion, held.name, held.source_path,
                                      held.sha256, options, labelled));
    report.takes.push_back(std::move(take_report));
  }
  report.total = finger_totals(report.takes);
  return report;
}

std::string finger_takes_text(const FingerTakesReport& report) {
  std::string out;
  for (size_t i = 0; i < report.takes.size(); ++i) {
    out += "== " + report.protocol + ", take " + std::to_string(i + 1) + " of " +
           std::to_string(report.takes.size()) + "\n" + finger_report_text(report.takes[i]) + "\n";
  }
  FingerEvaluationReport total;
  total.take = "total over " + std::to_string(report.takes.size()) + " takes";
  for (const FingerEvaluationReport& take : report.takes) {
    total.frames += take.frames - take.split_frame;
    total.store_segments = std::max(total.store_segments, take.store_segments);
    total.query_segments += take.query_segments;
    total.frame_time = take.frame_time;
  }
  total.results = report.total;
  total.notes.push_back("percentiles do not pool over takes (nan); liveliness pools the speeds");
  return out + "== " + report.protocol + ", total\n" + finger_report_text(total);
}

std::string finger_takes_json(const FingerTakesReport& report) {
  std::string out = "{\"protocol\": \"" + report.protocol + "\", \"takes\": [";
  for (size_t i = 0; i < report.takes.size(); ++i) {
    std::string take = finger_report_json(report.takes[i]);
    while (!take.empty() && take.back() == '\n') take.pop_back();
    out += (i ? ", " : "") + take;
  }
  out += "], \"total\": [";
  for (size_t i = 0; i < report.total.size(); ++i) {
    out += (i ? ", " : "") + finger_method_json(report.total[i]);
  }
  return out + "]}\n";
}

}  // namespace motiondb
