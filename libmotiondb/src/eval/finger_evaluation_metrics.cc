// The finger-accuracy metrics (doc/finger_evaluation.md, "Metrics"). Every output is compared as
// local finger rotations on the captured skeleton: the body of every output is the captured body
// (synthesis copies it bit for bit), so the wrist pose is the captured one and only the fingers
// differ. Liveliness and smoothness are measured on the same joints as the error (those that move
// in the captured held-out part), so a joint that never moves cannot dilute any of them.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "finger_evaluation_internal.h"
#include "motiondb/eval/finger_evaluation.h"
#include "motiondb/kinematics.h"

namespace motiondb {

using finger_evaluation_internal::invalid;

namespace {

constexpr double kDeg = 180.0 / M_PI;

// q-quantile (0..1) by linear interpolation between order statistics; 0 for no values.
double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const size_t lower = static_cast<size_t>(std::floor(position));
  const size_t upper = std::min(values.size() - 1, lower + 1);
  const double t = position - static_cast<double>(lower);
  return values[lower] * (1 - t) + values[upper] * t;
}

double mean_of(const std::vector<double>& values) {
  if (values.empty()) return 0;
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

// Magnitudes of a joint's angular velocity (rad/s), acceleration (rad/s^2) and jerk (rad/s^3):
// the velocity of step t is the rotation vector of q_t^-1 q_{t+1} over the frame time (local
// frame), the others its finite differences.
struct Derivatives {
  std::vector<double> speed, acceleration, jerk;
};

void add_derivatives(const HandRotations& track, int slot, double frame_time, Derivatives* out) {
  std::vector<Eigen::Vector3d> velocity;
  for (size_t f = 1; f < track.size(); ++f) {
    Eigen::Quaterniond step = track[f - 1][slot].conjugate() * track[f][slot];
    if (step.w() < 0) step.coeffs() = -step.coeffs();
    const double s = step.vec().norm();
    const double angle = 2.0 * std::atan2(s, step.w());
    velocity.push_back(s > 1e-15 ? Eigen::Vector3d(step.vec() * (angle / s / frame_time))
                                 : Eigen::Vector3d::Zero());
    out->speed.push_back(velocity.back().norm());
  }
  std::vector<Eigen::Vector3d> acceleration;
  for (size_t t = 1; t < velocity.size(); ++t) {
    acceleration.push_back((velocity[t] - velocity[t - 1]) / frame_time);
    out->acceleration.push_back(acceleration.back().norm());
  }
  for (size_t t = 1; t < acceleration.size(); ++t) {
    out->jerk.push_back(((acceleration[t] - acceleration[t - 1]) / frame_time).norm());
  }
}

// Hellinger distance between the histograms of two samples: sqrt(1 - sum_b sqrt(p_b q_b)) over
// 32 equal bins on [0, 2 x the 99th percentile of `reference`) plus one bin above; 0 for equal
// distributions, 1 for disjoint ones (0 when either sample is empty).
double hellinger(const std::vector<double>& sample, const std::vector<double>& reference) {
  if (sample.empty() || reference.empty()) return 0;
  constexpr int kBins = 32;
  const double top = 2.0 * quantile(reference, 0.99);
  auto histogram = [&](const std::vector<double>& values) {
    std::vector<double> counts(kBins + 1, 0.0);
    for (const double v : values) {
      const int bin = top > 0 ? static_cast<int>(v / top * kBins) : (v > 0 ? kBins : 0);
      counts[static_cast<size_t>(std::clamp(bin, 0, kBins))] += 1.0;
    }
    for (double& c : counts) c /= static_cast<double>(values.size());
    return counts;
  };
  const std::vector<double> p = histogram(sample), q = histogram(reference);
  double overlap = 0;
  for (size_t b = 0; b < p.size(); ++b) overlap += std::sqrt(p[b] * q[b]);
  return std::sqrt(std::max(0.0, 1.0 - overlap));
}

// World position of each finger's tip, chained from the captured wrist pose with `rotations`
// (one local rotation per finger joint, rig order) and the captured translations of `row`.
struct TipChain {
  std::vector<int> slots;      // positions in finger_joints() along the chain
  std::vector<int> joints;     // the chain's joints
  Eigen::Vector3d tip_offset;  // the End Site's offset below the last joint (zero if none)
};

std::vector<TipChain> tip_chains(const Skeleton& skeleton, const ArmRig& arm,
                                 const std::vector<int>& moving) {
  std::vector<TipChain> chains;
  int slot = 0;
  for (int f = 0; f < kNumFingers; ++f) {
    TipChain chain;
    bool any_moving = false;
    for (int joint : arm.fingers[f]) {
      chain.slots.push_back(slot);
      chain.joints.push_back(joint);
      any_moving = any_moving || std::find(moving.begin(), moving.end(), slot) != moving.end();
      ++slot;
    }
    if (chain.joints.empty() || !any_moving) continue;
    chain.tip_offset = Eigen::Vector3d::Zero();
    for (int child : skeleton.children(chain.joints.back())) {
      if (skeleton.joints[child].end_site) {
        chain.tip_offset = skeleton.joints[child].offset;
        break;
      }
    }
    chains.push_back(std::move(chain));
  }
  return chains;
}

Eigen::Vector3d tip_position(const Skeleton& skeleton, const TipChain& chain,
                             const Eigen::Vector3d& wrist_position,
                             const Eigen::Quaterniond& wrist_orientation,
                             const std::vector<Eigen::Quaterniond>& rotations, const double* row) {
  Eigen::Vector3d position = wrist_position;
  Eigen::Quaterniond orientation = wrist_orientation;
  for (size_t i = 0; i < chain.joints.size(); ++i) {
    const Joint& joint = skeleton.joints[chain.joints[i]];
    position += orientation * joint_translation(joint, row);
    orientation = orientation * rotations[chain.slots[i]];
  }
  return position + orientation * chain.tip_offset;
}

// Refuses outputs that do not fit the captured motion and the rig; fills the moving joints.
Status check_output(const Motion& captured, const HandRig& rig,
                    const std::array<HandRotations, 2>& output,
                    const std::array<HandRotations, 2>& truth,
                    const std::array<std::vector<int>, 2>& seams,
                    const FingerMetricOptions& options, std::array<std::vector<int>, 2>* moving,
                    int* moving_joints) {
  const int frames = captured.num_frames();
  for (int s = 0; s < 2; ++s) {
    const std::string hand = side_name(static_cast<Side>(s));
    if (static_cast<int>(output[s].size()) != frames) {
      return invalid("the " + hand + " hand's output has " + std::to_string(output[s].size()) +
                     " frames, the captured motion " + std::to_string(frames));
    }
    for (int f = 0; f < frames; ++f) {
      if (output[s][f].size() != truth[s][f].size()) {
        return invalid("the " + hand + " hand's output has " + std::to_string(output[s][f].size()) +
                       " finger joints in frame " + std::to_string(f) + ", the rig " +
                       std::to_string(truth[s][f].size()));
      }
      for (const Eigen::Quaterniond& q : output[s][f]) {
        if (!q.coeffs().allFinite() || q.norm() < 0.5) {
          return invalid("the " + hand + " hand's output has a non-rotation in frame " +
                         std::to_string(f));
        }
      }
    }
    for (int seam : seams[s]) {
      if (seam < 1 || seam >= frames) {
        return invalid("the " + hand + " hand's seam " + std::to_string(seam) +
                       " is not inside frames 1.." + std::to_string(frames - 1));
      }
    }
    (*moving)[s] = finger_evaluation_internal::moving_slots(captured, rig, static_cast<Side>(s),
                                                            options.moving_threshold);
    *moving_joints += static_cast<int>((*moving)[s].size());
  }
  return {};
}

// The per-(frame, joint) samples the metrics summarize, over both hands.
struct Samples {
  std::vector<double> errors, tips, output_steps, captured_steps;
  Derivatives out_motion, cap_motion;
  double seam_max = 0;
};

// Adds one hand's samples (its moving joints `moving`); fills its per-frame error.
void add_hand(const Motion& captured, const PoseTrack& world, const ArmRig& arm,
              const HandRotations& output, const HandRotations& truth,
              const std::vector<int>& moving, const std::vector<int>& seams, int seam_radius_frames,
              std::vector<double>* frame_error, Samples* samples) {
  const int frames = captured.num_frames();
  const std::vector<TipChain> chains = tip_chains(captured.skeleton, arm, moving);
  std::vector<char> in_seam(static_cast<size_t>(frames), 0);
  for (int seam : seams) {
    for (int t = std::max(1, seam - seam_radius_frames);
         t <= std::min(frames - 1, seam + seam_radius_frames); ++t) {
      in_seam[t] = 1;
    }
  }
  for (int f = 0; f < frames; ++f) {
    double sum = 0;
    for (int k : moving) {
      const double e = geodesic_angle(output[f][k], truth[f][k]) * kDeg;
      samples->errors.push_back(e);
      sum += e;
    }
    (*frame_error)[f] = sum / static_cast<double>(moving.size());
    const double* row = captured.channels.row(f).data();
    for (const TipChain& chain : chains) {
      const Eigen::Vector3d wrist_p = world.position(f, arm.wrist);
      const Eigen::Quaterniond wrist_q = world.orientation(f, arm.wrist);
      const Eigen::Vector3d a =
          tip_position(captured.skeleton, chain, wrist_p, wrist_q, output[f], row);
      const Eigen::Vector3d b =
          tip_position(captured.skeleton, chain, wrist_p, wrist_q, truth[f], row);
      samples->tips.push_back((a - b).norm() * captured.skeleton.metres_per_unit * 100.0);
    }
    if (f == 0) continue;
    for (int k : moving) {
      const double out_step = geodesic_angle(output[f - 1][k], output[f][k]);
      const double cap_step = geodesic_angle(truth[f - 1][k], truth[f][k]);
      samples->output_steps.push_back(out_step);
      samples->captured_steps.push_back(cap_step);
      if (in_seam[f]) samples->seam_max = std::max(samples->seam_max, out_step);
    }
  }
  for (int k : moving) {
    add_derivatives(output, k, captured.frame_time, &samples->out_motion);
    add_derivatives(truth, k, captured.frame_time, &samples->cap_motion);
  }
}

double max_of(const std::vector<double>& values) {
  return values.empty() ? 0 : *std::max_element(values.begin(), values.end());
}

void summarize(const Samples& samples, double frame_time, FingerMetrics* m) {
  m->error_mean_deg = mean_of(samples.errors);
  m->error_p50_deg = quantile(samples.errors, 0.5);
  m->error_p90_deg = quantile(samples.errors, 0.9);
  m->error_p99_deg = quantile(samples.errors, 0.99);
  m->tip_error_mean_cm = mean_of(samples.tips);
  m->tip_error_p90_cm = quantile(samples.tips, 0.9);
  m->output_speed_rad_s = mean_of(samples.output_steps) / frame_time;
  m->captured_speed_rad_s = mean_of(samples.captured_steps) / frame_time;
  m->liveliness = m->captured_speed_rad_s > 0 ? m->output_speed_rad_s / m->captured_speed_rad_s : 0;
  m->seam_max_step_deg = samples.seam_max * kDeg;
  m->output_max_step_deg = max_of(samples.output_steps) * kDeg;
  m->captured_max_step_deg = max_of(samples.captured_steps) * kDeg;
  m->seam_ratio =
      m->captured_max_step_deg > 0 ? m->seam_max_step_deg / m->captured_max_step_deg : 0;
  m->speed_hellinger = hellinger(samples.out_motion.speed, samples.cap_motion.speed);
  m->acceleration_hellinger =
      hellinger(samples.out_motion.acceleration, samples.cap_motion.acceleration);
  const double captured_jerk = mean_of(samples.cap_motion.jerk);
  m->jerk_ratio = captured_jerk > 0 ? mean_of(samples.out_motion.jerk) / captured_jerk : 0;
}

}  // namespace

namespace finger_evaluation_internal {

std::vector<int> moving_slots(const Motion& motion, const HandRig& rig, Side side,
                              double threshold) {
  std::vector<int> out;
  const std::vector<int> joints = rig.arm(side).finger_joints();
  for (size_t k = 0; k < joints.size(); ++k) {
    const Joint& joint = motion.skeleton.joints[joints[k]];
    bool moves = false;
    for (size_t c = 0; c < joint.channels.size() && !moves; ++c) {
      if (!is_rotation(joint.channels[c])) continue;
      const auto column = motion.channels.col(joint.first_channel + static_cast<int>(c));
      moves = column.maxCoeff() - column.minCoeff() > threshold;
    }
    if (moves) out.push_back(static_cast<int>(k));
  }
  return out;
}

std::map<Phase, PhaseError> per_phase_errors(const std::vector<Segment>& query_five,
                                             const FingerMetrics& metrics) {
  std::map<Phase, PhaseError> out;
  std::map<Phase, double> sums;
  for (const Segment& segment : query_five) {
    const std::vector<double>& errors = metrics.frame_error_deg[static_cast<int>(segment.hand)];
    PhaseError& p = out[segment.phase];
    ++p.segments;
    for (int f = segment.first_frame; f <= segment.last_frame; ++f) {
      if (std::isnan(errors[f])) continue;
      sums[segment.phase] += errors[f];
      ++p.frames;
    }
  }
  for (auto& [phase, p] : out) p.error_mean_deg = p.frames ? sums[phase] / p.frames : 0;
  return out;
}

}  // namespace finger_evaluation_internal

Result<TakeSplit> split_take(const Motion& motion, double store_fraction) {
  if (!(store_fraction > 0 && store_fraction < 1)) {
    return invalid("the store fraction must be inside (0, 1), got " +
                   std::to_string(store_fraction));
  }
  const int frames = motion.num_frames();
  const int split = static_cast<int>(std::lround(store_fraction * frames));
  if (split < 2 || frames - split < 2) {
    return invalid("a take of " + std::to_string(frames) + " frames split at " +
                   std::to_string(store_fraction) + " leaves a part shorter than two frames");
  }
  TakeSplit out;
  out.split_frame = split;
  out.store_part.skeleton = motion.skeleton;
  out.store_part.frame_time = motion.frame_time;
  out.store_part.channels = motion.channels.topRows(split);
  out.held_out.skeleton = motion.skeleton;
  out.held_out.frame_time = motion.frame_time;
  out.held_out.channels = motion.channels.bottomRows(frames - split);
  return out;
}

std::array<HandRotations, 2> finger_rotations(const Motion& motion, const HandRig& rig) {
  std::array<HandRotations, 2> out;
  for (int s = 0; s < 2; ++s) {
    const std::vector<int> joints = rig.arms[s].finger_joints();
    out[s].resize(static_cast<size_t>(motion.num_frames()));
    for (int f = 0; f < motion.num_frames(); ++f) {
      const double* row = motion.channels.row(f).data();
      std::vector<Eigen::Quaterniond>& pose = out[s][f];
      pose.reserve(joints.size());
      for (int joint : joints) pose.push_back(joint_rotation(motion.skeleton.joints[joint], row));
    }
  }
  return out;
}

double geodesic_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return rotation_angle(a, b);
}

