// motiondb_bench_scale_index: gives a large store made by motiondb_bench_scale a model and indices
// without training there, for the query and load benches (doc/performance.md, section 8): copies
// the newest model of SRC.db (as `motiondb index --model-from` does) and builds its indices with a
// fixed structure instead of kAuto's measured choice (which at a million segments spends ten
// minutes measuring two structures per phase; the query benches need an approximate index, not
// the best one).
//
//   motiondb_bench_scale_index --db BIG.db --model-from SRC.db [--algorithm kdtree|kmeans|linear]
//                              [--checks 128] [--trees 4]
//
// Prints per phase the points, the build seconds and the bytes on disk.
#include <cstdio>
#include <string>

#include "bench_util.h"
#include "motiondb/indexing.h"

namespace mb = motiondb::bench;
using namespace motiondb;

int main(int argc, char** argv) {
  const std::string db = mb::arg_value(argc, argv, "--db", "");
  const std::string from = mb::arg_value(argc, argv, "--model-from", "");
  const std::string algorithm = mb::arg_value(argc, argv, "--algorithm", "kdtree");
  if (db.empty() || from.empty() ||
      (algorithm != "kdtree" && algorithm != "kmeans" && algorithm != "linear")) {
    std::fprintf(stderr,
                 "usage: motiondb_bench_scale_index --db BIG.db --model-from SRC.db "
                 "[--algorithm kdtree|kmeans|linear] [--checks 128] [--trees 4]\n");
    return 2;
  }
  IndexBuildOptions options;
  options.algorithm = algorithm == "kdtree"   ? IndexAlgorithm::kKdTree
                      : algorithm == "kmeans" ? IndexAlgorithm::kKMeans
                                              : IndexAlgorithm::kLinear;
  options.search_checks = std::stoi(mb::arg_value(argc, argv, "--checks", "128"));
  options.kdtree_trees = std::stoi(mb::arg_value(argc, argv, "--trees", "4"));
  const Store source =
      mb::take_or_die(Store::open(from, StoreOptions::existing_read_only()), "open");
  Store store = mb::take_or_die(Store::open(db, StoreOptions::existing()), "open");
  const auto model_id = mb::take_or_die(source.latest_model(), "model");
  if (!model_id.has_value()) {
    std::fprintf(stderr, "%s has no model; run `motiondb index --db %s --train-only`\n",
                 from.c_str(), from.c_str());
    return 1;
  }
  const std::int64_t copied = mb::take_or_die(transfer_model(store, source, *model_id), "transfer");
  const double start = mb::wall_seconds();
  const std::vector<BuiltIndex> built = mb::take_or_die(
      build_store_indices(store, copied, default_index_dir(db), options), "build indices");
  for (const BuiltIndex& b : built) {
    std::printf("%s  %lld points  %s  %.1f s  %llu bytes\n", phase_name(b.record.phase),
                static_cast<long long>(b.record.points), b.record.algorithm.c_str(),
                b.build_seconds, static_cast<unsigned long long>(b.bytes_on_disk));
  }
  std::printf("model %lld (copied from %s), indices built in %.1f s wall\n",
              static_cast<long long>(copied), from.c_str(), mb::wall_seconds() - start);
  return 0;
}
