// libFuzzer target: parse_asf must accept or refuse any bytes without crashing, hanging, leaking
// or over-allocating. A skeleton that parses must be valid, and an AMC file written for it (two
// frames, every bone with dofs given) must parse against it, so parse_amc is exercised on
// arbitrary skeletons too. Seeds: tests/fuzz/corpus/asf, tests/bad_input/asf, the shared CMU ASF.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "motiondb/asf_amc.h"
#include "motiondb/motion.h"

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_asf: %s: %s\n", what, detail.c_str());
  std::abort();
}

// Two frames in which every bone with dofs has the value 0.5 for each dof.
std::string amc_for(const motiondb::Skeleton& skeleton) {
  std::string text = ":FULLY-SPECIFIED\n";
  for (int frame = 1; frame <= 2; ++frame) {
    text += std::to_string(frame) + "\n";
    for (const motiondb::Joint& joint : skeleton.joints) {
      if (joint.end_site || joint.channels.empty()) continue;
      text += joint.name;
      for (std::size_t c = 0; c < joint.channels.size(); ++c) text += " 0.5";
      text += '\n';
    }
  }
  return text;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  motiondb::Result<motiondb::AsfSkeleton> asf = motiondb::parse_asf(text, "fuzz.asf");
  if (!asf.ok()) {
    if (asf.error().where().rfind("fuzz.asf", 0) != 0) {
      fail("error does not name the source", asf.error().to_string());
    }
    return 0;
  }
  const motiondb::AsfSkeleton& skeleton = asf.value();
  const motiondb::Status valid = skeleton.skeleton.validate("fuzz.asf");
  if (!valid.ok()) fail("parsed skeleton is invalid", valid.error().to_string());
  if (skeleton.limits.size() != skeleton.skeleton.joints.size()) fail("limits", "one per joint");
  motiondb::Result<motiondb::Motion> motion =
      motiondb::parse_amc(amc_for(skeleton.skeleton), "fuzz.amc", skeleton);
  if (!motion.ok()) fail("AMC for the skeleton does not parse", motion.error().to_string());
  if (motion.value().num_frames() != 2 ||
      motion.value().channels.cols() != skeleton.skeleton.num_channels()) {
    fail("AMC for the skeleton", "wrong matrix shape");
  }
  return 0;
}
