// The finger-accuracy protocol (doc/finger_evaluation.md): the take is split, its store part
// imported into the store, and every method of the table (finger_evaluation_methods.cc) gives the
// held-out part's fingers from its body alone; the metrics (finger_evaluation_metrics.cc) compare
// them with the captured ones.
#include "motiondb/eval/finger_evaluation.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <set>

#include "finger_evaluation_internal.h"
#include "motiondb/analysis.h"
#include "motiondb/import.h"
#include "motiondb/sha256.h"

namespace motiondb {

namespace finger_evaluation_internal {

bool same_path(const std::string& a, const std::string& b) {
  return std::filesystem::path(a).lexically_normal() == std::filesystem::path(b).lexically_normal();
}

}  // namespace finger_evaluation_internal

namespace {

using finger_evaluation_internal::Context;
using finger_evaluation_internal::FingerMethod;
using finger_evaluation_internal::HandMatches;
using finger_evaluation_internal::invalid;
using finger_evaluation_internal::Output;
using finger_evaluation_internal::same_path;

// "take 3 'a', take 4 'b'", the first five of them and "and N more".
std::string name_takes(const std::vector<std::string>& named) {
  constexpr size_t kShown = 5;
  std::string out;
  for (size_t i = 0; i < named.size() && i < kShown; ++i) out += (i ? ", " : "") + named[i];
  if (named.size() > kShown) out += " and " + std::to_string(named.size() - kShown) + " more";
  return out;
}

// The store's takes other than the store part of this split (dataset_sha256). Refused when they
// hold or may hold the held-out frames (see evaluate_fingers); otherwise the notes that name them.
Result<std::vector<std::string>> check_other_takes(const Store& store,
                                                   const FingerEvaluationReport& report,
                                                   const std::string& source_sha256,
                                                   bool allow_other_takes) {
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, store.list_takes());
  std::vector<std::string> same_source, others;
  for (const TakeRecord& t : takes) {
    if (t.sha256 == report.dataset_sha256) continue;
    const std::string named = "take " + std::to_string(t.id) + " '" + t.name + "'";
    if (t.sha256 == source_sha256) {
      return Error(ErrorCode::kInvalidInput, store.path().string(),
                   named + " has the bytes of " + report.source +
                       ": the store already holds the held-out frames, which would be matched "
                       "with themselves; evaluate into a store without that take");
    }
    if (same_path(t.source_path, report.source)) {
      if (!allow_other_takes) {
        return Error(ErrorCode::kInvalidInput, store.path().string(),
                     named + " was imported from " + report.source +
                         ", the take being evaluated, and may hold its held-out frames; evaluate "
                         "into a store without it, or pass --allow-other-takes if it is other "
                         "data");
      }
      same_source.push_back(named);
    } else {
      others.push_back(named);
    }
  }
  std::vector<std::string> notes;
  if (!same_source.empty()) {
    notes.push_back("store: " + name_takes(same_source) + " imported from " + report.source +
                    " treated as other data (--allow-other-takes); every method searches it");
  }
  if (!others.empty()) {
    notes.push_back("store: also holds " + name_takes(others) +
                    " from other sources; every method searches them too");
  }
  return notes;
}

std::string split_sha256(const std::string& source_sha256, int frames, int split,
                         const std::string& settings) {
  return to_hex(sha256("motiondb finger split v1\n" + source_sha256 + "\nframes " +
                       std::to_string(frames) + "\nstore [0, " + std::to_string(split) + ")\n" +
                       settings));
}

}  // namespace

Status FingerEvaluationOptions::validate() const {
  if (!(store_fraction > 0 && store_fraction < 1)) {
    return invalid("store_fraction must be inside (0, 1)");
  }
  if (k < 1) return invalid("k must be at least 1");
  if (knn_k < 1) return invalid("the k-NN regression needs at least one neighbour");
  for (const std::string& name : methods) {
    const auto& known = finger_evaluation_methods();
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      return invalid("unknown method '" + name + "'");
    }
  }
  MOTIONDB_TRY_STATUS(synthesis.validate());
  return spec.validate();
}

