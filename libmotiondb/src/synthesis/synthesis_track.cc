// One hand's track: the Viterbi choice of one candidate per query segment (match and seam
// costs), the chosen warps cross-faded around their seams, and the local rotations written back
// as the joints' Euler channels, continuous along the track.
#include <algorithm>
#include <cmath>
#include <limits>

#include "synthesis_internal.h"

namespace motiondb {
namespace synthesis_internal {

namespace {

double unwrap_near(double angle, double previous) {
  return angle - 2 * M_PI * std::round((angle - previous) / (2 * M_PI));
}

// R = R_a0(e0) R_a1(e1) R_a2(e2) for three distinct axes; of the two solutions (mod 2 pi), the one
// nearest `previous`.
Eigen::Vector3d euler_nearest(const Eigen::Matrix3d& rotation, const int axes[3],
                              const Eigen::Vector3d& previous) {
  const Eigen::Vector3d first = rotation.eulerAngles(axes[0], axes[1], axes[2]);
  const Eigen::Vector3d second(first[0] + M_PI, M_PI - first[1], first[2] + M_PI);
  Eigen::Vector3d a, b;
  for (int i = 0; i < 3; ++i) {
    a[i] = unwrap_near(first[i], previous[i]);
    b[i] = unwrap_near(second[i], previous[i]);
  }
  return (a - previous).squaredNorm() <= (b - previous).squaredNorm() ? a : b;
}

double pose_distance(const Pose& a, const Pose& b) {
  double sum = 0;
  for (size_t k = 0; k < a.size(); ++k) sum += rotation_angle(a[k], b[k]);
  return sum;
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

RotationWriter::RotationWriter(const Joint& joint) : axis_(joint.axis) {
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    if (!is_rotation(joint.channels[c])) continue;
    columns_.push_back(joint.first_channel + static_cast<int>(c));
    axes_.push_back(channel_axis(joint.channels[c]));
  }
}

void RotationWriter::write(const Eigen::Quaterniond& local, double* row) {
  if (columns_.empty()) return;
  Eigen::Quaterniond r = local;
  if (axis_.w() != 1.0) r = axis_.conjugate() * local * axis_;
  if (columns_.size() == 1) {
    const int a = axes_[0];
    const double angle = unwrap_near(2.0 * std::atan2(r.vec()[a], r.w()), previous_[0]);
    previous_[0] = angle;
    row[columns_[0]] = angle;
    return;
  }
  int order[3] = {axes_[0], axes_[1], 3 - axes_[0] - axes_[1]};
  if (columns_.size() == 3) order[2] = axes_[2];
  if (columns_.size() == 2) previous_[2] = 0;
  const Eigen::Vector3d angles = euler_nearest(r.toRotationMatrix(), order, previous_);
  previous_ = angles;
  for (size_t c = 0; c < columns_.size(); ++c) row[columns_[c]] = angles[static_cast<int>(c)];
}

double median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(mid), values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + static_cast<long>(mid));
  return 0.5 * (lower + upper);
}

namespace {

// match_costs[i][c] += weight * (mean over c' != c of the pose distance between candidates c and
// c' of segment i, at its first and last frames) / the median of those means.
void add_consensus(const std::vector<std::vector<Pose>>& first_poses,
                   const std::vector<std::vector<Pose>>& last_poses, double weight,
                   std::vector<std::vector<double>>* match_costs) {
  std::vector<std::vector<double>> disagreement(first_poses.size());
  std::vector<double> all;
  for (size_t i = 0; i < first_poses.size(); ++i) {
    const size_t k = first_poses[i].size();
    for (size_t c = 0; c < k; ++c) {
      double sum = 0;
      for (size_t o = 0; o < k; ++o) {
        if (o == c) continue;
        sum += 0.5 * (pose_distance(first_poses[i][c], first_poses[i][o]) +
                      pose_distance(last_poses[i][c], last_poses[i][o]));
      }
      const double mean = k > 1 ? sum / static_cast<double>(k - 1) : 0.0;
      disagreement[i].push_back(mean);
      all.push_back(mean);
    }
  }
  const double scale = median(all);
  if (!(scale > 0)) return;
  for (size_t i = 0; i < disagreement.size(); ++i) {
    for (size_t c = 0; c < disagreement[i].size(); ++c) {
      (*match_costs)[i][c] += weight * disagreement[i][c] / scale;
    }
  }
}

}  // namespace

Result<HandResult> choose_for_hand(const std::vector<QuerySegmentMatches>& matches,
                                   const HandSetup& setup, double query_frame_time,
                                   const SynthesisOptions& options) {
  HandResult result;
  const size_t m = matches.size();
  std::vector<std::vector<double>> match_costs(m);
  std::vector<double> all_match;
  std::vector<std::vector<Pose>> first_poses(m), last_poses(m);
  for (size_t i = 0; i < m; ++i) {
    const Segment& segment = matches[i].segment;
    for (size_t c = 0; c < matches[i].candidates.size(); ++c) {
      const FingerCandidate& candidate = matches[i].candidates[c];
      match_costs[i].push_back(candidate.distance);
      all_match.push_back(candidate.distance);
      const Sampler& sampler = *setup.samplers[i][c];
      const Warp warp = make_warp(sampler, segment, candidate, query_frame_time, options.time_warp);
      Pose first, last;
      sampler.sample(warp.source_frame(segment.first_frame), &first);
      sampler.sample(warp.source_frame(segment.last_frame), &last);
      first_poses[i].push_back(std::move(first));
      last_poses[i].push_back(std::move(last));
    }
  }
  std::vector<Eigen::MatrixXd> seams;
  std::vector<double> all_seam;
  for (size_t i = 0; i + 1 < m; ++i) {
    Eigen::MatrixXd seam(last_poses[i].size(), first_poses[i + 1].size());
    for (Eigen::Index p = 0; p < seam.rows(); ++p) {
      for (Eigen::Index c = 0; c < seam.cols(); ++c) {
        seam(p, c) = pose_distance(last_poses[i][p], first_poses[i + 1][c]);
        all_seam.push_back(seam(p, c));
      }
    }
    seams.push_back(std::move(seam));
  }
  const double match_median = median(all_match);
  const double seam_median = median(all_seam);
  if (match_median > 0) result.match_scale = match_median;
  if (seam_median > 0) result.seam_scale = seam_median;
  for (std::vector<double>& costs : match_costs) {
    for (double& cost : costs) cost /= result.match_scale;
  }
  if (options.consensus_weight > 0) {
    add_consensus(first_poses, last_poses, options.consensus_weight, &match_costs);
  }
  for (Eigen::MatrixXd& seam : seams) seam /= result.seam_scale;
  MOTIONDB_TRY(const CandidatePath path,
               choose_candidates(match_costs, seams, options.transition_weight));
  result.chosen = path.chosen;
  result.cost = path.total_cost;
  return result;
}

std::vector<Pose> synthesize_hand(const std::vector<QuerySegmentMatches>& matches,
                                  const std::vector<Warp>& warps, int num_frames, double frame_time,
                                  double blend_seconds) {
  const size_t m = matches.size();
  std::vector<int> own_first(m), own_last(m);
  for (size_t i = 0; i < m; ++i) {
    own_first[i] = i == 0 ? 0 : matches[i].segment.first_frame;
    own_last[i] = i + 1 < m ? matches[i + 1].segment.first_frame - 1 : num_frames - 1;
  }
  // Seam i lies between owners i and i + 1.
  std::vector<double> centre(m > 0 ? m - 1 : 0), half(m > 0 ? m - 1 : 0);
  const double half_window = 0.5 * blend_seconds / frame_time;
  for (size_t i = 0; i + 1 < m; ++i) {
    centre[i] = own_first[i + 1] - 0.5;
    const double left = 0.5 * (own_last[i] - own_first[i] + 1);
    const double right = 0.5 * (own_last[i + 1] - own_first[i + 1] + 1);
    half[i] = std::min({half_window, left, right});
  }

  std::vector<Pose> track(static_cast<size_t>(num_frames));
  Pose other_pose;
  for (size_t i = 0; i < m; ++i) {
    for (int j = own_first[i]; j <= own_last[i]; ++j) {
      Pose& pose = track[j];
      warps[i].sample(j, &pose);
      if (i + 1 < m && j > centre[i] - half[i]) {
        warps[i + 1].sample(j, &other_pose);
        const double w = smoothstep((j - (centre[i] - half[i])) / (2 * half[i]));
        for (size_t k = 0; k < pose.size(); ++k)
          pose[k] = slerp_shortest(pose[k], other_pose[k], w);
      } else if (i > 0 && j < centre[i - 1] + half[i - 1]) {
        warps[i - 1].sample(j, &other_pose);
        const double w = smoothstep((j - (centre[i - 1] - half[i - 1])) / (2 * half[i - 1]));
        for (size_t k = 0; k < pose.size(); ++k)
          pose[k] = slerp_shortest(other_pose[k], pose[k], w);
      }
    }
  }
  return track;
}

}  // namespace synthesis_internal

