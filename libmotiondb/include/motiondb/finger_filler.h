// The front door for programs: fingers for body-only motion from an indexed store, in two calls.
//
//   FingerFiller::open(store)  opens the store read-only and loads its model, its per-phase
//                              indices and its segmentation settings, once;
//   filler.fill(body)          segments the body motion, ranks the store's finger segments for
//                              each query segment, aligns its gesture instances with the store's,
//                              plans the fingers (finger_plan.h) and synthesizes them (`query`
//                              stops after the ranking and returns it with the gesture vote).
//
// fill() is exactly what `motiondb query --synthesize` writes: the CLI and query_batch (query.h)
// are built on this class, so the default pipeline lives here once. doc/api.md is the user guide.
//
// Threading: a FingerFiller is safe to use from several threads at once. The model and indices are
// shared read-only; each call borrows one of the filler's workers (a read-only SQLite connection
// with a bounded cache of the store takes it reads; another is opened when all are busy). The
// filler must outlive every call on it; moving it while calls run is not allowed.
#ifndef MOTIONDB_FINGER_FILLER_H_
#define MOTIONDB_FINGER_FILLER_H_

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "motiondb/error.h"
#include "motiondb/finger_plan.h"
#include "motiondb/hand_rig.h"
#include "motiondb/motion.h"
#include "motiondb/query.h"
#include "motiondb/synthesis.h"

namespace motiondb {

struct FillerOptions {
  // k = 5 matches per segment, both hands, the model's hand matching, whole-gesture matching as
  // InstanceMatchOptions says.
  QueryOptions query;
  // How the matches become what synthesis plays (finger_plan.h): whole gestures along their
  // alignments where the store's calibration trusts them, rests at their own speed, the rest by
  // segments.
  FingerPlanOptions plan;
  SynthesisOptions synthesis;  // the recommended synthesis (SynthesisOptions{})
  // Where the index files are (IndexLoadRequest::index_dir, `motiondb query --index DIR`); empty:
  // the paths the store records.
  std::filesystem::path index_dir;
};

// A body motion with its synthesized fingers.
struct FilledMotion {
  Motion motion;                 // the body's channels bit for bit, plus finger channels
  HandRig rig;                   // rig of `motion` (attached finger chains included)
  std::size_t source_takes = 0;  // store takes the fingers came from
};

class FingerFiller {
 public:
  // Opens the store at `store` read-only and loads its model and indices (load_store_indices: the
  // newest model that has indices, from options.index_dir if given) and the model's instance
  // calibration (computed here, at the cost of up to 64 queries, when `motiondb index` did not
  // record one). Fails with the store's error
  // (kNotFound for a missing file), kNotFound or kStale naming `motiondb index` when there are no
  // usable indices, and kInvalidInput for options out of range (QueryOptions::k < 1,
  // check_finger_plan_options, SynthesisOptions::validate).
  static Result<FingerFiller> open(const std::filesystem::path& store,
                                   const FillerOptions& options = {});

  FingerFiller(FingerFiller&& other) noexcept;
  FingerFiller& operator=(FingerFiller&& other) noexcept;
  FingerFiller(const FingerFiller&) = delete;
  FingerFiller& operator=(const FingerFiller&) = delete;
  ~FingerFiller();

  // The ranked finger segments of each query segment and the gesture vote (query_motion with the
  // store's segmentation settings). The rig is found in body.skeleton (query_rig) unless given.
  Result<QueryResult> query(const Motion& body) const;
  Result<QueryResult> query(const Motion& body, const HandRig& rig) const;

  // query() then synthesize(): the body with fingers.
  Result<Motion> fill(const Motion& body) const;
  // Fingers for `body` from matches a query() of it returned, for callers that use both (the CLI
  // prints the matches and writes the motion).
  Result<FilledMotion> synthesize(const Motion& body, const HandRig& rig,
                                  const QueryResult& matches) const;

  // The model that answers, and LoadedIndices::note (non-empty when an older model answers
  // because the newest has no indices).
  std::int64_t model_id() const;
  const std::string& note() const;
  const InstanceCalibration& calibration() const;
  const FillerOptions& options() const;

 private:
  struct State;
  explicit FingerFiller(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace motiondb

#endif  // MOTIONDB_FINGER_FILLER_H_
