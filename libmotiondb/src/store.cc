#include "motiondb/store.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <sstream>
#include <system_error>

#include "byte_codec.h"
#include "motiondb/sha256.h"
#include "schema_migrations.h"
#include "sqlite_statement.h"
#include "store_impl.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;
using sqlite::Statement;

// --- Schema: migrations and verification ----------------------------------------------------

std::string migration_sha256(const internal::SchemaMigration& migration) {
  return to_hex(sha256(migration.sql));
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm parts{};
  gmtime_r(&now, &parts);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &parts);
  return text;
}

std::string hex32(std::int64_t value) {
  char text[16];
  std::snprintf(text, sizeof(text), "0x%08x", static_cast<unsigned>(value & 0xffffffff));
  return text;
}

// Applies migrations from_version+1 .. library version in one transaction.
Status migrate(Store::Impl& impl, int from_version) {
  const std::string where = impl.where();
  MOTIONDB_TRY_STATUS(
      sqlite::execute(impl.db, "BEGIN IMMEDIATE", where, "starting the schema migration"));
  auto apply = [&]() -> Status {
    // Another process may have migrated the store while we waited for the lock.
    MOTIONDB_TRY(const std::int64_t current,
                 sqlite::query_int(impl.db, "PRAGMA user_version", where));
    if (current != from_version) {
      // Nothing left to do, but the transaction must still end: it holds the write lock.
      if (current == internal::kNumSchemaMigrations) {
        return sqlite::execute(impl.db, "ROLLBACK", where, "ending the schema migration");
      }
      return Error(ErrorCode::kCorrupt, where,
                   "schema version changed from " + std::to_string(from_version) + " to " +
                       std::to_string(current) + " during migration");
    }
    const std::string applied_at = utc_now();
    for (int v = from_version + 1; v <= internal::kNumSchemaMigrations; ++v) {
      const internal::SchemaMigration& migration = internal::kSchemaMigrations[v - 1];
      MOTIONDB_TRY_STATUS(sqlite::execute(impl.db, migration.sql, where,
                                          std::string("applying ") + migration.name));
      MOTIONDB_TRY(Statement record,
                   impl.prepare("INSERT INTO schema_migration (version, name, sha256, applied_at) "
                                "VALUES (?, ?, ?, ?)",
                                impl.where("schema_migration")));
      MOTIONDB_TRY_STATUS(
          record.bind_all(v, migration.name, migration_sha256(migration), applied_at));
      MOTIONDB_TRY_STATUS(record.run());
    }
    // Pragmas take no parameters; both values are our own integer constants.
    const std::string pragmas =
        "PRAGMA application_id = " + std::to_string(kStoreApplicationId) +
        "; PRAGMA user_version = " + std::to_string(internal::kNumSchemaMigrations);
    MOTIONDB_TRY_STATUS(sqlite::execute(impl.db, pragmas.c_str(), where, "recording the version"));
    return sqlite::execute(impl.db, "COMMIT", where, "committing the schema migration");
  };
  Status status = apply();
  if (!status.ok()) (void)sqlite::execute(impl.db, "ROLLBACK", where, "rolling back");
  return status;
}

struct ObjectShape {
  std::string type;                  // table, index, view
  std::vector<std::string> columns;  // tables: "name type notnull pk"
};

// Tables, indices and views (excluding SQLite's own) with the columns of each table.
Result<std::map<std::string, ObjectShape>> schema_shape(sqlite3* db, const std::string& where) {
  std::map<std::string, ObjectShape> shape;
  MOTIONDB_TRY(Statement objects,
               Statement::prepare(db,
                                  "SELECT type, name FROM sqlite_master WHERE type IN "
                                  "('table', 'index', 'view') AND name NOT LIKE 'sqlite\\_%' "
                                  "ESCAPE '\\'",
                                  where));
  for (;;) {
    MOTIONDB_TRY(const bool row, objects.step());
    if (!row) break;
    shape[objects.column_text(1)].type = objects.column_text(0);
  }
  for (auto& [name, object] : shape) {
    if (object.type != "table") continue;
    MOTIONDB_TRY(Statement columns,
                 Statement::prepare(db,
                                    "SELECT name, type, \"notnull\", pk FROM pragma_table_info(?) "
                                    "ORDER BY cid",
                                    where));
    MOTIONDB_TRY_STATUS(columns.bind(1, name));
    for (;;) {
      MOTIONDB_TRY(const bool row, columns.step());
      if (!row) break;
      object.columns.push_back(columns.column_text(0) + " " + columns.column_text(1) +
                               (columns.column_int64(2) != 0 ? " NOT NULL" : "") +
                               (columns.column_int64(3) != 0 ? " PRIMARY KEY" : ""));
    }
  }
  return shape;
}

std::string join(const std::vector<std::string>& parts, const char* separator) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += separator;
    out += parts[i];
  }
  return out;
}

