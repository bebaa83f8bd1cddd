// `motiondb verify` (verify.h). The store is read twice: through Store's typed reads (model blobs
// checked by load_model) and through its inspection reads (Store::open_for_inspection and
// inspect_*: PRAGMA integrity_check and foreign_key_check, blob lengths, tiling), which work even
// on a store open() refuses and name a damaged row by table and id rather than failing a whole
// typed read. Index files go through verify_index_files, which makes every check PhaseIndex::load
// makes except handing the payload to FLANN: a damaged file can never crash verify. Three groups
// of checks, each its own function: the store's rows, its models, its indices.
#include "motiondb/verify.h"

#include <map>
#include <set>

#include "motiondb/file_io.h"
#include "motiondb/indexing.h"
#include "motiondb/phase_index.h"
#include "motiondb/sha256.h"
#include "motiondb/store.h"

namespace motiondb {

namespace {

// Collects offenders of one check and turns them into one VerifyCheck.
class Offenders {
 public:
  Offenders(std::string subject, std::string check, int max_named)
      : subject_(std::move(subject)), check_(std::move(check)), max_named_(max_named) {}
  void add(const std::string& what) {
    if (count_++ < max_named_) named_.push_back(what);
  }
  VerifyCheck result(const std::string& ok_detail) const {
    VerifyCheck c{subject_, check_, count_ == 0, ok_detail};
    if (count_ > 0) {
      std::string detail = std::to_string(count_) + (count_ == 1 ? " problem: " : " problems: ");
      for (size_t i = 0; i < named_.size(); ++i) detail += (i ? "; " : "") + named_[i];
      if (count_ > static_cast<long long>(named_.size())) detail += "; ...";
      c.detail = detail;
    }
    return c;
  }

