// The store: one SQLite file holding everything the pipeline learns from — import sessions,
// skeletons (joints, offsets, channel layouts, rig roles), takes and their channel matrices — so
// that later stages never need the source files again. Segments, features and models are added by
// later schema migrations (schemas/0002_....sql) with their own typed reads and writes here.
//
// Only store*.cc know SQL; this header shows typed rows. The schema (doc/schema.md) is applied as
// numbered migrations by Store::open, which refuses a store written by a newer motiondb, a file
// that is not a motiondb store, and a store whose tables do not match its recorded version.
//
// Writes of one logical object (a skeleton with its joints, a take with its channels) are atomic
// on their own; group several in a Transaction (begin() ... commit()) to make them all-or-nothing.
// A Store is one SQLite connection: use it from one thread at a time. Several processes may open
// the same file; writers wait up to StoreOptions::busy_timeout_ms for each other.
#ifndef MOTIONDB_STORE_H_
#define MOTIONDB_STORE_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/features.h"
#include "motiondb/gesture_instance.h"
#include "motiondb/hand_rig.h"
#include "motiondb/model.h"
#include "motiondb/motion.h"

namespace motiondb {

using SessionId = std::int64_t;
using SkeletonId = std::int64_t;
using TakeId = std::int64_t;

// PRAGMA application_id of every motiondb store ("MDB1" as a big-endian 32-bit integer).
constexpr std::int32_t kStoreApplicationId = 0x4d444231;

struct StoreOptions {
  bool create_if_missing = true;  // false: a missing file is kNotFound
  bool read_only = false;         // true: no writes; a store needing migration is refused (kStale)
  int busy_timeout_ms = 5000;     // how long a write waits for another process's lock

