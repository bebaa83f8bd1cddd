// Forward kinematics and the derived signals the later stages read: world and root-relative joint
// positions and orientations for every frame, and finite-difference derivatives.
//
// Frames: the world frame is the file's (Y up). The root-relative frame of a frame t has its origin
// at the root joint's position projected on the floor (y kept) and is turned so that the root's
// heading (yaw about +Y) is zero; see root_heading().
#ifndef MOTIONDB_KINEMATICS_H_
#define MOTIONDB_KINEMATICS_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "motiondb/motion.h"

namespace motiondb {

// Joint poses of a whole take: index [frame * num_joints + joint].
struct PoseTrack {
  int num_frames = 0;
  int num_joints = 0;
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Quaterniond> orientations;

  const Eigen::Vector3d& position(int frame, int joint) const {
    return positions[static_cast<size_t>(frame) * num_joints + joint];
  }
  const Eigen::Quaterniond& orientation(int frame, int joint) const {
    return orientations[static_cast<size_t>(frame) * num_joints + joint];
  }
};

// World-space pose of every joint in every frame (lengths in skeleton units).
PoseTrack forward_kinematics(const Motion& motion);
// forward_kinematics() of only the joints whose `wanted` entry is non-zero and of their ancestors
// (`wanted` has one entry per joint; joint_closure() makes one). The poses of those joints are
// bit-identical to forward_kinematics()'s; every other joint is left at the origin with the
// identity orientation. Import reads six joints of a 27-joint skeleton this way.
PoseTrack forward_kinematics(const Motion& motion, const std::vector<char>& wanted);
// The mask of `joints`, their ancestors and the root (joint 0): what root_relative() of those
// joints reads. Out-of-range indices are ignored.
std::vector<char> joint_closure(const Skeleton& skeleton, const std::vector<int>& joints);
// World-space pose of every joint at rest (all channels zero, offsets only): one frame.
PoseTrack rest_pose(const Skeleton& skeleton);

// Heading of the root in radians: yaw about +Y of the root's forward axis (local +Z, or local +X
// turned by 90 degrees when +Z is near vertical).
double root_heading(const Eigen::Quaterniond& root_orientation);

// Expresses every pose of `world` in its frame's root-relative frame (see above).
PoseTrack root_relative(const PoseTrack& world);
// root_relative() in place, of the joints whose `wanted` entry is non-zero (root_relative() of
// forward_kinematics(motion, wanted), bit-identical at those joints; `wanted` must include the
// root, as joint_closure() does). The others keep their values.
void root_relative_in_place(PoseTrack* poses, const std::vector<char>& wanted);

// Central differences inside, one-sided (second order) at the two ends; dt in seconds. A signal of
// one sample has derivative zero.
std::vector<Eigen::Vector3d> differentiate(const std::vector<Eigen::Vector3d>& signal, double dt);
std::vector<double> differentiate(const std::vector<double>& signal, double dt);
// Angular velocity (rad/s, world axes) of an orientation track by differences of q(t+1) q(t-1)^-1.
std::vector<Eigen::Vector3d> angular_velocity(const std::vector<Eigen::Quaterniond>& track,
                                              double dt);

// Geodesic angle between two orientations in [0, pi], accurate near 0 (relative error ~1e-15).
double rotation_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Weighted chordal mean of unit quaternions: their weighted sum, each sign-aligned with the first,
// normalized; the identity when the sum (nearly) vanishes, e.g. for no rotations. Good for
// clustered rotations (a finger joint over many frames). `weights` has one entry per rotation;
// without it every rotation weighs 1.
Eigen::Quaterniond mean_rotation(const std::vector<Eigen::Quaterniond>& rotations,
                                 const std::vector<double>& weights);
Eigen::Quaterniond mean_rotation(const std::vector<Eigen::Quaterniond>& rotations);

}  // namespace motiondb

#endif  // MOTIONDB_KINEMATICS_H_
