// The default data set: a deterministic generator of labelled finger-gesture captures shaped like
// the paper's "large dataset" (Mousas & Anagnostopoulos 2017: 8 gesture types x 8 variations), so
// that the whole pipeline (import -> segment -> features -> index -> query) runs and can be
// evaluated without any downloaded data. doc/default_data.md describes the set.
//
// Every take is a full-body BVH-style Motion on one skeleton (gesture_skeleton(): ZEGGS-like joint
// names, both arms with five three-joint fingers per hand, centimetres, Y up, facing +Z) built from
// gesture phases: rest -> preparation -> stroke (repeated for some types) -> hold -> retraction ->
// rest. Each gesture type has its own arm trajectory and its own hand shape, keyed to the same
// phases, so the finger pose goes with the arm motion; variations differ in timing, amplitude,
// speed, position, handedness, sway and noise. The same options give the same takes, bit for bit,
// on the same platform (a SplitMix64 generator; no std::random distributions).
#ifndef MOTIONDB_GENERATOR_H_
#define MOTIONDB_GENERATOR_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/motion.h"

namespace motiondb {

struct GeneratorOptions {
  int variations = 8;            // takes per gesture type: 1..1000
  std::uint32_t seed = 1;        // every take's randomness derives from (seed, gesture, variation)
  double fps = 120;              // frames per second: 10..1000
  double noise = 1.0;            // scale of body sway and trajectory/finger noise: 0..5 (0 = none)
  bool random_placement = true;  // per-take random floor position (+-50 cm) and heading (+-30 deg)
};

// One gesture phase of a take's gesturing hand(s), frames [first_frame, last_frame] inclusive.
// A take's phases tile [0, frame_count) in order: rest, preparation, stroke, hold, retraction,
// rest.
struct GeneratedPhase {
  std::string name;  // "rest", "preparation", "stroke", "hold", "retraction"
  int first_frame = 0;
  int last_frame = 0;
};

struct GeneratedTake {
  std::string name;     // "<gesture>_v<variation>", e.g. "ok_v3"; also the BVH file stem
  std::string gesture;  // one of gesture_types()
  int variation = 1;    // 1-based
  std::string hands;    // which hands gesture: "left", "right" or "both"
  Motion motion;
  // Phases as generated (ground truth for segmentation); for "both" those of the right hand (the
  // left one lags it by at most 60 ms).
  std::vector<GeneratedPhase> phases;
};

// The eight gesture types in generation order: attention, big, doubt-shrug, ok,
// palm-presentation, small, turn, wipe.
const std::vector<std::string>& gesture_types();

// The skeleton every generated take uses (End Sites included; metres_per_unit 0.01).
Skeleton gesture_skeleton();

// kInvalidInput naming the field if an option is outside its documented range.
Status validate_generator_options(const GeneratorOptions& options);

// One take: gesture is an index into gesture_types(), variation is 1-based. The take does not
// depend on options.variations. Fails (kInvalidInput) on bad options or indices.
Result<GeneratedTake> generate_take(const GeneratorOptions& options, int gesture, int variation);

// All gesture_types().size() x options.variations takes, gesture by gesture, variation by
// variation. Empty if validate_generator_options fails.
std::vector<GeneratedTake> generate_gesture_set(const GeneratorOptions& options);

// Writes every take as dir/<name>.bvh (save_bvh), then dir/labels.csv (`file,gesture`, file names
// relative to dir, read by `motiondb import --labels`) and dir/phases.csv
// (`file,hands,phase,first_frame,last_frame`). Creates dir if needed; each file goes to a
// temporary name and is renamed, so a failed run leaves no partial file behind. kIoError names the
// file that could not be written.
Status write_gesture_set(const GeneratorOptions& options, const std::filesystem::path& dir);

}  // namespace motiondb

#endif  // MOTIONDB_GENERATOR_H_
