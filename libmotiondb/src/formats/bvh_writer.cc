// BVH writer: write_bvh (text) and save_bvh (a file, through write_file_atomically).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "bvh_lexer.h"
#include "motiondb/bvh.h"
#include "motiondb/file_io.h"

namespace motiondb {
namespace {

using namespace bvh_lexer;  // NOLINT(build/namespaces): shared with the reader

// ---------------------------------------------------------------------------------------------
// Writer

// Fixed notation with 9 decimals, trailing zeros dropped: exact for values read from typical
// files (6 decimals), far inside the 1e-6 round-trip tolerance otherwise, and deterministic.
// Magnitudes beyond 1e15 (never real motion) use the shortest exact form.
char* format_number(char* out, char* limit, double value) {
  if (std::fabs(value) < 1e15) {
    char* last = std::to_chars(out, limit, value, std::chars_format::fixed, 9).ptr;
    while (last[-1] == '0') --last;
    if (last[-1] == '.') --last;
    if (last - out == 2 && out[0] == '-' && out[1] == '0') {
      out[0] = '0';
      last = out + 1;
    }
    return last;
  }
  return std::to_chars(out, limit, value).ptr;
}

void append_number(std::string* out, double value) {
  char buffer[64];
  out->append(buffer, format_number(buffer, buffer + sizeof(buffer), value));
}

bool has_identity_axis(const Joint& joint) {
  const Eigen::Vector4d q = joint.axis.coeffs();
  return q.w() == 1.0 && q.x() == 0.0 && q.y() == 0.0 && q.z() == 0.0;
}

// BVH has no unit, so the reader guesses one from the rest-pose size. Lengths are written in the
// motion's own unit when that guess gives it back, else in the unit (cm, m or mm) whose guess does.
double written_metres_per_unit(const Skeleton& skeleton) {
  const double unit = skeleton.metres_per_unit;
  const double size = rest_pose_size(skeleton);
  if (!(unit > 0) || !std::isfinite(unit) || guess_metres_per_unit(size) == unit) return unit;
  const double size_m = size * unit;
  if (size_m <= 0.2) return 1.0;
  if (size_m <= 10.0) return 0.01;
  return 0.001;
}

std::string joint_name_for_bvh(const Joint& joint, int index) {
  if (joint.name.empty()) return "joint" + std::to_string(index);
  std::string name = joint.name;
  for (char& c : name) {
    if (is_space(c) || is_brace(c)) c = '_';
  }
  return name;
}

// The MOTION block: frame count, frame time and one line per frame of the channels in file order
// (`columns`: matrix column and scale of each).
void append_motion(const Motion& motion, const std::vector<std::pair<int, double>>& columns,
                   std::string* text) {
  std::string& out = *text;
  out += "MOTION\nFrames: ";
  out += std::to_string(motion.num_frames());
  out += "\nFrame Time: ";
  char buffer[64];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof(buffer), motion.frame_time).ptr);
  out += '\n';
  out.reserve(out.size() + static_cast<size_t>(motion.num_frames()) * columns.size() * 11);
  for (int f = 0; f < motion.num_frames(); ++f) {
    const double* row = motion.channels.row(f).data();
    for (size_t c = 0; c < columns.size(); ++c) {
      if (c > 0) out += ' ';
      append_number(&out, row[columns[c].first] * columns[c].second);
    }
    out += '\n';
  }
}

