// The store's schema (store_impl.h): identity checks on a fresh connection (application_id,
// user_version), the migrations of schemas/ applied in one transaction, and the check that the
// file holds exactly the tables, indices, views and migration texts its version promises.
#include <cstdio>
#include <ctime>
#include <map>
#include <sstream>

#include "motiondb/sha256.h"
#include "motiondb/store.h"
#include "schema_migrations.h"
#include "sqlite_statement.h"
#include "store_impl.h"

namespace motiondb::internal {
namespace {

using sqlite::Statement;

std::string migration_sha256(const internal::SchemaMigration& migration) {
  return to_hex(sha256(migration.sql));
}

}  // namespace

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm parts{};
  gmtime_r(&now, &parts);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &parts);
  return text;
}

namespace {

// motiondb_relative_index_path(absolute header path), for 0006_relative_index_paths.sql: the file
// name of a header in a folder named "*.indices", else its path relative to the store's index
// folder (the store's path is the function's user data).
void relative_index_path_sql(sqlite3_context* context, int argc, sqlite3_value** argv) {
  if (argc != 1 || sqlite3_value_type(argv[0]) != SQLITE_TEXT) {
    sqlite3_result_error(context, "motiondb_relative_index_path takes one text argument", -1);
    return;
  }
  const auto* text = reinterpret_cast<const char*>(sqlite3_value_text(argv[0]));
  const std::filesystem::path header(
      std::string(text, static_cast<std::size_t>(sqlite3_value_bytes(argv[0]))));
  const std::string folder = header.parent_path().filename().string();
  const std::string suffix = ".indices";
  std::string recorded;
  if (folder.size() > suffix.size() &&
      folder.compare(folder.size() - suffix.size(), suffix.size(), suffix) == 0) {
    recorded = header.filename().string();
  } else {
    const auto* store = static_cast<const std::filesystem::path*>(sqlite3_user_data(context));
    Result<std::string> relative = recorded_index_path(*store, header);
    if (!relative.ok()) {
      sqlite3_result_error(context, relative.error().to_string().c_str(), -1);
      return;
    }
    recorded = std::move(relative).value();
  }
  sqlite3_result_text(context, recorded.data(), static_cast<int>(recorded.size()),
                      SQLITE_TRANSIENT);
}

std::string hex32(std::int64_t value) {
  char text[16];
  std::snprintf(text, sizeof(text), "0x%08x", static_cast<unsigned>(value & 0xffffffff));
  return text;
}

// Applies migrations from_version+1 .. library version in one transaction.
Status migrate(internal::StoreConnection& impl, int from_version) {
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
Status verify_schema(internal::StoreConnection& impl, int version) {
  const std::string where = impl.where();
  sqlite3* reference = nullptr;
  if (sqlite3_open_v2(":memory:", &reference, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    sqlite3_close(reference);
    return Error(ErrorCode::kInternal, where, "cannot open an in-memory database");
  }
  std::unique_ptr<sqlite3, int (*)(sqlite3*)> reference_guard(reference, sqlite3_close);
  MOTIONDB_TRY_STATUS(define_migration_functions(reference, impl.path));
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

}  // namespace

Status define_migration_functions(sqlite3* db, const std::filesystem::path& store_path) {
  auto* user_data = new std::filesystem::path(store_path);
  // DIRECTONLY: a view or trigger planted in a store file can never call it.
  const int rc = sqlite3_create_function_v2(
      db, "motiondb_relative_index_path", 1, SQLITE_UTF8 | SQLITE_DIRECTONLY, user_data,
      relative_index_path_sql, nullptr, nullptr,
      [](void* p) { delete static_cast<std::filesystem::path*>(p); });
  if (rc != SQLITE_OK) {
    return sqlite::make_error(db, rc, store_path.string(), "defining the migration functions");
  }
  return Status();
}

Status prepare_schema(internal::StoreConnection& impl, const StoreOptions& options) {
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

}  // namespace motiondb::internal
