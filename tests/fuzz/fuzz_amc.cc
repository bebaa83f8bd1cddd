// libFuzzer target: parse_amc must accept or refuse any bytes without crashing, hanging, leaking
// or over-allocating. Each input is parsed against two fixed skeletons, parsed once: the small
// skeleton of tests/bad_input/amc (its fixtures are seeds) and a CMU-style one with the bone
// names and dofs of CMU subject 02 (so shortened CMU takes are seeds too). A motion that parses
// must have the skeleton's channel count and finite values.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <utility>

#include "motiondb/asf_amc.h"
#include "motiondb/motion.h"

namespace {

// Same structure as tests/bad_input/amc/base.asf.
constexpr const char* kSmallAsf = R"(:version 1.10
:name small
:units
  mass 1.0
  length 0.45
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name upper
    direction 1 0 0
    length 2
    axis 0 0 0 XYZ
    dof rx ry rz
  end
  begin
    id 2
    name lower
    direction 0 1 0
    length 3
    axis 0 0 90 XYZ
    dof rz rx
    limits (-90 90)
           (-inf inf)
  end
  begin
    id 3
    name side
    direction 0 0 1
    length 1
    axis 0 0 0 XYZ
  end
  begin
    id 4
    name slider
    direction 0 0 -1
    length 1
    axis 10 20 30 ZYX
    dof tx ty tz rx
  end
:hierarchy
  begin
    root upper side
    upper lower slider
  end
)";

struct CmuBone {
  const char* name;
  const char* parent;
  const char* dofs;
};

// CMU subject 02's bone names, parents and dofs (directions and lengths are made up).
constexpr CmuBone kCmuBones[] = {
    {"lhipjoint", "root", ""},
    {"lfemur", "lhipjoint", "rx ry rz"},
    {"ltibia", "lfemur", "rx"},
    {"lfoot", "ltibia", "rx rz"},
    {"ltoes", "lfoot", "rx"},
    {"rhipjoint", "root", ""},
    {"rfemur", "rhipjoint", "rx ry rz"},
    {"rtibia", "rfemur", "rx"},
    {"rfoot", "rtibia", "rx rz"},
    {"rtoes", "rfoot", "rx"},
    {"lowerback", "root", "rx ry rz"},
    {"upperback", "lowerback", "rx ry rz"},
    {"thorax", "upperback", "rx ry rz"},
    {"lowerneck", "thorax", "rx ry rz"},
    {"upperneck", "lowerneck", "rx ry rz"},
    {"head", "upperneck", "rx ry rz"},
    {"lclavicle", "thorax", "ry rz"},
    {"lhumerus", "lclavicle", "rx ry rz"},
    {"lradius", "lhumerus", "rx"},
    {"lwrist", "lradius", "ry"},
    {"lhand", "lwrist", "rx rz"},
    {"lfingers", "lhand", "rx"},
    {"lthumb", "lhand", "rx rz"},
    {"rclavicle", "thorax", "ry rz"},
    {"rhumerus", "rclavicle", "rx ry rz"},
    {"rradius", "rhumerus", "rx"},
    {"rwrist", "rradius", "ry"},
    {"rhand", "rwrist", "rx rz"},
    {"rfingers", "rhand", "rx"},
    {"rthumb", "rhand", "rx rz"},
};

std::string cmu_asf() {
  std::string text =
      ":version 1.10\n:name cmu_like\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n"
      ":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n"
      ":bonedata\n";
  int id = 1;
  for (const CmuBone& bone : kCmuBones) {
    text += "  begin\n    id " + std::to_string(id++) + "\n    name " + bone.name +
            "\n    direction 0 1 0\n    length 2\n    axis 0 0 0 XYZ\n";
    if (*bone.dofs != '\0') text += std::string("    dof ") + bone.dofs + "\n";
    text += "  end\n";
  }
  text += ":hierarchy\n  begin\n";
  // One line per parent, children in table order.
  auto children_of = [](const std::string& parent) {
    std::string line;
    for (const CmuBone& bone : kCmuBones) {
      if (parent == bone.parent) line += std::string(" ") + bone.name;
    }
    return line;
  };
  text += "    root" + children_of("root") + "\n";
  for (const CmuBone& bone : kCmuBones) {
    const std::string line = children_of(bone.name);
    if (!line.empty()) text += std::string("    ") + bone.name + line + "\n";
  }
  text += "  end\n";
  return text;
}

motiondb::AsfSkeleton parsed(const std::string& text, const char* name) {
  motiondb::Result<motiondb::AsfSkeleton> result = motiondb::parse_asf(text, name);
  if (!result.ok()) {
    std::fprintf(stderr, "fuzz_amc: the fixed skeleton does not parse: %s\n",
                 result.error().to_string().c_str());
    std::abort();
  }
  return std::move(result).value();
}

void check(const motiondb::AsfSkeleton& skeleton, std::string_view text) {
  motiondb::Result<motiondb::Motion> motion = motiondb::parse_amc(text, "fuzz.amc", skeleton);
  if (!motion.ok()) {
    if (motion.error().where().rfind("fuzz.amc", 0) != 0) {
      std::fprintf(stderr, "fuzz_amc: error does not name the source: %s\n",
                   motion.error().to_string().c_str());
      std::abort();
    }
    return;
  }
  const motiondb::Motion& m = motion.value();
  if (m.num_frames() < 1 || m.channels.cols() != skeleton.skeleton.num_channels() ||
      !m.channels.allFinite()) {
    std::fprintf(stderr, "fuzz_amc: a parsed motion has the wrong shape or non-finite values\n");
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const motiondb::AsfSkeleton small = parsed(kSmallAsf, "small.asf");
  static const motiondb::AsfSkeleton cmu = parsed(cmu_asf(), "cmu_like.asf");
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  check(small, text);
  check(cmu, text);
  return 0;
}