  // An existing store (kNotFound if the file is missing), read-write or read-only.
  static StoreOptions existing() {
    StoreOptions options;
    options.create_if_missing = false;
    return options;
  }
  static StoreOptions existing_read_only() {
    StoreOptions options = existing();
    options.read_only = true;
    return options;
  }
};

// One row of `take`.
struct TakeRecord {
  TakeId id = 0;
  SessionId session_id = 0;
  std::string source_path;                     // absolute path of the file the take came from
  std::string name;                            // file stem
  std::string sha256;                          // 64 hex digits of the file's bytes
  std::string format;                          // "bvh" or "amc"
  std::optional<std::string> skeleton_source;  // AMC: path of the ASF file; BVH: none
  double frame_time = 0.0;                     // seconds
  std::int64_t frame_count = 0;
  std::optional<std::string> gesture;  // label, or none
  bool has_fingers = false;            // finger joints exist and move in this take
  SkeletonId skeleton_id = 0;
};

// What insert_take needs besides the motion: provenance and labels of the new row.
struct NewTake {
  std::string source_path;
  std::string name;
  std::string sha256;  // 64 hex digits
  std::string format;  // "bvh" or "amc"
  std::optional<std::string> skeleton_source;
  std::optional<std::string> gesture;  // must not be empty when present
  bool has_fingers = false;
};

// A skeleton as stored: the structure, the rig rebuilt from the joints' roles, and its identity.
struct StoredSkeleton {
  SkeletonId id = 0;
  Skeleton skeleton;
  std::vector<std::string> roles;  // per joint, "" where none (HandRig::role spelling)
  HandRig rig;                     // rebuilt from roles
  bool has_fingers = false;
  std::string sha256;  // structure hash, see skeleton_sha256()
};

// A take with everything later stages need: its row, its motion and its skeleton's rig.
struct StoredTake {
  TakeRecord record;
  Motion motion;
  HandRig rig;
};

// What `motiondb info` prints.
struct StoreSummary {
  struct FormatCount {
    std::string format;
    std::int64_t takes = 0;
    std::int64_t frames = 0;
    double seconds = 0.0;
  };
  struct SkeletonInfo {
    SkeletonId id = 0;
    std::string name;
    int joint_count = 0;
    int channel_count = 0;
    double metres_per_unit = 0.0;
    bool has_fingers = false;
    std::int64_t takes = 0;
    std::vector<std::string> joint_names;  // per joint
    HandRig rig;                           // rebuilt from the stored roles
  };
  struct GestureCount {
    std::string gesture;
    std::int64_t takes = 0;
    std::int64_t frames = 0;
    double seconds = 0.0;
  };
  int schema_version = 0;
  std::int64_t sessions = 0;
  std::int64_t takes = 0;
  std::int64_t takes_with_fingers = 0;
  std::vector<FormatCount> formats;     // by format name
  std::vector<SkeletonInfo> skeletons;  // by id
  std::vector<GestureCount> gestures;   // by label
  std::int64_t unlabelled_takes = 0;
};

// One row of `segment` with its features.
struct SegmentRecord {
  std::int64_t id = 0;
  TakeId take_id = 0;
  std::string take_name;
  std::int64_t params_id = 0;
  Scheme scheme = Scheme::kFivePhase;
  int ordinal = 0;
  Segment segment;  // hand, phase, frames, d/u end values
  std::optional<std::string> gesture;
  FeatureVector features;
  // The context and wrist_pose families (segment_extra_features); none for a segment stored before
  // schema 4 and not re-segmented since.
  std::optional<ExtraFeatureVector> extra;
};

// One row of gesture_instance.
struct InstanceRecord {
  std::int64_t id = 0;
  TakeId take_id = 0;
  std::string take_name;
  std::int64_t params_id = 0;
  GestureInstance instance;
  std::optional<std::string> gesture;
};

// What a typical whole-gesture alignment cost is in this store under one model (the
// instance_calibration table, schema 8; calibrate_instances in query.h): the median, over store
// instances, of the cost of their best repeat among the other takes' instances (of the same
// gesture where the takes are labelled). Whole-gesture matches are
// judged against it (finger_plan.h): a store whose gestures repeat has low costs between repeats;
// a single conversational take has none to compare.
struct InstanceCalibration {
  int takes_queried = 0;
  int instances = 0;                  // store instances that found a match
  std::optional<double> median_cost;  // none exactly when instances == 0
};

// Where a model came from (the model table's provenance columns).
struct ModelProvenance {
  std::string source = "labels";  // "labels", "finger_motion" or "transferred"
  std::optional<std::string> source_store;
  std::optional<std::int64_t> segmentation_params_id;
  std::int64_t training_segments = 0;
  std::string training_set_sha256;  // TrainingSet::sha256()
};

// One row of `model`, without the blobs.
struct ModelRecord {
  std::int64_t id = 0;
  std::string created_at;
  ModelProvenance provenance;
  std::string spec;
  std::optional<std::string> rbm_sha256;
  // SHA-256 of each phase's serialized metric, by phase.
  std::map<Phase, std::string> metric_sha256;
};

// One row of `phase_index`.
struct PhaseIndexRecord {
  std::int64_t model_id = 0;
  Phase phase = Phase::kP1;
  // The .mdbidx file. The row records it relative to the store's index folder
  // (store_index_folder); list_phase_indices gives it resolved against that folder (relative to
  // the working directory when the store's path is), replace_phase_indices takes any path.
  std::string header_path;
  std::int64_t points = 0;
  int dimension = 0;
  std::string algorithm;
  std::string header_sha256;
};

// One row of `evaluation`.
struct EvaluationRecord {
  std::string protocol;
  std::string configuration;
  std::string spec;
  std::string dataset_sha256;
  std::int64_t segments = 0;
  std::optional<double> accuracy;
  std::optional<double> take_vote_accuracy;
  std::string result_json;
  std::optional<std::int64_t> model_id;
};

// Raw facts about rows, for `motiondb verify` (the Store::inspect_* functions): read straight from
// the tables, without the typed reads' checks, so that a damaged row can be named by table and id.
struct ForeignKeyViolation {
  std::string table;       // the referring table
  std::int64_t rowid = 0;  // its row
  std::string parent;      // the table the missing row belongs to
};
struct TakeFrames {
  TakeId take = 0;
  std::string name;
  std::int64_t frame_count = 0;
};
struct TakeChannelsSize {
  TakeId take = 0;
  std::int64_t frame_count = 0;
  std::optional<std::int64_t> channel_count;  // none: the take's skeleton row is missing
  std::optional<std::int64_t> blob_bytes;     // none: the take has no take_channels row
};
struct SegmentSpan {
  std::int64_t segment_id = 0;
  TakeId take = 0;
  std::string scheme;  // as stored: "five_phase", "two_phase"
  std::string hand;    // as stored: "left", "right"
  std::int64_t first_frame = 0, last_frame = 0;
};

class Transaction;
namespace internal {
struct StoreConnection;  // the SQLite connection behind a Store, private to libmotiondb
}  // namespace internal

class Store {
 public:
  // Opens (creating it if allowed) and migrates the store at path. Sets foreign keys on, WAL
  // journal, synchronous=NORMAL and the busy timeout. Fails with kUnsupported for a store newer
  // than this library, kCorrupt for a file that is not a motiondb store or whose tables do not
  // match its version, kNotFound for a missing file when !create_if_missing; each message names
  // the file.
  static Result<Store> open(const std::filesystem::path& path, const StoreOptions& options = {});