namespace {

// The checks of evaluate_fingers' arguments that need no store; the take's rig.
Result<HandRig> check_request(const Motion& take, const std::string& take_name,
                              const std::string& source_sha256,
                              const FingerEvaluationOptions& options) {
  MOTIONDB_TRY_STATUS(options.validate());
  if (source_sha256.size() != 64) return invalid("source_sha256 must be 64 hex digits");
  MOTIONDB_TRY_STATUS(take.skeleton.validate(take_name));
  if (take.channels.cols() != take.skeleton.num_channels() || !take.channels.allFinite()) {
    return invalid(take_name + ": the channel matrix does not fit the skeleton or is not finite");
  }
  MOTIONDB_TRY(const HandRig rig, find_hand_rig(take.skeleton));
  if (!take_has_finger_motion(take, rig)) {
    return invalid(take_name + ": no finger joint moves; the protocol needs captured fingers");
  }
  return rig;
}

// Imports the split's store part as a take of its own, segmented; sets report->store_take_id.
Status import_store_part(Store& store, const TakeSplit& split, const HandRig& rig,
                         const SegmentationOptions& segmentation, const std::string& take_name,
                         FingerEvaluationReport* report) {
  const std::string& source = report->source;
  MOTIONDB_TRY(Transaction transaction, store.begin());
  MOTIONDB_TRY(
      const SessionId session,
      store.insert_import_session(std::string("motiondb evaluate-fingers: ") + source +
                                  " frames [0, " + std::to_string(split.split_frame) + ")"));
  MOTIONDB_TRY(const SkeletonId skeleton, store.insert_skeleton(split.store_part.skeleton, rig));
  NewTake row;
  row.source_path = source;
  row.name = take_name + "[0," + std::to_string(split.split_frame) + ")";
  row.sha256 = report->dataset_sha256;
  row.format = "bvh";
  row.has_fingers = take_has_finger_motion(split.store_part, rig);
  MOTIONDB_TRY(report->store_take_id, store.insert_take(session, row, skeleton, split.store_part));
  MOTIONDB_TRY_STATUS(
      segment_stored_take(store, report->store_take_id, split.store_part, rig, segmentation));
  return transaction.commit();
}

// The held-out part with its finger rotation channels zeroed: the query body.
Motion without_finger_rotations(Motion motion, const HandRig& rig) {
  for (int s = 0; s < 2; ++s) {
    for (int joint : rig.arms[s].finger_joints()) {
      const Joint& j = motion.skeleton.joints[joint];
      for (size_t c = 0; c < j.channels.size(); ++c) {
        if (is_rotation(j.channels[c])) {
          motion.channels.col(j.first_channel + static_cast<int>(c)).setZero();
        }
      }
    }
  }
  return motion;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Runs one method of the table and measures it; no result when the method does not apply.
Result<std::optional<FingerMethodResult>> run_method(Context& ctx, const FingerMethod& method,
                                                     int query_segments) {
  FingerMethodResult result;
  result.name = method.name;
  result.kind = method.kind;
  result.description = method.description;
  result.query_segments = query_segments;
  const auto start = std::chrono::steady_clock::now();
  ctx.synthesis = ctx.options->synthesis;
  MOTIONDB_TRY(const std::optional<Output> output, method.run(ctx, &result));
  if (!output) return std::optional<FingerMethodResult>();
  MOTIONDB_TRY(result.metrics, compare_finger_rotations(ctx.captured, ctx.rig, output->rotations,
                                                        output->seams, ctx.options->metrics));
  result.seconds = seconds_since(start);
  result.per_phase = finger_evaluation_internal::per_phase_errors(ctx.query_five, result.metrics);
  return std::optional<FingerMethodResult>(std::move(result));
}

// The default model's candidates synthesized with each of options.sweep.
Status run_sweep(Context& ctx, FingerEvaluationReport* report) {
  const FingerEvaluationOptions& options = *ctx.options;
  MOTIONDB_TRY(const LoadedIndices* indices, ctx.default_retrieval());
  MOTIONDB_TRY(const HandMatches matches, finger_evaluation_internal::retrieve(ctx, *indices));
  const std::string spec = indices->model.spec().to_string();
  for (const SynthesisSetting& setting : options.sweep) {
    FingerMethodResult result;
    result.name = setting.name;
    result.kind = "setting";
    result.description = "the default model's candidates, synthesized with " + setting.name;
    result.spec = spec;
    result.query_segments = report->query_segments;
    const auto start = std::chrono::steady_clock::now();
    ctx.synthesis = setting.synthesis;
    MOTIONDB_TRY(const Output output, finger_evaluation_internal::synthesize(ctx, matches));
    MOTIONDB_TRY(result.metrics, compare_finger_rotations(ctx.captured, ctx.rig, output.rotations,
                                                          output.seams, options.metrics));
    result.seconds = seconds_since(start);
    result.per_phase = finger_evaluation_internal::per_phase_errors(ctx.query_five, result.metrics);
    report->sweep.push_back(std::move(result));
  }
  return {};
}

// What every method reads, before the query is described.
Context new_context(Store& store, const FingerEvaluationOptions& options, const HandRig& rig) {
  Context ctx;
  ctx.store = &store;
  ctx.options = &options;
  ctx.rig = rig;
  return ctx;
}

// The report's fields that name the take and the settings.
FingerEvaluationReport new_report(const Motion& take, const std::string& take_name,
                                  const std::string& source,
                                  const FingerEvaluationOptions& options) {
  FingerEvaluationReport report;
  report.take = take_name;
  report.source = source;
  report.frames = take.num_frames();
  report.frame_time = take.frame_time;
  report.options = options;
  return report;
}

// Segments the query (`captured` with its fingers zeroed) and runs every wanted method of the
// table and the sweep on it against ctx.store.
Status run_on_query(Context& ctx, const Motion& captured, const Store* labelled,
                    FingerEvaluationReport* report) {
  const FingerEvaluationOptions& options = *ctx.options;
  MOTIONDB_TRY(report->store_segments, ctx.store->count_segments(Scheme::kFivePhase));
  ctx.captured = captured;
  ctx.query_body = without_finger_rotations(captured, ctx.rig);
  MOTIONDB_TRY(ctx.query_described, describe_take(ctx.query_body, ctx.rig, ctx.segmentation));
  for (const DescribedSegment& d : ctx.query_described) {
    if (d.scheme == Scheme::kFivePhase) ctx.query_five.push_back(d.segment);
  }
  report->query_segments = static_cast<int>(ctx.query_five.size());

  if (labelled != nullptr) {
    MOTIONDB_TRY(ctx.labelled_model, labelled->latest_model());
    report->labelled_store = labelled->path().string();
  }
  ctx.labelled = labelled;
  ctx.notes = &report->notes;
  for (const FingerMethod& method : finger_evaluation_internal::finger_method_table()) {
    const bool wanted = options.methods.empty() ||
                        std::find(options.methods.begin(), options.methods.end(), method.name) !=
                            options.methods.end();
    if (!wanted) continue;
    MOTIONDB_TRY(std::optional<FingerMethodResult> result,
                 run_method(ctx, method, report->query_segments));
    if (result) report->results.push_back(std::move(*result));
  }
  if (!options.sweep.empty()) {
    MOTIONDB_TRY_STATUS(run_sweep(ctx, report));
  }
  return {};
}

}  // namespace

Result<FingerEvaluationReport> evaluate_fingers(Store& store, const Motion& take,
                                                const std::string& take_name,
                                                const std::string& source,
                                                const std::string& source_sha256,
                                                const FingerEvaluationOptions& options,
                                                const Store* labelled) {
  MOTIONDB_TRY(const HandRig rig, check_request(take, take_name, source_sha256, options));
  MOTIONDB_TRY(TakeSplit split, split_take(take, options.store_fraction));

  Context ctx = new_context(store, options, rig);
  MOTIONDB_TRY(const std::optional<std::string> settings, store.segmentation_settings());
  if (settings) {
    MOTIONDB_TRY(ctx.segmentation, SegmentationOptions::parse(*settings));
  }

  FingerEvaluationReport report = new_report(take, take_name, source, options);
  report.split_frame = split.split_frame;
  report.store_fraction = options.store_fraction;
  report.dataset_sha256 = split_sha256(source_sha256, take.num_frames(), split.split_frame,
                                       ctx.segmentation.to_string());

  // The store must not hold the held-out frames already; then the store part, imported once.
  MOTIONDB_TRY(report.notes,
               check_other_takes(store, report, source_sha256, options.allow_other_takes));
  MOTIONDB_TRY(const std::optional<TakeId> existing,
               store.find_take_by_sha256(report.dataset_sha256));
  if (existing) {
    report.store_take_id = *existing;
  } else {
    MOTIONDB_TRY_STATUS(import_store_part(store, split, rig, ctx.segmentation, take_name, &report));
  }
  MOTIONDB_TRY(const TakeRecord store_take, store.get_take(report.store_take_id));
  ctx.skeleton_id = store_take.skeleton_id;
  MOTIONDB_TRY_STATUS(run_on_query(ctx, split.held_out, labelled, &report));
  return report;
}

Result<FingerEvaluationReport> evaluate_finger_take(Store& store, const Motion& take,
                                                    const std::string& take_name,
                                                    const std::string& source,
                                                    const std::string& source_sha256,
                                                    const FingerEvaluationOptions& options,
                                                    const Store* labelled) {
  MOTIONDB_TRY(const HandRig rig, check_request(take, take_name, source_sha256, options));
  Context ctx = new_context(store, options, rig);
  MOTIONDB_TRY(const std::optional<std::string> settings, store.segmentation_settings());
  if (!settings) {
    return Error(
        ErrorCode::kInvalidInput, store.path().string(),
        "the store has no segments to query " + take_name + " against; import finger takes first");
  }
  MOTIONDB_TRY(ctx.segmentation, SegmentationOptions::parse(*settings));

  FingerEvaluationReport report = new_report(take, take_name, source, options);
  report.dataset_sha256 = to_hex(
      sha256("motiondb finger take v1\n" + source_sha256 + "\n" + ctx.segmentation.to_string()));
  MOTIONDB_TRY(report.notes,
               check_other_takes(store, report, source_sha256, options.allow_other_takes));
  ctx.skeleton_id = 0;
  const std::string structure = skeleton_sha256(take.skeleton, rig);
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, store.list_takes());
  std::set<SkeletonId> seen;
  for (const TakeRecord& t : takes) {
    if (!seen.insert(t.skeleton_id).second) continue;
    MOTIONDB_TRY(const StoredSkeleton skeleton, store.load_skeleton(t.skeleton_id));
    if (skeleton.sha256 == structure) ctx.skeleton_id = t.skeleton_id;
  }
  MOTIONDB_TRY_STATUS(run_on_query(ctx, take, labelled, &report));
  return report;
}

}  // namespace motiondb
