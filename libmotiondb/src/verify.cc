// `motiondb verify` (verify.h). The store is read twice: through Store (typed reads, model blobs
// checked by load_model) and through a second, read-only SQLite connection for what the typed
// API does not expose (PRAGMA integrity_check and foreign_key_check, blob lengths, tiling), so a
// damaged row is named by table and id rather than failing a whole typed read. Index files go
// through verify_index_files, which makes every check PhaseIndex::load makes except handing the
// payload to FLANN: a damaged file can never crash verify.
#include "motiondb/verify.h"

#include <sqlite3.h>

#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "motiondb/indexing.h"
#include "motiondb/phase_index.h"
#include "motiondb/sha256.h"
#include "motiondb/store.h"
#include "sqlite_statement.h"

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

class Connection {
 public:
  ~Connection() {
    if (db_ != nullptr) sqlite3_close_v2(db_);
  }
  Status open(const std::filesystem::path& path) {
    const int rc = sqlite3_open_v2(path.string().c_str(), &db_, SQLITE_OPEN_READONLY, nullptr);
    if (rc != SQLITE_OK) {
      return Error(ErrorCode::kIoError, path.string(),
                   std::string("cannot open: ") + sqlite3_errstr(rc));
    }
    sqlite3_busy_timeout(db_, 5000);
    return {};
  }
  sqlite3* get() const { return db_; }

 private:
  sqlite3* db_ = nullptr;
};

// Runs `sql` and calls row() for each result row; an SQL error becomes a failed check.
Status each_row(sqlite3* db, const std::string& sql, const std::string& where,
                const std::function<void(const sqlite::Statement&)>& row) {
  MOTIONDB_TRY(sqlite::Statement statement, sqlite::Statement::prepare(db, sql, where));
  while (true) {
    MOTIONDB_TRY(const bool more, statement.step());
    if (!more) return {};
    row(statement);
  }
}

VerifyCheck failed(const std::string& subject, const std::string& check, const Error& error) {
  return VerifyCheck{subject, check, false, error.to_string()};
}

std::string take_name(const std::map<std::int64_t, std::string>& names, std::int64_t id) {
  const auto it = names.find(id);
  return "take " + std::to_string(id) + (it == names.end() ? "" : " (" + it->second + ")");
}

