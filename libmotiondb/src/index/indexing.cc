#include "motiondb/indexing.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "motiondb/features.h"
#include "motiondb/file_io.h"
#include "motiondb/sha256.h"
#include "util/single_thread_scope.h"

namespace motiondb {

namespace {

std::string run_index_hint(const Store& store) {
  return "run `motiondb index --db " + store.path().string() + "`";
}

Result<Sha256Digest> digest_from_hex(const std::optional<std::string>& hex,
                                     const std::string& where) {
  if (!hex.has_value()) return Sha256Digest{};
  Result<Sha256Digest> digest = sha256_from_hex(*hex);
  if (!digest.ok()) return Error(ErrorCode::kCorrupt, where, digest.error().what());
  return digest.value();
}

// SHA-256 over the ids, each as 8 bytes in host (little-endian) order.
Sha256Digest segment_ids_sha256(const std::vector<std::int64_t>& ids) {
  Sha256 hash;
  for (const std::int64_t id : ids) hash.update(&id, sizeof(id));
  return hash.finish();
}

// `points`: the index's, from its phase_index row; its segments must be the phase's first ones.
Result<IndexIdentity> expected_identity(const Store& store, const ModelRecord& model, Phase phase,
                                        std::optional<std::int64_t> points) {
  IndexIdentity identity;
  identity.db_schema_version = static_cast<std::uint32_t>(store.schema_version());
  identity.phase = static_cast<std::uint32_t>(phase);
  identity.model_id = model.id;
  const std::string where = store.path().string() + ": table model, id " + std::to_string(model.id);
  MOTIONDB_TRY(identity.rbm_sha256, digest_from_hex(model.rbm_sha256, where));
  const auto metric = model.metric_sha256.find(phase);
  if (metric == model.metric_sha256.end()) {
    return Error(ErrorCode::kNotFound, where,
                 std::string("the model has no metric for phase ") + phase_name(phase));
  }
  MOTIONDB_TRY(identity.metric_weights_sha256, digest_from_hex(metric->second, where));
  MOTIONDB_TRY(identity.segments_sha256, phase_segments_sha256(store, phase, points));
  return identity;
}

// Finger descriptors of the segments, loading each take once, in one slot layout for all the
// store's rigs (finger_slot_union: a store of ZEGGS and GENEA takes compares by finger and
// phalanx; one rig's descriptors are its own joints in their order). `groups` (per segment) becomes
// the segment's time block: take and the kFingerGroupSeconds-long stretch of it where the segment
// begins, so that finger neighbours and inner folds do not pair a segment with its own moment.
constexpr double kFingerGroupSeconds = 10.0;

Result<std::vector<Eigen::VectorXd>> segment_finger_descriptors(
    const Store& store, const std::vector<SegmentRecord>& segments, std::vector<int>* groups) {
  std::map<TakeId, StoredTake> takes;
  for (const SegmentRecord& s : segments) {
    if (takes.count(s.take_id) != 0) continue;
    MOTIONDB_TRY(StoredTake take, store.load_take(s.take_id));
    takes.emplace(s.take_id, std::move(take));
  }
  // One layout for every rig of the store, so that descriptors compare by finger and phalanx.
  std::vector<std::vector<FingerSlot>> arms;
  for (const auto& [id, take] : takes) {
    for (const ArmRig& arm : take.rig.arms) arms.push_back(finger_slots(take.motion.skeleton, arm));
  }
  const std::vector<FingerSlot> layout = finger_slot_union(arms);
  std::map<std::pair<TakeId, int>, int> block_ids;
  std::vector<Eigen::VectorXd> out;
  out.reserve(segments.size());
  groups->clear();
  for (const SegmentRecord& s : segments) {
    const StoredTake& take = takes.at(s.take_id);
    const double frame_time = take.motion.frame_time;
    const int block = static_cast<int>(s.segment.first_frame * frame_time / kFingerGroupSeconds);
    const auto key = std::make_pair(s.take_id, block);
    const auto found = block_ids.emplace(key, static_cast<int>(block_ids.size())).first;
    groups->push_back(found->second);
    Result<Eigen::VectorXd> d = finger_descriptor(take.motion, take.rig, s.segment.hand,
                                                  s.segment.first_frame, s.segment.last_frame,
                                                  /*samples=*/5, &layout);
    out.push_back(d.ok() ? std::move(d).value() : Eigen::VectorXd());
  }
  return out;
}

// Whether `name` is one of the file names index_file_stem gives ("model_<id>_phase_..."), and
// whose model id it carries.
std::optional<std::int64_t> index_file_model(const std::string& name) {
  constexpr std::string_view kPrefix = "model_";
  if (name.rfind(kPrefix, 0) != 0) return std::nullopt;
  const std::size_t end = name.find("_phase_", kPrefix.size());
  if (end == std::string::npos || end == kPrefix.size() || end - kPrefix.size() > 18) {
    return std::nullopt;
  }
  std::int64_t id = 0;
  for (std::size_t i = kPrefix.size(); i < end; ++i) {
    if (name[i] < '0' || name[i] > '9') return std::nullopt;
    id = id * 10 + (name[i] - '0');
  }
  return id;
}

bool is_temporary(const std::string& name) {
  return name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0;
}

// The index files of `dir` no index uses (leftover_index_files); `only_temporaries`: of those,
// the `*.tmp` files alone (what a run may remove before its set is recorded: the other files are
// the answering model's until then).
Result<std::vector<std::filesystem::path>> unused_index_files(const std::filesystem::path& dir,
                                                              std::int64_t recorded_model,
                                                              bool writer_running,
                                                              bool only_temporaries) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return out;
  // increment(ec), not a range-for: its operator++ throws on an I/O error.
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const std::optional<std::int64_t> model = index_file_model(name);
    if (!model.has_value()) continue;
    if (const std::optional<PrivateTempName> temp = parse_private_temp_name(name)) {
      if (!temp->writer_running()) out.push_back(it->path());
    } else if (!writer_running &&
               (is_temporary(name) || (!only_temporaries && *model != recorded_model))) {
      out.push_back(it->path());
    }
  }
  if (ec) return Error(ErrorCode::kIoError, dir.string(), "cannot list: " + ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

// Deletes, in `dir` only, the files of the dropped index rows (header <stem>.mdbidx, payload
// <stem>-<build>.flann, leftovers <stem>.mdbidx.tmp) and those of other models' interrupted builds
// (model_<other>_phase_*).
// Best effort: a file that cannot be removed is only disk space, never loaded again.
void remove_superseded_index_files(const std::filesystem::path& dir, std::int64_t model_id,
                                   const std::vector<PhaseIndexRecord>& dropped) {
  std::error_code ec;
  const std::filesystem::path here = std::filesystem::weakly_canonical(dir, ec);
  std::vector<std::string> prefixes;
  for (const PhaseIndexRecord& r : dropped) {
    const std::filesystem::path header(r.header_path);
    if (std::filesystem::weakly_canonical(header.parent_path(), ec) != here) continue;
    prefixes.push_back(header.stem().string() + ".");
    prefixes.push_back(header.stem().string() + "-");
  }
  const std::string own = "model_" + std::to_string(model_id) + "_phase_";
  std::vector<std::filesystem::path> doomed;
  // increment(ec), not a range-for: its operator++ throws on an I/O error.
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    bool remove = name.rfind("model_", 0) == 0 && name.find("_phase_") != std::string::npos &&
                  name.rfind(own, 0) != 0;
    for (const std::string& prefix : prefixes) remove = remove || name.rfind(prefix, 0) == 0;
    if (remove) doomed.push_back(it->path());
  }
  for (const std::filesystem::path& path : doomed) std::filesystem::remove(path, ec);
}

}  // namespace