 private:
  std::string subject_, check_;
  int max_named_;
  long long count_ = 0;
  std::vector<std::string> named_;
};

VerifyCheck failed(const std::string& subject, const std::string& check, const Error& error) {
  return VerifyCheck{subject, check, false, error.to_string()};
}

std::string take_name(const std::map<std::int64_t, std::string>& names, std::int64_t id) {
  const auto it = names.find(id);
  return "take " + std::to_string(id) + (it == names.end() ? "" : " (" + it->second + ")");
}

// SQLite's own checks of the file: page structure and references.
void check_sqlite(const Store& inspect, const VerifyOptions& options,
                  std::vector<VerifyCheck>* out) {
  const Result<std::vector<std::string>> messages = inspect.inspect_integrity();
  if (!messages.ok()) {
    out->push_back(failed("store", "integrity_check", messages.error()));
  } else {
    const std::vector<std::string>& m = messages.value();
    const bool ok = m.size() == 1 && m[0] == "ok";
    std::string detail = ok ? "ok" : "";
    for (size_t i = 0; !ok && i < m.size() && i < 5; ++i) detail += (i ? "; " : "") + m[i];
    out->push_back({"store", "integrity_check", ok, detail});
  }
  Offenders bad("store", "foreign_key_check", options.max_named);
  const Result<std::vector<ForeignKeyViolation>> dangling = inspect.inspect_foreign_keys();
  if (!dangling.ok()) {
    out->push_back(failed("store", "foreign_key_check", dangling.error()));
    return;
  }
  for (const ForeignKeyViolation& v : dangling.value()) {
    bad.add("table " + v.table + ", rowid " + std::to_string(v.rowid) +
            " refers to a missing row of " + v.parent);
  }
  out->push_back(bad.result("no dangling references"));
}

// Channel blobs: frames x channels float64 values.
VerifyCheck check_channel_blobs(const Store& inspect,
                                const std::map<std::int64_t, std::string>& names,
                                const VerifyOptions& options) {
  Offenders bad("takes", "channels = frames x channels", options.max_named);
  const Result<std::vector<TakeChannelsSize>> sizes = inspect.inspect_channel_sizes();
  if (!sizes.ok()) return failed("takes", "channels = frames x channels", sizes.error());
  for (const TakeChannelsSize& t : sizes.value()) {
    if (!t.channel_count) {
      bad.add(take_name(names, t.take) + ": its skeleton row is missing");
      continue;
    }
    if (!t.blob_bytes) {
      bad.add(take_name(names, t.take) + ": no take_channels row");
      continue;
    }
    const std::int64_t expected = t.frame_count * *t.channel_count * 8;
    if (*t.blob_bytes != expected) {
      bad.add(take_name(names, t.take) + ": channels blob " + std::to_string(*t.blob_bytes) +
              " bytes, expected " + std::to_string(t.frame_count) + " frames x " +
              std::to_string(*t.channel_count) + " channels x 8 = " + std::to_string(expected));
    }
  }
  return bad.result(std::to_string(sizes.value().size()) + " takes");
}

// Segments tile [0, frames) of each take, per scheme and hand, in order.
VerifyCheck check_tiling(const Store& inspect, const std::map<std::int64_t, std::string>& names,
                         std::map<std::int64_t, std::int64_t> frames_of,
                         const VerifyOptions& options) {
  Offenders bad("segments", "tile each take per hand", options.max_named);
  const Result<std::vector<SegmentSpan>> spans = inspect.inspect_segment_spans();
  if (!spans.ok()) return failed("segments", "tile each take per hand", spans.error());
  std::int64_t take = -1;
  std::string scheme, hand;
  std::int64_t next = 0;
  auto close = [&]() {
    if (take >= 0 && next != frames_of[take]) {
      bad.add(take_name(names, take) + " " + scheme + " " + hand + ": segments end at frame " +
              std::to_string(next - 1) + ", the take has " + std::to_string(frames_of[take]) +
              " frames");
    }
  };
  for (const SegmentSpan& s : spans.value()) {
    if (s.take != take || s.scheme != scheme || s.hand != hand) {
      close();
      take = s.take;
      scheme = s.scheme;
      hand = s.hand;
      next = 0;
    }
    if (s.first_frame != next) {
      bad.add("table segment, id " + std::to_string(s.segment_id) + " (" +
              take_name(names, s.take) + " " + s.scheme + " " + s.hand + "): starts at frame " +
              std::to_string(s.first_frame) + ", expected " + std::to_string(next) +
              (s.first_frame > next ? " (gap)" : " (overlap)"));
    }
    next = std::max(next, s.last_frame + 1);
  }
  close();
  return bad.result(std::to_string(spans.value().size()) + " segments");
}

// The store's rows: SQLite's checks, channel blobs, segment tiling, features present.
void check_store_rows(const Store& inspect, const VerifyOptions& options,
                      std::vector<VerifyCheck>* out) {
  check_sqlite(inspect, options, out);
  std::map<std::int64_t, std::string> names;
  std::map<std::int64_t, std::int64_t> frames_of;
  const Result<std::vector<TakeFrames>> takes = inspect.inspect_take_frames();
  if (takes.ok()) {
    for (const TakeFrames& t : takes.value()) {
      names[t.take] = t.name;
      frames_of[t.take] = t.frame_count;
    }
  }
  out->push_back(check_channel_blobs(inspect, names, options));
  out->push_back(check_tiling(inspect, names, frames_of, options));
  Offenders bad("segments", "features present", options.max_named);
  const Result<std::vector<std::int64_t>> bare = inspect.inspect_segments_without_features();
  if (!bare.ok()) {
    out->push_back(failed("segments", "features present", bare.error()));
    return;
  }
  for (std::int64_t id : bare.value()) {
    bad.add("table segment, id " + std::to_string(id) + ": no features");
  }
  out->push_back(bad.result("every segment has its 69 features"));
}

struct LoadedModels {
  std::map<std::int64_t, ModelRecord> records;
  std::map<std::int64_t, int> output_dimension;
};

// Models: each loads (blob hashes, dimensions) and has at least one metric.
LoadedModels check_models(const Store& s, const VerifyOptions& options,
                          std::vector<VerifyCheck>* out) {
  LoadedModels models;
  Offenders bad("models", "load with their metrics", options.max_named);
  std::vector<std::int64_t> ids;
  Result<std::vector<std::int64_t>> listed = s.list_model_ids();
  if (listed.ok()) {
    ids = std::move(listed).value();
  } else {
    bad.add(listed.error().to_string());
  }
  for (std::int64_t id : ids) {
    const Result<Model> model = s.load_model(id);
    const Result<ModelRecord> record = s.get_model(id);
    if (!model.ok() || !record.ok()) {
      bad.add(model.ok() ? record.error().to_string() : model.error().to_string());
      continue;
    }
    if (model.value().metrics().empty()) {
      bad.add("table model, id " + std::to_string(id) + ": no metric rows");
    }
    models.records.emplace(id, record.value());
    models.output_dimension[id] = model.value().output_dimension();
  }
  out->push_back(bad.result(std::to_string(ids.size()) + " models"));
  return models;
}

// Which model's indices answer queries: the newest model that has indices (load_store_indices).
// A newer model without any (`motiondb index --train-only`, or a run killed before it recorded its
// set) is not a failure while an older model's indices answer; it is said. No indices at all is.
VerifyCheck check_answering_model(const Store& s, const std::string& where) {
  const std::string subject = "queries";
  const std::string check = "a model with indices answers";
  const Result<std::optional<std::int64_t>> latest = s.latest_model();
  const Result<std::vector<std::int64_t>> indexed = s.indexed_models();
  if (!latest.ok()) return failed(subject, check, latest.error());
  if (!indexed.ok()) return failed(subject, check, indexed.error());
  if (!latest.value().has_value()) return {subject, check, true, "the store has no model yet"};
  const std::int64_t newest = *latest.value();
  if (indexed.value().empty()) {
    return {subject, check, false,
            "model " + std::to_string(newest) +
                " (the newest) has no indices and no other model has any; run `motiondb index "
                "--db " +
                where + "`"};
  }
  const std::int64_t answering = indexed.value().front();
  if (answering == newest) {
    return {subject, check, true, "model " + std::to_string(newest) + " (the newest)"};
  }
  return {subject, check, true,
          "model " + std::to_string(answering) + ", the newest with indices; model " +
              std::to_string(newest) +
              " (the newest) has none (trained with --train-only, or its `motiondb index` was "
              "interrupted); `motiondb index --db " +
              where + "` indexes a new model"};
}

// Phase index rows against their model and the store. Returns the rows.
std::vector<PhaseIndexRecord> check_phase_index_rows(const Store& s, const LoadedModels& models,
                                                     const std::string& where,
                                                     const VerifyOptions& options,
                                                     std::vector<VerifyCheck>* out) {
  std::vector<PhaseIndexRecord> rows;
  Offenders bad("phase_index", "rows fit models and segments", options.max_named);
  for (const auto& [id, record] : models.records) {
    const Result<std::vector<PhaseIndexRecord>> listed = s.list_phase_indices(id);
    if (!listed.ok()) {
      bad.add(listed.error().to_string());
      continue;
    }
    for (const PhaseIndexRecord& r : listed.value()) {
      rows.push_back(r);
      const std::string name =
          "table phase_index, model " + std::to_string(id) + " phase " + phase_name(r.phase);
      if (record.metric_sha256.count(r.phase) == 0) {
        bad.add(name + ": the model has no metric for this phase");
      }
      if (r.dimension != models.output_dimension.at(id)) {
        bad.add(name + ": dimension " + std::to_string(r.dimension) + ", the model's " +
                std::to_string(models.output_dimension.at(id)));
      }
      // More segments than points are takes imported since (the coverage warning); fewer, ones
      // deleted or re-segmented (list_segments: of takes that exist).
      const Result<std::vector<SegmentRecord>> segments =
          s.list_segments(Scheme::kFivePhase, r.phase);
      if (segments.ok() && static_cast<std::int64_t>(segments.value().size()) < r.points) {
        bad.add(name + ": " + std::to_string(r.points) + " points, the store has " +
                std::to_string(segments.value().size()) +
                " segments of the phase (stale; run "
                "`motiondb index --db " +
                where + "`)");
      }
    }
  }
  out->push_back(bad.result(std::to_string(rows.size()) + " rows"));
  out->push_back(check_answering_model(s, where));
  return rows;
}

// The takes the answering set does not hold (imported after it was built): a warning, since
// queries answer without them (load_store_indices). Meaningful while the set still fits the store,
// which the index file checks establish.
VerifyCheck check_coverage(const Store& s, const std::vector<PhaseIndexRecord>& rows,
                           const std::string& where, const VerifyOptions& options) {
  const std::string subject = "phase_index";
  const std::string check = "every take in the index";
  const Result<std::vector<std::int64_t>> indexed = s.indexed_models();
  if (!indexed.ok()) return failed(subject, check, indexed.error());
  if (indexed.value().empty()) return {subject, check, true, "no indices"};
  std::vector<PhaseIndexRecord> answering;
  for (const PhaseIndexRecord& r : rows) {
    if (r.model_id == indexed.value().front()) answering.push_back(r);
  }
  const Result<std::vector<TakeId>> missing = takes_not_indexed(s, answering);
  if (!missing.ok()) return failed(subject, check, missing.error());
  const std::size_t n = missing.value().size();
  if (n == 0) return {subject, check, true, "every take's segments are indexed"};
  std::string detail = std::to_string(n) + (n == 1 ? " take" : " takes") +
                       " of the store not in the index (imported after it was built; queries "
                       "answer without them): ";
  for (std::size_t i = 0; i < n && i < static_cast<std::size_t>(options.max_named); ++i) {
    const Result<TakeRecord> take = s.get_take(missing.value()[i]);
    detail += (i ? ", take " : "take ") + std::to_string(missing.value()[i]) +
              (take.ok() ? " (" + take.value().name + ")" : "");
  }
  if (n > static_cast<std::size_t>(options.max_named)) detail += ", ...";
  detail += "; `motiondb index --db " + where + "` adds them";
  VerifyCheck c{subject, check, true, detail};
  c.warning = true;
  return c;
}

// Files left in the index folders (the store's own, --index, and those of its rows) by killed
// `motiondb index` runs and queries: a warning (disk space; never loaded).
VerifyCheck check_leftovers(const Store& s, const std::filesystem::path& db,
                            const std::vector<PhaseIndexRecord>& rows,
                            const VerifyOptions& options) {
  const std::string subject = "index folder";
  const std::string check = "no leftovers of killed runs";
  std::set<std::filesystem::path> folders;
  if (options.index_dir) {
    folders.insert(*options.index_dir);
  } else {
    folders.insert(store_index_folder(db));
    for (const PhaseIndexRecord& r : rows) {
      folders.insert(std::filesystem::path(r.header_path).parent_path());
    }
  }
  const Result<std::vector<std::int64_t>> indexed = s.indexed_models();
  const std::int64_t recorded =
      indexed.ok() && !indexed.value().empty() ? indexed.value().front() : 0;
  std::vector<std::filesystem::path> found;
  for (const std::filesystem::path& folder : folders) {
    const Result<std::vector<std::filesystem::path>> files = leftover_index_files(folder, recorded);
    if (!files.ok()) return failed(subject, check, files.error());
    found.insert(found.end(), files.value().begin(), files.value().end());
  }
  if (found.empty()) return {subject, check, true, "none"};
  std::string detail = std::to_string(found.size()) + (found.size() == 1 ? " file" : " files") +
                       " of interrupted runs, never loaded: ";
  for (std::size_t i = 0; i < found.size() && i < static_cast<std::size_t>(options.max_named);
       ++i) {
    detail += (i ? ", " : "") + found[i].string();
  }
  if (found.size() > static_cast<std::size_t>(options.max_named)) detail += ", ...";
  detail += "; the next `motiondb index --db " + db.string() + "` removes them";
  VerifyCheck c{subject, check, true, detail};
  c.warning = true;
  return c;
}

// Each recorded index: files, hashes and identity against the store.
void check_index_files(const Store& s, const LoadedModels& models,
                       const std::vector<PhaseIndexRecord>& rows, const std::string& where,
                       const VerifyOptions& options, std::vector<VerifyCheck>* out) {
  for (const PhaseIndexRecord& r : rows) {
    const std::string subject =
        std::string("index ") + phase_name(r.phase) + " (model " + std::to_string(r.model_id) + ")";
    std::filesystem::path header = r.header_path;
    if (options.index_dir) header = *options.index_dir / header.filename();
    const Result<std::string> bytes = read_file(header);
    if (!bytes.ok()) {
      out->push_back({subject, "files", false,
                      header.string() + ": missing; run `motiondb index --db " + where + "`"});
      continue;
    }
    const bool same_hash = to_hex(sha256(bytes.value())) == r.header_sha256;

    const ModelRecord& model = models.records.at(r.model_id);
    IndexIdentity identity;
    identity.db_schema_version = static_cast<std::uint32_t>(s.schema_version());
    identity.phase = static_cast<std::uint32_t>(r.phase);
    identity.model_id = r.model_id;
    std::string problem;
    if (model.rbm_sha256) {
      const Result<Sha256Digest> d = sha256_from_hex(*model.rbm_sha256);
      if (d.ok()) identity.rbm_sha256 = d.value();
    }
    const auto metric = model.metric_sha256.find(r.phase);
    if (metric != model.metric_sha256.end()) {
      const Result<Sha256Digest> d = sha256_from_hex(metric->second);
      if (d.ok()) identity.metric_weights_sha256 = d.value();
    }
    const Result<Sha256Digest> segments = phase_segments_sha256(s, r.phase, r.points);
    if (segments.ok()) identity.segments_sha256 = segments.value();
    const Result<IndexHeaderInfo> info = verify_index_files(header, identity, where);
    if (!info.ok()) {
      out->push_back({subject, "header, payload, identity", false, info.error().to_string()});
      continue;
    }
    if (!same_hash) {
      out->push_back(
          {subject, "header, payload, identity", false,
           header.string() +
               ": the header's SHA-256 differs from the one recorded in "
               "table phase_index (rewritten by another build?); run `motiondb index --db " +
               where + "`"});
      continue;
    }
    out->push_back({subject, "header, payload, identity", true,
                    header.filename().string() + ": " + std::to_string(info.value().num_points) +
                        " points x " + std::to_string(info.value().feature_dim) + ", " +
                        index_algorithm_name(info.value().algorithm)});
  }
}

}  // namespace

bool all_passed(const std::vector<VerifyCheck>& checks) {
  for (const VerifyCheck& c : checks) {
    if (!c.passed) return false;
  }
  return true;
}

int count_warnings(const std::vector<VerifyCheck>& checks) {
  int warnings = 0;
  for (const VerifyCheck& c : checks) warnings += c.warning ? 1 : 0;
  return warnings;
}

Result<std::vector<VerifyCheck>> verify_store(const std::filesystem::path& db,
                                              const VerifyOptions& options) {
  std::error_code ec;
  if (!std::filesystem::exists(db, ec)) {
    return Error(ErrorCode::kNotFound, db.string(), "no such store");
  }
  std::vector<VerifyCheck> out;
  const std::string where = db.string();

  Result<Store> store = Store::open(db, StoreOptions::existing_read_only());
  out.push_back(
      store.ok() ? VerifyCheck{"store", "opens", true,
                               "schema version " + std::to_string(store.value().schema_version())}
                 : failed("store", "opens", store.error()));

  const Result<Store> inspect = Store::open_for_inspection(db);
  if (!inspect.ok()) {
    out.push_back(failed("store", "integrity_check", inspect.error()));
    return out;
  }
  check_store_rows(inspect.value(), options, &out);
  if (!store.ok()) return out;
  const Store& s = store.value();
  const LoadedModels models = check_models(s, options, &out);
  const std::vector<PhaseIndexRecord> rows =
      check_phase_index_rows(s, models, where, options, &out);
  out.push_back(check_coverage(s, rows, where, options));
  check_index_files(s, models, rows, where, options, &out);
  out.push_back(check_leftovers(s, db, rows, options));
  return out;
}

}  // namespace motiondb
