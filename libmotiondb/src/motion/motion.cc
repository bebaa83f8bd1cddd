#include "motiondb/motion.h"

#include <cmath>
#include <set>
#include <string>

#include "motiondb/kinematics.h"

namespace motiondb {

const char* channel_name(ChannelType type) {
  switch (type) {
    case ChannelType::kXposition:
      return "Xposition";
    case ChannelType::kYposition:
      return "Yposition";
    case ChannelType::kZposition:
      return "Zposition";
    case ChannelType::kXrotation:
      return "Xrotation";
    case ChannelType::kYrotation:
      return "Yrotation";
    case ChannelType::kZrotation:
      return "Zrotation";
  }
  return "?";
}

bool is_rotation(ChannelType type) { return static_cast<int>(type) >= 3; }

int channel_axis(ChannelType type) { return static_cast<int>(type) % 3; }

int Skeleton::num_channels() const {
  int count = 0;
  for (const Joint& joint : joints) count += static_cast<int>(joint.channels.size());
  return count;
}

int Skeleton::find(std::string_view joint_name) const {
  for (int i = 0; i < num_joints(); ++i) {
    if (!joints[i].end_site && joints[i].name == joint_name) return i;
  }
  return -1;
}

std::vector<int> Skeleton::children(int joint) const {
  std::vector<int> out;
  for (int i = joint + 1; i < num_joints(); ++i) {
    if (joints[i].parent == joint) out.push_back(i);
  }
  return out;
}

Status Skeleton::validate(std::string_view where) const {
  const std::string source(where);
  if (joints.empty()) return Error(ErrorCode::kInvalidInput, source, "skeleton has no joints");
  if (joints[0].parent != -1) {
    return Error(ErrorCode::kInvalidInput, source, "joint 0 must be the root (parent -1)");
  }
  std::set<std::string> names;
  int column = 0;
  for (int i = 0; i < num_joints(); ++i) {
    const Joint& joint = joints[i];
    if (i > 0 && (joint.parent < 0 || joint.parent >= i)) {
      return Error(ErrorCode::kInvalidInput, source,
                   "joint '" + joint.name + "' has parent " + std::to_string(joint.parent) +
                       ", which is not an earlier joint");
    }
    if (joint.end_site && !joint.channels.empty()) {
      return Error(ErrorCode::kInvalidInput, source,
                   "end site of '" + joints[joint.parent].name + "' has channels");
    }
    if (!joint.end_site && !names.insert(joint.name).second) {
      return Error(ErrorCode::kInvalidInput, source, "duplicate joint name '" + joint.name + "'");
    }
    if (!joint.channels.empty() && joint.first_channel != column) {
      return Error(ErrorCode::kInvalidInput, source,
                   "joint '" + joint.name + "' channels start at column " +
                       std::to_string(joint.first_channel) + ", expected " +
                       std::to_string(column));
    }
    column += static_cast<int>(joint.channels.size());
    if (!joint.offset.allFinite()) {
      return Error(ErrorCode::kInvalidInput, source,
                   "joint '" + joint.name + "' has a non-finite offset");
    }
  }
  return {};
}

Status check_frame_time(double seconds, std::string_view where) {
  if (seconds >= kMinFrameTimeSeconds && seconds <= kMaxFrameTimeSeconds) return {};
  return Error(ErrorCode::kInvalidInput, std::string(where),
               "frame time " + number_text(seconds) + " s is outside the physical range [" +
                   number_text(kMinFrameTimeSeconds) + ", " + number_text(kMaxFrameTimeSeconds) +
                   "] s (0.1 Hz to 100 kHz)");
}

namespace {

Eigen::Quaterniond axis_rotation(int axis, double angle) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)));
}

}  // namespace

Eigen::Quaterniond joint_rotation(const Joint& joint, const double* frame_channels) {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    const ChannelType type = joint.channels[c];
    if (!is_rotation(type)) continue;
    rotation =
        rotation * axis_rotation(channel_axis(type), frame_channels[joint.first_channel + c]);
  }
  if (joint.axis.w() != 1.0) rotation = joint.axis * rotation * joint.axis.conjugate();
  return rotation;
}