std::string index_file_stem(std::int64_t model_id, Phase phase) {
  return "model_" + std::to_string(model_id) + "_phase_" + phase_name(phase);
}

Result<StoreTrainingSet> store_training_set(const Store& store, const TrainOptions& options) {
  MOTIONDB_TRY(const std::vector<SegmentRecord> segments, store.list_segments(options.spec.scheme));
  if (segments.empty()) {
    return Error(ErrorCode::kNotFound, store.path().string(),
                 "the store has no segments to train on; import takes first (`motiondb import`)");
  }
  StoreTrainingSet out;
  std::set<std::string> gestures;
  for (const SegmentRecord& s : segments) {
    if (s.gesture.has_value()) gestures.insert(*s.gesture);
  }
  out.data.label_names.assign(gestures.begin(), gestures.end());
  if (options.spec.feature_set == FeatureSet::kJorgWrist) {
    return Error(ErrorCode::kUnsupported, store.path().string(),
                 "indices are built on stored features (paper69, paper69+context, "
                 "paper69+context+wrist_pose), not jorg_wrist");
  }
  out.data.features.resize(static_cast<Eigen::Index>(segments.size()),
                           feature_set_dimension(options.spec.feature_set));
  for (size_t i = 0; i < segments.size(); ++i) {
    const SegmentRecord& s = segments[i];
    auto row = feature_row(options.spec.feature_set, s.features, s.extra);
    if (!row.ok()) {
      return Error(row.error().code(), store.path().string() + ": segment " + std::to_string(s.id),
                   row.error().what() + std::string(" --db ") + store.path().string());
    }
    out.data.features.row(static_cast<Eigen::Index>(i)) = row.value();
    out.data.phases.push_back(s.segment.phase);
    out.data.groups.push_back(static_cast<int>(s.take_id));
    out.data.partitions.push_back(static_cast<int>(s.segment.hand));
    int label = -1;
    if (s.gesture.has_value()) {
      label = static_cast<int>(
          std::lower_bound(out.data.label_names.begin(), out.data.label_names.end(), *s.gesture) -
          out.data.label_names.begin());
    }
    out.data.labels.push_back(label);
    out.segment_ids.push_back(s.id);
    out.take_ids.push_back(s.take_id);
  }
  TripletSource source = options.triplets;
  if (source == TripletSource::kAuto) {
    source = gestures.size() >= 2 ? TripletSource::kLabels : TripletSource::kFingerMotion;
  }
  if (source == TripletSource::kLabels) {
    if (gestures.size() < 2) {
      return Error(ErrorCode::kInvalidInput, store.path().string(),
                   "label triplets need at least two gestures; the store has " +
                       std::to_string(gestures.size()) +
                       " (use finger-motion triplets or --model-from a labelled store)");
    }
    out.source = "labels";
    return out;
  }
  out.source = "finger_motion";
  std::vector<int> blocks;
  MOTIONDB_TRY(std::vector<Eigen::VectorXd> descriptors,
               segment_finger_descriptors(store, segments, &blocks));
  if (options.spec.triplet_rule == TripletRule::kFingerNeighbours) {
    // Model::train builds the triplets itself (C and k by inner folds over the time blocks).
    size_t described = 0;
    for (const Eigen::VectorXd& d : descriptors) described += d.size() > 0 ? 1 : 0;
    if (described < 2) {
      return Error(ErrorCode::kInvalidInput, store.path().string(),
                   "no gesture labels and no finger motion to learn from; import finger captures "
                   "or use --model-from a labelled store");
    }
    out.data.finger = std::move(descriptors);
    out.data.groups = std::move(blocks);
    return out;
  }
  std::map<Phase, std::vector<Eigen::VectorXd>> by_phase;
  for (size_t i = 0; i < segments.size(); ++i) {
    by_phase[segments[i].segment.phase].push_back(descriptors[i]);
  }
  size_t usable = 0;
  for (const auto& [phase, rows] : by_phase) {
    FingerTripletOptions finger = options.finger;
    finger.seed = options.finger.seed + static_cast<std::uint64_t>(phase);
    out.data.triplets[phase] = finger_triplets(rows, finger);
    usable += out.data.triplets[phase].size();
  }
  if (usable == 0) {
    return Error(ErrorCode::kInvalidInput, store.path().string(),
                 "no gesture labels and no finger motion to learn from; import finger captures or "
                 "use --model-from a labelled store");
  }
  return out;
}

