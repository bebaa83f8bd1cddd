#include "motiondb/gesture_alignment.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "motiondb/features.h"
#include "motiondb/kinematics.h"

namespace motiondb {

Status check_alignment_options(const AlignmentOptions& o) {
  const auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "alignment options", what);
  };
  if (!(o.sample_rate >= 1 && o.sample_rate <= 240)) {
    return bad("sample_rate must lie in [1, 240], got " + number_text(o.sample_rate));
  }
  for (const double w : {o.position_weight, o.orientation_weight, o.velocity_weight}) {
    if (!(w >= 0 && std::isfinite(w))) return bad("weights must be finite and >= 0");
  }
  if (!(o.position_weight + o.orientation_weight + o.velocity_weight > 0)) {
    return bad("at least one weight must be above 0");
  }
  if (!(o.velocity_seconds > 0 && o.velocity_seconds <= 10)) {
    return bad("velocity_seconds must lie in (0, 10], got " + number_text(o.velocity_seconds));
  }
  return {};
}

namespace {

// The mean root-relative wrist orientation over the fifth of the frames in which the wrist hangs
// lowest below its shoulder.
Eigen::Quaterniond rest_orientation(const HandTrack& track) {
  const int n = track.num_frames();
  std::vector<int> order(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  const auto height = [&](int f) { return track.wrist[f].y() - track.shoulder[f].y(); };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return height(a) < height(b); });
  const int count = std::max(1, n / 5);
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond first = track.wrist_orientation[static_cast<size_t>(order[0])];
  for (int i = 0; i < count; ++i) {
    Eigen::Quaterniond q = track.wrist_orientation[static_cast<size_t>(order[i])];
    if (q.dot(first) < 0) q.coeffs() = -q.coeffs();
    sum += q.coeffs();
  }
  if (!(sum.norm() > 0)) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(sum.normalized());
}

// The 18 unweighted values of one arm at each frame: positions (6), orientation (6), velocities.
Eigen::MatrixXd arm_frames(const HandTrack& track, double lateral_sign, double velocity_seconds) {
  const int n = track.num_frames();
  const Eigen::Vector3d flip(lateral_sign, 1.0, lateral_sign);
  std::vector<Eigen::Vector3d> wrist(static_cast<size_t>(n)), elbow(static_cast<size_t>(n));
  for (int f = 0; f < n; ++f) {
    wrist[f] = flip.cwiseProduct(track.wrist[f] - track.shoulder[f]) / track.arm_length;
    elbow[f] = flip.cwiseProduct(track.elbow[f] - track.shoulder[f]) / track.arm_length;
  }
  const std::vector<Eigen::Vector3d> wrist_v = differentiate(wrist, track.frame_time);
  const std::vector<Eigen::Vector3d> elbow_v = differentiate(elbow, track.frame_time);
  const Eigen::Quaterniond rest_inverse = rest_orientation(track).conjugate();
  Eigen::MatrixXd out(n, 3 * kDescriptorBlockWidth);
  for (int f = 0; f < n; ++f) {
    const Eigen::Matrix3d r =
        (track.wrist_orientation[f] * rest_inverse).normalized().toRotationMatrix();
    out.row(f) << wrist[f].transpose(), elbow[f].transpose(),
        flip.cwiseProduct(r.col(0)).transpose(), flip.cwiseProduct(r.col(1)).transpose(),
        velocity_seconds * wrist_v[f].transpose(), velocity_seconds * elbow_v[f].transpose();
  }
  return out;
}

}  // namespace