  Store(Store&& other) noexcept;
  Store& operator=(Store&& other) noexcept;
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;
  ~Store();

  // The schema version this library writes (= the number of embedded migrations).
  static int library_schema_version();
  // PRAGMA user_version of this store (after migration: library_schema_version()).
  int schema_version() const;
  const std::filesystem::path& path() const;

  // BEGIN IMMEDIATE: takes the write lock now, waiting up to busy_timeout_ms.
  Result<Transaction> begin();
  bool in_transaction() const;

  // A new import_session row (started now, UTC; tool_version = this library's version).
  Result<SessionId> insert_import_session(std::string_view command_line);

  // The id of the skeleton with this structure and rig, inserting it (with its joints) if the store
  // has none yet. Fails with kInvalidInput if skeleton.validate() fails.
  Result<SkeletonId> insert_skeleton(const Skeleton& skeleton, const HandRig& rig);
  // Inserts a take row and its channel matrix. motion.skeleton must have the stored skeleton's
  // channel count; take.sha256 must be new (kInvalidInput names the existing take otherwise).
  Result<TakeId> insert_take(SessionId session, const NewTake& take, SkeletonId skeleton,
                             const Motion& motion);
  // Deletes a take with its channels and every row that references it (ON DELETE CASCADE in later
  // tables), and its skeleton if no other take uses it. kNotFound if there is no such take.
  Status delete_take(TakeId take);

  Result<std::optional<TakeId>> find_take_by_sha256(std::string_view sha256_hex) const;
  // kNotFound if there is no such take.
  Result<TakeRecord> get_take(TakeId take) const;
  // Every take, by id.
  Result<std::vector<TakeRecord>> list_takes() const;

  // The skeleton row with its joints, checked with Skeleton::validate (kCorrupt on failure).
  Result<StoredSkeleton> load_skeleton(SkeletonId skeleton) const;
  // The take's motion exactly as inserted: skeleton, frame time and every channel value.
  Result<Motion> load_motion(TakeId take) const;
  // load_motion plus the take row and the skeleton's rig.
  Result<StoredTake> load_take(TakeId take) const;

  Result<StoreSummary> summary() const;

  // A canonical text dump of the store: user_version, application_id, the schema, and every row of
  // every table in a fixed order (blobs as length + SHA-256). Equal dumps mean equal content; tests
  // use it to show that a failed operation changed nothing.
  Result<std::string> dump() const;

