// The in-memory motion model that every format is converted into: a Skeleton (joints in depth-first
// order with offsets, channel layouts and rotation orders) and a channel matrix (frames x
// channels). Parsers (bvh.h, asf_amc.h) produce it, kinematics.h consumes it, store.h persists it.
// Everything after the parsers is format-agnostic.
//
// Units: lengths stay in the file's length unit (Skeleton::metres_per_unit converts to metres);
// rotation channels are radians (parsers convert degrees at the boundary); time is seconds.
#ifndef MOTIONDB_MOTION_H_
#define MOTIONDB_MOTION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"

namespace motiondb {

enum class ChannelType : std::uint8_t {
  kXposition = 0,
  kYposition = 1,
  kZposition = 2,
  kXrotation = 3,
  kYrotation = 4,
  kZrotation = 5,
};

// "Xposition", ..., "Zrotation" (the BVH spelling).
const char* channel_name(ChannelType type);
bool is_rotation(ChannelType type);
// 0, 1, 2 for X, Y, Z.
int channel_axis(ChannelType type);

struct Joint {
  std::string name;
  int parent = -1;                                   // index of the parent joint; -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // rest translation in the parent's frame
  // Pre-rotation C of the joint's local frame: local rotation = C * R(channels) * C^-1. Identity
  // for BVH; the bone `axis` for ASF.
  Eigen::Quaterniond axis = Eigen::Quaterniond::Identity();
  std::vector<ChannelType> channels;  // in file order; rotation order is the order listed here
  int first_channel = 0;              // column of channels[0] in Motion::channels
  bool end_site = false;              // a BVH End Site / bone tip: no channels, no name in BVH
};

// Joints are stored depth-first: parent(i) < i, the root is joint 0 with parent -1.
struct Skeleton {
  std::string name;
  std::vector<Joint> joints;
  double metres_per_unit = 0.01;  // length unit of offsets and position channels

  int num_joints() const { return static_cast<int>(joints.size()); }
  int num_channels() const;
  // Index of the joint with this exact name, or -1.
  int find(std::string_view joint_name) const;
  // Children of joint i, in order.
  std::vector<int> children(int joint) const;
  // Checks parents, channel columns, unique names; where names the source for the message.
  Status validate(std::string_view where) const;
};

using ChannelMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The physical range of motion data, one place for every reader and consumer: a capture rate
// from 0.1 Hz to 100 kHz, and nothing farther than 10 km from the origin. Readers refuse values
// outside it with file and line; the store, segmentation and synthesis refuse in-memory motions
// outside it. Every size derived from a frame time (smoothing kernels, minimum segment lengths,
// blend windows) is then bounded.
constexpr double kMinFrameTimeSeconds = 1e-5;
constexpr double kMaxFrameTimeSeconds = 10.0;
constexpr double kMaxAbsCoordinateMetres = 1e4;  // offsets and position channels
constexpr double kMaxAbsAngleDegrees = 1e6;      // rotation channels (unwrapped Euler angles)

// Ok if `seconds` lies in [kMinFrameTimeSeconds, kMaxFrameTimeSeconds]; else kInvalidInput at
// `where`, saying the value and the range.
Status check_frame_time(double seconds, std::string_view where);

struct Motion {
  Skeleton skeleton;
  double frame_time = 1.0 / 30.0;  // seconds per frame
  ChannelMatrix channels;          // frames x skeleton.num_channels()

  int num_frames() const { return static_cast<int>(channels.rows()); }
  double duration() const { return num_frames() * frame_time; }
};

// Rotation of one joint in one frame from its rotation channels (listed order: R = R1 * R2 * R3),
// including the joint's axis pre-rotation.
Eigen::Quaterniond joint_rotation(const Joint& joint, const double* frame_channels);
// Translation of one joint in one frame: offset, with each position channel replacing its component
// (the convention of Blender's and assimp's BVH readers).
Eigen::Vector3d joint_translation(const Joint& joint, const double* frame_channels);

// A copy whose every joint has identity axis and the given Euler rotation order channels (positions
// kept where present; the root gets positions if it had none), with the same world motion. Used to
// write ASF/AMC-sourced motion as BVH.
Motion with_euler_channels(const Motion& motion, std::string_view rotation_order = "ZXY");

}  // namespace motiondb

#endif  // MOTIONDB_MOTION_H_
