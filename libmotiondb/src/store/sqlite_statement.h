// RAII wrappers around the SQLite C API for store*.cc: a prepared Statement (finalized in its
// destructor) with bind / step / column helpers that turn SQLite result codes into Errors, and
// free functions for one-off SQL. Private to libmotiondb: sqlite3.h never reaches a public header.
//
// Every value goes through bind_*(): SQL text is never assembled from data. Text is bound and read
// back as raw bytes with an explicit length, so names with quotes, ';', NUL or non-UTF-8 bytes
// round-trip unchanged.
#ifndef MOTIONDB_SRC_SQLITE_STATEMENT_H_
#define MOTIONDB_SRC_SQLITE_STATEMENT_H_

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "motiondb/error.h"

namespace motiondb::sqlite {

// The error SQLite reports for the last call on db, as an Error. `where` names the store file and,
// where known, the table and row ("gestures.db: table take, id 4").
inline Error make_error(sqlite3* db, int rc, std::string where, std::string_view doing) {
  const int primary = rc & 0xff;
  ErrorCode code = ErrorCode::kInternal;
  switch (primary) {
    case SQLITE_CONSTRAINT:
    case SQLITE_MISMATCH:
    case SQLITE_TOOBIG:
      code = ErrorCode::kInvalidInput;
      break;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
    case SQLITE_FORMAT:
      code = ErrorCode::kCorrupt;
      break;
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_FULL:
    case SQLITE_READONLY:
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_PERM:
      code = ErrorCode::kIoError;
      break;
    default:
      break;
  }
  std::string what(doing);
  what += " failed: ";
  const char* message = db != nullptr ? sqlite3_errmsg(db) : nullptr;
  what += message != nullptr ? message : sqlite3_errstr(rc);
  what += " (";
  what += sqlite3_errstr(rc);
  what += ")";
  return Error(code, std::move(where), std::move(what));
}

class Statement {
 public:
  // Prepares one SQL statement; `where` is used in every Error this statement reports.
  static Result<Statement> prepare(sqlite3* db, std::string_view sql, std::string where) {
    sqlite3_stmt* stmt = nullptr;
    const int rc = sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
    if (rc != SQLITE_OK) {
      sqlite3_finalize(stmt);
      return make_error(db, rc, std::move(where), "preparing SQL");
    }
    return Statement(db, stmt, std::move(where));
  }

  Statement(Statement&& other) noexcept
      : db_(other.db_),
        stmt_(std::exchange(other.stmt_, nullptr)),
        where_(std::move(other.where_)) {}
  Statement& operator=(Statement&& other) noexcept {
    if (this != &other) {
      sqlite3_finalize(stmt_);
      db_ = other.db_;
      stmt_ = std::exchange(other.stmt_, nullptr);
      where_ = std::move(other.where_);
    }
    return *this;
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement() { sqlite3_finalize(stmt_); }

  // Parameters are numbered from 1, as in SQLite.
  Status bind(int index, std::int64_t value) {
    return check(sqlite3_bind_int64(stmt_, index, value), "binding a parameter");
  }
  Status bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Status bind(int index, bool value) { return bind(index, static_cast<std::int64_t>(value)); }
  Status bind(int index, double value) {
    return check(sqlite3_bind_double(stmt_, index, value), "binding a parameter");
  }
  Status bind(int index, std::string_view text) {
    // SQLITE_TRANSIENT: SQLite copies the bytes, so the caller's buffer may go away.
    return check(
        sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8),
        "binding a parameter");
  }
  Status bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  Status bind(int index, const std::string& text) { return bind(index, std::string_view(text)); }
  Status bind(int index, const std::optional<std::string>& text) {
    if (!text.has_value()) return bind_null(index);
    return bind(index, std::string_view(*text));
  }
  Status bind_blob(int index, const void* data, std::size_t size) {
    // A zero-length blob must still be a blob, not NULL: pass a non-null pointer.
    static const char kEmpty = 0;
    return check(
        sqlite3_bind_blob64(stmt_, index, size == 0 ? &kEmpty : data, size, SQLITE_TRANSIENT),
        "binding a blob");
  }
  // SQLITE_STATIC: no copy; the caller keeps the bytes alive and unchanged until the statement
  // is finalized or the parameter rebound (a take's channel matrix, bound where it lies).
  Status bind_blob_static(int index, const void* data, std::size_t size) {
    static const char kEmpty = 0;
    return check(sqlite3_bind_blob64(stmt_, index, size == 0 ? &kEmpty : data, size, SQLITE_STATIC),
                 "binding a blob");
  }
  Status bind_null(int index) {
    return check(sqlite3_bind_null(stmt_, index), "binding a parameter");
  }