Result<std::int64_t> train_store_model(
    Store& store, const TrainOptions& options,
    const std::function<void(const TrainingProgress&)>& on_progress) {
  TrainOptions resolved = options;
  MOTIONDB_TRY(const ModelSpec finger_motion, apply_model_preset(options.spec, "finger-motion"));
  if (options.triplets == TripletSource::kFingerMotion) resolved.spec = finger_motion;
  MOTIONDB_TRY(StoreTrainingSet training, store_training_set(store, resolved));
  if (training.source == "finger_motion" && options.triplets != TripletSource::kFingerMotion) {
    // kAuto chose finger motion: read the store again with the finger-motion spec's features.
    resolved.spec = finger_motion;
    resolved.triplets = TripletSource::kFingerMotion;
    MOTIONDB_TRY(training, store_training_set(store, resolved));
  }
  const SingleThreadScope single_thread;  // see single_thread_scope.h
  MOTIONDB_TRY(const Model model, Model::train(training.data, resolved.spec, on_progress));
  ModelProvenance provenance;
  provenance.source = training.source;
  provenance.training_segments = training.data.features.rows();
  provenance.training_set_sha256 = training.data.sha256();
  return store.insert_model(model, provenance);
}

Result<std::int64_t> transfer_model(Store& target, const Store& source, std::int64_t model_id) {
  MOTIONDB_TRY(const Model model, source.load_model(model_id));
  MOTIONDB_TRY(const ModelRecord record, source.get_model(model_id));
  ModelProvenance provenance = record.provenance;
  provenance.source = "transferred";
  provenance.source_store = source.path().string() + " (model " + std::to_string(model_id) + ")";
  provenance.segmentation_params_id.reset();
  return target.insert_model(model, provenance);
}

