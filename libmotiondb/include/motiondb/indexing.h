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

// Where a store's indices live by default: "<store>.indices" beside it.
std::filesystem::path default_index_dir(const std::filesystem::path& store_path);

// SHA-256 over the ids (in order) of a phase's five-phase segments: ties an index to the store.
Result<Sha256Digest> phase_segments_sha256(const Store& store, Phase phase);

struct BuiltIndex {
  PhaseIndexRecord record;
  double build_seconds = 0;
  std::uint64_t bytes_on_disk = 0;
};

// The file stem of a model's index of one phase in the index folder: "model_<id>_phase_<P>".
std::string index_file_stem(std::int64_t model_id, Phase phase);

// Builds and saves (atomically, see phase_index.h) one index per phase the model has a metric
// for, under index_file_stem names, then records the whole set in one write that drops every other
// model's phase_index rows, and deletes those models' files in `dir`. Until that write, queries
// keep answering with the previous model's indices: a killed run leaves them in place.
Result<std::vector<BuiltIndex>> build_store_indices(
    Store& store, std::int64_t model_id, const std::filesystem::path& dir,
    const IndexBuildOptions& options,
    const std::function<void(Phase, std::size_t done, std::size_t total)>& on_phase = {});

// A store's model and its loaded indices, ready for queries.
struct LoadedIndices {
  std::int64_t model_id = 0;
  Model model;
  std::map<Phase, PhaseIndex> indices;
  // Non-empty when the newest model has no indices and an older model's answer: says which.
  std::string note;
};
// Loads `model_id`, or else the newest model that has indices (noting it when a newer model has
// none), and every recorded index, validating each against the store (identity, segments).
// kNotFound/kStale name `motiondb index --db <store>`. A load that fails with kNotFound or kStale
// is tried once more from the store's rows: a `motiondb index` finishing meanwhile replaces the
// set (and deletes the old files) between this load's reads, and its new set then answers.
// `between_rows_and_files`, if set, runs on the first attempt after the phase_index rows are read
// and before any file is opened (tests finish an index run there).
Result<LoadedIndices> load_store_indices(const Store& store,
                                         std::optional<std::int64_t> model_id = std::nullopt,
                                         const std::function<void()>& between_rows_and_files = {});

}  // namespace motiondb

#endif  // MOTIONDB_INDEXING_H_
