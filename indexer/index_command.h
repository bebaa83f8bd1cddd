// `motiondb index --db FILE`: trains the model on the store's segments (RBM + per-phase metric;
// label triplets, finger-motion triplets for unlabelled stores, or --model-from a labelled store)
// and builds the per-phase indices beside the store (or in --index DIR). Exit 0, 1 on failure,
// 2 on a usage error.
#ifndef MOTIONDB_INDEXER_INDEX_COMMAND_H_
#define MOTIONDB_INDEXER_INDEX_COMMAND_H_

#include <string>
#include <vector>

namespace motiondb::cli {

int run_index(const std::vector<std::string>& args);

}  // namespace motiondb::cli

#endif  // MOTIONDB_INDEXER_INDEX_COMMAND_H_
