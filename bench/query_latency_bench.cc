// motiondb_bench_query_latency --db STORE [-k 5] [--repeat N] BODY.bvh...
// Query latency per query segment against a store's indices (as `motiondb query` uses them):
// for every five-phase segment of every query file, the time of embedding its features with the
// model and searching its phase's index (top-k), and of the same plus reading the k matched rows
// from the store; repeated --repeat times; median and p99 over all (segment, repeat) samples. Also
// the time to load the indices and the whole query_motion call per segment, and per take with and
// without whole-gesture matching (QueryOptions::instances, issue 25: the DTW stage), the two
// interleaved. One run's numbers on this machine: read the ratios (doc/finger_evaluation.md,
// "Speed"; doc/performance.md).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "motiondb/bvh.h"
#include "motiondb/features.h"
#include "motiondb/hand_rig.h"
#include "motiondb/indexing.h"
#include "motiondb/instance_matching.h"
#include "motiondb/model_spec.h"
#include "motiondb/query.h"
#include "motiondb/store.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

int fail(const motiondb::Error& error) {
  std::fprintf(stderr, "%s\n", error.to_string().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string db;
  int k = 5, repeat = 20;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--db" && i + 1 < argc) {
      db = argv[++i];
    } else if (a == "-k" && i + 1 < argc) {
      k = std::atoi(argv[++i]);
    } else if (a == "--repeat" && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
    } else {
      files.push_back(a);
    }
  }
  if (db.empty() || files.empty() || k < 1 || repeat < 1) {
    std::fprintf(
        stderr, "usage: motiondb_bench_query_latency --db STORE [-k 5] [--repeat N] BODY.bvh...\n");
    return 2;
  }
  auto store = motiondb::Store::open(db, motiondb::StoreOptions::existing_read_only());
  if (!store.ok()) return fail(store.error());
  auto start = Clock::now();
  auto indices = motiondb::load_store_indices(store.value());
  if (!indices.ok()) return fail(indices.error());
  const double load_seconds = seconds_since(start);
  std::int64_t points = 0;
  for (const auto& [phase, index] : indices.value().indices) points += index.size();

  const auto settings = store.value().segmentation_settings();
  motiondb::SegmentationOptions segmentation;
  if (settings.ok() && settings.value()) {
    segmentation = motiondb::SegmentationOptions::parse(*settings.value()).value();
  }
  std::vector<double> search, with_rows, whole, take_without, take_with;
  int segments = 0;
  for (const std::string& file : files) {
    auto motion = motiondb::read_bvh(file);
    if (!motion.ok()) return fail(motion.error());
    auto rig = motiondb::find_hand_rig(motion.value().skeleton);
    if (!rig.ok()) return fail(rig.error());
    auto described = motiondb::describe_take(motion.value(), rig.value(), segmentation);
    if (!described.ok()) return fail(described.error());
    for (int r = 0; r < repeat; ++r) {
      for (const motiondb::DescribedSegment& d : described.value()) {
        if (d.scheme != motiondb::Scheme::kFivePhase) continue;
        const auto index = indices.value().indices.find(d.segment.phase);
        if (index == indices.value().indices.end()) continue;
        if (r == 0) ++segments;
        start = Clock::now();
        auto raw =
            motiondb::feature_row(indices.value().model.spec().feature_set, d.features, d.extra);
        if (!raw.ok()) return fail(raw.error());
        auto embedded = indices.value().model.embed(raw.value(), d.segment.phase);
        if (!embedded.ok()) return fail(embedded.error());
        const Eigen::RowVectorXf point = embedded.value().row(0).cast<float>();
        auto found = index->second.search(point, k);
        if (!found.ok()) return fail(found.error());
        search.push_back(seconds_since(start));
        for (const motiondb::Neighbour& n : found.value()) {
          auto row = store.value().get_segment(n.segment_id);
          if (!row.ok()) return fail(row.error());
        }
        with_rows.push_back(seconds_since(start));
      }
      motiondb::QueryOptions options;
      options.k = k;
      for (const bool instances : {false, true}) {
        options.instances.enabled = instances;
        motiondb::TakeCache cache;  // a fresh one: every store take it aligns with is read
        start = Clock::now();
        auto result = motiondb::query_motion(store.value(), indices.value(), motion.value(),
                                             rig.value(), options, segmentation, &cache);
        if (!result.ok()) return fail(result.error());
        const double took = seconds_since(start);
        (instances ? take_with : take_without).push_back(took);
        if (!instances) {
          whole.push_back(took /
                          static_cast<double>(std::max<size_t>(1, result.value().segments.size())));
        }
      }
    }
  }
  std::printf("store %s: %zu indices, %lld points, loaded in %.1f ms\n", db.c_str(),
              indices.value().indices.size(), static_cast<long long>(points), load_seconds * 1e3);
  std::printf("%d query segments x %d repeats, k = %d\n", segments, repeat, k);
  std::printf("embed + search:              median %8.1f us   p99 %8.1f us\n",
              quantile(search, 0.5) * 1e6, quantile(search, 0.99) * 1e6);
  std::printf("embed + search + k store rows: median %6.1f us   p99 %8.1f us\n",
              quantile(with_rows, 0.5) * 1e6, quantile(with_rows, 0.99) * 1e6);
  std::printf(
      "query_motion per segment (incl. segmentation and features): median %.1f us   p99 %.1f us\n",
      quantile(whole, 0.5) * 1e6, quantile(whole, 0.99) * 1e6);
  std::printf(
      "query_motion per take: segments only median %.2f ms, with whole-gesture matching %.2f ms "
      "(%.2fx; store takes read through a fresh cache)\n",
      quantile(take_without, 0.5) * 1e3, quantile(take_with, 0.5) * 1e3,
      quantile(take_with, 0.5) / std::max(1e-12, quantile(take_without, 0.5)));
  return 0;
}