Result<DescriptorSequence> instance_descriptors(const ArmTracks& tracks, int first_frame,
                                                int last_frame, const AlignmentOptions& options) {
  MOTIONDB_TRY_STATUS(check_alignment_options(options));
  if (first_frame < 0 || last_frame < first_frame || last_frame >= tracks.num_frames) {
    return Error(ErrorCode::kInvalidInput, "instance_descriptors",
                 "frames " + std::to_string(first_frame) + ".." + std::to_string(last_frame) +
                     " lie outside the take's " + std::to_string(tracks.num_frames));
  }
  const HandTrack* left = tracks.arms[0] ? &*tracks.arms[0] : nullptr;
  const HandTrack* right = tracks.arms[1] ? &*tracks.arms[1] : nullptr;
  const double sign = take_lateral_sign(left, right);
  const double span_seconds = (last_frame - first_frame) * tracks.frame_time;
  const int samples =
      std::max(2, static_cast<int>(std::lround(span_seconds * options.sample_rate)) + 1);
  DescriptorSequence out;
  out.rows = Eigen::MatrixXf::Zero(samples, kDescriptorWidth);
  out.frames.resize(static_cast<size_t>(samples));
  for (int k = 0; k < samples; ++k) {
    out.frames[static_cast<size_t>(k)] =
        first_frame + static_cast<double>(k) * (last_frame - first_frame) / (samples - 1);
  }
  const double block_scale = 1.0 / std::sqrt(static_cast<double>(kDescriptorBlockWidth));
  const double weights[3] = {options.position_weight * block_scale,
                             options.orientation_weight * block_scale,
                             options.velocity_weight * block_scale};
  for (int s = 0; s < 2; ++s) {
    if (!tracks.arms[s]) continue;
    const Eigen::MatrixXd frames = arm_frames(*tracks.arms[s], sign, options.velocity_seconds);
    for (int k = 0; k < samples; ++k) {
      const double u = out.frames[static_cast<size_t>(k)];
      const int a = std::min(static_cast<int>(std::floor(u)), last_frame);
      const int b = std::min(a + 1, last_frame);
      const double t = u - a;
      const Eigen::RowVectorXd row = (1 - t) * frames.row(a) + t * frames.row(b);
      for (int block = 0; block < 3; ++block) {
        out.rows.block(k, s * 3 * kDescriptorBlockWidth + block * kDescriptorBlockWidth, 1,
                       kDescriptorBlockWidth) =
            (weights[block] * row.segment(block * kDescriptorBlockWidth, kDescriptorBlockWidth))
                .cast<float>();
      }
    }
  }
  return out;
}

namespace {

enum Step : std::uint8_t { kNone = 0, kStart, kDiagonal, kStoreTwo, kQueryTwo };

}  // namespace

