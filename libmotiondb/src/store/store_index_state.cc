// Store reads for loading indices (store.h): what a query reads from the store before it can trust
// its index files, kept to the SQLite index pages that answer it.
#include <string>
#include <vector>

#include "motiondb/store.h"
#include "store_impl.h"

namespace motiondb {

Result<std::vector<std::int64_t>> Store::list_phase_segment_ids(Scheme scheme, Phase phase) const {
  // segment_by_phase (scheme, phase) covers the rowid: SQLite answers from the index b-tree.
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT id FROM segment WHERE scheme = ?1 AND phase = ?2 ORDER BY id",
                              impl_->where("segment")));
  MOTIONDB_TRY_STATUS(select.bind(1, scheme_name(scheme)));
  MOTIONDB_TRY_STATUS(select.bind(2, phase_name(phase)));
  return select.first_column_int64();
}

}  // namespace motiondb
