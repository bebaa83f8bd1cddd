// New body motion against a store: segments the query's hands (with the store's own segmentation
// settings), computes the 69 features, applies the stored model, and searches the index of each
// segment's phase for the top-k finger segments. Ranked by (distance, segment id).
#ifndef MOTIONDB_QUERY_H_
#define MOTIONDB_QUERY_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/indexing.h"
#include "motiondb/instance_matching.h"
#include "motiondb/motion.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"
#include "motiondb/synthesis.h"

namespace motiondb {

struct QueryOptions {
  int k = 5;
  std::optional<Side> hand;  // none: both hands the query rig has
  // true: rank every point of the phase's index by brute force (what an exact scan returns),
  // whatever the index's algorithm.
  bool exact = false;
  // Which store segments may match a query segment of one hand: kModel follows the model
  // (ModelSpec::same_hand: same hand only when its metric learned same-hand comparisons), kSame
  // and kAny force it.
  enum class HandMatch { kModel, kSame, kAny };
  HandMatch hand_match = HandMatch::kModel;
  // Whole-gesture matching of the query's instances against the store's (instance_matching.h).
  InstanceMatchOptions instances;
  // Set: no segment of this store take matches (a take of the store queried against the others,
  // as calibrate_instances does).
  std::optional<std::int64_t> exclude_take;
};

struct QueryMatch {
  int rank = 0;  // 1-based
  double distance = 0;
  std::int64_t segment_id = 0;
  std::int64_t take_id = 0;
  std::string take;
  std::optional<std::string> gesture;
  Phase phase = Phase::kP1;
  Side hand = Side::kRight;
  int first_frame = 0;
  int last_frame = 0;
};

struct QuerySegment {
  Segment segment;  // in the query's frames
  std::vector<QueryMatch> matches;
  // Why there are no matches (e.g. the model has no index for this phase); empty otherwise.
  std::string note;
};

struct QueryResult {
  std::vector<QuerySegment> segments;  // left hand first, then right, each in frame order
  // The query's gesture instances with their store matches (QueryOptions::instances), in frame
  // order; empty when whole-gesture matching is off.
  std::vector<QueryInstance> instances;
  // The gesture of the query: by its instances' best matches (instance_gesture_vote) where one is
  // labelled, else segment_vote; none if unlabelled.
  std::optional<std::string> gesture_vote;
  // The gesture most of the segments' best matches carry (ties: alphabetical).
  std::optional<std::string> segment_vote;
  std::string segmentation_settings;
  // What the answer leaves out, from LoadedIndices::note: takes of the store not in the index, an
  // older model answering; empty when nothing.
  std::string note;
};

Result<QueryResult> query_motion(const Store& store, const LoadedIndices& indices,
                                 const Motion& query, const HandRig& rig,
                                 const QueryOptions& options);
// The same with the store's segmentation settings already read (store_segmentation_options): a
// batch reads them once, not once per input (Store::segmentation_settings counts every segment).
Result<QueryResult> query_motion(const Store& store, const LoadedIndices& indices,
                                 const Motion& query, const HandRig& rig,
                                 const QueryOptions& options,
                                 const SegmentationOptions& segmentation);
// The same, loading the store takes whole-gesture matching aligns against through `cache` (kept
// by the caller across queries, e.g. one per batch worker).
Result<QueryResult> query_motion(const Store& store, const LoadedIndices& indices,
                                 const Motion& query, const HandRig& rig,
                                 const QueryOptions& options,
                                 const SegmentationOptions& segmentation, TakeCache* cache);

// The hand rig a query finds in `skeleton` (find_hand_rig with `overrides`); kInvalidInput naming
// `where` when it has no arm (shoulder, elbow, wrist) on either side, as a query then has nothing
// to match.
Result<HandRig> query_rig(const Skeleton& skeleton, std::string_view where,
                          const RigOverrides& overrides = {});

// The store's own leave-one-take-out instance costs (InstanceCalibration): up to `max_takes`
// takes of the store, evenly spread over its take ids, are queried body-only against the others
// (QueryOptions::exclude_take, whole-gesture matching on, every aligned proposal kept), and each of
// their instances keeps the cost of its best repeat: for a labelled take the best match of its own
// gesture (none when no other take holds it), for an unlabelled take its best match. Through
// `cache`. No median for a store without two takes or without repeats (a library of one capture
// per gesture): its fingers then come from segments.
Result<InstanceCalibration> calibrate_instances(const Store& store, const LoadedIndices& indices,
                                                const QueryOptions& options, TakeCache* cache,
                                                int max_takes = 64);
// calibrate_instances with the default QueryOptions, recorded as the model's calibration
// (Store::put_instance_calibration), which FingerFiller reads; `motiondb index` runs it after the
// indices are built.
Result<InstanceCalibration> record_instance_calibration(Store& store, const LoadedIndices& indices);

// The segmentation the store's segments were made with (its most used settings), which a query
// must segment with; the defaults for a store without segments.
Result<SegmentationOptions> store_segmentation_options(const Store& store);

// The matches of a query as synthesize_fingers() takes them: per query hand (index = Side), every
// segment that has matches, with its matches as candidates in rank order.
std::array<std::vector<QuerySegmentMatches>, 2> finger_candidates(const QueryResult& result);

// Brute-force top-k over an index's points, ranked by (distance, segment id): the reference an
// exact search must equal.
std::vector<Neighbour> brute_force_search(const PhaseIndex& index,
                                          const Eigen::Ref<const Eigen::RowVectorXf>& query, int k);

// ---------------------------------------------------------------------------------------------
// Batches: many body-only takes against one store, the model and indices loaded once.

// Where a batch writes each input's synthesized BVH: `out_dir`/<input's stem>.bvh. kInvalidInput
// if two inputs share a stem (their outputs would collide) or an output would be one of the
// inputs (never overwritten, whatever `force` says elsewhere).
Result<std::vector<std::filesystem::path>> batch_output_paths(
    const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& out_dir);

struct BatchQueryRequest {
  std::filesystem::path db;  // the store (opened read-only)
  // The folder holding the index files (IndexLoadRequest::index_dir); empty: the store's own paths.
  std::filesystem::path index_dir;
  std::vector<std::filesystem::path> inputs;  // .bvh, or .amc read with `skeleton`
  std::filesystem::path skeleton;             // the ASF of .amc inputs
  RigOverrides rig_overrides;                 // joint roles for rigs find_hand_rig misreads
  QueryOptions query;
  // Per input, where to write its body with synthesized fingers (empty: no file); empty vector:
  // none at all. Written through a private temporary file and a rename (file_io.h). Private
  // temporaries of these outputs whose writer has exited (a killed batch's) are removed first.
  std::vector<std::filesystem::path> outputs;
  bool force = false;  // replace existing outputs (otherwise that input fails, untouched)
  int threads = 1;     // inputs run in parallel on this many threads, one shared index set
};

struct BatchItem {
  std::size_t input = 0;  // position in BatchQueryRequest::inputs
  std::filesystem::path path;
  std::optional<Error> error;    // why this input failed; the others still run
  QueryResult result;            // when !error
  double frame_time = 0;         // of the input motion
  std::filesystem::path output;  // the BVH written (empty: none)
  int output_joints = 0;         // of the written motion (fingers included)
  int output_frames = 0;
  std::size_t source_takes = 0;  // store takes the fingers came from
};

struct BatchProgress {
  std::size_t done = 0;
  std::size_t failed = 0;
  std::size_t total = 0;
  std::int64_t segments = 0;  // query segments answered so far
  double seconds = 0;         // since the indices were loaded
};

struct BatchSummary {
  std::int64_t model_id = 0;
  // LoadedIndices::note: takes not in the index, which model answers when the newest has none
  std::string note;
  std::size_t done = 0;
  std::size_t failed = 0;
  std::int64_t segments = 0;
  double load_seconds = 0;   // opening the store and loading the model and indices
  double query_seconds = 0;  // the inputs
};

// Opens the store read-only (one connection per thread), loads the model and its indices once
// (load_store_indices), then for each input: reads it (BVH, or AMC with the skeleton), finds its
// hand rig, queries it (query_motion) and, when it has an output, synthesizes its fingers
// (synthesize_fingers) and writes the BVH. `on_item` is called once per input, in input order,
// under a lock (from any worker thread; never two at once); `on_progress` after each input,
// under the same lock. An input that fails (unreadable, no arm, an existing output without
// `force`, ...) is reported in its BatchItem and the others go on. The Result fails only when
// nothing can run: the store or its indices do not open, or the request is malformed.
Result<BatchSummary> query_batch(const BatchQueryRequest& request,
                                 const std::function<void(const BatchItem&)>& on_item,
                                 const std::function<void(const BatchProgress&)>& on_progress = {});

// `motiondb query --format json`: one query's matches as one line of JSON, no newline:
// {"frame_time", "segments": [{"hand", "phase", "first_frame", "last_frame", "matches": [{"rank",
// "distance", "segment_id", "take", "take_id", "gesture", "phase", "hand", "first_frame",
// "last_frame"}], and "note" where there is one}], "gesture_vote", and "note" where the result
// has one (QueryResult::note)}; frame_time is the query motion's. Strings are valid UTF-8; numbers
// as doc/evaluation.md ("JSON") spells them.
std::string query_result_json(const QueryResult& result, double frame_time);

// `motiondb query --format jsonl`: one batch item as one line of JSON, no newline: {"input",
// "error"} for an input that failed, else {"input", "output" (null: none written), then the
// members of query_result_json}.
std::string batch_item_json(const BatchItem& item);

}  // namespace motiondb

#endif  // MOTIONDB_QUERY_H_