void raw_checks(sqlite3* db, const std::string& where, const VerifyOptions& options,
                std::vector<VerifyCheck>* out) {
  // SQLite's own structure check.
  {
    std::vector<std::string> messages;
    const Status s = each_row(db, "PRAGMA integrity_check", where, [&](const sqlite::Statement& r) {
      messages.push_back(r.column_text(0));
    });
    if (!s.ok()) {
      out->push_back(failed("store", "integrity_check", s.error()));
    } else {
      const bool ok = messages.size() == 1 && messages[0] == "ok";
      std::string detail = ok ? "ok" : "";
      for (size_t i = 0; !ok && i < messages.size() && i < 5; ++i) {
        detail += (i ? "; " : "") + messages[i];
      }
      out->push_back({"store", "integrity_check", ok, detail});
    }
  }
  {
    Offenders bad("store", "foreign_key_check", options.max_named);
    const Status s =
        each_row(db, "PRAGMA foreign_key_check", where, [&](const sqlite::Statement& r) {
          bad.add("table " + r.column_text(0) + ", rowid " + std::to_string(r.column_int64(1)) +
                  " refers to a missing row of " + r.column_text(2));
        });
    out->push_back(s.ok() ? bad.result("no dangling references")
                          : failed("store", "foreign_key_check", s.error()));
  }

  std::map<std::int64_t, std::string> names;
  std::map<std::int64_t, std::int64_t> frames_of;
  (void)each_row(db, "SELECT id, name, frame_count FROM take", where,
                 [&](const sqlite::Statement& r) {
                   names[r.column_int64(0)] = r.column_text(1);
                   frames_of[r.column_int64(0)] = r.column_int64(2);
                 });

  // Channel blobs: frames x channels float64 values.
  {
    Offenders bad("takes", "channels = frames x channels", options.max_named);
    std::int64_t takes = 0;
    const Status s = each_row(
        db,
        "SELECT take.id, take.frame_count, skeleton.channel_count, length(take_channels.data) "
        "FROM take LEFT JOIN skeleton ON skeleton.id = take.skeleton_id "
        "LEFT JOIN take_channels ON take_channels.take_id = take.id ORDER BY take.id",
        where, [&](const sqlite::Statement& r) {
          ++takes;
          const std::int64_t id = r.column_int64(0);
          if (r.is_null(2)) {
            bad.add(take_name(names, id) + ": its skeleton row is missing");
            return;
          }
          if (r.is_null(3)) {
            bad.add(take_name(names, id) + ": no take_channels row");
            return;
          }
          const std::int64_t expected = r.column_int64(1) * r.column_int64(2) * 8;
          if (r.column_int64(3) != expected) {
            bad.add(take_name(names, id) + ": channels blob " + std::to_string(r.column_int64(3)) +
                    " bytes, expected " + std::to_string(r.column_int64(1)) + " frames x " +
                    std::to_string(r.column_int64(2)) +
                    " channels x 8 = " + std::to_string(expected));
          }
        });
    out->push_back(s.ok() ? bad.result(std::to_string(takes) + " takes")
                          : failed("takes", "channels = frames x channels", s.error()));
  }

  // Segments tile [0, frames) of each take, per scheme and hand, in order.
  {
    Offenders bad("segments", "tile each take per hand", options.max_named);
    std::int64_t segments = 0;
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
    const Status s =
        each_row(db,
                 "SELECT take_id, scheme, hand, first_frame, last_frame, id FROM segment "
                 "ORDER BY take_id, scheme, hand, first_frame, id",
                 where, [&](const sqlite::Statement& r) {
                   ++segments;
                   const std::int64_t t = r.column_int64(0);
                   const std::string sc = r.column_text(1), h = r.column_text(2);
                   if (t != take || sc != scheme || h != hand) {
                     close();
                     take = t;
                     scheme = sc;
                     hand = h;
                     next = 0;
                   }
                   const std::int64_t first = r.column_int64(3), last = r.column_int64(4);
                   if (first != next) {
                     bad.add("table segment, id " + std::to_string(r.column_int64(5)) + " (" +
                             take_name(names, t) + " " + sc + " " + h + "): starts at frame " +
                             std::to_string(first) + ", expected " + std::to_string(next) +
                             (first > next ? " (gap)" : " (overlap)"));
                   }
                   next = std::max(next, last + 1);
                 });
    close();
    out->push_back(s.ok() ? bad.result(std::to_string(segments) + " segments")
                          : failed("segments", "tile each take per hand", s.error()));
  }

  // Every segment has its feature row.
  {
    Offenders bad("segments", "features present", options.max_named);
    const Status s = each_row(
        db,
        "SELECT segment.id FROM segment LEFT JOIN segment_features "
        "ON segment_features.segment_id = segment.id WHERE segment_features.segment_id IS NULL",
        where, [&](const sqlite::Statement& r) {
          bad.add("table segment, id " + std::to_string(r.column_int64(0)) + ": no features");
        });
    out->push_back(s.ok() ? bad.result("every segment has its 69 features")
                          : failed("segments", "features present", s.error()));
  }
}

}  // namespace

bool all_passed(const std::vector<VerifyCheck>& checks) {
  for (const VerifyCheck& c : checks) {
    if (!c.passed) return false;
  }
  return true;
}