  // Binds values to parameters 1, 2, ... in order.
  template <class... Values>
  Status bind_all(const Values&... values) {
    int index = 0;
    Status status;
    ((status.ok() ? (void)(status = bind(++index, values)) : (void)0), ...);
    return status;
  }

  // Runs one step: true when a row is available, false when the statement is done.
  Result<bool> step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return make_error(db_, rc, where_, "running SQL");
  }
  // Steps to the end, collecting the first column of every row as an integer (a list of ids).
  Result<std::vector<std::int64_t>> first_column_int64() {
    std::vector<std::int64_t> out;
    while (true) {
      MOTIONDB_TRY(const bool row, step());
      if (!row) return out;
      out.push_back(column_int64(0));
    }
  }
  // Steps a statement that returns no rows (INSERT, UPDATE, DELETE).
  Status run() {
    Result<bool> row = step();
    if (!row.ok()) return row.error();
    if (row.value()) {
      return Error(ErrorCode::kInternal, where_,
                   "statement returned a row where none was expected");
    }
    return Status();
  }
  // Makes the statement runnable again with new bindings.
  Status reset() {
    sqlite3_reset(stmt_);
    return check(sqlite3_clear_bindings(stmt_), "resetting a statement");
  }

  // Columns are numbered from 0, as in SQLite.
  bool is_null(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  int type(int column) const { return sqlite3_column_type(stmt_, column); }
  std::int64_t column_int64(int column) const { return sqlite3_column_int64(stmt_, column); }
  double column_double(int column) const { return sqlite3_column_double(stmt_, column); }
  std::string column_text(int column) const {
    const auto* text = sqlite3_column_text(stmt_, column);
    const int size = sqlite3_column_bytes(stmt_, column);
    if (text == nullptr) return std::string();
    return std::string(reinterpret_cast<const char*>(text), static_cast<std::size_t>(size));
  }
  std::optional<std::string> column_optional_text(int column) const {
    if (is_null(column)) return std::nullopt;
    return column_text(column);
  }
  // The blob's bytes, valid until the next step/reset/finalize.
  std::string_view column_blob(int column) const {
    const void* data = sqlite3_column_blob(stmt_, column);
    const int size = sqlite3_column_bytes(stmt_, column);
    if (data == nullptr) return std::string_view();
    return std::string_view(static_cast<const char*>(data), static_cast<std::size_t>(size));
  }
  int column_count() const { return sqlite3_column_count(stmt_); }

  const std::string& where() const { return where_; }

 private:
  Statement(sqlite3* db, sqlite3_stmt* stmt, std::string where)
      : db_(db), stmt_(stmt), where_(std::move(where)) {}

  Status check(int rc, std::string_view doing) const {
    if (rc == SQLITE_OK) return Status();
    return make_error(db_, rc, where_, doing);
  }

  sqlite3* db_;
  sqlite3_stmt* stmt_;
  std::string where_;
};

// Runs SQL that returns no rows (may hold several statements; used for migrations and
// transaction control). Never pass data in `sql`: use a Statement with bound parameters.
inline Status execute(sqlite3* db, const char* sql, const std::string& where,
                      std::string_view doing) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &message);
  if (rc == SQLITE_OK) return Status();
  std::string what(doing);
  what += " failed: ";
  what += message != nullptr ? message : sqlite3_errstr(rc);
  sqlite3_free(message);
  Error error = make_error(db, rc, where, doing);
  return Error(error.code(), where, std::move(what));
}

// The single integer a query such as `PRAGMA user_version` returns.
inline Result<std::int64_t> query_int(sqlite3* db, std::string_view sql, const std::string& where) {
  MOTIONDB_TRY(Statement stmt, Statement::prepare(db, sql, where));
  MOTIONDB_TRY(const bool row, stmt.step());
  if (!row) return Error(ErrorCode::kInternal, where, "query returned no row: " + std::string(sql));
  return stmt.column_int64(0);
}

}  // namespace motiondb::sqlite

#endif  // MOTIONDB_SRC_SQLITE_STATEMENT_H_
