#include "motiondb/finger_motion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace motiondb {

namespace {

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond shortest = q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q;
  const Eigen::AngleAxisd aa(shortest.normalized());
  return aa.axis() * aa.angle();
}

}  // namespace

Result<Eigen::VectorXd> finger_descriptor(const Motion& motion, const HandRig& rig, Side side,
                                          int first_frame, int last_frame, int samples) {
  const std::vector<int> joints = rig.arm(side).finger_joints();
  if (joints.empty()) {
    return Error(ErrorCode::kNotFound, motion.skeleton.name,
                 std::string("no ") + side_name(side) + " finger joints");
  }
  if (first_frame < 0 || last_frame < first_frame || last_frame >= motion.num_frames() ||
      samples < 1) {
    return Error(ErrorCode::kInvalidInput, motion.skeleton.name,
                 "finger descriptor frames out of range");
  }
  Eigen::VectorXd out(static_cast<Eigen::Index>(samples) * 3 *
                      static_cast<Eigen::Index>(joints.size()));
  Eigen::Index k = 0;
  for (int s = 0; s < samples; ++s) {
    const double u = samples == 1 ? 0.5 : static_cast<double>(s) / (samples - 1);
    const int frame = first_frame + static_cast<int>(std::lround(u * (last_frame - first_frame)));
    const double* row = motion.channels.row(frame).data();
    for (int joint : joints) {
      out.segment<3>(k) = rotation_vector(joint_rotation(motion.skeleton.joints[joint], row));
      k += 3;
    }
  }
  return out;
}

std::vector<Triplet> finger_triplets(const std::vector<Eigen::VectorXd>& descriptors,
                                     const FingerTripletOptions& options) {
  std::vector<int> usable;
  for (int i = 0; i < static_cast<int>(descriptors.size()); ++i) {
    if (descriptors[i].size() > 0) usable.push_back(i);
  }
  std::vector<Triplet> triplets;
  if (usable.size() < 3) return triplets;
  std::mt19937_64 rng(options.seed);
  for (int r : usable) {
    std::vector<int> others;
    for (int i : usable) {
      if (i != r && descriptors[i].size() == descriptors[r].size()) others.push_back(i);
    }
    if (others.size() < 2) continue;
    std::shuffle(others.begin(), others.end(), rng);
    others.resize(
        std::min<size_t>(others.size(), static_cast<size_t>(options.candidates_per_reference)));
    std::vector<std::pair<double, int>> by_distance;
    for (int i : others) by_distance.emplace_back((descriptors[i] - descriptors[r]).norm(), i);
    std::sort(by_distance.begin(), by_distance.end());
    const int n = static_cast<int>(by_distance.size());
    const int near = std::max(1, static_cast<int>(std::floor(options.near_fraction * n)));
    const int far_start = std::min(
        n - 1, std::max(near, static_cast<int>(std::ceil((1.0 - options.far_fraction) * n))));
    std::uniform_int_distribution<int> pick_near(0, near - 1);
    std::uniform_int_distribution<int> pick_far(far_start, n - 1);
    for (int t = 0; t < options.triplets_per_reference; ++t) {
      const auto& f = by_distance[pick_near(rng)];
      const auto& g = by_distance[pick_far(rng)];
      if (!(f.first < g.first)) continue;
      triplets.push_back({r, f.second, g.second});
    }
  }
  std::sort(triplets.begin(), triplets.end(), [](const Triplet& a, const Triplet& b) {
    return std::tie(a.r, a.f, a.g) < std::tie(b.r, b.f, b.g);
  });
  triplets.erase(std::unique(triplets.begin(), triplets.end()), triplets.end());
  return triplets;
}

}  // namespace motiondb