Result<FingerMetrics> compare_finger_rotations(const Motion& captured, const HandRig& rig,
                                               const std::array<HandRotations, 2>& output,
                                               const std::array<std::vector<int>, 2>& seams,
                                               const FingerMetricOptions& options) {
  const int frames = captured.num_frames();
  if (frames < 2) return invalid("the captured motion needs at least two frames");
  if (options.seam_radius_frames < 0) return invalid("seam radius must be >= 0");
  const std::array<HandRotations, 2> truth = finger_rotations(captured, rig);
  FingerMetrics m;
  m.frames = frames;
  std::array<std::vector<int>, 2> moving;
  MOTIONDB_TRY_STATUS(
      check_output(captured, rig, output, truth, seams, options, &moving, &m.moving_joints));
  if (m.moving_joints == 0) return invalid("no finger joint moves in the captured motion");

  const PoseTrack world = forward_kinematics(captured);
  Samples samples;
  for (int s = 0; s < 2; ++s) {
    m.frame_error_deg[s].assign(static_cast<size_t>(frames),
                                std::numeric_limits<double>::quiet_NaN());
    if (moving[s].empty()) continue;
    add_hand(captured, world, rig.arms[s], output[s], truth[s], moving[s], seams[s],
             options.seam_radius_frames, &m.frame_error_deg[s], &samples);
    m.seams += static_cast<int>(seams[s].size());
  }
  summarize(samples, captured.frame_time, &m);
  return m;
}

}  // namespace motiondb