// The store must hold every table, index and view that migrations 1..version create, with the same
// columns, and must record the same migration texts.
Status verify_schema(Store::Impl& impl, int version) {
  const std::string where = impl.where();
  sqlite3* reference = nullptr;
  if (sqlite3_open_v2(":memory:", &reference, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    sqlite3_close(reference);
    return Error(ErrorCode::kInternal, where, "cannot open an in-memory database");
  }
  std::unique_ptr<sqlite3, int (*)(sqlite3*)> reference_guard(reference, sqlite3_close);
  for (int v = 1; v <= version; ++v) {
    MOTIONDB_TRY_STATUS(sqlite::execute(reference, internal::kSchemaMigrations[v - 1].sql,
                                        internal::kSchemaMigrations[v - 1].name,
                                        "building the reference schema"));
  }
  MOTIONDB_TRY(const auto expected, schema_shape(reference, "reference schema"));
  MOTIONDB_TRY(const auto actual, schema_shape(impl.db, where));
  const std::string version_text = "schema version " + std::to_string(version);
  for (const auto& [name, object] : expected) {
    const auto found = actual.find(name);
    if (found == actual.end() || found->second.type != object.type) {
      return Error(ErrorCode::kCorrupt, where,
                   object.type + " " + name + " is missing (" + version_text + " defines it)");
    }
    if (found->second.columns != object.columns) {
      return Error(ErrorCode::kCorrupt, impl.where(name),
                   "columns (" + join(found->second.columns, ", ") + ") differ from " +
                       version_text + "'s (" + join(object.columns, ", ") + ")");
    }
  }
  MOTIONDB_TRY(Statement recorded,
               impl.prepare("SELECT version, name, sha256 FROM schema_migration ORDER BY version",
                            impl.where("schema_migration")));
  int next = 1;
  for (;; ++next) {
    MOTIONDB_TRY(const bool row, recorded.step());
    if (!row) break;
    const std::int64_t v = recorded.column_int64(0);
    if (v != next || v > version) {
      return Error(ErrorCode::kCorrupt, impl.where("schema_migration"),
                   "unexpected migration " + std::to_string(v) + " (" + version_text + ")");
    }
    const internal::SchemaMigration& migration = internal::kSchemaMigrations[v - 1];
    const std::string expected_sha = migration_sha256(migration);
    if (recorded.column_text(2) != expected_sha) {
      return Error(ErrorCode::kCorrupt, impl.where("schema_migration", v, "version"),
                   std::string(migration.name) + " was applied with sha256 " +
                       recorded.column_text(2) + " but this motiondb embeds " + expected_sha +
                       " (a released migration was edited)");
    }
  }
  if (next != version + 1) {
    return Error(ErrorCode::kCorrupt, impl.where("schema_migration"),
                 "records " + std::to_string(next - 1) + " migrations, " + version_text +
                     " needs " + std::to_string(version));
  }
  return Status();
}

// Identity checks on a freshly opened connection, then migration and verification.
Status prepare_schema(Store::Impl& impl, const StoreOptions& options) {
  const std::string where = impl.where();
  // The three identity reads share one read transaction, hence one snapshot: read one by one,
  // another process creating the same store could commit its migration between two of them (seen
  // as "no schema version but 33 schema objects"). The first read of the file header: a file that
  // is not SQLite fails here (SQLITE_NOTADB).
  MOTIONDB_TRY_STATUS(sqlite::execute(impl.db, "BEGIN", where, "reading the store's identity"));
  Result<std::int64_t> application_id = sqlite::query_int(impl.db, "PRAGMA application_id", where);
  Result<std::int64_t> user_version_read =
      application_id.ok() ? sqlite::query_int(impl.db, "PRAGMA user_version", where)
                          : Result<std::int64_t>(application_id.error());
  Result<std::int64_t> objects_read =
      user_version_read.ok()
          ? sqlite::query_int(impl.db, "SELECT count(*) FROM sqlite_master", where)
          : Result<std::int64_t>(user_version_read.error());
  const Status ended = sqlite::execute(impl.db, objects_read.ok() ? "COMMIT" : "ROLLBACK", where,
                                       "reading the store's identity");
  if (!application_id.ok()) {
    return Error(application_id.error().code(), where,
                 "not a motiondb store: " + application_id.error().what());
  }
  MOTIONDB_TRY(const std::int64_t user_version, std::move(user_version_read));
  MOTIONDB_TRY(const std::int64_t objects, std::move(objects_read));
  MOTIONDB_TRY_STATUS(ended);
  const int library = internal::kNumSchemaMigrations;
  if (user_version == 0) {
    if (objects > 0 || application_id.value() != 0) {
      return Error(ErrorCode::kCorrupt, where,
                   "not a motiondb store: a SQLite database with " + std::to_string(objects) +
                       " schema objects, application_id " + hex32(application_id.value()) +
                       " and no schema version");
    }
  } else if (application_id.value() != kStoreApplicationId) {
    return Error(ErrorCode::kCorrupt, where,
                 "not a motiondb store: application_id is " + hex32(application_id.value()) +
                     ", a motiondb store has " + hex32(kStoreApplicationId));
  }
  if (user_version < 0 || user_version > library) {
    return Error(ErrorCode::kUnsupported, where,
                 "store has schema version " + std::to_string(user_version) +
                     ", this motiondb knows versions up to " + std::to_string(library) +
                     "; use a newer motiondb");
  }
  if (!options.read_only) {
    // WAL cannot be switched on inside a transaction, so before migrating. In-memory stores
    // answer "memory".
    MOTIONDB_TRY(Statement journal, impl.prepare("PRAGMA journal_mode = WAL", where));
    MOTIONDB_TRY(const bool row, journal.step());
    (void)row;
    MOTIONDB_TRY_STATUS(
        sqlite::execute(impl.db, "PRAGMA synchronous = NORMAL", where, "setting synchronous"));
  }
  if (user_version < library) {
    if (options.read_only) {
      return Error(ErrorCode::kStale, where,
                   "store has schema version " + std::to_string(user_version) +
                       ", this motiondb writes " + std::to_string(library) +
                       "; open it read-write once (e.g. with `motiondb import`) to migrate it");
    }
    MOTIONDB_TRY_STATUS(migrate(impl, static_cast<int>(user_version)));
  }
  MOTIONDB_TRY(const std::int64_t version,
               sqlite::query_int(impl.db, "PRAGMA user_version", where));
  MOTIONDB_TRY_STATUS(verify_schema(impl, static_cast<int>(version)));
  impl.schema_version = static_cast<int>(version);
  return Status();
}

// --- Encodings --------------------------------------------------------------------------------

// SQLite stores a REAL -0.0 as the integer 0, so the hash sees +0.0 for both.
double canonical_zero(double value) { return value == 0.0 ? 0.0 : value; }

std::string channels_text(const std::vector<ChannelType>& channels) {
  std::string text;
  for (ChannelType type : channels) {
    if (!text.empty()) text += ' ';
    text += channel_name(type);
  }
  return text;
}

std::optional<ChannelType> channel_from_name(std::string_view name) {
  for (int t = 0; t <= static_cast<int>(ChannelType::kZrotation); ++t) {
    const auto type = static_cast<ChannelType>(t);
    if (name == channel_name(type)) return type;
  }
  return std::nullopt;
}

std::vector<std::string> split_words(std::string_view text) {
  std::vector<std::string> words;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && text[i] == ' ') ++i;
    const std::size_t start = i;
    while (i < text.size() && text[i] != ' ') ++i;
    if (i > start) words.emplace_back(text.substr(start, i - start));
  }
  return words;
}

