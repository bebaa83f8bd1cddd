#include "motiondb/store.h"

// Store (store.h): opening a store (store_schema.cc checks and migrates its schema),
// transactions, import sessions, the summary `motiondb info` prints and the canonical dump. The
// tables of each stage have their own file: store_takes.cc (skeletons, takes), store_segments.cc,
// store_models.cc, store_inspection.cc (the raw reads of `motiondb verify`).
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <sstream>
#include <system_error>

#include "motiondb/sha256.h"
#include "schema_migrations.h"
#include "sqlite_statement.h"
#include "store_impl.h"

namespace motiondb {
namespace {

namespace fs = std::filesystem;
using sqlite::Statement;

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

// "file:<path>?immutable=1" with every byte outside [A-Za-z0-9/._~-] percent-encoded (RFC 3986,
// as SQLite's URI filenames expect: '?', '#' and '%' would otherwise end or escape the path).
std::string immutable_uri(const fs::path& path) {
  std::string uri = "file:";
  for (const unsigned char c : path.string()) {
    const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                       c == '/' || c == '.' || c == '_' || c == '~' || c == '-';
    if (plain) {
      uri.push_back(static_cast<char>(c));
    } else {
      char escaped[4];
      std::snprintf(escaped, sizeof(escaped), "%%%02X", c);
      uri += escaped;
    }
  }
  return uri + "?immutable=1";
}

// Whether SQLite could create the -shm and -wal files beside `path` (its folder is writable by
// this process's effective ids; false on a read-only file system).
bool folder_writable(const fs::path& path) {
  const fs::path folder = path.parent_path();
  return ::faccessat(AT_FDCWD, folder.empty() ? "." : folder.c_str(), W_OK, AT_EACCESS) == 0;
}

}  // namespace

namespace internal {

int open_read_only(const fs::path& path, sqlite3** db) {
  std::error_code ec;
  const fs::path wal = path.string() + "-wal";
  const bool wal_has_content = fs::exists(wal, ec) && fs::file_size(wal, ec) > 0 && !ec;
  if (path != ":memory:" && !folder_writable(path) && !wal_has_content) {
    return sqlite3_open_v2(immutable_uri(path).c_str(), db, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI,
                           nullptr);
  }
  return sqlite3_open_v2(path.c_str(), db, SQLITE_OPEN_READONLY, nullptr);
}

}  // namespace internal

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
  int rc = SQLITE_OK;
  if (options.read_only) {
    rc = internal::open_read_only(path, &impl->db);
  } else {
    const int flags = SQLITE_OPEN_READWRITE | (options.create_if_missing ? SQLITE_OPEN_CREATE : 0);
    rc = sqlite3_open_v2(path.c_str(), &impl->db, flags, nullptr);
  }
  if (rc != SQLITE_OK) return sqlite::make_error(impl->db, rc, where, "opening the store");
  sqlite3_extended_result_codes(impl->db, 1);
  if (!options.read_only) {
    MOTIONDB_TRY_STATUS(internal::define_migration_functions(impl->db, path));
  }
  sqlite3_db_config(impl->db, SQLITE_DBCONFIG_DEFENSIVE, 1, static_cast<int*>(nullptr));
  sqlite3_busy_timeout(impl->db, options.busy_timeout_ms);
  MOTIONDB_TRY_STATUS(
      sqlite::execute(impl->db, "PRAGMA foreign_keys = ON", where, "enabling foreign keys"));
  MOTIONDB_TRY_STATUS(internal::prepare_schema(*impl, options));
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
  internal::StoreConnection* impl = std::exchange(impl_, nullptr);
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
  MOTIONDB_TRY_STATUS(insert.bind_all(internal::utc_now(), MOTIONDB_VERSION_STRING, command_line));
  MOTIONDB_TRY_STATUS(insert.run());
  return sqlite3_last_insert_rowid(impl_->db);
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

}  // namespace motiondb
