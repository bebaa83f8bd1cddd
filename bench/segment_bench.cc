// motiondb_bench_segment: how fast the analysis that import runs on every take goes, stage by
// stage, on real captures held in memory.
//
//   motiondb_bench_segment [DATA_DIR] [--benchmark_* flags]
//
// Parses every *.bvh under DATA_DIR (default: MOTIONDB_TEST_DATA_DIR) once, then times, over the
// whole set in one process: forward kinematics with the root-relative transform, hand-track
// extraction, the five-phase and the two-phase segmentation, the 69 features of every segment,
// and describe_take (all of it, as import calls it). Prints one table: frames/s, segments/s and
// feature values/s per stage, and each stage's share of describe_take, all from that one run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "cpu_time_recorder.h"
#include "motiondb/bvh.h"
#include "motiondb/features.h"
#include "motiondb/hand_rig.h"
#include "motiondb/kinematics.h"
#include "motiondb/segmentation.h"

namespace {

struct Take {
  std::string name;
  motiondb::Motion motion;
  motiondb::HandRig rig;
  motiondb::PoseTrack root_relative;
  std::vector<motiondb::HandTrack> tracks;               // one per arm the rig has
  std::vector<std::vector<motiondb::Segment>> segments;  // five-phase, per track
};

struct DataSet {
  std::vector<Take> takes;
  long long frames = 0;       // frames summed over takes
  long long hand_frames = 0;  // frames summed over hand tracks
  long long segments = 0;     // five-phase segments
  long long two_phase = 0;    // two-phase segments
  long long described = 0;    // segments describe_take returns (both schemes)
};

const motiondb::SegmentationOptions kOptions;

bool load(const std::filesystem::path& dir, DataSet* data) {
  for (const auto& path : motiondb::bench::bvh_files_under(dir)) {
    motiondb::Result<motiondb::Motion> motion = motiondb::read_bvh(path);
    if (!motion.ok()) {
      std::fprintf(stderr, "%s\n", motion.error().to_string().c_str());
      return false;
    }
    motiondb::Result<motiondb::HandRig> rig = motiondb::find_hand_rig(motion.value().skeleton);
    if (!rig.ok()) continue;  // no arms: import stores it without segments
    Take take{
        path.filename().string(), std::move(motion).value(), std::move(rig).value(), {}, {}, {}};
    take.root_relative = motiondb::root_relative(motiondb::forward_kinematics(take.motion));
    for (motiondb::Side side : {motiondb::Side::kLeft, motiondb::Side::kRight}) {
      if (!take.rig.arm(side).has_arm()) continue;
      auto track = motiondb::extract_hand_track(take.motion, take.root_relative, take.rig, side);
      if (!track.ok()) continue;
      auto segments = motiondb::segment_hand(track.value(), kOptions);
      auto two_phase = motiondb::segment_two_phase(track.value(), kOptions);
      if (!segments.ok() || !two_phase.ok()) {
        std::fprintf(stderr, "%s: segmentation failed\n", take.name.c_str());
        return false;
      }
      data->hand_frames += track.value().num_frames();
      data->segments += static_cast<long long>(segments.value().size());
      data->two_phase += static_cast<long long>(two_phase.value().size());
      take.tracks.push_back(std::move(track).value());
      take.segments.push_back(std::move(segments).value());
    }
    auto described = motiondb::describe_take(take.motion, take.rig, kOptions);
    if (!described.ok()) {
      std::fprintf(stderr, "%s\n", described.error().to_string().c_str());
      return false;
    }
    data->described += static_cast<long long>(described.value().size());
    data->frames += take.motion.num_frames();
    data->takes.push_back(std::move(take));
  }
  return !data->takes.empty();
}

void bm_kinematics(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Take& take : data->takes) {
      motiondb::PoseTrack poses =
          motiondb::root_relative(motiondb::forward_kinematics(take.motion));
      benchmark::DoNotOptimize(poses.positions.data());
    }
  }
}

void bm_hand_tracks(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Take& take : data->takes) {
      for (const motiondb::HandTrack& known : take.tracks) {
        auto track =
            motiondb::extract_hand_track(take.motion, take.root_relative, take.rig, known.side);
        benchmark::DoNotOptimize(track.value().wrist.data());
      }
    }
  }
}

