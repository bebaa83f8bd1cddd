// motiondb_bench_scale: writes a large store for the scale runs (doc/performance.md, "Scale") by
// replicating a real store through the Store API: every take of SRC.db is copied (skeleton,
// channels, label), and its segments (both schemes, real frame ranges) are inserted again and
// again with jittered features until the store holds about --segments five-phase segments.
//
//   motiondb_bench_scale --from SRC.db --out BIG.db --segments 100000 [--jitter 0.05]
//
// Copy c of a segment has features x + jitter * sd(feature) * N(0, 1) (per-feature sd over SRC's
// segments of that scheme); c = 0 is the original. All copies of a take are inserted in one
// insert_segments call per take, grouped by (scheme, hand), so their ordinals run on past the
// take's real ones (the frame ranges repeat). One transaction per take, as `motiondb import` does.
// Prints the seconds spent, segments/s and peak RSS. The store then goes through the ordinary
// CLI: `motiondb index --db BIG.db`, `motiondb query --db BIG.db BODY.bvh`.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench_util.h"
#include "motiondb/store.h"

namespace mb = motiondb::bench;
using namespace motiondb;

int main(int argc, char** argv) {
  const std::string from = mb::arg_value(argc, argv, "--from", "");
  const std::string out = mb::arg_value(argc, argv, "--out", "");
  const long long target = std::stoll(mb::arg_value(argc, argv, "--segments", "100000"));
  const double jitter = std::stod(mb::arg_value(argc, argv, "--jitter", "0.05"));
  if (from.empty() || out.empty() || target < 1) {
    std::fprintf(stderr,
                 "usage: motiondb_bench_scale --from SRC.db --out BIG.db --segments N "
                 "[--jitter 0.05]\n");
    return 2;
  }
  const Store src = mb::take_or_die(Store::open(from, StoreOptions::existing_read_only()), "open");
  std::map<TakeId, std::vector<DescribedSegment>> by_take;
  std::map<Scheme, std::vector<FeatureVector>> all;
  long long five = 0;
  for (Scheme scheme : {Scheme::kFivePhase, Scheme::kTwoPhase}) {
    for (const SegmentRecord& r : mb::take_or_die(src.list_segments(scheme), "segments")) {
      by_take[r.take_id].push_back({r.scheme, r.segment, r.features});
      all[scheme].push_back(r.features);
      if (scheme == Scheme::kFivePhase) ++five;
    }
  }
  if (five == 0) {
    std::fprintf(stderr, "%s has no five-phase segments\n", from.c_str());
    return 1;
  }
  std::map<Scheme, FeatureVector> sd;
  for (auto& [scheme, rows] : all) {
    FeatureVector mean = FeatureVector::Zero(), sq = FeatureVector::Zero();
    for (const FeatureVector& f : rows) mean += f;
    mean /= static_cast<double>(rows.size());
    for (const FeatureVector& f : rows) sq += (f - mean).cwiseAbs2();
    sd[scheme] = (sq / static_cast<double>(rows.size())).cwiseSqrt();
  }
  const long long copies = (target + five - 1) / five;
  const std::string settings =
      mb::take_or_die(src.segmentation_settings(), "settings").value_or(std::string());

  std::filesystem::remove(out);
  std::filesystem::remove(out + "-wal");
  std::filesystem::remove(out + "-shm");
  Store dst = mb::take_or_die(Store::open(out), "create");
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double t0 = mb::wall_seconds();
  const SessionId session =
      mb::take_or_die(dst.insert_import_session("motiondb_bench_scale --from " + from), "session");
  const std::int64_t params = mb::take_or_die(dst.insert_segmentation_params(settings), "params");
  long long written = 0, written_five = 0;
  for (const TakeRecord& record : mb::take_or_die(src.list_takes(), "takes")) {
    const StoredTake take = mb::take_or_die(src.load_take(record.id), "load take");
    Transaction txn = mb::take_or_die(dst.begin(), "begin");
    const StoredSkeleton skeleton = mb::take_or_die(src.load_skeleton(record.skeleton_id), "skel");
    const SkeletonId skel =
        mb::take_or_die(dst.insert_skeleton(skeleton.skeleton, skeleton.rig), "skeleton");
    NewTake nt{record.source_path,     record.name,    record.sha256,     record.format,
               record.skeleton_source, record.gesture, record.has_fingers};
    const TakeId id = mb::take_or_die(dst.insert_take(session, nt, skel, take.motion), "take");
    std::vector<DescribedSegment> rows;
    const auto& originals = by_take[record.id];
    // Group by (scheme, hand); within a group, copy after copy of the take's segments in order.
    for (Scheme scheme : {Scheme::kFivePhase, Scheme::kTwoPhase}) {
      for (Side hand : {Side::kLeft, Side::kRight}) {
        for (long long c = 0; c < copies; ++c) {
          for (const DescribedSegment& s : originals) {
            if (s.scheme != scheme || s.segment.hand != hand) continue;
            DescribedSegment copy = s;
            if (c > 0) {
              for (int f = 0; f < kNumFeatures; ++f) {
                copy.features[f] += jitter * sd[scheme][f] * normal(rng);
              }
            }
            rows.push_back(copy);
          }
        }
      }
    }
    mb::check_or_die(dst.insert_segments(id, params, rows, record.gesture), "insert_segments");
    mb::check_or_die(txn.commit(), "commit");
    written += static_cast<long long>(rows.size());
    for (const auto& r : rows) written_five += r.scheme == Scheme::kFivePhase;
  }
  const double seconds = mb::wall_seconds() - t0;
  std::printf(
      "wrote %s: %lld segments (%lld five-phase, %lld copies of each of %lld real), "
      "%.1f s, %.0f segments/s, peak RSS %.0f MiB, %.1f MB on disk\n",
      out.c_str(), written, written_five, copies, five, seconds,
      static_cast<double>(written) / seconds, mb::peak_rss_mib(),
      static_cast<double>(std::filesystem::file_size(out)) / 1e6);
  return 0;
}
