#include "motiondb/kinematics.h"

#include <algorithm>
#include <cmath>

namespace motiondb {

namespace {

void pose_frame(const Skeleton& skeleton, const double* channels, Eigen::Vector3d* positions,
                Eigen::Quaterniond* orientations, const char* wanted = nullptr) {
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (wanted != nullptr && wanted[j] == 0) continue;
    const Joint& joint = skeleton.joints[j];
    const Eigen::Vector3d translation =
        channels != nullptr ? joint_translation(joint, channels) : joint.offset;
    const Eigen::Quaterniond rotation =
        channels != nullptr ? joint_rotation(joint, channels) : Eigen::Quaterniond::Identity();
    if (joint.parent < 0) {
      positions[j] = translation;
      orientations[j] = rotation;
    } else {
      positions[j] = positions[joint.parent] + orientations[joint.parent] * translation;
      orientations[j] = (orientations[joint.parent] * rotation).normalized();
    }
  }
}

PoseTrack empty_track(int frames, int joints) {
  PoseTrack track;
  track.num_frames = frames;
  track.num_joints = joints;
  track.positions.resize(static_cast<size_t>(frames) * joints);
  track.orientations.resize(static_cast<size_t>(frames) * joints);
  return track;
}

}  // namespace

PoseTrack forward_kinematics(const Motion& motion) {
  const int joints = motion.skeleton.num_joints();
  PoseTrack track = empty_track(motion.num_frames(), joints);
  for (int f = 0; f < motion.num_frames(); ++f) {
    const size_t base = static_cast<size_t>(f) * joints;
    pose_frame(motion.skeleton, motion.channels.row(f).data(), &track.positions[base],
               &track.orientations[base]);
  }
  return track;
}

PoseTrack forward_kinematics(const Motion& motion, const std::vector<char>& wanted) {
  const int joints = motion.skeleton.num_joints();
  // The closure of `wanted` under parents: a joint's pose reads its parent's.
  std::vector<char> needed(static_cast<size_t>(joints), 0);
  for (int j = joints - 1; j >= 0; --j) {
    if (static_cast<size_t>(j) < wanted.size() && wanted[static_cast<size_t>(j)] != 0) {
      for (int k = j; k >= 0 && needed[static_cast<size_t>(k)] == 0;
           k = motion.skeleton.joints[static_cast<size_t>(k)].parent) {
        needed[static_cast<size_t>(k)] = 1;
      }
    }
  }
  PoseTrack track = empty_track(motion.num_frames(), joints);
  std::fill(track.positions.begin(), track.positions.end(), Eigen::Vector3d::Zero());
  std::fill(track.orientations.begin(), track.orientations.end(), Eigen::Quaterniond::Identity());
  for (int f = 0; f < motion.num_frames(); ++f) {
    const size_t base = static_cast<size_t>(f) * joints;
    pose_frame(motion.skeleton, motion.channels.row(f).data(), &track.positions[base],
               &track.orientations[base], needed.data());
  }
  return track;
}

std::vector<char> joint_closure(const Skeleton& skeleton, const std::vector<int>& joints) {
  std::vector<char> mask(static_cast<size_t>(skeleton.num_joints()), 0);
  if (mask.empty()) return mask;
  mask[0] = 1;
  for (const int joint : joints) {
    for (int k = joint; k >= 0 && k < skeleton.num_joints() && mask[static_cast<size_t>(k)] == 0;
         k = skeleton.joints[static_cast<size_t>(k)].parent) {
      mask[static_cast<size_t>(k)] = 1;
    }
  }
  return mask;
}

PoseTrack rest_pose(const Skeleton& skeleton) {
  PoseTrack track = empty_track(1, skeleton.num_joints());
  pose_frame(skeleton, nullptr, track.positions.data(), track.orientations.data());
  return track;
}

double root_heading(const Eigen::Quaterniond& root_orientation) {
  Eigen::Vector3d forward = root_orientation * Eigen::Vector3d::UnitZ();
  if (std::hypot(forward.x(), forward.z()) < 0.3) {
    const Eigen::Vector3d side = root_orientation * Eigen::Vector3d::UnitX();
    forward = Eigen::Vector3d(-side.z(), 0.0, side.x());  // +X turned by +90 degrees about +Y
  }
  return std::atan2(forward.x(), forward.z());
}