void bm_five_phase(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Take& take : data->takes) {
      for (const motiondb::HandTrack& track : take.tracks) {
        auto segments = motiondb::segment_hand(track, kOptions);
        benchmark::DoNotOptimize(segments.value().data());
      }
    }
  }
}

void bm_two_phase(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Take& take : data->takes) {
      for (const motiondb::HandTrack& track : take.tracks) {
        auto segments = motiondb::segment_two_phase(track, kOptions);
        benchmark::DoNotOptimize(segments.value().data());
      }
    }
  }
}

void bm_features(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Take& take : data->takes) {
      for (size_t t = 0; t < take.tracks.size(); ++t) {
        const motiondb::TrackDerivatives derivatives = motiondb::track_derivatives(take.tracks[t]);
        for (const motiondb::Segment& segment : take.segments[t]) {
          auto features = motiondb::compute_features(take.tracks[t], derivatives, segment);
          if (!features.ok()) state.SkipWithError(features.error().to_string().c_str());
          benchmark::DoNotOptimize(features.value().data());
        }
      }
    }
  }
}

void bm_describe_take(benchmark::State& state, const DataSet* data) {
  for (auto _ : state) {
    for (const Take& take : data->takes) {
      auto described = motiondb::describe_take(take.motion, take.rig, kOptions);
      if (!described.ok()) state.SkipWithError(described.error().to_string().c_str());
      benchmark::DoNotOptimize(described.value().data());
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const std::filesystem::path dir = argc > 1 ? argv[1] : MOTIONDB_BENCH_DATA_DIR;
  DataSet data;
  if (!load(dir, &data)) {
    std::fprintf(stderr, "no readable BVH takes with arms under %s\n", dir.string().c_str());
    return 1;
  }
  // segments: how many segments the stage produces or describes per pass (0: not per segment);
  // features: whether it computes the 69 features of each.
  const struct {
    const char* name;
    void (*function)(benchmark::State&, const DataSet*);
    long long segments;
    bool features;
  } kStages[] = {
      {"forward kinematics + root-relative", bm_kinematics, 0, false},
      {"hand tracks", bm_hand_tracks, 0, false},
      {"five-phase segmentation", bm_five_phase, data.segments, false},
      {"two-phase segmentation", bm_two_phase, data.two_phase, false},
      {"69 features per segment", bm_features, data.segments, true},
      {"describe_take (all of import's analysis)", bm_describe_take, data.described, true},
  };
  for (const auto& stage : kStages) {
    benchmark::RegisterBenchmark(stage.name, stage.function, &data)
        ->Unit(benchmark::kMillisecond)
        ->MinTime(1.0);
  }
  motiondb::bench::CpuTimeRecorder recorder;
  benchmark::RunSpecifiedBenchmarks(&recorder);
  benchmark::Shutdown();

  const double whole = recorder.seconds_of("describe_take (all of import's analysis)");
  std::printf(
      "\nSegmentation and features: %zu takes, %lld frames, %lld hand-track frames, "
      "%lld five-phase + %lld two-phase segments, under %s\n",
      data.takes.size(), data.frames, data.hand_frames, data.segments, data.two_phase,
      dir.string().c_str());
  std::printf("%-42s %12s %12s %14s %9s\n", "stage", "frames/s", "segments/s", "features/s",
              "share");
  for (const auto& stage : kStages) {
    const double t = recorder.seconds_of(stage.name);
    if (t <= 0) {
      std::printf("%-42s %12s\n", stage.name, "(not run)");
      continue;
    }
    char segments[32] = "-";
    char features[32] = "-";
    if (stage.segments > 0) {
      std::snprintf(segments, sizeof(segments), "%.0f", static_cast<double>(stage.segments) / t);
    }
    if (stage.features) {
      std::snprintf(features, sizeof(features), "%.3g",
                    static_cast<double>(stage.segments) * motiondb::kNumFeatures / t);
    }
    char share[32] = "-";
    if (whole > 0) std::snprintf(share, sizeof(share), "%.0f%%", 100.0 * t / whole);
    std::printf("%-42s %12.0f %12s %14s %9s\n", stage.name, static_cast<double>(data.frames) / t,
                segments, features, share);
  }
  std::printf(
      "(CPU time, one thread, ratios from this one run; features/s counts values, 69 per "
      "segment; describe_take's segments are both schemes')\n");
  return 0;
}