std::filesystem::path default_index_dir(const std::filesystem::path& store_path) {
  return store_index_folder(store_path);
}

Result<Sha256Digest> phase_segments_sha256(const Store& store, Phase phase,
                                           std::optional<std::int64_t> first) {
  MOTIONDB_TRY(const std::vector<std::int64_t> ids,
               store.list_phase_segment_ids(Scheme::kFivePhase, phase, first));
  return segment_ids_sha256(ids);
}

Result<std::vector<TakeId>> takes_not_indexed(const Store& store,
                                              const std::vector<PhaseIndexRecord>& records) {
  std::map<Phase, std::int64_t> points;
  for (const PhaseIndexRecord& r : records) points[r.phase] = r.points;
  std::set<TakeId> takes;
  for (const Phase phase : {Phase::kP1, Phase::kP2, Phase::kP3, Phase::kP4, Phase::kP5}) {
    // The newest segment the index holds: the last of the phase's first `points` ids.
    std::int64_t last_indexed = 0;
    const auto found = points.find(phase);
    if (found != points.end() && found->second > 0) {
      MOTIONDB_TRY(const std::vector<std::int64_t> ids,
                   store.list_phase_segment_ids(Scheme::kFivePhase, phase, found->second));
      if (!ids.empty()) last_indexed = ids.back();
    }
    MOTIONDB_TRY(const std::vector<TakeId> newer,
                 store.list_takes_with_segments_after(Scheme::kFivePhase, phase, last_indexed));
    takes.insert(newer.begin(), newer.end());
  }
  return std::vector<TakeId>(takes.begin(), takes.end());
}