std::vector<std::string> rig_roles(const Skeleton& skeleton, const HandRig& rig) {
  std::vector<std::string> roles;
  roles.reserve(skeleton.joints.size());
  for (int i = 0; i < skeleton.num_joints(); ++i) roles.push_back(rig.role(i));
  return roles;
}

std::string skeleton_hash(const Skeleton& skeleton, const std::vector<std::string>& roles) {
  byte_codec::ByteWriter bytes(std::string("motiondb.skeleton.v1", 21));  // with its NUL
  bytes.f64(canonical_zero(skeleton.metres_per_unit));
  bytes.u32(static_cast<std::uint32_t>(skeleton.joints.size()));
  for (std::size_t i = 0; i < skeleton.joints.size(); ++i) {
    const Joint& joint = skeleton.joints[i];
    bytes.string(joint.name);
    bytes.i32(joint.parent);
    for (int k = 0; k < 3; ++k) bytes.f64(canonical_zero(joint.offset[k]));
    bytes.f64(canonical_zero(joint.axis.w()));
    bytes.f64(canonical_zero(joint.axis.x()));
    bytes.f64(canonical_zero(joint.axis.y()));
    bytes.f64(canonical_zero(joint.axis.z()));
    bytes.string(channels_text(joint.channels));
    bytes.i32(joint.first_channel);
    bytes.u8(joint.end_site ? 1 : 0);
    bytes.string(i < roles.size() ? roles[i] : std::string());
  }
  return to_hex(sha256(bytes.data()));
}

std::string encode_channels(const ChannelMatrix& channels) {
  byte_codec::ByteWriter bytes;
  bytes.reserve(static_cast<std::size_t>(channels.size()) * 8);
  for (Eigen::Index r = 0; r < channels.rows(); ++r) {
    for (Eigen::Index c = 0; c < channels.cols(); ++c) bytes.f64(channels(r, c));
  }
  return bytes.take();
}

void decode_channels(std::string_view bytes, ChannelMatrix* channels) {
  std::size_t at = 0;
  for (Eigen::Index r = 0; r < channels->rows(); ++r) {
    for (Eigen::Index c = 0; c < channels->cols(); ++c, at += 8) {
      (*channels)(r, c) = byte_codec::get_f64_at(bytes, at);
    }
  }
}

bool is_hex_digest(std::string_view text) {
  return text.size() == 64 && std::all_of(text.begin(), text.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

constexpr const char* kTakeColumns =
    "id, session_id, source_path, name, sha256, format, skeleton_source, frame_time, frame_count, "
    "gesture, has_fingers, skeleton_id";

TakeRecord read_take_row(const Statement& stmt) {
  TakeRecord take;
  take.id = stmt.column_int64(0);
  take.session_id = stmt.column_int64(1);
  take.source_path = stmt.column_text(2);
  take.name = stmt.column_text(3);
  take.sha256 = stmt.column_text(4);
  take.format = stmt.column_text(5);
  take.skeleton_source = stmt.column_optional_text(6);
  take.frame_time = stmt.column_double(7);
  take.frame_count = stmt.column_int64(8);
  take.gesture = stmt.column_optional_text(9);
  take.has_fingers = stmt.column_int64(10) != 0;
  take.skeleton_id = stmt.column_int64(11);
  return take;
}

// Text for the dump: printable ASCII as is, everything else as \xNN, so any bytes show.
std::string dump_text(std::string_view text) {
  std::string out = "'";
  for (unsigned char c : text) {
    if (c >= 0x20 && c < 0x7f && c != '\\' && c != '\'') {
      out.push_back(static_cast<char>(c));
    } else {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02x", c);
      out += escaped;
    }
  }
  return out + "'";
}

std::string quote_identifier(std::string_view name) {
  std::string out = "\"";
  for (char c : name) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  return out + "\"";
}

}  // namespace

// --- Store ------------------------------------------------------------------------------------

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&& other) noexcept = default;
Store& Store::operator=(Store&& other) noexcept = default;
Store::~Store() = default;

