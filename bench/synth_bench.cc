// motiondb_bench_synth: seconds of output motion per second of compute, for finger synthesis
// (synthesize_fingers on the ranked matches of query_motion) and for the whole query path
// (segmentation + features + model + index search) that feeds it.
//
//   motiondb_bench_synth --store F.db [--reps 3] BODY.bvh...
//
// F.db must have fingers and indices (tools/bench.sh: `motiondb generate`, `motiondb import`,
// `motiondb index`). Each BODY.bvh is queried with k = 5 (the CLI's default), and its matches
// are synthesized exactly as `motiondb query --synthesize` does. Source takes are loaded from the
// store once, before timing (the CLI caches them the same way). Times are thread CPU time, best
// of --reps, one thread.
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "bench_util.h"
#include "motiondb/bvh.h"
#include "motiondb/indexing.h"
#include "motiondb/query.h"
#include "motiondb/store.h"
#include "motiondb/synthesis.h"

namespace mb = motiondb::bench;
using namespace motiondb;

int main(int argc, char** argv) {
  const std::string store_path = mb::arg_value(argc, argv, "--store", "");
  const int reps = std::stoi(mb::arg_value(argc, argv, "--reps", "3"));
  std::vector<std::string> bodies;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--store" || a == "--reps") {
      ++i;
      continue;
    }
    bodies.push_back(a);
  }
  if (store_path.empty() || bodies.empty()) {
    std::fprintf(stderr, "usage: motiondb_bench_synth --store F.db [--reps N] BODY.bvh...\n");
    return 2;
  }
  Eigen::setNbThreads(1);
  const Store store =
      mb::take_or_die(Store::open(store_path, StoreOptions::existing_read_only()), "open store");
  const LoadedIndices indices = mb::take_or_die(load_store_indices(store), "load indices");

  double motion_seconds = 0, query_best_total = 0, synth_best_total = 0;
  long long frames = 0;
  std::map<std::int64_t, StoredTake> takes;
  for (const std::string& body : bodies) {
    const Motion motion = mb::take_or_die(read_bvh(body), body.c_str());
    const HandRig rig = mb::take_or_die(find_hand_rig(motion.skeleton), "rig");
    QueryOptions options;
    double query_best = 1e30, synth_best = 1e30;
    for (int r = 0; r < reps; ++r) {
      double t0 = mb::thread_cpu_seconds();
      const QueryResult result =
          mb::take_or_die(query_motion(store, indices, motion, rig, options), "query");
      query_best = std::min(query_best, mb::thread_cpu_seconds() - t0);

      const std::array<std::vector<QuerySegmentMatches>, 2> matches = finger_candidates(result);
      for (const auto& hand : matches) {
        for (const QuerySegmentMatches& m : hand) {
          for (const FingerCandidate& c : m.candidates) {
            if (takes.count(c.take_id) == 0) {
              takes.emplace(c.take_id, mb::take_or_die(store.load_take(c.take_id), "load take"));
            }
          }
        }
      }
      auto sources = [&](std::int64_t take_id) -> Result<FingerSource> {
        const auto it = takes.find(take_id);
        if (it == takes.end()) return Error(ErrorCode::kNotFound, "bench", "take not preloaded");
        return FingerSource{&it->second.motion, &it->second.rig};
      };
      t0 = mb::thread_cpu_seconds();
      const SynthesisResult out = mb::take_or_die(
          synthesize_fingers(motion, rig, matches, sources, without_recentring()), "synthesize");
      synth_best = std::min(synth_best, mb::thread_cpu_seconds() - t0);
      if (out.motion.num_frames() != motion.num_frames()) {
        std::fprintf(stderr, "synthesized a different frame count\n");
        return 1;
      }
    }
    motion_seconds += motion.duration();
    frames += motion.num_frames();
    query_best_total += query_best;
    synth_best_total += synth_best;
  }
  std::printf(
      "\nSynthesis: %zu query takes, %lld frames, %.1f s of motion, store %s (%zu source "
      "takes used), best of %d\n",
      bodies.size(), frames, motion_seconds, store_path.c_str(), takes.size(), reps);
  std::printf("%-44s %12s %16s\n", "stage", "seconds", "x real time");
  std::printf("%-44s %12.4f %15.0fx\n", "synthesize_fingers (DP + warp + blend)", synth_best_total,
              motion_seconds / synth_best_total);
  std::printf("%-44s %12.4f %15.0fx\n", "query_motion (segment, features, model, search)",
              query_best_total, motion_seconds / query_best_total);
  std::printf("%-44s %12.4f %15.0fx\n", "both", synth_best_total + query_best_total,
              motion_seconds / (synth_best_total + query_best_total));
  std::printf("('x real time' = seconds of output motion / seconds of compute; target >= 100x)\n");
  return 0;
}