namespace {

// Root-relative poses of frame `base`'s joints (all, or those `wanted`), read from `in` and
// written to `out` (which may be `in`: each joint is read before it is written, and the root,
// joint 0, whose pose defines the frame, is read before any joint is written).
void root_relative_frame(const PoseTrack& in, PoseTrack* out, size_t base, const char* wanted) {
  const Eigen::Vector3d origin(in.positions[base].x(), 0.0, in.positions[base].z());
  const Eigen::Quaterniond unturn(
      Eigen::AngleAxisd(-root_heading(in.orientations[base]), Eigen::Vector3d::UnitY()));
  for (int j = 0; j < in.num_joints; ++j) {
    if (wanted != nullptr && wanted[j] == 0) continue;
    out->positions[base + j] = unturn * (in.positions[base + j] - origin);
    out->orientations[base + j] = (unturn * in.orientations[base + j]).normalized();
  }
}

}  // namespace

PoseTrack root_relative(const PoseTrack& world) {
  PoseTrack out = world;
  for (int f = 0; f < world.num_frames; ++f) {
    root_relative_frame(world, &out, static_cast<size_t>(f) * world.num_joints, nullptr);
  }
  return out;
}

void root_relative_in_place(PoseTrack* poses, const std::vector<char>& wanted) {
  if (poses->num_joints == 0) return;
  std::vector<char> mask(static_cast<size_t>(poses->num_joints), 0);
  std::copy_n(wanted.begin(), std::min(wanted.size(), mask.size()), mask.begin());
  mask[0] = 1;  // the frame is the root's
  for (int f = 0; f < poses->num_frames; ++f) {
    root_relative_frame(*poses, poses, static_cast<size_t>(f) * poses->num_joints, mask.data());
  }
}

namespace {

template <class T>
std::vector<T> differentiate_impl(const std::vector<T>& x, double dt, T zero) {
  const size_t n = x.size();
  std::vector<T> d(n, zero);
  if (n < 2) return d;
  if (n == 2) {
    d[0] = d[1] = (x[1] - x[0]) / dt;
    return d;
  }
  for (size_t t = 1; t + 1 < n; ++t) d[t] = (x[t + 1] - x[t - 1]) / (2 * dt);
  d[0] = (-3.0 * x[0] + 4.0 * x[1] - x[2]) / (2 * dt);
  d[n - 1] = (3.0 * x[n - 1] - 4.0 * x[n - 2] + x[n - 3]) / (2 * dt);
  return d;
}

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  Eigen::Quaterniond shortest = q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q;
  const Eigen::AngleAxisd aa(shortest.normalized());
  return aa.axis() * aa.angle();
}

}  // namespace

std::vector<Eigen::Vector3d> differentiate(const std::vector<Eigen::Vector3d>& signal, double dt) {
  return differentiate_impl<Eigen::Vector3d>(signal, dt, Eigen::Vector3d::Zero());
}

std::vector<double> differentiate(const std::vector<double>& signal, double dt) {
  return differentiate_impl<double>(signal, dt, 0.0);
}

std::vector<Eigen::Vector3d> angular_velocity(const std::vector<Eigen::Quaterniond>& track,
                                              double dt) {
  const size_t n = track.size();
  std::vector<Eigen::Vector3d> w(n, Eigen::Vector3d::Zero());
  if (n < 2) return w;
  auto step = [&](size_t a, size_t b, double span) -> Eigen::Vector3d {
    return rotation_vector(track[b] * track[a].conjugate()) / span;
  };
  for (size_t t = 1; t + 1 < n; ++t) w[t] = step(t - 1, t + 1, 2 * dt);
  w[0] = step(0, 1, dt);
  w[n - 1] = step(n - 2, n - 1, dt);
  return w;
}

double rotation_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  // atan2 of the relative rotation's vector and scalar parts: unlike acos of the dot product it
  // keeps full resolution near zero (acos cannot resolve angles below ~1e-8 rad).
  const Eigen::Quaterniond relative = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(relative.vec().norm(), std::abs(relative.w()));
}

Eigen::Quaterniond mean_rotation(const std::vector<Eigen::Quaterniond>& rotations,
                                 const std::vector<double>& weights) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (size_t n = 0; n < rotations.size(); ++n) {
    Eigen::Vector4d q = rotations[n].coeffs();
    if (q.dot(rotations[0].coeffs()) < 0) q = -q;
    sum += weights[n] * q;
  }
  if (sum.norm() < 1e-12) return Eigen::Quaterniond::Identity();
  sum.normalize();
  return Eigen::Quaterniond(sum[3], sum[0], sum[1], sum[2]);
}

Eigen::Quaterniond mean_rotation(const std::vector<Eigen::Quaterniond>& rotations) {
  return mean_rotation(rotations, std::vector<double>(rotations.size(), 1.0));
}

}  // namespace motiondb