Result<std::vector<std::filesystem::path>> leftover_index_files(const std::filesystem::path& dir,
                                                                std::int64_t recorded_model) {
  const bool writer_running = FileLock::held_elsewhere(dir / kIndexLockFile);
  return unused_index_files(dir, recorded_model, writer_running, /*only_temporaries=*/false);
}

Result<std::vector<BuiltIndex>> build_store_indices(
    Store& store, std::int64_t model_id, const std::filesystem::path& dir,
    const IndexBuildOptions& options,
    const std::function<void(Phase, std::size_t, std::size_t)>& on_phase) {
  MOTIONDB_TRY(const Model model, store.load_model(model_id));
  MOTIONDB_TRY(const ModelRecord record, store.get_model(model_id));
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return Error(ErrorCode::kIoError, dir.string(),
                 "cannot create the index folder: " + ec.message());
  }
  // One run writes a folder at a time (the other waits here): the `.tmp` files found now are a
  // killed run's, and the superseded files removed at the end are never a running build's.
  MOTIONDB_TRY(const FileLock lock, FileLock::acquire(dir / kIndexLockFile));
  MOTIONDB_TRY(const std::vector<std::filesystem::path> stale,
               unused_index_files(dir, model_id, /*writer_running=*/false,
                                  /*only_temporaries=*/true));
  for (const std::filesystem::path& path : stale) std::filesystem::remove(path, ec);
  std::vector<BuiltIndex> built;
  size_t done = 0;
  for (const auto& [phase, metric] : model.metrics()) {
    ++done;
    if (phase == Phase::kMotion || phase == Phase::kHold) continue;
    MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
                 store.list_segments(Scheme::kFivePhase, phase));
    if (segments.empty()) continue;
    // Embedded in blocks of rows straight into the index's float matrix: a phase of a
    // million-segment store never holds its 750-dimensional embedding in double.
    IndexMatrix embedded(static_cast<Eigen::Index>(segments.size()), model.output_dimension());
    std::vector<std::int64_t> ids;
    ids.reserve(segments.size());
    constexpr size_t kBlockRows = 4096;
    for (size_t first = 0; first < segments.size(); first += kBlockRows) {
      const size_t count = std::min(kBlockRows, segments.size() - first);
      Eigen::MatrixXd raw(static_cast<Eigen::Index>(count), model.input_dimension());
      for (size_t i = 0; i < count; ++i) {
        const SegmentRecord& s = segments[first + i];
        auto row = feature_row(model.spec().feature_set, s.features, s.extra);
        if (!row.ok()) {
          return Error(row.error().code(),
                       store.path().string() + ": segment " + std::to_string(s.id),
                       row.error().what());
        }
        raw.row(static_cast<Eigen::Index>(i)) = row.value();
        ids.push_back(s.id);
      }
      MOTIONDB_TRY(const Eigen::MatrixXd block, model.embed(raw, phase));
      embedded.middleRows(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(count)) =
          block.cast<float>();
    }
    // The digest of the ids indexed (in id order, as listed), not of the store's ids now: a take
    // imported meanwhile is only not in the index yet.
    MOTIONDB_TRY(IndexIdentity identity, expected_identity(store, record, phase, 0));
    identity.segments_sha256 = segment_ids_sha256(ids);
    const auto start = std::chrono::steady_clock::now();
    MOTIONDB_TRY(const PhaseIndex index,
                 PhaseIndex::build(embedded, std::move(ids), identity, options));
    const std::string stem = index_file_stem(model_id, phase);
    MOTIONDB_TRY_STATUS(index.save(dir, stem));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::filesystem::path header = dir / (stem + kIndexHeaderExtension);
    std::ifstream in(header, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    BuiltIndex out;
    out.record.model_id = model_id;
    out.record.phase = phase;
    out.record.header_path = header.string();
    out.record.points = index.size();
    out.record.dimension = index.feature_dim();
    out.record.algorithm = index_algorithm_name(index.algorithm());
    out.record.header_sha256 = to_hex(sha256(bytes.str()));
    out.build_seconds = seconds;
    out.bytes_on_disk = bytes.str().size();
    if (!index.info().payload_name.empty()) {
      out.bytes_on_disk += std::filesystem::file_size(dir / index.info().payload_name, ec);
    }
    built.push_back(std::move(out));
    if (on_phase) on_phase(phase, done, model.metrics().size());
  }
  // Only now does the new set replace the old one, in one write: until here queries answered with
  // the previous model's indices, whose files have other names.
  // The older models go in the same transaction: nothing answers with them any more.
  std::vector<PhaseIndexRecord> records;
  for (const BuiltIndex& b : built) records.push_back(b.record);
  std::optional<Transaction> transaction;
  if (!store.in_transaction()) {
    MOTIONDB_TRY(transaction, store.begin());
  }
  MOTIONDB_TRY(const std::vector<PhaseIndexRecord> dropped,
               store.replace_phase_indices(model_id, records));
  MOTIONDB_TRY_STATUS(store.delete_models_before(model_id));
  if (transaction.has_value()) {
    MOTIONDB_TRY_STATUS(transaction->commit());
  }
  remove_superseded_index_files(dir, model_id, dropped);
  return built;
}