Result<std::vector<VerifyCheck>> verify_store(const std::filesystem::path& db,
                                              const VerifyOptions& options) {
  std::error_code ec;
  if (!std::filesystem::exists(db, ec)) {
    return Error(ErrorCode::kNotFound, db.string(), "no such store");
  }
  std::vector<VerifyCheck> out;
  const std::string where = db.string();

  StoreOptions store_options;
  store_options.create_if_missing = false;
  store_options.read_only = true;
  Result<Store> store = Store::open(db, store_options);
  out.push_back(
      store.ok() ? VerifyCheck{"store", "opens", true,
                               "schema version " + std::to_string(store.value().schema_version())}
                 : failed("store", "opens", store.error()));

  Connection connection;
  const Status opened = connection.open(db);
  if (!opened.ok()) {
    out.push_back(failed("store", "integrity_check", opened.error()));
    return out;
  }
  raw_checks(connection.get(), where, options, &out);
  if (!store.ok()) return out;
  const Store& s = store.value();

  // Models: each loads (blob hashes, dimensions) and has at least one metric.
  std::map<std::int64_t, ModelRecord> models;
  std::map<std::int64_t, int> output_dimension;
  {
    Offenders bad("models", "load with their metrics", options.max_named);
    std::vector<std::int64_t> ids;
    const Status listed =
        each_row(connection.get(), "SELECT id FROM model ORDER BY id", where,
                 [&](const sqlite::Statement& r) { ids.push_back(r.column_int64(0)); });
    if (!listed.ok()) bad.add(listed.error().to_string());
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
      models.emplace(id, record.value());
      output_dimension[id] = model.value().output_dimension();
    }
    out.push_back(bad.result(std::to_string(ids.size()) + " models"));
  }

  // Phase index rows against their model and the store.
  std::vector<PhaseIndexRecord> rows;
  {
    Offenders bad("phase_index", "rows fit models and segments", options.max_named);
    for (const auto& [id, record] : models) {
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
        if (r.dimension != output_dimension[id]) {
          bad.add(name + ": dimension " + std::to_string(r.dimension) + ", the model's " +
                  std::to_string(output_dimension[id]));
        }
        const Result<std::vector<SegmentRecord>> segments =
            s.list_segments(Scheme::kFivePhase, r.phase);
        if (segments.ok() && static_cast<std::int64_t>(segments.value().size()) != r.points) {
          bad.add(name + ": " + std::to_string(r.points) + " points, the store has " +
                  std::to_string(segments.value().size()) +
                  " segments of the phase (stale; run "
                  "`motiondb index --db " +
                  where + "`)");
        }
      }
    }
    const Result<std::optional<std::int64_t>> latest = s.latest_model();
    if (latest.ok() && latest.value().has_value()) {
      bool any = false;
      for (const PhaseIndexRecord& r : rows) any = any || r.model_id == *latest.value();
      if (!any) {
        bad.add("model " + std::to_string(*latest.value()) +
                " (the newest) has no indices; run `motiondb index --db " + where + "`");
      }
    }
    out.push_back(bad.result(std::to_string(rows.size()) + " rows"));
  }

  // Each recorded index: files, hashes and identity against the store.
  for (const PhaseIndexRecord& r : rows) {
    const std::string subject =
        std::string("index ") + phase_name(r.phase) + " (model " + std::to_string(r.model_id) + ")";
    std::filesystem::path header = r.header_path;
    if (options.index_dir) header = *options.index_dir / header.filename();
    std::ifstream in(header, std::ios::binary);
    if (!in) {
      out.push_back({subject, "files", false,
                     header.string() + ": missing; run `motiondb index --db " + where + "`"});
      continue;
    }
    std::ostringstream bytes;
    bytes << in.rdbuf();
    const bool same_hash = to_hex(sha256(bytes.str())) == r.header_sha256;

    const ModelRecord& model = models.at(r.model_id);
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
    const Result<Sha256Digest> segments = phase_segments_sha256(s, r.phase);
    if (segments.ok()) identity.segments_sha256 = segments.value();
    const Result<IndexHeaderInfo> info = verify_index_files(header, identity, where);
    if (!info.ok()) {
      out.push_back({subject, "header, payload, identity", false, info.error().to_string()});
      continue;
    }
    if (!same_hash) {
      out.push_back(
          {subject, "header, payload, identity", false,
           header.string() +
               ": the header's SHA-256 differs from the one recorded in "
               "table phase_index (rewritten by another build?); run `motiondb index --db " +
               where + "`"});
      continue;
    }
    out.push_back({subject, "header, payload, identity", true,
                   header.filename().string() + ": " + std::to_string(info.value().num_points) +
                       " points x " + std::to_string(info.value().feature_dim) + ", " +
                       index_algorithm_name(info.value().algorithm)});
  }
  return out;
}

}  // namespace motiondb