std::string write_text(const Motion& motion) {
  const Skeleton& skeleton = motion.skeleton;
  const int n = skeleton.num_joints();
  const double unit = skeleton.metres_per_unit;
  const double written_unit = written_metres_per_unit(skeleton);
  const double length_scale = written_unit == unit ? 1.0 : unit / written_unit;

  std::vector<std::vector<int>> children(static_cast<size_t>(n));
  std::vector<int> roots;
  for (int i = 0; i < n; ++i) {
    const int parent = skeleton.joints[i].parent;
    if (parent >= 0 && parent < i) {
      children[parent].push_back(i);
    } else {
      roots.push_back(i);
    }
  }
  auto written_as_end_site = [&](int j) {
    return skeleton.joints[j].end_site && skeleton.joints[j].channels.empty() &&
           children[j].empty() && skeleton.joints[j].parent >= 0;
  };

  std::string out = "HIERARCHY\n";
  std::vector<std::pair<int, double>> columns;  // (matrix column, scale) in file order
  // Indentation is capped so that text size stays linear in the joint count at any depth.
  constexpr size_t kMaxIndent = 64;
  auto indent = [&](size_t depth) { out.append(std::min(depth, kMaxIndent), '\t'); };
  auto write_offset = [&](const Joint& joint, size_t depth) {
    indent(depth);
    out += "OFFSET";
    for (int axis = 0; axis < 3; ++axis) {
      out += ' ';
      append_number(&out, joint.offset[axis] * length_scale);
    }
    out += '\n';
  };
  auto open = [&](int j, size_t depth) {
    const Joint& joint = skeleton.joints[j];
    indent(depth);
    if (written_as_end_site(j)) {
      out += "End Site\n";
    } else {
      out += depth == 0 ? "ROOT " : "JOINT ";
      out += joint_name_for_bvh(joint, j);
      out += '\n';
    }
    indent(depth);
    out += "{\n";
    write_offset(joint, depth + 1);
    if (written_as_end_site(j)) return;
    indent(depth + 1);
    out += "CHANNELS ";
    out += std::to_string(joint.channels.size());
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      out += ' ';
      out += channel_name(joint.channels[c]);
      const double scale = is_rotation(joint.channels[c]) ? kDegreesPerRadian : length_scale;
      columns.emplace_back(joint.first_channel + static_cast<int>(c), scale);
    }
    out += '\n';
  };

  // Depth-first with an explicit stack, so any depth is safe.
  struct Open {
    int joint;
    size_t next_child;
  };
  std::vector<Open> stack;
  for (int root : roots) {
    open(root, 0);
    stack.push_back({root, 0});
    while (!stack.empty()) {
      const size_t depth = stack.size();
      const int joint = stack.back().joint;
      if (stack.back().next_child < children[joint].size()) {
        const int child = children[joint][stack.back().next_child++];
        open(child, depth);
        stack.push_back({child, 0});
      } else {
        indent(depth - 1);
        out += "}\n";
        stack.pop_back();
      }
    }
  }

  append_motion(motion, columns, &out);
  return out;
}

}  // namespace

std::string write_bvh(const Motion& motion) {
  for (const Joint& joint : motion.skeleton.joints) {
    if (!has_identity_axis(joint)) return write_text(with_euler_channels(motion));
  }
  return write_text(motion);
}

Status save_bvh(const Motion& motion, const std::filesystem::path& path,
                const AtomicWriteOptions& write) {
  const std::string where = path.string();
  if (!motion.channels.allFinite()) {
    return Error(ErrorCode::kInvalidInput, where, "motion has non-finite channel values");
  }
  if (!(motion.frame_time > 0) || !std::isfinite(motion.frame_time)) {
    return Error(ErrorCode::kInvalidInput, where, "frame time must be a positive number");
  }
  if (motion.channels.cols() != motion.skeleton.num_channels()) {
    return Error(ErrorCode::kInvalidInput, where,
                 "channel matrix has " + std::to_string(motion.channels.cols()) +
                     " columns but the skeleton has " +
                     std::to_string(motion.skeleton.num_channels()) + " channels");
  }
  MOTIONDB_TRY_STATUS(motion.skeleton.validate(where));
  std::string text;
  try {
    text = write_bvh(motion);
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, where, "out of memory while writing BVH");
  }
  return write_file_atomically(path, {text}, write);
}

}  // namespace motiondb