namespace {

// PhaseIndex::load of every record, on up to one thread per record (no more than the machine's
// cores): most of a load at scale is FLANN rebuilding its trees from the payload (60 % of a 1M
// query's CPU), one phase independent of the others. The store is not touched here (its
// connection is not shared between threads). The first error in record order is returned.
Result<std::vector<PhaseIndex>> load_phase_indices(const std::vector<PhaseIndexRecord>& records,
                                                   const std::vector<IndexIdentity>& identities,
                                                   const Store& store) {
  const std::string store_name = store.path().string();
  std::vector<std::optional<Result<PhaseIndex>>> results(records.size());
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t i = next++; i < records.size(); i = next++) {
      try {
        results[i] = PhaseIndex::load(records[i].header_path, identities[i], store_name);
        if (!results[i]->ok() && results[i]->error().code() == ErrorCode::kNotFound &&
            results[i]->error().where() == records[i].header_path) {
          const Error& e = results[i]->error();
          results[i] = Error(e.code(), e.where(),
                             e.what() +
                                 " (or name the folder that holds the index files with "
                                 "--index DIR)");
        }
      } catch (const std::exception& e) {  // std::thread must not see one (a std::system_error)
        results[i] = Error(ErrorCode::kInternal, records[i].header_path, e.what());
      }
    }
  };
  const std::size_t threads =
      std::min<std::size_t>(records.size(), std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  std::vector<PhaseIndex> out;
  for (std::optional<Result<PhaseIndex>>& r : results) {
    if (!r->ok()) return r->error();
    out.push_back(std::move(*r).value());
  }
  return out;
}

// "2 takes of the store are not in the index ..." (empty for none).
std::string not_indexed_note(const Store& store, std::size_t takes) {
  if (takes == 0) return "";
  return std::to_string(takes) +
         (takes == 1 ? " take of the store is" : " takes of the store are") +
         " not in the index (imported after it was built); " + run_index_hint(store) +
         (takes == 1 ? " to add it" : " to add them");
}

