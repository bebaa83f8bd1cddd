// From a store to searchable per-phase indices and back: trains the model on the store's segments
// (gesture-label triplets, or finger-motion triplets for stores without labels, or a model copied
// from another store), builds one PhaseIndex per phase over the metric-scaled features
// sqrt(a) ⊙ rbm(x) of that phase's five-phase segments, and loads them again for queries, refusing
// indices that no longer fit the store (kStale, naming the command to run).
#ifndef MOTIONDB_INDEXING_H_
#define MOTIONDB_INDEXING_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/finger_motion.h"
#include "motiondb/model.h"
#include "motiondb/phase_index.h"
#include "motiondb/store.h"

namespace motiondb {

enum class TripletSource {
  kAuto,          // labels where at least two gestures are labelled, else finger motion
  kLabels,        // the paper's: same gesture+phase vs other gesture, same phase
  kFingerMotion,  // f's finger motion nearer to r's than g's (finger_motion.h)
};

struct TrainOptions {
  ModelSpec spec;
  TripletSource triplets = TripletSource::kAuto;
  FingerTripletOptions finger;
};

// The store's five-phase segments as a training set (rows in segment id order), with the segment
// ids, and the triplet source actually used.
struct StoreTrainingSet {
  TrainingSet data;
  std::vector<std::int64_t> segment_ids;
  std::vector<std::int64_t> take_ids;
  std::string source;  // "labels" or "finger_motion"
};
Result<StoreTrainingSet> store_training_set(const Store& store, const TrainOptions& options);

// Trains and stores a model; returns its id. Finger-motion triplets (asked for, or chosen by
// kAuto for a store without two labelled gestures) train with the finger-motion preset applied to
// options.spec (model_spec.h: the 69 features, RBM hidden units only, the paper's regularizer,
// matches of either hand, C as given — the configuration the finger protocols measure,
// doc/finger_evaluation.md). The labelled default (133 features, target neighbours, Euclidean
// prior, inner cross-validation) needs gesture labels for its selection and has not been
// measured on finger error.
// Trains on the calling thread alone (its OpenMP thread count set to 1, restored on return):
// faster on a shared machine, and the model is the same bits whatever the core count.
Result<std::int64_t> train_store_model(
    Store& store, const TrainOptions& options,
    const std::function<void(const TrainingProgress&)>& on_progress = {});

// Copies model `model_id` of `source` into `target` (as source 'transferred'); returns the new id.
Result<std::int64_t> transfer_model(Store& target, const Store& source, std::int64_t model_id);

// Where a store's indices live by default: "<store>.indices" beside it (store_index_folder).
std::filesystem::path default_index_dir(const std::filesystem::path& store_path);

// SHA-256 over the ids (in id order) of a phase's five-phase segments: ties an index to the store
// (its header's segments_sha256). With `first`, over the first `first` ids only: segment rows are
// never changed in place and their ids only grow (AUTOINCREMENT), so an index of n points still
// fits the store exactly while the digest of the store's first n ids equals the index's — new
// takes add ids above them; a deleted or re-segmented segment changes them.
Result<Sha256Digest> phase_segments_sha256(const Store& store, Phase phase,
                                           std::optional<std::int64_t> first = std::nullopt);

// The takes (ascending) with five-phase segments that the index set `records` (one model's
// phase_index rows) does not hold: of each recorded phase the segments above its first
// `points` ids, of every other phase all. These are the takes imported after the set was built,
// as long as the set still fits the store (phase_segments_sha256 with `first`).
Result<std::vector<TakeId>> takes_not_indexed(const Store& store,
                                              const std::vector<PhaseIndexRecord>& records);

// The files in the index folder `dir` that no index uses and no running `motiondb index` writes:
// the partial files (`*.tmp`) of killed runs and the files of models other than `recorded_model`
// (a run killed before it recorded its set), among the `model_<id>_phase_*` names
// index_file_stem gives; and the private temporaries (`<name>.<pid>-<n>.tmp`, a check record being
// written) of writers that have exited. Only the latter while a `motiondb index` holds the
// folder's lock (kIndexLockFile). Empty for a missing folder; kIoError if it cannot be listed.
Result<std::vector<std::filesystem::path>> leftover_index_files(const std::filesystem::path& dir,
                                                                std::int64_t recorded_model);

// The lock file `motiondb index` (build_store_indices) holds in its index folder while it writes
// there: a second run waits for the first.
inline constexpr char kIndexLockFile[] = ".motiondb-index.lock";

struct BuiltIndex {
  PhaseIndexRecord record;
  double build_seconds = 0;
  std::uint64_t bytes_on_disk = 0;
};

// The file stem of a model's index of one phase in the index folder: "model_<id>_phase_<P>".
std::string index_file_stem(std::int64_t model_id, Phase phase);

// Builds and saves (atomically, see phase_index.h) one index per phase the model has a metric
// for, under index_file_stem names, then records the whole set in one write that drops every other
// model's phase_index rows and deletes the models older than `model_id` (store.h,
// delete_models_before: they have no indices any more, and nothing can index an older model), and
// deletes those models' files in `dir`. Until that write, queries keep answering with the previous
// model's indices: a killed run leaves them in place. Holds the lock kIndexLockFile in `dir` for
// the whole build (another run waits for it) and first removes the partial files killed runs left
// there (leftover_index_files: their `*.tmp` files).
Result<std::vector<BuiltIndex>> build_store_indices(
    Store& store, std::int64_t model_id, const std::filesystem::path& dir,
    const IndexBuildOptions& options,
    const std::function<void(Phase, std::size_t done, std::size_t total)>& on_phase = {});

// A store's model and its loaded indices, ready for queries.
struct LoadedIndices {
  std::int64_t model_id = 0;
  Model model;
  std::map<Phase, PhaseIndex> indices;
  // Takes of the store the indices do not hold (imported after `motiondb index`;
  // takes_not_indexed).
  std::int64_t takes_not_indexed = 0;
  // What a query's answer should say about these indices, "; "-separated: that the newest model
  // has no indices and an older model's answer, and how many takes are not in the index. Empty
  // when neither.
  std::string note;
};

// What load_store_indices loads.
struct IndexLoadRequest {
  // The model; none: the newest model that has indices.
  std::optional<std::int64_t> model_id;
  // Where the index files are; none: the store's phase_index paths. Given, each recorded header is
  // looked for in this folder under its file name (`motiondb query --index DIR`).
  std::optional<std::filesystem::path> index_dir;
  // If set, runs on the first attempt after the phase_index rows are read and before any file is
  // opened (tests finish an index run there).
  std::function<void()> between_rows_and_files;
};
// Loads the request's model, or else the newest model that has indices (noting it when a newer
// model has none), and every recorded index, validating each against the store (identity; the
// segments it holds must still be the store's first ones of their phase, phase_segments_sha256:
// takes imported since are only counted, in takes_not_indexed and the note). kNotFound/kStale
// name `motiondb index --db <store>` (a missing header also `--index DIR`). A load that fails with
// kNotFound or kStale is tried once more from the store's rows: a `motiondb index` finishing
// meanwhile replaces the set (and deletes the old files) between this load's reads, and its new
// set then answers.
Result<LoadedIndices> load_store_indices(const Store& store, const IndexLoadRequest& request);
// The same with the store's own index paths.
Result<LoadedIndices> load_store_indices(const Store& store,
                                         std::optional<std::int64_t> model_id = std::nullopt,
                                         const std::function<void()>& between_rows_and_files = {});

}  // namespace motiondb

#endif  // MOTIONDB_INDEXING_H_
