#include "motiondb/finger_motion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <tuple>

namespace motiondb {

namespace {

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond shortest = q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q;
  const Eigen::AngleAxisd aa(shortest.normalized());
  return aa.axis() * aa.angle();
}

}  // namespace

Result<Eigen::VectorXd> finger_descriptor(const Motion& motion, const HandRig& rig, Side side,
                                          int first_frame, int last_frame, int samples,
                                          const std::vector<FingerSlot>* layout) {
  const ArmRig& arm = rig.arm(side);
  const std::vector<int> joints = arm.finger_joints();
  if (joints.empty()) {
    return Error(ErrorCode::kNotFound, motion.skeleton.name,
                 std::string("no ") + side_name(side) + " finger joints");
  }
  if (first_frame < 0 || last_frame < first_frame || last_frame >= motion.num_frames() ||
      samples < 1) {
    return Error(ErrorCode::kInvalidInput, motion.skeleton.name,
                 "finger descriptor frames out of range");
  }
  // placed[i]: where joint i's three values go within a sample, or -1.
  std::vector<Eigen::Index> placed(joints.size());
  Eigen::Index width = 3 * static_cast<Eigen::Index>(joints.size());
  if (layout == nullptr) {
    for (size_t i = 0; i < joints.size(); ++i) placed[i] = 3 * static_cast<Eigen::Index>(i);
  } else {
    const std::vector<FingerSlot> slots = finger_slots(motion.skeleton, arm);
    width = 3 * static_cast<Eigen::Index>(layout->size());
    for (size_t i = 0; i < joints.size(); ++i) {
      const auto at = std::find(layout->begin(), layout->end(), slots[i]);
      placed[i] = at == layout->end() ? -1 : 3 * static_cast<Eigen::Index>(at - layout->begin());
    }
  }
  Eigen::VectorXd out = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(samples) * width);
  for (int s = 0; s < samples; ++s) {
    const double u = samples == 1 ? 0.5 : static_cast<double>(s) / (samples - 1);
    const int frame = first_frame + static_cast<int>(std::lround(u * (last_frame - first_frame)));
    const double* row = motion.channels.row(frame).data();
    for (size_t i = 0; i < joints.size(); ++i) {
      if (placed[i] < 0) continue;
      out.segment<3>(s * width + placed[i]) =
          rotation_vector(joint_rotation(motion.skeleton.joints[joints[i]], row));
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

Result<std::vector<Triplet>> finger_neighbour_triplets(const Eigen::MatrixXd& space,
                                                       const Eigen::MatrixXd& finger,
                                                       const std::vector<int>& groups,
                                                       const std::vector<int>& partitions,
                                                       const NeighbourTripletOptions& options) {
  const Eigen::Index n = space.rows();
  const auto count = static_cast<std::size_t>(n);
  if (finger.rows() != n || (!groups.empty() && groups.size() != count) ||
      (!partitions.empty() && partitions.size() != count)) {
    return Error(ErrorCode::kInvalidInput, "finger_neighbour_triplets",
                 "finger rows, groups and partitions must have one entry per row");
  }
  if (options.targets < 1 || options.impostors < 1) {
    return Error(ErrorCode::kInvalidInput, "finger_neighbour_triplets",
                 "targets and impostors must be at least 1");
  }
  std::vector<int> references;
  for (Eigen::Index r = 0; r < n; ++r) {
    if (finger.cols() > 0 && std::isfinite(finger(r, 0))) references.push_back(static_cast<int>(r));
  }
  const std::vector<int> described = references;
  if (options.max_references > 0 &&
      static_cast<std::int64_t>(references.size()) > options.max_references) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(references.begin(), references.end(), rng);
    references.resize(static_cast<std::size_t>(options.max_references));
    std::sort(references.begin(), references.end());
  }
  const auto group_of = [&](int row) {
    return groups.empty() ? row : groups[static_cast<std::size_t>(row)];
  };
  const auto partition_of = [&](int row) {
    return partitions.empty() ? 0 : partitions[static_cast<std::size_t>(row)];
  };
  std::vector<Triplet> out;
  struct Candidate {
    int row;
    double arm;
    double finger;
  };
  std::vector<Candidate> candidates;
  for (const int r : references) {
    candidates.clear();
    for (const int c : described) {
      if (c == r || group_of(c) == group_of(r) || partition_of(c) != partition_of(r)) continue;
      candidates.push_back(
          {c, (space.row(c) - space.row(r)).squaredNorm(), (finger.row(c) - finger.row(r)).norm()});
    }
    if (candidates.size() < 2) continue;
    const auto by_finger = [](const Candidate& a, const Candidate& b) {
      return a.finger < b.finger || (a.finger == b.finger && a.row < b.row);
    };
    const auto by_arm = [](const Candidate& a, const Candidate& b) {
      return a.arm < b.arm || (a.arm == b.arm && a.row < b.row);
    };
    std::vector<Candidate> targets = candidates;
    const auto k =
        std::min<std::size_t>(static_cast<std::size_t>(options.targets), targets.size() - 1);
    std::partial_sort(targets.begin(), targets.begin() + static_cast<std::ptrdiff_t>(k),
                      targets.end(), by_finger);
    targets.resize(k);
    std::vector<Candidate> nearest = candidates;
    const auto m =
        std::min<std::size_t>(static_cast<std::size_t>(options.impostors), nearest.size());
    std::partial_sort(nearest.begin(), nearest.begin() + static_cast<std::ptrdiff_t>(m),
                      nearest.end(), by_arm);
    nearest.resize(m);
    std::vector<Triplet> own;
    for (const Candidate& f : targets) {
      for (const Candidate& g : nearest) {
        if (g.row == f.row || !(g.arm < f.arm) || !(g.finger > f.finger)) continue;
        own.push_back({r, f.row, g.row});
      }
    }
    std::sort(own.begin(), own.end(), [](const Triplet& a, const Triplet& b) {
      return std::tie(a.f, a.g) < std::tie(b.f, b.g);
    });
    out.insert(out.end(), own.begin(), own.end());
  }
  return out;
}

std::pair<double, std::int64_t> nearest_finger_loss(
    const Eigen::MatrixXd& rows, const Eigen::MatrixXd& finger, const std::vector<int>& partitions,
    const std::vector<int>& train, const std::vector<int>& test, const Eigen::VectorXd& weights,
    bool within_partitions) {
  const auto described = [&](int row) {
    return finger.cols() > 0 && std::isfinite(finger(row, 0));
  };
  const Eigen::MatrixXd x = rows * weights.cwiseSqrt().asDiagonal();
  double sum = 0;
  std::int64_t scored = 0;
  for (const int q : test) {
    if (!described(q)) continue;
    double best = std::numeric_limits<double>::infinity();
    int best_row = -1;
    for (const int c : train) {
      if (!described(c)) continue;
      if (within_partitions && !partitions.empty() &&
          partitions[static_cast<std::size_t>(c)] != partitions[static_cast<std::size_t>(q)]) {
        continue;
      }
      const double d = (x.row(c) - x.row(q)).squaredNorm();
      if (d < best) {
        best = d;
        best_row = c;
      }
    }
    if (best_row < 0) continue;
    sum += (finger.row(best_row) - finger.row(q)).norm();
    ++scored;
  }
  return {sum, scored};
}

}  // namespace motiondb