  // --- Segments and features (schema 2; store_segments.cc) ---------------------------------
  // The id of the segmentation_params row with these settings (SegmentationOptions::to_string()),
  // inserting it if new.
  Result<std::int64_t> insert_segmentation_params(std::string_view settings);
  // Inserts the segments of one take (with their 69 features and the 64 of the extra families),
  // numbering them per take, scheme and hand in the given order. Every segment inherits `gesture`.
  // Atomic on its own.
  Status insert_segments(TakeId take, std::int64_t params_id,
                         const std::vector<DescribedSegment>& segments,
                         const std::optional<std::string>& gesture);
  // Deletes every segment (and its features) of every take; used before a re-segmentation inside
  // a Transaction.
  Status delete_all_segments();
  // Segments of one scheme (optionally one phase), by id, with their features (extra: none where
  // segment_extra_features has no row) and take name.
  Result<std::vector<SegmentRecord>> list_segments(Scheme scheme,
                                                   std::optional<Phase> phase = std::nullopt) const;
  // The ids list_segments(scheme, phase) would return, in the same order, without reading the
  // features: what ties an index to the store (phase_segments_sha256) at every query.
  Result<std::vector<std::int64_t>> list_segment_ids(Scheme scheme, Phase phase) const;
  // The same ids from the (scheme, phase) index alone (store_index_state.cc): equal to
  // list_segment_ids on every store whose segments all have their features (import writes both in
  // one transaction; `motiondb verify` checks it), without touching a feature row. What ties an
  // index to the store at every query (phase_segments_sha256): at a million segments the join
  // read the whole feature table, 0.86 s of CPU per phase. With `limit`, the first `limit` ids.
  Result<std::vector<std::int64_t>> list_phase_segment_ids(
      Scheme scheme, Phase phase, std::optional<std::int64_t> limit = std::nullopt) const;
  // The takes (ascending, each once) that have a segment of this scheme and phase whose id is above
  // `after_id`, read from the (scheme, phase) index: the rows a phase index built when `after_id`
  // was the phase's newest segment does not hold (segment ids only grow; store_index_state.cc).
  Result<std::vector<TakeId>> list_takes_with_segments_after(Scheme scheme, Phase phase,
                                                             std::int64_t after_id) const;
  // One segment with its features; kNotFound if there is none with that id.
  Result<SegmentRecord> get_segment(std::int64_t segment) const;
  // The settings (SegmentationOptions::to_string()) of the store's segments: the most used one,
  // or none when the store has no segments.
  Result<std::optional<std::string>> segmentation_settings() const;
  // Number of segments of one scheme.
  Result<std::int64_t> count_segments(Scheme scheme) const;
  // --- Gesture instances (schema 7; store_segments.cc) -------------------------------------
  // Inserts the gesture instances of one take (gesture_instance.h), each labelled `gesture`.
  // Atomic on its own.
  Status insert_gesture_instances(TakeId take, std::int64_t params_id,
                                  const std::vector<GestureInstance>& instances,
                                  const std::optional<std::string>& gesture);
  // Every instance of the store (of one take, if given), by take and first frame.
  Result<std::vector<InstanceRecord>> list_gesture_instances(
      std::optional<TakeId> take = std::nullopt) const;
  // Fills feature_def from features.h's feature_defs() (all 133, with their families) unless it
  // holds exactly that many rows already; a store migrated from schema 3 holds only the 69 and is
  // refilled. Done by insert_segments.
  Status ensure_feature_defs();

