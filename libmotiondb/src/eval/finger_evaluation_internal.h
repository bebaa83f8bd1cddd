// Private to libmotiondb: what the finger-accuracy protocol's files share (doc/
// finger_evaluation.md). finger_evaluation_metrics.cc compares rotations (the metrics);
// finger_evaluation_methods.cc holds the method table and every method and baseline;
// finger_evaluation.cc prepares the split and the store and runs the table;
// finger_evaluation_report.cc writes the text and JSON reports.
#ifndef MOTIONDB_SRC_FINGER_EVALUATION_INTERNAL_H_
#define MOTIONDB_SRC_FINGER_EVALUATION_INTERNAL_H_

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/eval/finger_evaluation.h"
#include "motiondb/query.h"

namespace motiondb::finger_evaluation_internal {

constexpr const char* kWhere = "evaluate-fingers";

inline Error invalid(const std::string& what) {
  return Error(ErrorCode::kInvalidInput, kWhere, what);
}

// Whether two paths name the same file once normalized ("a/./b" and "a/b").
bool same_path(const std::string& a, const std::string& b);

// Joints of one hand's finger chains whose rotation channels span more than `threshold` in the
// motion; returned as positions k in rig.arm(side).finger_joints().
std::vector<int> moving_slots(const Motion& motion, const HandRig& rig, Side side,
                              double threshold);

// The mean geodesic angle, in degrees, of `rotations` ([frame][slot] over one segment that starts
// at `first_frame`) from `captured` ([frame][slot] over the whole motion), over the `moving` slots.
double segment_finger_error(const HandRotations& rotations, const HandRotations& captured,
                            int first_frame, const std::vector<int>& moving);

// Mean error per phase of the query's five-phase segments (`query_five`, both hands).
std::map<Phase, PhaseError> per_phase_errors(const std::vector<Segment>& query_five,
                                             const FingerMetrics& metrics);

// Everything the methods share.
struct Context {
  Store* store = nullptr;
  const FingerEvaluationOptions* options = nullptr;
  HandRig rig;
  Motion captured;    // the held-out part, fingers as captured
  Motion query_body;  // the held-out part with finger rotation channels zeroed
  SkeletonId skeleton_id = 0;
  SegmentationOptions segmentation;
  std::vector<DescribedSegment> query_described;  // both schemes
  std::vector<Segment> query_five;                // five-phase, left then right, frame order
  std::map<TakeId, StoredTake> takes;             // source cache
  SynthesisOptions synthesis;                     // of the method being run
  const Store* labelled = nullptr;                // the transfer's store, if given
  std::optional<std::int64_t> labelled_model;     // its newest model
  std::vector<std::string>* notes = nullptr;      // the report's notes
  // The default's model (train_finger_motion, not euclidean) and its in-memory indices, trained
  // on first use: every row and setting that retrieves with it shares the one training.
  std::optional<LoadedIndices> default_indices;

  Result<const StoredTake*> take(TakeId id);
  Result<const LoadedIndices*> default_retrieval();
};

using HandMatches = std::array<std::vector<QuerySegmentMatches>, 2>;

// A method's fingers for the held-out part and the seams between its pieces.
struct Output {
  std::array<HandRotations, 2> rotations;
  std::array<std::vector<int>, 2> seams;
};

// One row of the method table. `run` may rewrite result->description and sets result->spec where
// a model is used; it returns no output when the method does not apply (with a note saying why).
struct FingerMethod {
  std::string name;
  std::string kind;  // "method", "bound" or "baseline"
  std::string description;
  Result<std::optional<Output>> (*run)(Context& ctx, FingerMethodResult* result);
};

// Every method and baseline, in the order they are run and reported.
const std::vector<FingerMethod>& finger_method_table();

// The model an unlabelled store trains (`motiondb index`): finger-motion triplets; or, for
// `euclidean`, the same features with equal weights and no RBM.
Result<Model> train_finger_motion(const Store& store, const FingerEvaluationOptions& options,
                                  bool euclidean);

// Exact in-memory indices of the store's five-phase segments under `model` (what `motiondb
// query --exact` searches for that model; nothing on disk changes).
Result<LoadedIndices> in_memory_indices(const Store& store, Model model);

// The top-k candidates of every segment of `body` (both hands; `same_hand`: only candidates of
// the segment's own hand).
Result<HandMatches> retrieve_from(const Store& store, const LoadedIndices& indices,
                                  const Motion& body, const HandRig& rig, int k, bool same_hand);

// The top-k candidates of every query segment under `model` (exact search of in-memory indices),
// or in indices already built.
Result<HandMatches> retrieve(Context& ctx, const Model& model);
Result<HandMatches> retrieve(Context& ctx, const LoadedIndices& indices);

// The finger-error re-ranker's method row (finger_evaluation_rerank.cc).
Result<std::optional<Output>> run_finger_rerank(Context& ctx, FingerMethodResult* result);

// Synthesis over per-hand candidate lists, as `motiondb query --synthesize` does it.
Result<Output> synthesize(Context& ctx, const HandMatches& matches);

}  // namespace motiondb::finger_evaluation_internal

#endif  // MOTIONDB_SRC_FINGER_EVALUATION_INTERNAL_H_
