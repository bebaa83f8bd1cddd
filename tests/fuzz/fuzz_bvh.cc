// libFuzzer target: parse_bvh must accept or refuse any bytes without crashing, hanging, leaking
// or allocating beyond what the input can hold. When a file parses, write_bvh's text must parse
// again to the same structure and values (the round trip bvh.h promises), so the writer is
// fuzzed too. Seeds: tests/fuzz/corpus/bvh, tests/bad_input/bvh, shortened shared captures
// (tests/fuzz/run_fuzzers.sh makes those in its work folder).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "motiondb/bvh.h"
#include "motiondb/motion.h"

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_bvh: %s: %s\n", what, detail.c_str());
  std::abort();
}

bool same_structure(const motiondb::Skeleton& a, const motiondb::Skeleton& b) {
  if (a.num_joints() != b.num_joints() || a.num_channels() != b.num_channels()) return false;
  for (int i = 0; i < a.num_joints(); ++i) {
    const motiondb::Joint& x = a.joints[i];
    const motiondb::Joint& y = b.joints[i];
    if (x.parent != y.parent || x.end_site != y.end_site || x.channels != y.channels ||
        x.first_channel != y.first_channel) {
      return false;
    }
  }
  return true;
}

// Values written with 9 decimals (angles in degrees) come back within 1e-6, relative for large
// magnitudes (the writer switches to the shortest exact form beyond 1e15).
bool close(double a, double b) { return std::fabs(a - b) <= 1e-6 * std::max(1.0, std::fabs(a)); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  motiondb::Result<motiondb::Motion> motion = motiondb::parse_bvh(text, "fuzz.bvh");
  if (!motion.ok()) {
    if (motion.error().where().rfind("fuzz.bvh", 0) != 0) {
      fail("error does not name the source", motion.error().to_string());
    }
    return 0;
  }
  const motiondb::Motion& first = motion.value();
  const std::string written = motiondb::write_bvh(first);
  motiondb::Result<motiondb::Motion> again = motiondb::parse_bvh(written, "written.bvh");
  if (!again.ok()) fail("write_bvh output does not parse", again.error().to_string());
  const motiondb::Motion& second = again.value();
  if (!same_structure(first.skeleton, second.skeleton)) fail("round trip", "structure differs");
  if (first.num_frames() != second.num_frames()) fail("round trip", "frame count differs");
  if (!close(first.frame_time, second.frame_time)) fail("round trip", "frame time differs");
  if (first.skeleton.metres_per_unit != second.skeleton.metres_per_unit) {
    fail("round trip", "unit differs");
  }
  for (int j = 0; j < first.skeleton.num_joints(); ++j) {
    for (int k = 0; k < 3; ++k) {
      if (!close(first.skeleton.joints[j].offset[k], second.skeleton.joints[j].offset[k])) {
        fail("round trip", "offset of joint " + std::to_string(j) + " differs");
      }
    }
  }
  for (int f = 0; f < first.num_frames(); ++f) {
    for (int c = 0; c < first.channels.cols(); ++c) {
      if (!close(first.channels(f, c), second.channels(f, c))) {
        fail("round trip", "frame " + std::to_string(f) + " channel " + std::to_string(c));
      }
    }
  }
  return 0;
}