std::optional<Alignment> align_subsequence(const Eigen::MatrixXf& query,
                                           const Eigen::MatrixXf& store) {
  const int n = static_cast<int>(query.rows());
  const int m = static_cast<int>(store.rows());
  if (n == 0 || m == 0 || query.cols() != store.cols()) return std::nullopt;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const auto cost = [&](int i, int j) {
    return static_cast<double>((query.row(i) - store.row(j)).norm());
  };
  // Rows i, i-1, i-2 of the accumulated cost and of each cell's path start, and every step.
  std::vector<double> d[3];
  std::vector<int> start[3];
  for (int r = 0; r < 3; ++r) {
    d[r].assign(static_cast<size_t>(m), kInf);
    start[r].assign(static_cast<size_t>(m), 0);
  }
  std::vector<std::uint8_t> steps(static_cast<size_t>(n) * static_cast<size_t>(m), kNone);
  const auto step_at = [&](int i, int j) -> std::uint8_t& {
    return steps[static_cast<size_t>(i) * static_cast<size_t>(m) + static_cast<size_t>(j)];
  };
  std::vector<double> row_cost(static_cast<size_t>(m)), previous_row_cost(static_cast<size_t>(m));
  for (int i = 0; i < n; ++i) {
    std::vector<double>& here = d[i % 3];
    std::vector<int>& here_start = start[i % 3];
    const std::vector<double>& one = d[(i + 2) % 3];
    const std::vector<int>& one_start = start[(i + 2) % 3];
    const std::vector<double>& two = d[(i + 1) % 3];
    const std::vector<int>& two_start = start[(i + 1) % 3];
    std::swap(row_cost, previous_row_cost);
    for (int j = 0; j < m; ++j) row_cost[static_cast<size_t>(j)] = cost(i, j);
    for (int j = 0; j < m; ++j) {
      const double c = row_cost[static_cast<size_t>(j)];
      double best = kInf;
      int best_start = 0;
      std::uint8_t best_step = kNone;
      if (i == 0) {
        best = c;
        best_start = j;
        best_step = kStart;
      } else {
        if (j >= 1 && one[j - 1] < kInf) {
          best = one[j - 1] + 2 * c;
          best_start = one_start[j - 1];
          best_step = kDiagonal;
        }
        if (j >= 2 && one[j - 2] < kInf) {
          const double v = one[j - 2] + 2 * row_cost[static_cast<size_t>(j - 1)] + c;
          if (v < best) {
            best = v;
            best_start = one_start[j - 2];
            best_step = kStoreTwo;
          }
        }
        if (i >= 2 && j >= 1 && two[j - 1] < kInf) {
          const double v = two[j - 1] + 2 * previous_row_cost[static_cast<size_t>(j)] + c;
          if (v < best) {
            best = v;
            best_start = two_start[j - 1];
            best_step = kQueryTwo;
          }
        }
      }
      here[static_cast<size_t>(j)] = best;
      here_start[static_cast<size_t>(j)] = best_start;
      step_at(i, j) = best_step;
    }
  }
  const std::vector<double>& last_row = d[(n - 1) % 3];
  const std::vector<int>& last_start = start[(n - 1) % 3];
  double best = kInf;
  int end = -1;
  for (int j = 0; j < m; ++j) {
    if (!(last_row[static_cast<size_t>(j)] < kInf)) continue;
    const double normalized =
        last_row[static_cast<size_t>(j)] / (n + j - last_start[static_cast<size_t>(j)]);
    if (normalized < best) {
      best = normalized;
      end = j;
    }
  }
  if (end < 0) return std::nullopt;
  Alignment out;
  out.cost = best;
  out.store_last = end;
  out.store_first = last_start[static_cast<size_t>(end)];
  for (int i = n - 1, j = end;;) {
    out.path.emplace_back(i, j);
    const std::uint8_t s = step_at(i, j);
    if (s == kStart) break;
    if (s == kDiagonal) {
      --i;
      --j;
    } else if (s == kStoreTwo) {
      out.path.emplace_back(i, j - 1);
      --i;
      j -= 2;
    } else {
      out.path.emplace_back(i - 1, j);
      i -= 2;
      --j;
    }
  }
  std::reverse(out.path.begin(), out.path.end());
  return out;
}

std::vector<double> aligned_frames(const Alignment& alignment, const DescriptorSequence& query,
                                   const DescriptorSequence& store) {
  const int nq = query.num_samples();
  if (nq == 0 || store.num_samples() == 0 || alignment.path.empty()) return {};
  // The store sample each query sample reads: the mean of the store samples it is paired with.
  std::vector<double> sum(static_cast<size_t>(nq), 0.0), count(static_cast<size_t>(nq), 0.0);
  for (const auto& [i, j] : alignment.path) {
    sum[static_cast<size_t>(i)] += j;
    count[static_cast<size_t>(i)] += 1;
  }
  std::vector<double> sample(static_cast<size_t>(nq));
  double running = 0;
  for (int i = 0; i < nq; ++i) {
    const double v = count[i] > 0 ? sum[i] / count[i] : running;
    running = i == 0 ? v : std::max(running, v);
    sample[static_cast<size_t>(i)] = running;
  }
  const auto store_frame = [&](double s) {
    const int last = store.num_samples() - 1;
    s = std::clamp(s, 0.0, static_cast<double>(last));
    const int a = std::min(static_cast<int>(std::floor(s)), last);
    const int b = std::min(a + 1, last);
    return store.frames[a] + (s - a) * (store.frames[b] - store.frames[a]);
  };
  const int first = static_cast<int>(std::lround(query.frames.front()));
  const int last = static_cast<int>(std::lround(query.frames.back()));
  std::vector<double> out;
  out.reserve(static_cast<size_t>(last - first + 1));
  for (int f = first; f <= last; ++f) {
    const double q =
        last > first ? static_cast<double>(f - first) / (last - first) * (nq - 1) : 0.0;
    const int a = std::min(static_cast<int>(std::floor(q)), nq - 1);
    const int b = std::min(a + 1, nq - 1);
    out.push_back(store_frame(sample[a] + (q - a) * (sample[b] - sample[a])));
  }
  return out;
}

}  // namespace motiondb