  // --- Models, phase indices, evaluations (schema 3; store_models.cc) ---------------------
  // Inserts a trained model with its per-phase metrics. Atomic on its own.
  Result<std::int64_t> insert_model(const Model& model, const ModelProvenance& provenance);
  // The stored model, rebuilt and checked (kCorrupt names the row for damaged blobs).
  Result<Model> load_model(std::int64_t model) const;
  Result<ModelRecord> get_model(std::int64_t model) const;
  // The newest model, or none.
  Result<std::optional<std::int64_t>> latest_model() const;
  // Records `records` (every one of model `model`) as the model's whole set of indices and drops
  // the phase_index rows of every other model, in one atomic write: a reader sees the old set or
  // the new one, never a mix. Returns the dropped rows (their files are the caller's to delete).
  // kInvalidInput if a record names another model or two name one phase.
  Result<std::vector<PhaseIndexRecord>> replace_phase_indices(
      std::int64_t model, const std::vector<PhaseIndexRecord>& records);
  Result<std::vector<PhaseIndexRecord>> list_phase_indices(std::int64_t model) const;
  // The models that have phase_index rows, newest first.
  Result<std::vector<std::int64_t>> indexed_models() const;
  // Deletes every model older (of a lower id) than `model`, with their metrics and phase_index
  // rows; evaluation rows stay, their model_id set to NULL. Returns how many models went.
  Result<std::int64_t> delete_models_before(std::int64_t model);
  Result<std::int64_t> insert_evaluation(const EvaluationRecord& record);
  // The model's instance calibration, replacing any earlier one (schema 8). kInvalidInput when
  // median_cost is set but not positive or set exactly when instances is 0.
  Status put_instance_calibration(std::int64_t model, const InstanceCalibration& calibration);
  // None: never calibrated (a store indexed before schema 8, or by build_store_indices alone).
  Result<std::optional<InstanceCalibration>> get_instance_calibration(std::int64_t model) const;

  // --- Inspection (`motiondb verify`; store_inspection.cc) ---
  // Opens `path` read-only without checking or migrating its schema, so that the inspect_*
  // functions can look at a store that open() refuses (the other functions may then fail).
  // kIoError ("cannot open: ...") if SQLite cannot open the file.
  static Result<Store> open_for_inspection(const std::filesystem::path& path);
  // The lines of PRAGMA integrity_check: exactly {"ok"} for a sound file.
  Result<std::vector<std::string>> inspect_integrity() const;
  // The rows of PRAGMA foreign_key_check: references to missing rows.
  Result<std::vector<ForeignKeyViolation>> inspect_foreign_keys() const;
  // Every take's name and frame count, by id.
  Result<std::vector<TakeFrames>> inspect_take_frames() const;
  // Every take's channel blob size beside what its frames and skeleton call for, by take id.
  Result<std::vector<TakeChannelsSize>> inspect_channel_sizes() const;
  // Every segment, by take, scheme, hand, first frame and id.
  Result<std::vector<SegmentSpan>> inspect_segment_spans() const;
  // The ids of segments that have no segment_features row.
  Result<std::vector<std::int64_t>> inspect_segments_without_features() const;
  // The ids of every model row, ascending (list_model_ids reads no blobs).
  Result<std::vector<std::int64_t>> list_model_ids() const;

 private:
  using Impl = internal::StoreConnection;  // defined in src/store_impl.h
  explicit Store(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// An open write transaction (BEGIN IMMEDIATE). Rolled back by the destructor unless commit() was
// called. The Store must outlive it (moving the Store is fine); one at a time per Store.
class Transaction {
 public:
  Transaction(Transaction&& other) noexcept;
  Transaction& operator=(Transaction&& other) noexcept;
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();

  // Makes every write since begin() durable. After a failed commit the transaction is rolled back.
  Status commit();
  // Undoes every write since begin(). Also done by the destructor.
  Status rollback();
  bool active() const { return impl_ != nullptr; }

 private:
  friend class Store;
  explicit Transaction(internal::StoreConnection* impl) : impl_(impl) {}
  internal::StoreConnection* impl_;
};

// The folder a store's phase_index paths are relative to, and where `motiondb index` writes the
// indices by default: "<store file>.indices", beside the store file (a copy or a move of the store
// with this folder answers from its own files).
std::filesystem::path store_index_folder(const std::filesystem::path& store_path);

// SHA-256 (hex) identifying a skeleton's structure and rig: metres_per_unit and every joint's name,
// parent, offset, axis, channels, first channel, end-site flag and role. The skeleton's name is not
// part of it. Byte layout: doc/schema.md.
std::string skeleton_sha256(const Skeleton& skeleton, const HandRig& rig);

// Rebuilds a rig from per-joint roles in HandRig::role() spelling; unknown roles are ignored.
HandRig rig_from_roles(const std::vector<std::string>& roles);

}  // namespace motiondb

#endif  // MOTIONDB_STORE_H_
