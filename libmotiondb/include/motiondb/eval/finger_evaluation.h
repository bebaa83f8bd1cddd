// Finger accuracy on real data (issue 7, "Finger accuracy on real data"; doc/finger_evaluation.md):
// hold out the end of a real finger take, keep its beginning as the store, query with the held-out
// body motion only, synthesize fingers, and compare them with the captured ones on three counts:
//   accuracy    geodesic angle between synthesized and captured local rotations of the finger
//               joints that move (mean, p50, p90, p99, degrees) and the fingertips' distance (cm)
//   liveliness  the output's mean finger angular speed over the captured one's (frozen = 0)
//   smoothness  the largest frame-to-frame finger rotation at the seams of the output, against
//               the largest within the captured motion
// for the method's variants (finger-motion triplets, a model transferred from a labelled store,
// plain Euclidean) and the baselines (the store's mean finger pose, a random segment of the same
// phase, Jörg et al. 2012's wrist-only metric, per-frame k-nearest-neighbour regression).
//
// Data flow: take (Motion) -> split_take -> store part imported into the Store (segments, features)
// -> model per variant -> in-memory exact indices -> query_motion(held-out body) ->
// synthesize_fingers -> finger_rotations -> compare_finger_rotations -> FingerEvaluationReport ->
// finger_report_text / finger_report_json / finger_evaluation_records (evaluation table).
#ifndef MOTIONDB_FINGER_EVALUATION_H_
#define MOTIONDB_FINGER_EVALUATION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/finger_motion.h"
#include "motiondb/hand_rig.h"
#include "motiondb/model.h"
#include "motiondb/motion.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"
#include "motiondb/synthesis.h"

namespace motiondb {

// A take cut in two: frames [0, split_frame) and [split_frame, frames), same skeleton and frame
// time. split_frame = round(store_fraction * frames). kInvalidInput unless 0 < store_fraction < 1
// and both parts get at least two frames.
struct TakeSplit {
  Motion store_part;
  Motion held_out;
  int split_frame = 0;
};
Result<TakeSplit> split_take(const Motion& motion, double store_fraction);

// Local rotations of one hand's finger joints, [frame][k] for joint k of
// rig.arm(side).finger_joints() (finger by finger, from the hand outwards).
using HandRotations = std::vector<std::vector<Eigen::Quaterniond>>;

// Both hands' finger rotations of every frame (index = Side); a hand without finger joints gets
// one empty row per frame.
std::array<HandRotations, 2> finger_rotations(const Motion& motion, const HandRig& rig);

// Geodesic angle between two rotations in [0, pi], accurate for nearly equal ones (atan2 form).
double geodesic_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

struct FingerMetricOptions {
  // A finger joint counts ("moves") when one of its rotation channels spans more than this in the
  // captured motion (radians; the 1-degree rule of ../shared/data/README.md).
  double moving_threshold = 0.017453292519943295;
  // The steps ending at frames seam - radius .. seam + radius count as the seam's steps (the
  // default blend window is 0.1 s, three frames at 30 fps).
  int seam_radius_frames = 2;
};

// The three counts of one output against the captured motion.
struct FingerMetrics {
  int frames = 0;
  int moving_joints = 0;  // over both hands
  // Accuracy: over every (frame, moving joint): geodesic angle, degrees.
  double error_mean_deg = 0, error_p50_deg = 0, error_p90_deg = 0, error_p99_deg = 0;
  // Fingertips (the End Site below each chain's last joint, else that joint) of fingers with a
  // moving joint: distance between synthesized and captured world positions, centimetres.
  double tip_error_mean_cm = 0, tip_error_p90_cm = 0;
  // Liveliness: mean over (step, moving joint) of the rotation between consecutive frames per
  // second; output / captured (0 for a frozen pose, 1 for the captured motion itself).
  double output_speed_rad_s = 0, captured_speed_rad_s = 0, liveliness = 0;
  // Smoothness: the largest one-frame rotation of a moving joint within the seam windows of the
  // output (0 if it has no seams), the largest anywhere in the output, and the largest in the
  // captured motion; degrees. seam_ratio = seam / captured (<= 1: no rougher than captured).
  int seams = 0;
  double seam_max_step_deg = 0, output_max_step_deg = 0, captured_max_step_deg = 0, seam_ratio = 0;
  // Distributions (GENEA's numerical measures), over (step, moving joint): Hellinger distance
  // between the histograms of the output's and the captured angular speed, and of the angular
  // acceleration (32 bins on [0, 2 x the captured 99th percentile) and one above; 0 = same
  // distribution, 1 = disjoint), and the mean angular jerk of the output over the captured one's.
  // A frozen pose and a jittery one both score badly here.
  double speed_hellinger = 0, acceleration_hellinger = 0, jerk_ratio = 0;
  // Mean error over the moving joints of each hand, per frame ([side][frame]), degrees; NaN
  // where the hand has no moving joint. For per-phase breakdowns.
  std::array<std::vector<double>, 2> frame_error_deg;
};

// Compares `output` (the synthesized finger rotations of each hand, same layout as
// finger_rotations(captured, rig)) with the captured motion. seams[side]: frames at which a new
// piece of output begins (the step from frame - 1 to frame crosses it). Fingertip positions chain
// the rotations from the captured wrist pose with the captured translations (the body is the
// captured one in every output). kInvalidInput if the layouts disagree, there are fewer than two
// frames, no finger joint moves, or a value is not finite.
Result<FingerMetrics> compare_finger_rotations(const Motion& captured, const HandRig& rig,
                                               const std::array<HandRotations, 2>& output,
                                               const std::array<std::vector<int>, 2>& seams,
                                               const FingerMetricOptions& options = {});

// Per-phase accuracy: the mean of frame_error_deg over the frames of the query segments of each
// phase (both hands).
struct PhaseError {
  int segments = 0;
  int frames = 0;
  double error_mean_deg = 0;
};

// One setting of the synthesis sweep: a name ("anchor 0.6, match speed 1.0") and its options.
struct SynthesisSetting {
  std::string name;
  SynthesisOptions synthesis;
};

// The grid of `--sweep` around `base` (its transition weight, blend and time warp kept): anchor
// weights {0, 0.3, 0.5, 0.6, 0.7, 0.8, 1} x (motion gains {0, 1, 1.3} and match speeds
// {0.9, 1.0, 1.2}): 42 settings.
std::vector<SynthesisSetting> synthesis_sweep(const SynthesisOptions& base);

struct FingerEvaluationOptions {
  double store_fraction = 0.7;
  int k = 5;  // candidates per query segment (method, jorg2012)
  // Every method's synthesis (the default: the recommended one);
  // "finger-motion" turns re-centring off (anchor_weight 0, match_speed 0, motion_gain 1,
  // pose_average 1), the configuration measured before it.
  SynthesisOptions synthesis;
  // The training settings every variant starts from (seeds set from `seed`): the finger-motion
  // preset is applied to it for the default, finger-motion and Euclidean variants, and
  // finger-neighbours for that one (model_spec.h).
  ModelSpec spec;
  FingerTripletOptions finger;
  // Method variants: keep only candidates of the query segment's own hand (the index holds both
  // hands; the other hand's segments are mirrored by synthesis). The search asks for enough
  // neighbours to keep k.
  bool same_hand = false;
  int knn_k = 10;  // frame-knn: neighbours averaged per frame
  std::uint64_t seed = 1;
  // Which to run, by name (finger_evaluation_methods()); empty: all that apply ("transfer" needs
  // a labelled store).
  std::vector<std::string> methods;
  FingerMetricOptions metrics;
  // false: evaluate_fingers refuses a store holding a take, other than this split's own store
  // part, that was imported from the same source path (another split, or the whole file): it may
  // hold the held-out frames (issue 16). true: the caller says such takes are other data; the
  // report names them in its notes. A take with the evaluated take's own bytes is refused either
  // way.
  bool allow_other_takes = false;
  // Synthesis settings to run on the default model's retrieval besides the methods (error against
  // liveliness: the trade-off map of issue 13); empty: none.
  std::vector<SynthesisSetting> sweep;