int Store::library_schema_version() { return internal::kNumSchemaMigrations; }
int Store::schema_version() const { return impl_->schema_version; }
const std::filesystem::path& Store::path() const { return impl_->path; }
bool Store::in_transaction() const { return impl_->in_transaction; }

Result<Store> Store::open(const std::filesystem::path& path, const StoreOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  const std::string where = impl->where();
  const bool in_memory = path == ":memory:";
  if (!in_memory) {
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (fs::is_directory(status)) {
      return Error(ErrorCode::kIoError, where, "is a directory, not a store file");
    }
    if (!fs::exists(status) && (!options.create_if_missing || options.read_only)) {
      return Error(ErrorCode::kNotFound, where,
                   "no such store (`motiondb import --db FILE ...` creates one)");
    }
  }
  int flags = options.read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (!options.read_only && options.create_if_missing) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &impl->db, flags, nullptr);
  if (rc != SQLITE_OK) return sqlite::make_error(impl->db, rc, where, "opening the store");
  sqlite3_extended_result_codes(impl->db, 1);
  sqlite3_db_config(impl->db, SQLITE_DBCONFIG_DEFENSIVE, 1, static_cast<int*>(nullptr));
  sqlite3_busy_timeout(impl->db, options.busy_timeout_ms);
  MOTIONDB_TRY_STATUS(
      sqlite::execute(impl->db, "PRAGMA foreign_keys = ON", where, "enabling foreign keys"));
  MOTIONDB_TRY_STATUS(prepare_schema(*impl, options));
  Store store(std::move(impl));
  if (!options.read_only) {
    // A store segmented before schema 4 lists only the paper's 69 in feature_def: complete it
    // (a store never segmented keeps an empty feature_def, as a new one).
    MOTIONDB_TRY(const std::int64_t defs,
                 sqlite::query_int(store.impl_->db, "SELECT count(*) FROM feature_def", where));
    if (defs > 0) MOTIONDB_TRY_STATUS(store.ensure_feature_defs());
  }
  return store;
}

Result<Transaction> Store::begin() {
  if (impl_->in_transaction) {
    return Error(ErrorCode::kInvalidInput, impl_->where(),
                 "a transaction is already open on this store");
  }
  MOTIONDB_TRY_STATUS(
      sqlite::execute(impl_->db, "BEGIN IMMEDIATE", impl_->where(), "starting a transaction"));
  impl_->in_transaction = true;
  return Transaction(impl_.get());
}

Transaction::Transaction(Transaction&& other) noexcept
    : impl_(std::exchange(other.impl_, nullptr)) {}

Transaction& Transaction::operator=(Transaction&& other) noexcept {
  if (this != &other) {
    (void)rollback();
    impl_ = std::exchange(other.impl_, nullptr);
  }
  return *this;
}

Transaction::~Transaction() { (void)rollback(); }

Status Transaction::commit() {
  if (impl_ == nullptr) {
    return Error(ErrorCode::kInvalidInput, "", "commit on a transaction that is not open");
  }
  Status status = sqlite::execute(impl_->db, "COMMIT", impl_->where(), "committing");
  if (!status.ok()) {
    (void)rollback();
    return status;
  }
  impl_->in_transaction = false;
  impl_ = nullptr;
  return Status();
}

Status Transaction::rollback() {
  if (impl_ == nullptr) return Status();
  Store::Impl* impl = std::exchange(impl_, nullptr);
  impl->in_transaction = false;
  // A failed COMMIT may already have ended the transaction; then there is nothing to undo.
  if (sqlite3_get_autocommit(impl->db) != 0) return Status();
  return sqlite::execute(impl->db, "ROLLBACK", impl->where(), "rolling back");
}

Result<SessionId> Store::insert_import_session(std::string_view command_line) {
  MOTIONDB_TRY(Statement insert,
               impl_->prepare("INSERT INTO import_session (started_at, tool_version, command_line) "
                              "VALUES (?, ?, ?)",
                              impl_->where("import_session")));
  MOTIONDB_TRY_STATUS(insert.bind_all(utc_now(), MOTIONDB_VERSION_STRING, command_line));
  MOTIONDB_TRY_STATUS(insert.run());
  return sqlite3_last_insert_rowid(impl_->db);
}

