// Store methods for `motiondb verify`: raw facts about rows, read without the typed reads' checks
// (a damaged row is named rather than failing a whole typed read) and, through
// open_for_inspection, even from a file that Store::open refuses.
#include <sqlite3.h>

#include <string>
#include <utility>
#include <vector>

#include "motiondb/store.h"
#include "sqlite_statement.h"
#include "store_impl.h"

namespace motiondb {
namespace {

// Runs `sql` and returns row(statement) for each result row, in order.
template <class Row, class F>
Result<std::vector<Row>> collect(const internal::StoreConnection& impl, const char* sql, F&& row) {
  MOTIONDB_TRY(sqlite::Statement statement, impl.prepare(sql, impl.where()));
  std::vector<Row> rows;
  while (true) {
    MOTIONDB_TRY(const bool more, statement.step());
    if (!more) return rows;
    rows.push_back(row(statement));
  }
}

std::optional<std::int64_t> optional_int64(const sqlite::Statement& s, int column) {
  if (s.is_null(column)) return std::nullopt;
  return s.column_int64(column);
}

}  // namespace

Result<Store> Store::open_for_inspection(const std::filesystem::path& path) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  const int rc = internal::open_read_only(path, &impl->db);
  if (rc != SQLITE_OK) {
    return Error(ErrorCode::kIoError, path.string(),
                 std::string("cannot open: ") + sqlite3_errstr(rc));
  }
  sqlite3_busy_timeout(impl->db, 5000);
  return Store(std::move(impl));
}

Result<std::vector<std::string>> Store::inspect_integrity() const {
  return collect<std::string>(*impl_, "PRAGMA integrity_check",
                              [](const sqlite::Statement& r) { return r.column_text(0); });
}

Result<std::vector<ForeignKeyViolation>> Store::inspect_foreign_keys() const {
  return collect<ForeignKeyViolation>(
      *impl_, "PRAGMA foreign_key_check", [](const sqlite::Statement& r) {
        return ForeignKeyViolation{r.column_text(0), r.column_int64(1), r.column_text(2)};
      });
}

Result<std::vector<TakeFrames>> Store::inspect_take_frames() const {
  return collect<TakeFrames>(
      *impl_, "SELECT id, name, frame_count FROM take", [](const sqlite::Statement& r) {
        return TakeFrames{r.column_int64(0), r.column_text(1), r.column_int64(2)};
      });
}

Result<std::vector<TakeChannelsSize>> Store::inspect_channel_sizes() const {
  return collect<TakeChannelsSize>(
      *impl_,
      "SELECT take.id, take.frame_count, skeleton.channel_count, length(take_channels.data) "
      "FROM take LEFT JOIN skeleton ON skeleton.id = take.skeleton_id "
      "LEFT JOIN take_channels ON take_channels.take_id = take.id ORDER BY take.id",
      [](const sqlite::Statement& r) {
        return TakeChannelsSize{r.column_int64(0), r.column_int64(1), optional_int64(r, 2),
                                optional_int64(r, 3)};
      });
}

Result<std::vector<SegmentSpan>> Store::inspect_segment_spans() const {
  return collect<SegmentSpan>(*impl_,
                              "SELECT take_id, scheme, hand, first_frame, last_frame, id FROM "
                              "segment ORDER BY take_id, scheme, hand, first_frame, id",
                              [](const sqlite::Statement& r) {
                                return SegmentSpan{r.column_int64(5), r.column_int64(0),
                                                   r.column_text(1),  r.column_text(2),
                                                   r.column_int64(3), r.column_int64(4)};
                              });
}

Result<std::vector<std::int64_t>> Store::inspect_segments_without_features() const {
  MOTIONDB_TRY(sqlite::Statement statement,
               impl_->prepare("SELECT segment.id FROM segment LEFT JOIN segment_features "
                              "ON segment_features.segment_id = segment.id "
                              "WHERE segment_features.segment_id IS NULL",
                              impl_->where()));
  return statement.first_column_int64();
}

Result<std::vector<std::int64_t>> Store::list_model_ids() const {
  MOTIONDB_TRY(sqlite::Statement statement,
               impl_->prepare("SELECT id FROM model ORDER BY id", impl_->where()));
  return statement.first_column_int64();
}

}  // namespace motiondb