  // kInvalidInput naming the first option out of range: store_fraction inside (0, 1), k and
  // knn_k at least 1, a known method name, and the synthesis and the spec as their validate()
  // says.
  Status validate() const;
};

// "default" (what `motiondb query` does with no options on an unlabelled store: the finger-motion
// model, recommended synthesis), "finger-neighbours", "finger-motion", "transfer", "euclidean"
// (methods), "mean-pose", "random-segment", "jorg2012", "frame-knn" (baselines).
const std::vector<std::string>& finger_evaluation_methods();

struct FingerMethodResult {
  std::string name;
  std::string kind;         // "method" or "baseline"
  std::string description;  // one line
  std::string spec;         // ModelSpec::to_string() where a model is used, else ""
  FingerMetrics metrics;
  std::map<Phase, PhaseError> per_phase;  // by the query segment's phase
  int query_segments = 0;
  double seconds = 0;  // training + search + synthesis
};

struct FingerEvaluationReport {
  std::string take;  // name of the take
  std::string source;
  int frames = 0;
  int split_frame = 0;
  double store_fraction = 0;
  double frame_time = 0;
  std::int64_t store_take_id = 0;
  std::int64_t store_segments = 0;  // five-phase segments in the store
  int query_segments = 0;           // five-phase segments of the held-out part, both hands
  std::string dataset_sha256;       // the take's bytes' hash + the split + segmentation settings
  std::optional<std::string> labelled_store;  // where the transfer's model came from
  FingerEvaluationOptions options;
  std::vector<FingerMethodResult> results;
  // One per options.sweep setting (kind "setting", name = the setting's): the default model's
  // candidates synthesized with that setting.
  std::vector<FingerMethodResult> sweep;
  // Methods skipped and why; the store's other takes (every method searches them too).
  std::vector<std::string> notes;
};

// Runs the protocol. The store part of `take` is imported into `store` (segmented with the
// store's settings, or the defaults) unless the store already holds this split of this take
// (same source_sha256 and split); the store's other takes, if any, are part of the store as well
// and are named in the notes. Refused with kInvalidInput, before anything is written, when the
// store holds the held-out frames or may: a take with the bytes of `take` (sha256 ==
// source_sha256), or, unless options.allow_other_takes, a take imported from the same source path
// (another split of the take, or the whole file) other than this split's store part.
// `labelled` (optional) provides the model of the "transfer" variant (its newest). take_name,
// source and source_sha256 (64 hex digits of the file's bytes) name the take. Models trained here
// are kept in memory only. kInvalidInput for bad options, a take without moving fingers or an
// unknown method name; errors of the store, training and synthesis are passed on.
Result<FingerEvaluationReport> evaluate_fingers(Store& store, const Motion& take,
                                                const std::string& take_name,
                                                const std::string& source,
                                                const std::string& source_sha256,
                                                const FingerEvaluationOptions& options,
                                                const Store* labelled = nullptr);

// The whole-take protocol (issue 13 item 5): `take` (a real finger take that is not in the store)
// queried whole, with its body only, against the store as it is (other takes, of any rig); the
// same methods, measures and report as evaluate_fingers, with split_frame and store_fraction 0
// and no store part (store_take_id 0). Refused, before anything is read, like evaluate_fingers:
// a store take with the bytes of `take`, or (unless options.allow_other_takes) one imported from
// the same path; kInvalidInput for a store without segments. Writes nothing to the store.
Result<FingerEvaluationReport> evaluate_finger_take(Store& store, const Motion& take,
                                                    const std::string& take_name,
                                                    const std::string& source,
                                                    const std::string& source_sha256,
                                                    const FingerEvaluationOptions& options,
                                                    const Store* labelled = nullptr);

// Several whole takes: one report per query take and, per method, the total over them.
struct FingerTakesReport {
  std::string protocol;  // "fingers-query-takes" or "fingers-loto"
  std::vector<FingerEvaluationReport> takes;
  std::vector<FingerMethodResult> total;  // finger_totals(takes)
};

// Per method (those every take reports, in the first take's order), the takes pooled: frames,
// segments, seams and seconds summed; the mean angle and fingertip errors, Hellinger distances
// and jerk ratio weighted by frames x moving joints; liveliness = pooled output speed / pooled
// captured speed (each weighted by steps x moving joints); the largest steps the largest of any
// take; per-phase errors weighted by frames. Percentiles do not pool: NaN (null in JSON).
std::vector<FingerMethodResult> finger_totals(const std::vector<FingerEvaluationReport>& takes);

// Leave one take out over a store of finger takes (`motiondb evaluate-fingers --loto`): each take
// with moving fingers in turn is queried whole (evaluate_finger_take) against a scratch store, in
// `scratch_dir`, that holds the store's other takes (re-imported and segmented with the store's
// settings; takes with the same bytes or source path as the held-out one are left out too) and
// is deleted afterwards. `progress` (optional) hears "take i/n: name". The store is only read.
// kInvalidInput when fewer than two takes have moving fingers.
Result<FingerTakesReport> evaluate_fingers_loto(
    const Store& store, const FingerEvaluationOptions& options,
    const std::filesystem::path& scratch_dir, const Store* labelled = nullptr,
    const std::function<void(const std::string&)>& progress = {});

std::string finger_takes_text(const FingerTakesReport& report);
// {"protocol": ..., "takes": [finger_report_json of each], "total": [finger_method_json of each]}
std::string finger_takes_json(const FingerTakesReport& report);

// Text tables (one row per method; per-phase errors) and JSON (doc/finger_evaluation.md).
std::string finger_report_text(const FingerEvaluationReport& report);
std::string finger_report_json(const FingerEvaluationReport& report);
// Error against liveliness as an SVG: every result and sweep setting a dot (class = its kind, a
// <title> with the numbers), the mean pose and the captured motion as black squares, the target
// band (liveliness 0.8-1.25, error at most the mean pose's) shaded, and the Pareto front of the
// methods, baselines and settings (the bounds use the capture, so not them) (points
// that no other point beats on both error and distance of liveliness from 1) as a dashed line.
std::string finger_tradeoff_svg(const FingerEvaluationReport& report);
// The indices of the Pareto front of (liveliness, error) points, by ascending liveliness: a point
// is on it when no other has an error and a |liveliness - 1| both at most its own, one smaller.
std::vector<int> pareto_front(const std::vector<std::pair<double, double>>& liveliness_error);

// The JSON of one method (an element of "results" and the evaluation row's result_json).
std::string finger_method_json(const FingerMethodResult& result);
// One evaluation row per method: protocol "fingers", configuration = method name, segments =
// query segments, accuracy and take_vote_accuracy NULL, result_json = finger_method_json.
std::vector<EvaluationRecord> finger_evaluation_records(const FingerEvaluationReport& report);

}  // namespace motiondb

#endif  // MOTIONDB_FINGER_EVALUATION_H_