Eigen::Vector3d joint_translation(const Joint& joint, const double* frame_channels) {
  Eigen::Vector3d translation = joint.offset;
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    const ChannelType type = joint.channels[c];
    if (is_rotation(type)) continue;
    translation[channel_axis(type)] = frame_channels[joint.first_channel + c];
  }
  return translation;
}

namespace {

// Euler angles (a0, a1, a2) about axes order[0..2] with R = R(a0) R(a1) R(a2), for a proper
// (Tait-Bryan) order. Two solutions exist; the one nearest `previous` (mod 2 pi) is returned so
// that a track stays continuous.
Eigen::Vector3d euler_near(const Eigen::Quaterniond& q, const int order[3],
                           const Eigen::Vector3d& previous) {
  const Eigen::Vector3d first = q.toRotationMatrix().eulerAngles(order[0], order[1], order[2]);
  const Eigen::Vector3d second(first[0] + M_PI, M_PI - first[1], first[2] + M_PI);
  auto unwrap = [&](Eigen::Vector3d angles) {
    for (int i = 0; i < 3; ++i) {
      angles[i] -= 2 * M_PI * std::round((angles[i] - previous[i]) / (2 * M_PI));
    }
    return angles;
  };
  const Eigen::Vector3d a = unwrap(first);
  const Eigen::Vector3d b = unwrap(second);
  return (a - previous).squaredNorm() <= (b - previous).squaredNorm() ? a : b;
}

}  // namespace

Motion with_euler_channels(const Motion& motion, std::string_view rotation_order) {
  int order[3] = {2, 0, 1};
  if (rotation_order.size() == 3) {
    for (int i = 0; i < 3; ++i) order[i] = rotation_order[i] - 'X';
  }
  const ChannelType rotation_types[3] = {static_cast<ChannelType>(3 + order[0]),
                                         static_cast<ChannelType>(3 + order[1]),
                                         static_cast<ChannelType>(3 + order[2])};

  Motion out;
  out.frame_time = motion.frame_time;
  out.skeleton.name = motion.skeleton.name;
  out.skeleton.metres_per_unit = motion.skeleton.metres_per_unit;
  int column = 0;
  for (const Joint& source : motion.skeleton.joints) {
    Joint joint = source;
    joint.axis = Eigen::Quaterniond::Identity();
    joint.channels.clear();
    if (!source.end_site) {
      bool has_position = source.parent < 0;
      for (ChannelType type : source.channels) has_position |= !is_rotation(type);
      if (has_position) {
        joint.channels = {ChannelType::kXposition, ChannelType::kYposition,
                          ChannelType::kZposition};
      }
      bool has_rotation = false;
      for (ChannelType type : source.channels) has_rotation |= is_rotation(type);
      if (has_rotation)
        joint.channels.insert(joint.channels.end(), rotation_types, rotation_types + 3);
    }
    joint.first_channel = column;
    column += static_cast<int>(joint.channels.size());
    out.skeleton.joints.push_back(std::move(joint));
  }

  out.channels.resize(motion.num_frames(), column);
  std::vector<Eigen::Vector3d> previous(motion.skeleton.joints.size(), Eigen::Vector3d::Zero());
  for (int f = 0; f < motion.num_frames(); ++f) {
    const double* in = motion.channels.row(f).data();
    double* row = out.channels.row(f).data();
    for (int j = 0; j < motion.skeleton.num_joints(); ++j) {
      const Joint& source = motion.skeleton.joints[j];
      const Joint& target = out.skeleton.joints[j];
      int c = target.first_channel;
      if (target.channels.empty()) continue;
      if (!is_rotation(target.channels[0])) {
        const Eigen::Vector3d t = joint_translation(source, in);
        row[c++] = t.x();
        row[c++] = t.y();
        row[c++] = t.z();
      }
      if (c < target.first_channel + static_cast<int>(target.channels.size())) {
        const Eigen::Vector3d angles = euler_near(joint_rotation(source, in), order, previous[j]);
        previous[j] = angles;
        row[c++] = angles[0];
        row[c++] = angles[1];
        row[c++] = angles[2];
      }
    }
  }
  return out;
}

}  // namespace motiondb