Result<CandidatePath> choose_candidates(const std::vector<std::vector<double>>& match_costs,
                                        const std::vector<Eigen::MatrixXd>& seam_costs,
                                        double transition_weight) {
  const std::string where = "choose_candidates";
  CandidatePath path;
  const size_t m = match_costs.size();
  if (m == 0) return path;
  if (!std::isfinite(transition_weight) || transition_weight < 0) {
    return synthesis_internal::invalid(where, "transition weight must be finite and >= 0");
  }
  if (seam_costs.size() != m - 1) {
    return synthesis_internal::invalid(where, std::to_string(m) + " steps need " +
                                                  std::to_string(m - 1) + " seam matrices, got " +
                                                  std::to_string(seam_costs.size()));
  }
  for (size_t i = 0; i < m; ++i) {
    if (match_costs[i].empty())
      return synthesis_internal::invalid(where, "step " + std::to_string(i) + " is empty");
    for (double cost : match_costs[i]) {
      if (!std::isfinite(cost)) {
        return synthesis_internal::invalid(
            where, "step " + std::to_string(i) + " has a non-finite match cost");
      }
    }
    if (i + 1 < m) {
      const Eigen::MatrixXd& seam = seam_costs[i];
      if (seam.rows() != static_cast<Eigen::Index>(match_costs[i].size()) ||
          seam.cols() != static_cast<Eigen::Index>(match_costs[i + 1].size())) {
        return synthesis_internal::invalid(where, "seam matrix " + std::to_string(i) + " is " +
                                                      std::to_string(seam.rows()) + "x" +
                                                      std::to_string(seam.cols()) + ", expected " +
                                                      std::to_string(match_costs[i].size()) + "x" +
                                                      std::to_string(match_costs[i + 1].size()));
      }
      if (!seam.allFinite()) {
        return synthesis_internal::invalid(
            where, "seam matrix " + std::to_string(i) + " has non-finite values");
      }
    }
  }

  std::vector<double> cost = match_costs[0];
  std::vector<std::vector<int>> back(m);
  for (size_t i = 1; i < m; ++i) {
    std::vector<double> next(match_costs[i].size());
    back[i].resize(match_costs[i].size());
    for (size_t c = 0; c < match_costs[i].size(); ++c) {
      double best = std::numeric_limits<double>::infinity();
      int best_p = 0;
      for (size_t p = 0; p < cost.size(); ++p) {
        const double value =
            cost[p] + transition_weight * seam_costs[i - 1](static_cast<Eigen::Index>(p),
                                                            static_cast<Eigen::Index>(c));
        if (value < best) {
          best = value;
          best_p = static_cast<int>(p);
        }
      }
      next[c] = best + match_costs[i][c];
      back[i][c] = best_p;
    }
    cost = std::move(next);
  }
  int last = 0;
  for (size_t c = 1; c < cost.size(); ++c) {
    if (cost[c] < cost[last]) last = static_cast<int>(c);
  }
  path.total_cost = cost[last];
  path.chosen.assign(m, 0);
  path.chosen[m - 1] = last;
  for (size_t i = m - 1; i > 0; --i) path.chosen[i - 1] = back[i][path.chosen[i]];
  return path;
}

}  // namespace motiondb
