#include "test_util.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

namespace motiondb::test {

std::filesystem::path data_dir() {
  const char* override_dir = std::getenv("MOTIONDB_TEST_DATA_DIR");
  if (override_dir != nullptr && *override_dir != '\0') return override_dir;
  return MOTIONDB_TEST_DATA_DIR;
}

std::filesystem::path source_dir() { return MOTIONDB_TEST_SOURCE_DIR; }

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

namespace {

struct TempRoot {
  std::filesystem::path path;
  TempRoot() {
    path = std::filesystem::temp_directory_path() /
           ("motiondb_tests_" + std::to_string(static_cast<long>(getpid())));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempRoot() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
};

}  // namespace

std::filesystem::path temp_dir(const std::string& name) {
  static TempRoot root;
  static int counter = 0;
  const std::filesystem::path dir = root.path / (name + "_" + std::to_string(++counter));
  std::filesystem::create_directories(dir);
  return dir;
}

namespace {

const std::vector<ChannelType> kZYX = {ChannelType::kZrotation, ChannelType::kYrotation,
                                       ChannelType::kXrotation};

int add_joint(Skeleton* skeleton, const std::string& name, int parent, Eigen::Vector3d offset,
              std::vector<ChannelType> channels, int* column) {
  Joint joint;
  joint.name = name;
  joint.parent = parent;
  joint.offset = offset;
  joint.channels = std::move(channels);
  joint.first_channel = *column;
  *column += static_cast<int>(joint.channels.size());
  skeleton->joints.push_back(joint);
  return skeleton->num_joints() - 1;
}

int add_end_site(Skeleton* skeleton, int parent, Eigen::Vector3d offset, int column) {
  Joint joint;
  joint.parent = parent;
  joint.offset = offset;
  joint.end_site = true;
  joint.first_channel = column;
  skeleton->joints.push_back(joint);
  return skeleton->num_joints() - 1;
}

void add_arm(Skeleton* skeleton, const std::string& side, double sign, int spine, bool fingers,
             int* column) {
  const int arm = add_joint(skeleton, side + "Arm", spine, {sign * 15, 20, 0}, kZYX, column);
  const int fore = add_joint(skeleton, side + "ForeArm", arm, {sign * 28, 0, 0}, kZYX, column);
  const int hand = add_joint(skeleton, side + "Hand", fore, {sign * 25, 0, 0}, kZYX, column);
  if (!fingers) {
    add_end_site(skeleton, hand, {sign * 8, 0, 0}, *column);
    return;
  }
  const char* names[] = {"Thumb", "Index", "Middle", "Ring", "Pinky"};
  for (int f = 0; f < 5; ++f) {
    int parent = hand;
    for (int k = 1; k <= 3; ++k) {
      const Eigen::Vector3d offset =
          k == 1 ? Eigen::Vector3d(sign * 8, 0, 3.0 - 1.5 * f) : Eigen::Vector3d(sign * 3, 0, 0);
      parent = add_joint(skeleton, side + "Hand" + names[f] + std::to_string(k), parent, offset,
                         kZYX, column);
    }
    add_end_site(skeleton, parent, {sign * 2, 0, 0}, *column);
  }
}

}  // namespace

Skeleton test_skeleton() {
  Skeleton skeleton;
  skeleton.name = "test_skeleton";
  skeleton.metres_per_unit = 0.01;
  int column = 0;
  const int hips =
      add_joint(&skeleton, "Hips", -1, {0, 90, 0},
                {ChannelType::kXposition, ChannelType::kYposition, ChannelType::kZposition,
                 ChannelType::kZrotation, ChannelType::kYrotation, ChannelType::kXrotation},
                &column);
  const int spine = add_joint(&skeleton, "Spine", hips, {0, 20, 0}, kZYX, &column);
  const int head = add_joint(&skeleton, "Head", spine, {0, 30, 0}, kZYX, &column);
  add_end_site(&skeleton, head, {0, 15, 0}, column);
  add_arm(&skeleton, "Right", -1.0, spine, true, &column);
  add_arm(&skeleton, "Left", 1.0, spine, true, &column);
  return skeleton;
}

Motion random_motion(const Skeleton& skeleton, int frames, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> amplitude(-0.6, 0.6);
  std::uniform_real_distribution<double> frequency(0.2, 2.0);
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  Motion motion;
  motion.skeleton = skeleton;
  motion.frame_time = 1.0 / 30.0;
  const int channels = skeleton.num_channels();
  motion.channels.resize(frames, channels);
  for (const Joint& joint : skeleton.joints) {
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const bool rotation = is_rotation(joint.channels[c]);
      const double a = rotation ? amplitude(rng) : 40.0 * amplitude(rng);
      const double w = frequency(rng);
      const double p = phase(rng);
      const double base = rotation ? 0.0 : joint.offset[channel_axis(joint.channels[c])];
      for (int f = 0; f < frames; ++f) {
        const double t = f * motion.frame_time;
        motion.channels(f, joint.first_channel + static_cast<int>(c)) =
            base + a * std::sin(2 * M_PI * w * t + p);
      }
    }
  }
  return motion;
}

std::string svg_structure(const std::string& svg) {
  std::string out;
  int depth = 0;
  size_t at = 0;
  while ((at = svg.find('<', at)) != std::string::npos) {
    const size_t end = svg.find('>', at);
    if (end == std::string::npos) break;
    const std::string tag = svg.substr(at + 1, end - at - 1);
    at = end + 1;
    if (tag.empty() || tag[0] == '?' || tag[0] == '!') continue;
    if (tag[0] == '/') {
      --depth;
      continue;
    }
    const bool self_closing = tag.back() == '/';
    const size_t name_end = tag.find_first_of(" /");
    std::string line(static_cast<size_t>(2 * std::max(depth, 0)), ' ');
    line += tag.substr(0, name_end);
    // Attributes: name="value" pairs; keep class and data-*.
    size_t pos = name_end == std::string::npos ? tag.size() : name_end;
    while (pos < tag.size()) {
      const size_t eq = tag.find("=\"", pos);
      if (eq == std::string::npos) break;
      size_t name_start = tag.rfind(' ', eq);
      name_start = name_start == std::string::npos ? 0 : name_start + 1;
      const std::string attribute = tag.substr(name_start, eq - name_start);
      const size_t close = tag.find('"', eq + 2);
      if (close == std::string::npos) break;
      if (attribute == "class" || attribute.rfind("data-", 0) == 0) {
        line += " " + attribute + "=" + tag.substr(eq + 2, close - eq - 2);
      }
      pos = close + 1;
    }
    out += line + "\n";
    if (!self_closing) ++depth;
  }
  return out;
}

std::string golden_difference(const std::string& name, const std::string& actual) {
  const std::filesystem::path path = source_dir() / "golden" / name;
  const char* update = std::getenv("MOTIONDB_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    std::ofstream(path, std::ios::binary) << actual;
    return "";
  }
  const std::string expected = std::filesystem::exists(path) ? read_file(path) : "";
  if (expected == actual) return "";
  std::istringstream a(expected), b(actual);
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(a, la));
    const bool more_b = static_cast<bool>(std::getline(b, lb));
    if (!more_a && !more_b) break;
    if (!more_a || !more_b || la != lb) {
      return path.string() + ":" + std::to_string(line) + ": expected '" + (more_a ? la : "<end>") +
             "', got '" + (more_b ? lb : "<end>") +
             "' (MOTIONDB_UPDATE_GOLDEN=1 rewrites the file; review its diff)";
    }
  }
  return path.string() + ": differs";
}

int count_of(const std::string& text, const std::string& needle) {
  int n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

HandRig arm_rig(const Skeleton& skeleton) {
  HandRig rig;
  for (Side side : {Side::kLeft, Side::kRight}) {
    const std::string prefix = side == Side::kLeft ? "Left" : "Right";
    ArmRig& arm = rig.arms[static_cast<int>(side)];
    arm.shoulder = skeleton.find(prefix + "Arm");
    arm.elbow = skeleton.find(prefix + "ForeArm");
    arm.wrist = skeleton.find(prefix + "Hand");
  }
  return rig;
}

Eigen::MatrixXd normal_matrix(int rows, int cols, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) m(r, c) = normal(rng);
  }
  return m;
}

ModelSpec simple_spec() { return apply_model_preset(ModelSpec{}, "finger-motion").value(); }

ModelSpec quick_spec() {
  ModelSpec spec = simple_spec();
  spec.rbm.hidden = 16;
  spec.rbm.epochs = 5;
  spec.triplets.max_triplets = 2000;
  spec.metric.max_iterations = 200;
  return spec;
}

ModelSpec paper_spec() { return apply_model_preset(ModelSpec{}, "paper").value(); }

}  // namespace motiondb::test