Result<SkeletonId> Store::insert_skeleton(const Skeleton& skeleton, const HandRig& rig) {
  const std::string where = impl_->where("skeleton");
  Status valid = skeleton.validate(skeleton.name);
  if (!valid.ok()) {
    return Error(ErrorCode::kInvalidInput, where,
                 "refusing an invalid skeleton: " + valid.error().to_string());
  }
  const std::vector<std::string> roles = rig_roles(skeleton, rig);
  const std::string hash = skeleton_hash(skeleton, roles);
  MOTIONDB_TRY(Statement find, impl_->prepare("SELECT id FROM skeleton WHERE sha256 = ?", where));
  MOTIONDB_TRY_STATUS(find.bind(1, hash));
  MOTIONDB_TRY(const bool found, find.step());
  if (found) return find.column_int64(0);

  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(Statement insert,
               impl_->prepare("INSERT INTO skeleton (name, joint_count, channel_count, "
                              "metres_per_unit, has_fingers, sha256) VALUES (?, ?, ?, ?, ?, ?)",
                              where));
  MOTIONDB_TRY_STATUS(insert.bind_all(skeleton.name, skeleton.num_joints(), skeleton.num_channels(),
                                      skeleton.metres_per_unit, rig.has_fingers(), hash));
  MOTIONDB_TRY_STATUS(insert.run());
  const SkeletonId id = sqlite3_last_insert_rowid(impl_->db);

  MOTIONDB_TRY(Statement joint,
               impl_->prepare("INSERT INTO joint (skeleton_id, idx, name, parent, offset_x, "
                              "offset_y, offset_z, axis_w, axis_x, axis_y, axis_z, channels, "
                              "first_channel, end_site, role) "
                              "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                              impl_->where("joint", id, "skeleton_id")));
  for (int i = 0; i < skeleton.num_joints(); ++i) {
    const Joint& j = skeleton.joints[static_cast<std::size_t>(i)];
    const std::string& role = roles[static_cast<std::size_t>(i)];
    MOTIONDB_TRY_STATUS(joint.bind_all(id, i, j.name, j.parent, j.offset.x(), j.offset.y(),
                                       j.offset.z(), j.axis.w(), j.axis.x(), j.axis.y(), j.axis.z(),
                                       channels_text(j.channels), j.first_channel, j.end_site));
    if (role.empty()) {
      MOTIONDB_TRY_STATUS(joint.bind_null(15));
    } else {
      MOTIONDB_TRY_STATUS(joint.bind(15, role));
    }
    MOTIONDB_TRY_STATUS(joint.run());
    MOTIONDB_TRY_STATUS(joint.reset());
  }
  MOTIONDB_TRY_STATUS(savepoint.release());
  return id;
}

Result<TakeId> Store::insert_take(SessionId session, const NewTake& take, SkeletonId skeleton,
                                  const Motion& motion) {
  const std::string where = impl_->where("take");
  auto invalid = [&](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, where, take.source_path + ": " + what);
  };
  if (!is_hex_digest(take.sha256)) return invalid("sha256 must be 64 lower-case hex digits");
  if (take.format != "bvh" && take.format != "amc") {
    return invalid("format must be 'bvh' or 'amc', not '" + take.format + "'");
  }
  if (take.gesture.has_value() && take.gesture->empty()) return invalid("empty gesture label");
  if (!(motion.frame_time > 0.0) || !std::isfinite(motion.frame_time)) {
    return invalid("frame time must be positive and finite");
  }
  if (motion.channels.cols() != motion.skeleton.num_channels()) {
    return invalid("channel matrix has " + std::to_string(motion.channels.cols()) +
                   " columns, the skeleton " + std::to_string(motion.skeleton.num_channels()) +
                   " channels");
  }
  MOTIONDB_TRY(Statement skeleton_row,
               impl_->prepare("SELECT channel_count FROM skeleton WHERE id = ?",
                              impl_->where("skeleton", skeleton)));
  MOTIONDB_TRY_STATUS(skeleton_row.bind(1, skeleton));
  MOTIONDB_TRY(const bool has_skeleton, skeleton_row.step());
  if (!has_skeleton) {
    return Error(ErrorCode::kNotFound, impl_->where("skeleton", skeleton), "no such skeleton");
  }
  if (skeleton_row.column_int64(0) != motion.channels.cols()) {
    return invalid("motion has " + std::to_string(motion.channels.cols()) + " channels, skeleton " +
                   std::to_string(skeleton) + " has " +
                   std::to_string(skeleton_row.column_int64(0)));
  }
  MOTIONDB_TRY(const std::optional<TakeId> existing, find_take_by_sha256(take.sha256));
  if (existing.has_value()) {
    return invalid("a file with sha256 " + take.sha256 + " is already imported as take " +
                   std::to_string(*existing));
  }
  const std::int64_t bytes = static_cast<std::int64_t>(motion.channels.size()) * 8;
  const std::int64_t limit = sqlite3_limit(impl_->db, SQLITE_LIMIT_LENGTH, -1);
  if (bytes > limit) {
    return Error(ErrorCode::kLimitExceeded, where,
                 take.source_path + ": channel matrix of " + std::to_string(bytes) +
                     " bytes exceeds the store's limit of " + std::to_string(limit) + " bytes");
  }

  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(Statement insert,
               impl_->prepare("INSERT INTO take (session_id, source_path, name, sha256, format, "
                              "skeleton_source, frame_time, frame_count, gesture, has_fingers, "
                              "skeleton_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                              where));
  MOTIONDB_TRY_STATUS(insert.bind_all(
      session, take.source_path, take.name, take.sha256, take.format, take.skeleton_source,
      motion.frame_time, motion.num_frames(), take.gesture, take.has_fingers, skeleton));
  MOTIONDB_TRY_STATUS(insert.run());
  const TakeId id = sqlite3_last_insert_rowid(impl_->db);

  const std::string data = encode_channels(motion.channels);
  MOTIONDB_TRY(Statement channels,
               impl_->prepare("INSERT INTO take_channels (take_id, data) VALUES (?, ?)",
                              impl_->where("take_channels", id, "take_id")));
  MOTIONDB_TRY_STATUS(channels.bind(1, id));
  MOTIONDB_TRY_STATUS(channels.bind_blob(2, data.data(), data.size()));
  MOTIONDB_TRY_STATUS(channels.run());
  MOTIONDB_TRY_STATUS(savepoint.release());
  return id;
}

Status Store::delete_take(TakeId take) {
  const std::string where = impl_->where("take", take);
  MOTIONDB_TRY(Statement find, impl_->prepare("SELECT skeleton_id FROM take WHERE id = ?", where));
  MOTIONDB_TRY_STATUS(find.bind(1, take));
  MOTIONDB_TRY(const bool found, find.step());
  if (!found) return Error(ErrorCode::kNotFound, where, "no such take");
  const SkeletonId skeleton = find.column_int64(0);

  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(Statement remove, impl_->prepare("DELETE FROM take WHERE id = ?", where));
  MOTIONDB_TRY_STATUS(remove.bind(1, take));
  MOTIONDB_TRY_STATUS(remove.run());
  MOTIONDB_TRY(Statement orphan, impl_->prepare("DELETE FROM skeleton WHERE id = ?1 AND NOT EXISTS "
                                                "(SELECT 1 FROM take WHERE skeleton_id = ?1)",
                                                impl_->where("skeleton", skeleton)));
  MOTIONDB_TRY_STATUS(orphan.bind(1, skeleton));
  MOTIONDB_TRY_STATUS(orphan.run());
  return savepoint.release();
}

Result<std::optional<TakeId>> Store::find_take_by_sha256(std::string_view sha256_hex) const {
  MOTIONDB_TRY(Statement find,
               impl_->prepare("SELECT id FROM take WHERE sha256 = ?", impl_->where("take")));
  MOTIONDB_TRY_STATUS(find.bind(1, lower(sha256_hex)));
  MOTIONDB_TRY(const bool found, find.step());
  if (!found) return std::optional<TakeId>();
  return std::optional<TakeId>(find.column_int64(0));
}

Result<TakeRecord> Store::get_take(TakeId take) const {
  const std::string where = impl_->where("take", take);
  MOTIONDB_TRY(
      Statement select,
      impl_->prepare(std::string("SELECT ") + kTakeColumns + " FROM take WHERE id = ?", where));
  MOTIONDB_TRY_STATUS(select.bind(1, take));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return Error(ErrorCode::kNotFound, where, "no such take");
  return read_take_row(select);
}

Result<std::vector<TakeRecord>> Store::list_takes() const {
  MOTIONDB_TRY(Statement select,
               impl_->prepare(std::string("SELECT ") + kTakeColumns + " FROM take ORDER BY id",
                              impl_->where("take")));
  std::vector<TakeRecord> takes;
  for (;;) {
    MOTIONDB_TRY(const bool row, select.step());
    if (!row) break;
    takes.push_back(read_take_row(select));
  }
  return takes;
}

Result<StoredSkeleton> Store::load_skeleton(SkeletonId skeleton) const {
  const std::string where = impl_->where("skeleton", skeleton);
  MOTIONDB_TRY(Statement select,
               impl_->prepare("SELECT name, joint_count, channel_count, metres_per_unit, "
                              "has_fingers, sha256 FROM skeleton WHERE id = ?",
                              where));
  MOTIONDB_TRY_STATUS(select.bind(1, skeleton));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return Error(ErrorCode::kNotFound, where, "no such skeleton");
  StoredSkeleton stored;
  stored.id = skeleton;
  stored.skeleton.name = select.column_text(0);
  const std::int64_t joint_count = select.column_int64(1);
  const std::int64_t channel_count = select.column_int64(2);
  stored.skeleton.metres_per_unit = select.column_double(3);
  stored.has_fingers = select.column_int64(4) != 0;
  stored.sha256 = select.column_text(5);

  const std::string joint_where = impl_->where("joint", skeleton, "skeleton_id");
  MOTIONDB_TRY(Statement joints,
               impl_->prepare("SELECT idx, name, parent, offset_x, offset_y, offset_z, axis_w, "
                              "axis_x, axis_y, axis_z, channels, first_channel, end_site, role "
                              "FROM joint WHERE skeleton_id = ? ORDER BY idx",
                              joint_where));
  MOTIONDB_TRY_STATUS(joints.bind(1, skeleton));
  for (;;) {
    MOTIONDB_TRY(const bool row, joints.step());
    if (!row) break;
    const std::int64_t idx = joints.column_int64(0);
    const std::string row_where = joint_where + ", idx " + std::to_string(idx);
    if (idx != static_cast<std::int64_t>(stored.skeleton.joints.size())) {
      return Error(ErrorCode::kCorrupt, row_where,
                   "joint indices are not 0.." + std::to_string(joint_count - 1));
    }
    Joint joint;
    joint.name = joints.column_text(1);
    joint.parent = static_cast<int>(joints.column_int64(2));
    joint.offset =
        Eigen::Vector3d(joints.column_double(3), joints.column_double(4), joints.column_double(5));
    joint.axis = Eigen::Quaterniond(joints.column_double(6), joints.column_double(7),
                                    joints.column_double(8), joints.column_double(9));
    for (const std::string& word : split_words(joints.column_text(10))) {
      const std::optional<ChannelType> type = channel_from_name(word);
      if (!type.has_value()) {
        return Error(ErrorCode::kCorrupt, row_where, "unknown channel '" + word + "'");
      }
      joint.channels.push_back(*type);
    }
    joint.first_channel = static_cast<int>(joints.column_int64(11));
    joint.end_site = joints.column_int64(12) != 0;
    stored.roles.push_back(joints.is_null(13) ? std::string() : joints.column_text(13));
    stored.skeleton.joints.push_back(std::move(joint));
  }
  if (static_cast<std::int64_t>(stored.skeleton.joints.size()) != joint_count) {
    return Error(ErrorCode::kCorrupt, where,
                 "joint_count is " + std::to_string(joint_count) + " but table joint has " +
                     std::to_string(stored.skeleton.joints.size()) + " rows");
  }
  Status valid = stored.skeleton.validate(where);
  if (!valid.ok()) return Error(ErrorCode::kCorrupt, where, valid.error().what());
  if (stored.skeleton.num_channels() != channel_count) {
    return Error(ErrorCode::kCorrupt, where,
                 "channel_count is " + std::to_string(channel_count) + " but the joints have " +
                     std::to_string(stored.skeleton.num_channels()) + " channels");
  }
  if (skeleton_hash(stored.skeleton, stored.roles) != stored.sha256) {
    return Error(ErrorCode::kCorrupt, where,
                 "joints do not match the skeleton's sha256 (rows were edited)");
  }
  stored.rig = rig_from_roles(stored.roles);
  return stored;
}

Result<StoredTake> Store::load_take(TakeId take) const {
  MOTIONDB_TRY(TakeRecord record, get_take(take));
  MOTIONDB_TRY(StoredSkeleton skeleton, load_skeleton(record.skeleton_id));
  const std::string where = impl_->where("take_channels", take, "take_id");
  MOTIONDB_TRY(Statement select,
               impl_->prepare("SELECT data FROM take_channels WHERE take_id = ?", where));
  MOTIONDB_TRY_STATUS(select.bind(1, take));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return Error(ErrorCode::kCorrupt, where, "the take has no channel data");
  const std::string_view data = select.column_blob(0);
  const std::int64_t channels = skeleton.skeleton.num_channels();
  if (record.frame_count < 0 ||
      static_cast<std::uint64_t>(data.size()) != static_cast<std::uint64_t>(record.frame_count) *
                                                     static_cast<std::uint64_t>(channels) * 8) {
    return Error(ErrorCode::kCorrupt, where,
                 "data has " + std::to_string(data.size()) + " bytes, expected frame_count " +
                     std::to_string(record.frame_count) + " x " + std::to_string(channels) +
                     " channels x 8");
  }
  StoredTake stored;
  stored.motion.skeleton = std::move(skeleton.skeleton);
  stored.motion.frame_time = record.frame_time;
  stored.motion.channels.resize(record.frame_count, channels);
  decode_channels(data, &stored.motion.channels);
  stored.rig = std::move(skeleton.rig);
  stored.record = std::move(record);
  return stored;
}

Result<Motion> Store::load_motion(TakeId take) const {
  MOTIONDB_TRY(StoredTake stored, load_take(take));
  return std::move(stored.motion);
}

Result<StoreSummary> Store::summary() const {
  StoreSummary summary;
  summary.schema_version = impl_->schema_version;
  const std::string where = impl_->where();
  MOTIONDB_TRY(summary.sessions,
               sqlite::query_int(impl_->db, "SELECT count(*) FROM import_session", where));
  MOTIONDB_TRY(summary.takes, sqlite::query_int(impl_->db, "SELECT count(*) FROM take", where));
  MOTIONDB_TRY(summary.takes_with_fingers,
               sqlite::query_int(impl_->db, "SELECT count(*) FROM take WHERE has_fingers", where));
  MOTIONDB_TRY(
      summary.unlabelled_takes,
      sqlite::query_int(impl_->db, "SELECT count(*) FROM take WHERE gesture IS NULL", where));

  MOTIONDB_TRY(Statement formats,
               impl_->prepare("SELECT format, count(*), sum(frame_count), "
                              "sum(frame_count * frame_time) FROM take GROUP BY format "
                              "ORDER BY format",
                              impl_->where("take")));
  for (;;) {
    MOTIONDB_TRY(const bool row, formats.step());
    if (!row) break;
    summary.formats.push_back({formats.column_text(0), formats.column_int64(1),
                               formats.column_int64(2), formats.column_double(3)});
  }

  MOTIONDB_TRY(Statement gestures,
               impl_->prepare("SELECT gesture, count(*), sum(frame_count), "
                              "sum(frame_count * frame_time) FROM take WHERE gesture IS NOT NULL "
                              "GROUP BY gesture ORDER BY gesture",
                              impl_->where("take")));
  for (;;) {
    MOTIONDB_TRY(const bool row, gestures.step());
    if (!row) break;
    summary.gestures.push_back({gestures.column_text(0), gestures.column_int64(1),
                                gestures.column_int64(2), gestures.column_double(3)});
  }

  MOTIONDB_TRY(Statement skeletons,
               impl_->prepare("SELECT id, name, joint_count, channel_count, metres_per_unit, "
                              "has_fingers, (SELECT count(*) FROM take WHERE skeleton_id = "
                              "skeleton.id) FROM skeleton ORDER BY id",
                              impl_->where("skeleton")));
  MOTIONDB_TRY(Statement joints,
               impl_->prepare("SELECT name, role FROM joint WHERE skeleton_id = ? ORDER BY idx",
                              impl_->where("joint")));
  for (;;) {
    MOTIONDB_TRY(const bool row, skeletons.step());
    if (!row) break;
    StoreSummary::SkeletonInfo info;
    info.id = skeletons.column_int64(0);
    info.name = skeletons.column_text(1);
    info.joint_count = static_cast<int>(skeletons.column_int64(2));
    info.channel_count = static_cast<int>(skeletons.column_int64(3));
    info.metres_per_unit = skeletons.column_double(4);
    info.has_fingers = skeletons.column_int64(5) != 0;
    info.takes = skeletons.column_int64(6);
    std::vector<std::string> roles;
    MOTIONDB_TRY_STATUS(joints.reset());
    MOTIONDB_TRY_STATUS(joints.bind(1, info.id));
    for (;;) {
      MOTIONDB_TRY(const bool joint_row, joints.step());
      if (!joint_row) break;
      info.joint_names.push_back(joints.column_text(0));
      roles.push_back(joints.is_null(1) ? std::string() : joints.column_text(1));
    }
    info.rig = rig_from_roles(roles);
    summary.skeletons.push_back(std::move(info));
  }
  return summary;
}

Result<std::string> Store::dump() const {
  const std::string where = impl_->where();
  std::ostringstream out;
  MOTIONDB_TRY(const std::int64_t user_version,
               sqlite::query_int(impl_->db, "PRAGMA user_version", where));
  MOTIONDB_TRY(const std::int64_t application_id,
               sqlite::query_int(impl_->db, "PRAGMA application_id", where));
  out << "user_version " << user_version << "\napplication_id " << application_id << "\n";

  MOTIONDB_TRY(Statement schema,
               impl_->prepare("SELECT type, name, coalesce(sql, '') FROM sqlite_master "
                              "ORDER BY type, name",
                              where));
  std::vector<std::string> tables;
  for (;;) {
    MOTIONDB_TRY(const bool row, schema.step());
    if (!row) break;
    const std::string type = schema.column_text(0);
    const std::string name = schema.column_text(1);
    out << "schema " << type << " " << name << ": " << schema.column_text(2) << "\n";
    if (type == "table" && name.rfind("sqlite_stat", 0) != 0) tables.push_back(name);
  }
  for (const std::string& table : tables) {
    out << "table " << table << "\n";
    const std::string quoted = quote_identifier(table);
    MOTIONDB_TRY(Statement shape,
                 impl_->prepare("SELECT * FROM " + quoted + " LIMIT 0", impl_->where(table)));
    std::string order;
    for (int c = 1; c <= shape.column_count(); ++c) {
      order += (c > 1 ? ", " : "") + std::to_string(c);
    }
    MOTIONDB_TRY(Statement rows, impl_->prepare("SELECT * FROM " + quoted +
                                                    (order.empty() ? "" : " ORDER BY ") + order,
                                                impl_->where(table)));
    for (;;) {
      MOTIONDB_TRY(const bool row, rows.step());
      if (!row) break;
      for (int c = 0; c < rows.column_count(); ++c) {
        out << (c > 0 ? " | " : "  ");
        switch (rows.type(c)) {
          case SQLITE_NULL:
            out << "NULL";
            break;
          case SQLITE_INTEGER:
            out << rows.column_int64(c);
            break;
          case SQLITE_FLOAT: {
            char text[32];
            std::snprintf(text, sizeof(text), "%.17g", rows.column_double(c));
            out << text;
            break;
          }
          case SQLITE_TEXT:
            out << dump_text(rows.column_text(c));
            break;
          default: {
            const std::string_view blob = rows.column_blob(c);
            out << "blob(" << blob.size() << " bytes, sha256 " << to_hex(sha256(blob)) << ")";
            break;
          }
        }
      }
      out << "\n";
    }
  }
  return out.str();
}

// --- Free functions ---------------------------------------------------------------------------

std::string skeleton_sha256(const Skeleton& skeleton, const HandRig& rig) {
  return skeleton_hash(skeleton, rig_roles(skeleton, rig));
}

HandRig rig_from_roles(const std::vector<std::string>& roles) {
  HandRig rig;
  // finger joints collected with their chain number, sorted afterwards
  std::array<std::array<std::vector<std::pair<long, int>>, kNumFingers>, 2> chains;
  for (std::size_t i = 0; i < roles.size(); ++i) {
    const int joint = static_cast<int>(i);
    const std::vector<std::string> parts = [&] {
      std::vector<std::string> out;
      std::string part;
      for (char c : roles[i]) {
        if (c == '.') {
          out.push_back(part);
          part.clear();
        } else {
          part.push_back(c);
        }
      }
      out.push_back(part);
      return out;
    }();
    if (parts.size() == 1 && parts[0] == "root") {
      rig.root = joint;
      continue;
    }
    if (parts.size() < 2) continue;
    int side = -1;
    for (int s = 0; s < 2; ++s) {
      if (parts[0] == side_name(static_cast<Side>(s))) side = s;
    }
    if (side < 0) continue;
    ArmRig& arm = rig.arms[static_cast<std::size_t>(side)];
    if (parts.size() == 2) {
      if (parts[1] == "shoulder") arm.shoulder = joint;
      if (parts[1] == "elbow") arm.elbow = joint;
      if (parts[1] == "wrist") arm.wrist = joint;
      continue;
    }
    if (parts.size() != 3) continue;
    for (int f = 0; f < kNumFingers; ++f) {
      if (parts[1] != finger_name(static_cast<Finger>(f))) continue;
      char* end = nullptr;
      const long number = std::strtol(parts[2].c_str(), &end, 10);
      if (end == parts[2].c_str() || *end != '\0') break;
      chains[static_cast<std::size_t>(side)][static_cast<std::size_t>(f)].emplace_back(number,
                                                                                       joint);
    }
  }
  for (std::size_t s = 0; s < 2; ++s) {
    for (std::size_t f = 0; f < static_cast<std::size_t>(kNumFingers); ++f) {
      auto& chain = chains[s][f];
      std::sort(chain.begin(), chain.end());
      for (const auto& [number, joint] : chain) rig.arms[s].fingers[f].push_back(joint);
    }
  }
  return rig;
}

}  // namespace motiondb
