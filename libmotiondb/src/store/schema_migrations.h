// The SQL migrations of schemas/ embedded at build time (schemas/embed_schemas.cmake generates the
// definitions). Store::open applies kSchemaMigrations[v] for every version v above the store's
// PRAGMA user_version.
#ifndef MOTIONDB_SRC_SCHEMA_MIGRATIONS_H_
#define MOTIONDB_SRC_SCHEMA_MIGRATIONS_H_

namespace motiondb::internal {

struct SchemaMigration {
  int version;       // 1, 2, ...: the NNNN of the file name
  const char* name;  // "0001_init.sql"
  const char* sql;   // the file's text, unchanged
};

extern const SchemaMigration kSchemaMigrations[];
extern const int kNumSchemaMigrations;  // = the schema version this library writes

}  // namespace motiondb::internal

#endif  // MOTIONDB_SRC_SCHEMA_MIGRATIONS_H_
