// Store reads for loading indices (store.h): what a query reads from the store before it can trust
// its index files, kept to the SQLite index pages that answer it.
#include <optional>
#include <string>
#include <vector>

#include "motiondb/store.h"
#include "store_impl.h"

namespace motiondb {

Result<std::vector<std::int64_t>> Store::list_phase_segment_ids(
    Scheme scheme, Phase phase, std::optional<std::int64_t> limit) const {
  // segment_by_phase (scheme, phase) covers the rowid: SQLite answers from the index b-tree.
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT id FROM segment WHERE scheme = ?1 AND phase = ?2 ORDER BY id "
                              "LIMIT ?3",
                              impl_->where("segment")));
  MOTIONDB_TRY_STATUS(select.bind(1, scheme_name(scheme)));
  MOTIONDB_TRY_STATUS(select.bind(2, phase_name(phase)));
  MOTIONDB_TRY_STATUS(select.bind(3, limit.value_or(-1)));  // a negative LIMIT: no limit
  return select.first_column_int64();
}

Result<std::vector<TakeId>> Store::list_takes_with_segments_after(Scheme scheme, Phase phase,
                                                                  std::int64_t after_id) const {
  // A range of segment_by_phase (scheme, phase, rowid): only the rows above after_id are read.
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT DISTINCT take_id FROM segment WHERE scheme = ?1 AND "
                              "phase = ?2 AND id > ?3 ORDER BY take_id",
                              impl_->where("segment")));
  MOTIONDB_TRY_STATUS(select.bind(1, scheme_name(scheme)));
  MOTIONDB_TRY_STATUS(select.bind(2, phase_name(phase)));
  MOTIONDB_TRY_STATUS(select.bind(3, after_id));
  return select.first_column_int64();
}

}  // namespace motiondb
