#include "motiondb/kinematics.h"

#include <algorithm>
#include <cmath>

namespace motiondb {

namespace {

void pose_frame(const Skeleton& skeleton, const double* channels, Eigen::Vector3d* positions,
                Eigen::Quaterniond* orientations) {
  for (int j = 0; j < skeleton.num_joints(); ++j) {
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

PoseTrack root_relative(const PoseTrack& world) {
  PoseTrack out = world;
  for (int f = 0; f < world.num_frames; ++f) {
    const size_t base = static_cast<size_t>(f) * world.num_joints;
    const Eigen::Vector3d origin(world.positions[base].x(), 0.0, world.positions[base].z());
    const Eigen::Quaterniond unturn(
        Eigen::AngleAxisd(-root_heading(world.orientations[base]), Eigen::Vector3d::UnitY()));
    for (int j = 0; j < world.num_joints; ++j) {
      out.positions[base + j] = unturn * (world.positions[base + j] - origin);
      out.orientations[base + j] = (unturn * world.orientations[base + j]).normalized();
    }
  }
  return out;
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