Result<LoadedIndices> load_indices_once(const Store& store, const IndexLoadRequest& request,
                                        const std::function<void()>& between_rows_and_files) {
  std::optional<std::int64_t> model_id = request.model_id;
  std::string note;
  if (!model_id.has_value()) {
    MOTIONDB_TRY(const std::optional<std::int64_t> latest, store.latest_model());
    if (!latest.has_value()) {
      return Error(ErrorCode::kNotFound, store.path().string(),
                   "the store has no model yet; " + run_index_hint(store));
    }
    MOTIONDB_TRY(const std::vector<std::int64_t> indexed, store.indexed_models());
    model_id = indexed.empty() ? *latest : indexed.front();
    if (*model_id != *latest) {
      note = "model " + std::to_string(*latest) +
             ", the newest, has no indices (an interrupted or --train-only `motiondb index`); "
             "answering with model " +
             std::to_string(*model_id) + ", the newest indexed one";
    }
  }
  MOTIONDB_TRY(Model model, store.load_model(*model_id));
  MOTIONDB_TRY(const ModelRecord record, store.get_model(*model_id));
  MOTIONDB_TRY(std::vector<PhaseIndexRecord> records, store.list_phase_indices(*model_id));
  if (request.index_dir.has_value()) {
    for (PhaseIndexRecord& r : records) {
      r.header_path =
          (*request.index_dir / std::filesystem::path(r.header_path).filename()).string();
    }
  }
  if (records.empty()) {
    return Error(
        ErrorCode::kNotFound, store.path().string(),
        "model " + std::to_string(*model_id) + " has no indices; " + run_index_hint(store));
  }
  std::vector<IndexIdentity> identities;
  for (const PhaseIndexRecord& r : records) {
    MOTIONDB_TRY(IndexIdentity identity, expected_identity(store, record, r.phase, r.points));
    identities.push_back(identity);
  }
  if (between_rows_and_files) between_rows_and_files();
  MOTIONDB_TRY(std::vector<PhaseIndex> loaded, load_phase_indices(records, identities, store));
  std::map<Phase, PhaseIndex> indices;
  for (std::size_t i = 0; i < records.size(); ++i) {
    indices.emplace(records[i].phase, std::move(loaded[i]));
  }
  // A `motiondb index` killed between two phases leaves the model with only some indices: refuse
  // it rather than answer with phases missing (build_store_indices skips only empty phases).
  for (const auto& [phase, metric] : model.metrics()) {
    if (phase == Phase::kMotion || phase == Phase::kHold || indices.count(phase) > 0) continue;
    MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
                 store.list_segments(Scheme::kFivePhase, phase));
    if (segments.empty()) continue;
    return Error(ErrorCode::kStale, store.path().string(),
                 "model " + std::to_string(*model_id) + " has no index for phase " +
                     phase_name(phase) + " (an interrupted `motiondb index`?); " +
                     run_index_hint(store));
  }
  // Every index still holds the first segments of its phase (checked above, by digest): what
  // is newer is only not indexed yet.
  MOTIONDB_TRY(const std::vector<TakeId> missing, takes_not_indexed(store, records));
  const std::string missing_note = not_indexed_note(store, missing.size());
  if (!missing_note.empty()) note += (note.empty() ? "" : "; ") + missing_note;
  LoadedIndices out{*model_id, std::move(model), std::move(indices),
                    static_cast<std::int64_t>(missing.size()), std::move(note)};
  return out;
}

}  // namespace

Result<LoadedIndices> load_store_indices(const Store& store, const IndexLoadRequest& request) {
  Result<LoadedIndices> first = load_indices_once(store, request, request.between_rows_and_files);
  if (first.ok()) return first;
  const ErrorCode code = first.error().code();
  if (code != ErrorCode::kNotFound && code != ErrorCode::kStale) return first;
  // A `motiondb index` that finished while this load ran records its new set in one write and
  // then deletes the files of the old one (build_store_indices): rows read just before that write
  // name files that are gone, or a model whose rows are gone. The new set is complete by then, so
  // one more attempt loads it. Only once: a second failure is the store's real state.
  return load_indices_once(store, request, {});
}

Result<LoadedIndices> load_store_indices(const Store& store, std::optional<std::int64_t> model_id,
                                         const std::function<void()>& between_rows_and_files) {
  IndexLoadRequest request;
  request.model_id = model_id;
  request.between_rows_and_files = between_rows_and_files;
  return load_store_indices(store, request);
}

}  // namespace motiondb
