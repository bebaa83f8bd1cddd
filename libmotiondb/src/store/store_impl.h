// internal::StoreConnection: the SQLite connection behind a Store (its private Store::Impl).
// Private to libmotiondb. A later module that adds tables (segments, features, models) implements
// its Store methods in its own store_*.cc by including this header, preparing Statements on
// impl_->db and naming rows with where().
#ifndef MOTIONDB_SRC_STORE_IMPL_H_
#define MOTIONDB_SRC_STORE_IMPL_H_

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>

#include "motiondb/store.h"
#include "sqlite_statement.h"

namespace motiondb {

namespace internal {

struct StoreConnection {
  ~StoreConnection() {
    cached_statements.clear();  // finalized before the connection closes
    if (db != nullptr) sqlite3_close_v2(db);
  }

  // "gestures.db"
  std::string where() const { return path.string(); }
  // "gestures.db: table take"
  std::string where(std::string_view table) const {
    return path.string() + ": table " + std::string(table);
  }
  // "gestures.db: table take, id 4" (or another key name)
  std::string where(std::string_view table, std::int64_t id, std::string_view key = "id") const {
    return where(table) + ", " + std::string(key) + " " + std::to_string(id);
  }

  Result<sqlite::Statement> prepare(std::string_view sql, std::string where_text) const {
    return sqlite::Statement::prepare(db, sql, std::move(where_text));
  }

  // Statements prepared once per connection and reused (reset before each use), by SQL text: a
  // 70-column INSERT costs far more to compile than to run (doc/performance.md, store bench).
  Result<sqlite::Statement*> cached(const std::string& sql, std::string_view table) {
    auto it = cached_statements.find(sql);
    if (it == cached_statements.end()) {
      MOTIONDB_TRY(sqlite::Statement statement, prepare(sql, where(table)));
      it = cached_statements.emplace(sql, std::move(statement)).first;
    }
    MOTIONDB_TRY_STATUS(it->second.reset());
    return &it->second;
  }

  std::filesystem::path path;
  sqlite3* db = nullptr;
  std::map<std::string, sqlite::Statement> cached_statements;
  int schema_version = 0;
  bool in_transaction = false;  // a Transaction is open
  int savepoint_depth = 0;      // nesting of internal savepoints
};

}  // namespace internal

// Resets a cached statement (Impl::cached) when the scope ends, clearing its bindings: a SELECT
// left on a row would keep the connection's read snapshot open, and a blob bound without a copy
// must not stay bound to memory that goes away.
class ResetAfterUse {
 public:
  explicit ResetAfterUse(sqlite::Statement* statement) : statement_(statement) {}
  ~ResetAfterUse() { (void)statement_->reset(); }
  ResetAfterUse(const ResetAfterUse&) = delete;
  ResetAfterUse& operator=(const ResetAfterUse&) = delete;

 private:
  sqlite::Statement* statement_;
};

// An internal SAVEPOINT making one multi-statement write atomic, inside or outside a Transaction.
// Rolled back to (and released) by the destructor unless release() was called.
class Savepoint {
 public:
  static Result<Savepoint> begin(internal::StoreConnection* impl) {
    const std::string name = "motiondb_" + std::to_string(impl->savepoint_depth);
    MOTIONDB_TRY_STATUS(sqlite::execute(impl->db, ("SAVEPOINT " + name).c_str(), impl->where(),
                                        "starting a savepoint"));
    ++impl->savepoint_depth;
    return Savepoint(impl, name);
  }
  Savepoint(Savepoint&& other) noexcept
      : impl_(std::exchange(other.impl_, nullptr)), name_(std::move(other.name_)) {}
  Savepoint& operator=(Savepoint&&) = delete;
  Savepoint(const Savepoint&) = delete;
  Savepoint& operator=(const Savepoint&) = delete;
  ~Savepoint() {
    if (impl_ == nullptr) return;
    // Undo, then drop the savepoint; errors here leave nothing more to do.
    (void)sqlite::execute(impl_->db, ("ROLLBACK TO " + name_ + "; RELEASE " + name_).c_str(),
                          impl_->where(), "rolling back a savepoint");
    --impl_->savepoint_depth;
  }

  Status release() {
    internal::StoreConnection* impl = impl_;
    MOTIONDB_TRY_STATUS(sqlite::execute(impl->db, ("RELEASE " + name_).c_str(), impl->where(),
                                        "releasing a savepoint"));
    impl_ = nullptr;
    --impl->savepoint_depth;
    return Status();
  }

 private:
  Savepoint(internal::StoreConnection* impl, std::string name)
      : impl_(impl), name_(std::move(name)) {}
  internal::StoreConnection* impl_;
  std::string name_;
};

namespace internal {

// Identity checks on a freshly opened connection (application_id, user_version, no foreign
// schema), then the missing migrations (unless options.read_only) and the check that the schema
// is exactly the one of its version; sets impl.schema_version. store_schema.cc.
Status prepare_schema(internal::StoreConnection& impl, const StoreOptions& options);

// "2026-12-17T10:11:12Z": the time stamps of the store's rows.
std::string utc_now();

// Opens a connection for reading only. SQLite needs a WAL store's -shm file to read it and creates
// it (and the -wal) beside the store; in a folder the reader cannot write, where neither exists
// (another user's store, a read-only file system), the store is opened with SQLite's `immutable`
// URI parameter instead: read as it is on disk, without locks. A -wal file with content means a
// writer is (or was) there: then the usual read-only open, which needs the -shm file. store.cc.
int open_read_only(const std::filesystem::path& path, sqlite3** db);

// Defines the SQL functions the migrations use on a connection to the store at `store_path`
// (motiondb_relative_index_path, schemas/0006_relative_index_paths.sql). store_schema.cc.
Status define_migration_functions(sqlite3* db, const std::filesystem::path& store_path);

// phase_index.header_path as recorded: `header` relative to the store's index folder
// (store_index_folder), compared lexically after making both absolute; kInvalidInput for a path
// that cannot be expressed so. And back: the recorded path resolved against that folder.
// store_models.cc.
Result<std::string> recorded_index_path(const std::filesystem::path& store_path,
                                        const std::filesystem::path& header);
std::filesystem::path resolved_index_path(const std::filesystem::path& store_path,
                                          const std::string& recorded);

}  // namespace internal

}  // namespace motiondb

#endif  // MOTIONDB_SRC_STORE_IMPL_H_
