// The finger-accuracy protocol (doc/finger_evaluation.md). Why it is built this way:
// - Every output is compared as local finger rotations on the captured skeleton: the body of
//   every output is the captured body (synthesis copies it bit for bit), so the wrist pose is the
//   captured one and only the fingers differ. Baselines that do not go through synthesis
//   (mean pose, per-frame regression) produce rotations directly, with no Euler round trip.
// - The method's variants search in-memory exact indices built from the model, so the ranking is
//   what `motiondb query --exact` returns for that model; nothing on disk changes.
// - Liveliness and smoothness are measured on the same joints as the error (those that move in
//   the captured held-out part), so a joint that never moves cannot dilute any of them.
#include "motiondb/finger_evaluation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <set>
#include <sstream>

#include "motiondb/analysis.h"
#include "motiondb/features.h"
#include "motiondb/import.h"
#include "motiondb/indexing.h"
#include "motiondb/kinematics.h"
#include "motiondb/query.h"
#include "motiondb/sha256.h"

namespace motiondb {

namespace {

constexpr const char* kWhere = "evaluate --protocol fingers";
constexpr double kDeg = 180.0 / M_PI;

Error invalid(const std::string& what) { return Error(ErrorCode::kInvalidInput, kWhere, what); }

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

// Normalized sum of sign-aligned quaternions: the chordal mean, good for clustered rotations.
Eigen::Quaterniond average_rotation(const std::vector<const Eigen::Quaterniond*>& rotations) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (const Eigen::Quaterniond* q : rotations) {
    const Eigen::Vector4d c = q->coeffs();
    sum += c.dot(sum) < 0 ? Eigen::Vector4d(-c) : c;
  }
  Eigen::Quaterniond out = Eigen::Quaterniond::Identity();
  if (sum.norm() > 0) out.coeffs() = sum.normalized();
  return out;
}

// Joints of one hand's finger chains whose rotation channels span more than `threshold` in the
// motion; returned as positions k in rig.arm(side).finger_joints().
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

}  // namespace

// ---------------------------------------------------------------------------------------------
// Split, rotations, metrics.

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
  const Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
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
    moving[s] = moving_slots(captured, rig, static_cast<Side>(s), options.moving_threshold);
    m.moving_joints += static_cast<int>(moving[s].size());
  }
  if (m.moving_joints == 0) return invalid("no finger joint moves in the captured motion");

  const PoseTrack world = forward_kinematics(captured);
  std::vector<double> errors, tips, output_steps, captured_steps;
  Derivatives out_motion, cap_motion;
  double seam_max = 0;
  for (int s = 0; s < 2; ++s) {
    m.frame_error_deg[s].assign(static_cast<size_t>(frames),
                                std::numeric_limits<double>::quiet_NaN());
    if (moving[s].empty()) continue;
    const ArmRig& arm = rig.arms[s];
    const std::vector<TipChain> chains = tip_chains(captured.skeleton, arm, moving[s]);
    std::vector<char> in_seam(static_cast<size_t>(frames), 0);
    for (int seam : seams[s]) {
      for (int t = std::max(1, seam - options.seam_radius_frames);
           t <= std::min(frames - 1, seam + options.seam_radius_frames); ++t) {
        in_seam[t] = 1;
      }
    }
    for (int f = 0; f < frames; ++f) {
      double sum = 0;
      for (int k : moving[s]) {
        const double e = geodesic_angle(output[s][f][k], truth[s][f][k]) * kDeg;
        errors.push_back(e);
        sum += e;
      }
      m.frame_error_deg[s][f] = sum / static_cast<double>(moving[s].size());
      const double* row = captured.channels.row(f).data();
      for (const TipChain& chain : chains) {
        const Eigen::Vector3d wrist_p = world.position(f, arm.wrist);
        const Eigen::Quaterniond wrist_q = world.orientation(f, arm.wrist);
        const Eigen::Vector3d a =
            tip_position(captured.skeleton, chain, wrist_p, wrist_q, output[s][f], row);
        const Eigen::Vector3d b =
            tip_position(captured.skeleton, chain, wrist_p, wrist_q, truth[s][f], row);
        tips.push_back((a - b).norm() * captured.skeleton.metres_per_unit * 100.0);
      }
      if (f == 0) continue;
      for (int k : moving[s]) {
        const double out_step = geodesic_angle(output[s][f - 1][k], output[s][f][k]);
        const double cap_step = geodesic_angle(truth[s][f - 1][k], truth[s][f][k]);
        output_steps.push_back(out_step);
        captured_steps.push_back(cap_step);
        if (in_seam[f]) seam_max = std::max(seam_max, out_step);
      }
    }
    for (int k : moving[s]) {
      add_derivatives(output[s], k, captured.frame_time, &out_motion);
      add_derivatives(truth[s], k, captured.frame_time, &cap_motion);
    }
    m.seams += static_cast<int>(seams[s].size());
  }
  m.error_mean_deg = mean_of(errors);
  m.error_p50_deg = quantile(errors, 0.5);
  m.error_p90_deg = quantile(errors, 0.9);
  m.error_p99_deg = quantile(errors, 0.99);
  m.tip_error_mean_cm = mean_of(tips);
  m.tip_error_p90_cm = quantile(tips, 0.9);
  m.output_speed_rad_s = mean_of(output_steps) / captured.frame_time;
  m.captured_speed_rad_s = mean_of(captured_steps) / captured.frame_time;
  m.liveliness = m.captured_speed_rad_s > 0 ? m.output_speed_rad_s / m.captured_speed_rad_s : 0;
  m.seam_max_step_deg = seam_max * kDeg;
  m.output_max_step_deg =
      (output_steps.empty() ? 0 : *std::max_element(output_steps.begin(), output_steps.end())) *
      kDeg;
  m.captured_max_step_deg =
      (captured_steps.empty() ? 0
                              : *std::max_element(captured_steps.begin(), captured_steps.end())) *
      kDeg;
  m.seam_ratio = m.captured_max_step_deg > 0 ? m.seam_max_step_deg / m.captured_max_step_deg : 0;
  m.speed_hellinger = hellinger(out_motion.speed, cap_motion.speed);
  m.acceleration_hellinger = hellinger(out_motion.acceleration, cap_motion.acceleration);
  const double captured_jerk = mean_of(cap_motion.jerk);
  m.jerk_ratio = captured_jerk > 0 ? mean_of(out_motion.jerk) / captured_jerk : 0;
  return m;
}

// ---------------------------------------------------------------------------------------------
// The protocol.

const std::vector<std::string>& finger_evaluation_methods() {
  static const std::vector<std::string> names = {
      "default", "oracle-all", "oracle-top-k", "finger-neighbours", "finger-motion", "transfer",
      "euclidean",
      "mean-pose",         "random-segment", "jorg2012", "frame-knn"};
  return names;
}

namespace {

// Everything the methods share.
struct Context {
  Store* store = nullptr;
  const FingerEvaluationOptions* options = nullptr;
  HandRig rig;
  Motion captured;    // the held-out part, fingers as captured
  Motion query_body;  // the held-out part with finger rotation channels zeroed
  SkeletonId skeleton_id = 0;
  SegmentationOptions segmentation;
  std::vector<DescribedSegment> query_described;  // both schemes
  std::vector<Segment> query_five;                // five-phase, left then right, frame order
  std::map<TakeId, StoredTake> takes;             // source cache
  SynthesisOptions synthesis;                     // of the method being run

  Result<const StoredTake*> take(TakeId id) {
    auto it = takes.find(id);
    if (it == takes.end()) {
      MOTIONDB_TRY(StoredTake loaded, store->load_take(id));
      it = takes.emplace(id, std::move(loaded)).first;
    }
    return &it->second;
  }
};

std::array<std::vector<int>, 2> seams_of(const std::array<std::vector<QuerySegmentMatches>, 2>& m) {
  std::array<std::vector<int>, 2> seams;
  for (int s = 0; s < 2; ++s) {
    for (size_t i = 1; i < m[s].size(); ++i) seams[s].push_back(m[s][i].segment.first_frame);
  }
  return seams;
}

struct Output {
  std::array<HandRotations, 2> rotations;
  std::array<std::vector<int>, 2> seams;
};

// The model an unlabelled store trains (`motiondb index`): finger-motion triplets; or, for
// `euclidean`, the same features with equal weights and no RBM.
Result<Model> train_finger_motion(const Store& store, const FingerEvaluationOptions& options,
                                  bool euclidean) {
  TrainOptions train;
  train.spec = options.spec;
  train.spec.rbm.seed = options.seed;
  train.spec.triplets.seed = options.seed;
  train.spec.metric.seed = options.seed;
  train.finger = options.finger;
  train.finger.seed = options.seed;
  train.triplets = TripletSource::kFingerMotion;
  if (euclidean) {
    train.spec.use_rbm = false;
    train.spec.learn_weights = false;
  }
  MOTIONDB_TRY(const StoreTrainingSet data, store_training_set(store, train));
  return Model::train(data.data, train.spec);
}

// Synthesis over per-hand candidate lists, as `motiondb query --synthesize` does it.
Result<Output> synthesize(Context& ctx, const std::array<std::vector<QuerySegmentMatches>, 2>& m) {
  auto sources = [&](std::int64_t take_id) -> Result<FingerSource> {
    MOTIONDB_TRY(const StoredTake* take, ctx.take(take_id));
    return FingerSource{&take->motion, &take->rig};
  };
  MOTIONDB_TRY(const SynthesisResult result,
               synthesize_fingers(ctx.query_body, ctx.rig, m, sources, ctx.synthesis));
  Output out;
  out.rotations = finger_rotations(result.motion, result.rig);
  out.seams = seams_of(m);
  // A hand without any segment keeps the query's (zeroed) fingers: counts as the rest pose.
  return out;
}

Result<LoadedIndices> in_memory_indices(const Store& store, Model model) {
  LoadedIndices loaded{0, std::move(model), {}, {}};
  for (const auto& [phase, metric] : loaded.model.metrics()) {
    if (phase == Phase::kMotion || phase == Phase::kHold) continue;
    MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
                 store.list_segments(Scheme::kFivePhase, phase));
    if (segments.empty()) continue;
    const FeatureSet features = loaded.model.spec().feature_set;
    Eigen::MatrixXd raw(static_cast<Eigen::Index>(segments.size()),
                        feature_set_dimension(features));
    std::vector<std::int64_t> ids;
    for (size_t i = 0; i < segments.size(); ++i) {
      MOTIONDB_TRY(raw.row(static_cast<Eigen::Index>(i)),
                   feature_row(features, segments[i].features, segments[i].extra));
      ids.push_back(segments[i].id);
    }
    MOTIONDB_TRY(const Eigen::MatrixXd embedded, loaded.model.embed(raw, phase));
    IndexIdentity identity;
    identity.phase = static_cast<std::uint32_t>(phase);
    IndexBuildOptions build;
    build.exact = true;
    MOTIONDB_TRY(PhaseIndex index,
                 PhaseIndex::build(embedded.cast<float>(), std::move(ids), identity, build));
    loaded.indices.emplace(phase, std::move(index));
  }
  return loaded;
}

using HandMatches = std::array<std::vector<QuerySegmentMatches>, 2>;

// The top-k candidates of every query segment under `model` (exact search of in-memory indices).
Result<HandMatches> retrieve(Context& ctx, const Model& model) {
  MOTIONDB_TRY(const LoadedIndices indices, in_memory_indices(*ctx.store, model));
  QueryOptions query;
  query.k = ctx.options->same_hand ? 4 * ctx.options->k : ctx.options->k;
  query.exact = true;
  MOTIONDB_TRY(const QueryResult result,
               query_motion(*ctx.store, indices, ctx.query_body, ctx.rig, query));
  std::array<std::vector<QuerySegmentMatches>, 2> matches;
  for (const QuerySegment& s : result.segments) {
    if (s.matches.empty()) continue;
    QuerySegmentMatches m;
    m.segment = s.segment;
    for (const QueryMatch& q : s.matches) {
      if (ctx.options->same_hand && q.hand != s.segment.hand) continue;
      if (static_cast<int>(m.candidates.size()) == ctx.options->k) break;
      m.candidates.push_back({q.take_id, q.hand, q.first_frame, q.last_frame, q.distance});
    }
    if (m.candidates.empty()) continue;
    matches[static_cast<int>(s.segment.hand)].push_back(std::move(m));
  }
  return matches;
}

Result<Output> run_model(Context& ctx, const Model& model) {
  MOTIONDB_TRY(const HandMatches matches, retrieve(ctx, model));
  return synthesize(ctx, matches);
}

// Synthesis without re-centring: each candidate as it is.
SynthesisOptions plain_synthesis(SynthesisOptions options) {
  options.anchor_weight = 0;
  options.anchor_confidence = 0;
  options.pose_average = 1;
  options.motion_gain = 1;
  options.match_speed = 0;
  return options;
}

// A bound, not a method (issue 13): per query segment, the one candidate of `pools` whose fingers,
// warped onto the segment, are closest to the captured ones (mean geodesic angle over the
// segment's frames and the hand's moving joints); then the same synthesis without re-centring.
Result<Output> run_oracle(Context& ctx, const HandMatches& pools) {
  auto sources = [&ctx](std::int64_t take_id) -> Result<FingerSource> {
    MOTIONDB_TRY(const StoredTake* take, ctx.take(take_id));
    return FingerSource{&take->motion, &take->rig};
  };
  CandidateRotations warped(ctx.query_body, ctx.rig, sources, ctx.synthesis.time_warp);
  const std::array<HandRotations, 2> captured = finger_rotations(ctx.captured, ctx.rig);
  HandMatches best;
  for (int s = 0; s < 2; ++s) {
    const std::vector<int> moving = moving_slots(ctx.captured, ctx.rig, static_cast<Side>(s),
                                                 ctx.options->metrics.moving_threshold);
    for (const QuerySegmentMatches& pool : pools[s]) {
      double lowest = std::numeric_limits<double>::infinity();
      size_t chosen = 0;
      for (size_t c = 0; c < pool.candidates.size() && !moving.empty(); ++c) {
        MOTIONDB_TRY(const HandRotations rotations,
                     warped.rotations(pool.segment, pool.candidates[c]));
        double sum = 0;
        for (size_t j = 0; j < rotations.size(); ++j) {
          const auto& truth = captured[s][static_cast<size_t>(pool.segment.first_frame) + j];
          for (const int k : moving) sum += geodesic_angle(rotations[j][k], truth[k]);
        }
        if (sum < lowest) {
          lowest = sum;
          chosen = c;
        }
      }
      best[s].push_back({pool.segment, {pool.candidates[chosen]}});
    }
  }
  ctx.synthesis = plain_synthesis(ctx.synthesis);
  return synthesize(ctx, best);
}

// Every store segment of the query segment's phase and hand, as candidates.
Result<HandMatches> whole_phase_pools(Context& ctx) {
  MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
               ctx.store->list_segments(Scheme::kFivePhase));
  HandMatches pools;
  for (const Segment& q : ctx.query_five) {
    QuerySegmentMatches m;
    m.segment = q;
    for (const SegmentRecord& s : segments) {
      if (s.segment.phase != q.phase || s.segment.hand != q.hand) continue;
      m.candidates.push_back(
          {s.take_id, s.segment.hand, s.segment.first_frame, s.segment.last_frame, 0.0});
    }
    if (!m.candidates.empty()) pools[static_cast<int>(q.hand)].push_back(std::move(m));
  }
  return pools;
}

Result<Output> run_random_segment(Context& ctx) {
  MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
               ctx.store->list_segments(Scheme::kFivePhase));
  std::mt19937_64 random(ctx.options->seed);
  std::array<std::vector<QuerySegmentMatches>, 2> matches;
  for (const Segment& q : ctx.query_five) {
    std::vector<const SegmentRecord*> same_hand, any_hand;
    for (const SegmentRecord& s : segments) {
      if (s.segment.phase != q.phase) continue;
      any_hand.push_back(&s);
      if (s.segment.hand == q.hand) same_hand.push_back(&s);
    }
    const std::vector<const SegmentRecord*>& pool = same_hand.empty() ? any_hand : same_hand;
    if (pool.empty()) continue;
    std::uniform_int_distribution<size_t> pick(0, pool.size() - 1);
    const SegmentRecord& chosen = *pool[pick(random)];
    QuerySegmentMatches m;
    m.segment = q;
    m.candidates.push_back({chosen.take_id, chosen.segment.hand, chosen.segment.first_frame,
                            chosen.segment.last_frame, 0.0});
    matches[static_cast<int>(q.hand)].push_back(std::move(m));
  }
  return synthesize(ctx, matches);
}

// Store takes that can give fingers to the query rig frame by frame: same skeleton, moving
// fingers.
Result<std::vector<const StoredTake*>> same_skeleton_takes(Context& ctx) {
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, ctx.store->list_takes());
  std::vector<const StoredTake*> out;
  for (const TakeRecord& t : takes) {
    if (t.skeleton_id != ctx.skeleton_id || !t.has_fingers) continue;
    MOTIONDB_TRY(const StoredTake* take, ctx.take(t.id));
    out.push_back(take);
  }
  return out;
}

Result<Output> run_mean_pose(Context& ctx) {
  MOTIONDB_TRY(const std::vector<const StoredTake*> takes, same_skeleton_takes(ctx));
  std::vector<std::array<HandRotations, 2>> keep;
  keep.reserve(takes.size());
  for (const StoredTake* take : takes) keep.push_back(finger_rotations(take->motion, take->rig));
  Output out;
  for (int s = 0; s < 2; ++s) {
    const size_t joints = ctx.rig.arms[s].finger_joints().size();
    std::vector<Eigen::Quaterniond> mean(joints, Eigen::Quaterniond::Identity());
    for (size_t k = 0; k < joints; ++k) {
      std::vector<const Eigen::Quaterniond*> all;
      for (const auto& rotations : keep) {
        for (const auto& frame : rotations[s]) {
          if (k < frame.size()) all.push_back(&frame[k]);
        }
      }
      mean[k] = average_rotation(all);
    }
    out.rotations[s].assign(static_cast<size_t>(ctx.captured.num_frames()), mean);
  }
  return out;
}

// Root-relative hand tracks of a motion (both sides, where the rig has an arm).
std::array<std::optional<HandTrack>, 2> hand_tracks(const Motion& motion, const HandRig& rig) {
  const PoseTrack relative = root_relative(forward_kinematics(motion));
  std::array<std::optional<HandTrack>, 2> out;
  for (int s = 0; s < 2; ++s) {
    if (!rig.arms[s].has_arm()) continue;
    Result<HandTrack> track = extract_hand_track(motion, relative, rig, static_cast<Side>(s));
    if (track.ok()) out[s] = std::move(track).value();
  }
  return out;
}

// Jörg et al. 2012: two-phase segments described by the wrist's position and orientation
// (jorg_features), standardized over the store, nearest k of the same phase and hand; then the
// same choice by transition cost and synthesis as the method.
Result<Output> run_jorg(Context& ctx) {
  MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
               ctx.store->list_segments(Scheme::kTwoPhase));
  std::map<TakeId, std::array<std::optional<HandTrack>, 2>> tracks;
  std::vector<Eigen::VectorXd> rows;
  std::vector<const SegmentRecord*> row_segment;
  for (const SegmentRecord& s : segments) {
    MOTIONDB_TRY(const StoredTake* take, ctx.take(s.take_id));
    if (!take->rig.arm(s.segment.hand).has_fingers()) continue;
    auto it = tracks.find(s.take_id);
    if (it == tracks.end())
      it = tracks.emplace(s.take_id, hand_tracks(take->motion, take->rig)).first;
    const std::optional<HandTrack>& track = it->second[static_cast<int>(s.segment.hand)];
    if (!track) continue;
    MOTIONDB_TRY(Eigen::VectorXd f, jorg_features(*track, s.segment));
    rows.push_back(std::move(f));
    row_segment.push_back(&s);
  }
  if (rows.empty()) return invalid("jorg2012: the store has no two-phase segments with fingers");
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(kNumJorgFeatures);
  for (const Eigen::VectorXd& r : rows) mean += r;
  mean /= static_cast<double>(rows.size());
  Eigen::VectorXd var = Eigen::VectorXd::Zero(kNumJorgFeatures);
  for (const Eigen::VectorXd& r : rows) var += (r - mean).cwiseAbs2();
  Eigen::VectorXd scale = (var / static_cast<double>(rows.size())).cwiseSqrt();
  for (Eigen::Index i = 0; i < scale.size(); ++i) {
    if (!(scale[i] > 1e-12)) scale[i] = 1;
  }

  const std::array<std::optional<HandTrack>, 2> query_tracks = hand_tracks(ctx.query_body, ctx.rig);
  std::array<std::vector<QuerySegmentMatches>, 2> matches;
  for (const DescribedSegment& d : ctx.query_described) {
    if (d.scheme != Scheme::kTwoPhase) continue;
    const std::optional<HandTrack>& track = query_tracks[static_cast<int>(d.segment.hand)];
    if (!track) continue;
    MOTIONDB_TRY(const Eigen::VectorXd q, jorg_features(*track, d.segment));
    std::vector<std::pair<double, size_t>> ranked;
    for (size_t r = 0; r < rows.size(); ++r) {
      const SegmentRecord& s = *row_segment[r];
      if (s.segment.phase != d.segment.phase || s.segment.hand != d.segment.hand) continue;
      ranked.emplace_back(((rows[r] - q).cwiseQuotient(scale)).norm(), r);
    }
    if (ranked.empty()) continue;
    std::sort(ranked.begin(), ranked.end(), [&](const auto& a, const auto& b) {
      return a.first != b.first ? a.first < b.first
                                : row_segment[a.second]->id < row_segment[b.second]->id;
    });
    QuerySegmentMatches m;
    m.segment = d.segment;
    for (size_t i = 0; i < ranked.size() && static_cast<int>(i) < ctx.options->k; ++i) {
      const SegmentRecord& s = *row_segment[ranked[i].second];
      m.candidates.push_back({s.take_id, s.segment.hand, s.segment.first_frame,
                              s.segment.last_frame, ranked[i].first});
    }
    matches[static_cast<int>(d.segment.hand)].push_back(std::move(m));
  }
  return synthesize(ctx, matches);
}

// Per-frame arm description for the k-NN regression: shoulder-relative wrist and elbow positions
// (arm lengths), the wrist's root-relative orientation (w >= 0) and the wrist velocity (arm
// lengths per second).
constexpr int kFrameFeatures = 13;

Eigen::MatrixXd frame_features(const HandTrack& track) {
  const int n = track.num_frames();
  const std::vector<Eigen::Vector3d> velocity = differentiate(track.wrist, track.frame_time);
  Eigen::MatrixXd out(n, kFrameFeatures);
  for (int f = 0; f < n; ++f) {
    const Eigen::Vector3d w = (track.wrist[f] - track.shoulder[f]) / track.arm_length;
    const Eigen::Vector3d e = (track.elbow[f] - track.shoulder[f]) / track.arm_length;
    Eigen::Quaterniond q = track.wrist_orientation[f];
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const Eigen::Vector3d v = velocity[f] / track.arm_length;
    out.row(f) << w.transpose(), e.transpose(), q.w(), q.x(), q.y(), q.z(), v.transpose();
  }
  return out;
}

Result<Output> run_frame_knn(Context& ctx) {
  MOTIONDB_TRY(const std::vector<const StoredTake*> takes, same_skeleton_takes(ctx));
  const std::array<std::optional<HandTrack>, 2> query_tracks = hand_tracks(ctx.query_body, ctx.rig);
  const int frames = ctx.captured.num_frames();
  const int k_wanted = std::max(1, ctx.options->knn_k);
  Output out;
  for (int s = 0; s < 2; ++s) {
    const size_t joints = ctx.rig.arms[s].finger_joints().size();
    out.rotations[s].assign(
        static_cast<size_t>(frames),
        std::vector<Eigen::Quaterniond>(joints, Eigen::Quaterniond::Identity()));
    if (joints == 0 || !query_tracks[s]) continue;
    std::vector<Eigen::MatrixXd> features;
    std::vector<std::array<HandRotations, 2>> rotations;
    for (const StoredTake* take : takes) {
      const std::array<std::optional<HandTrack>, 2> t = hand_tracks(take->motion, take->rig);
      if (!t[s]) continue;
      features.push_back(frame_features(*t[s]));
      rotations.push_back(finger_rotations(take->motion, take->rig));
    }
    Eigen::Index total = 0;
    for (const Eigen::MatrixXd& f : features) total += f.rows();
    if (total == 0) continue;
    Eigen::MatrixXd all(total, kFrameFeatures);
    std::vector<const std::vector<Eigen::Quaterniond>*> pose_of_row;
    Eigen::Index r = 0;
    for (size_t t = 0; t < features.size(); ++t) {
      all.middleRows(r, features[t].rows()) = features[t];
      r += features[t].rows();
      for (const auto& pose : rotations[t][s]) pose_of_row.push_back(&pose);
    }
    const Eigen::RowVectorXd mean = all.colwise().mean();
    Eigen::RowVectorXd scale =
        ((all.rowwise() - mean).array().square().colwise().mean()).sqrt().matrix();
    for (Eigen::Index i = 0; i < scale.size(); ++i) {
      if (!(scale[i] > 1e-12)) scale[i] = 1;
    }
    const Eigen::MatrixXd standardized = (all.rowwise() - mean).array().rowwise() / scale.array();
    const Eigen::MatrixXd query =
        (frame_features(*query_tracks[s]).rowwise() - mean).array().rowwise() / scale.array();
    const int k = std::min<int>(k_wanted, static_cast<int>(total));
    std::vector<std::pair<double, Eigen::Index>> distances(static_cast<size_t>(total));
    for (int f = 0; f < frames; ++f) {
      for (Eigen::Index i = 0; i < total; ++i) {
        distances[static_cast<size_t>(i)] = {(standardized.row(i) - query.row(f)).squaredNorm(), i};
      }
      std::partial_sort(distances.begin(), distances.begin() + k, distances.end());
      for (size_t j = 0; j < joints; ++j) {
        std::vector<const Eigen::Quaterniond*> picked;
        for (int n = 0; n < k; ++n) picked.push_back(&(*pose_of_row[distances[n].second])[j]);
        out.rotations[s][f][j] = average_rotation(picked);
      }
    }
    for (int f = 1; f < frames; ++f) out.seams[s].push_back(f);  // every frame is its own piece
  }
  return out;
}

std::map<Phase, PhaseError> per_phase_errors(const Context& ctx, const FingerMetrics& metrics) {
  std::map<Phase, PhaseError> out;
  std::map<Phase, double> sums;
  for (const Segment& segment : ctx.query_five) {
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

bool same_path(const std::string& a, const std::string& b) {
  return std::filesystem::path(a).lexically_normal() == std::filesystem::path(b).lexically_normal();
}

// "take 3 'a', take 4 'b'", the first five of them and "and N more".
std::string name_takes(const std::vector<std::string>& named) {
  constexpr size_t kShown = 5;
  std::string out;
  for (size_t i = 0; i < named.size() && i < kShown; ++i) out += (i ? ", " : "") + named[i];
  if (named.size() > kShown) out += " and " + std::to_string(named.size() - kShown) + " more";
  return out;
}

// The store's takes other than the store part of this split (dataset_sha256). Refused when they
// hold or may hold the held-out frames (see evaluate_fingers); otherwise the notes that name them.
Result<std::vector<std::string>> check_other_takes(const Store& store,
                                                   const FingerEvaluationReport& report,
                                                   const std::string& source_sha256,
                                                   bool allow_other_takes) {
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, store.list_takes());
  std::vector<std::string> same_source, others;
  for (const TakeRecord& t : takes) {
    if (t.sha256 == report.dataset_sha256) continue;
    const std::string named = "take " + std::to_string(t.id) + " '" + t.name + "'";
    if (t.sha256 == source_sha256) {
      return Error(ErrorCode::kInvalidInput, store.path().string(),
                   named + " has the bytes of " + report.source +
                       ": the store already holds the held-out frames, which would be matched "
                       "with themselves; evaluate into a store without that take");
    }
    if (same_path(t.source_path, report.source)) {
      if (!allow_other_takes) {
        return Error(ErrorCode::kInvalidInput, store.path().string(),
                     named + " was imported from " + report.source +
                         ", the take being evaluated, and may hold its held-out frames; evaluate "
                         "into a store without it, or pass --allow-other-takes if it is other "
                         "data");
      }
      same_source.push_back(named);
    } else {
      others.push_back(named);
    }
  }
  std::vector<std::string> notes;
  if (!same_source.empty()) {
    notes.push_back("store: " + name_takes(same_source) + " imported from " + report.source +
                    " treated as other data (--allow-other-takes); every method searches it");
  }
  if (!others.empty()) {
    notes.push_back("store: also holds " + name_takes(others) +
                    " from other sources; every method searches them too");
  }
  return notes;
}

std::string split_sha256(const std::string& source_sha256, int frames, int split,
                         const std::string& settings) {
  return to_hex(sha256("motiondb finger split v1\n" + source_sha256 + "\nframes " +
                       std::to_string(frames) + "\nstore [0, " + std::to_string(split) + ")\n" +
                       settings));
}

}  // namespace

Result<FingerEvaluationReport> evaluate_fingers(Store& store, const Motion& take,
                                                const std::string& take_name,
                                                const std::string& source,
                                                const std::string& source_sha256,
                                                const FingerEvaluationOptions& options,
                                                const Store* labelled) {
  if (options.k < 1) return invalid("k must be at least 1");
  if (options.knn_k < 1) return invalid("the k-NN regression needs at least one neighbour");
  if (source_sha256.size() != 64) return invalid("source_sha256 must be 64 hex digits");
  for (const std::string& name : options.methods) {
    const auto& known = finger_evaluation_methods();
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      return invalid("unknown method '" + name + "'");
    }
  }
  MOTIONDB_TRY_STATUS(take.skeleton.validate(take_name));
  if (take.channels.cols() != take.skeleton.num_channels() || !take.channels.allFinite()) {
    return invalid(take_name + ": the channel matrix does not fit the skeleton or is not finite");
  }
  MOTIONDB_TRY(const HandRig rig, find_hand_rig(take.skeleton));
  if (!take_has_finger_motion(take, rig)) {
    return invalid(take_name + ": no finger joint moves; the protocol needs captured fingers");
  }
  MOTIONDB_TRY(TakeSplit split, split_take(take, options.store_fraction));

  Context ctx;
  ctx.store = &store;
  ctx.options = &options;
  ctx.rig = rig;
  MOTIONDB_TRY(const std::optional<std::string> settings, store.segmentation_settings());
  if (settings) {
    MOTIONDB_TRY(ctx.segmentation, SegmentationOptions::parse(*settings));
  }

  FingerEvaluationReport report;
  report.take = take_name;
  report.source = source;
  report.frames = take.num_frames();
  report.split_frame = split.split_frame;
  report.store_fraction = options.store_fraction;
  report.frame_time = take.frame_time;
  report.options = options;
  report.dataset_sha256 = split_sha256(source_sha256, take.num_frames(), split.split_frame,
                                       ctx.segmentation.to_string());

  // The store must not hold the held-out frames already; then the store part, imported once.
  MOTIONDB_TRY(report.notes,
               check_other_takes(store, report, source_sha256, options.allow_other_takes));
  MOTIONDB_TRY(const std::optional<TakeId> existing,
               store.find_take_by_sha256(report.dataset_sha256));
  if (existing) {
    report.store_take_id = *existing;
  } else {
    MOTIONDB_TRY(Transaction transaction, store.begin());
    MOTIONDB_TRY(
        const SessionId session,
        store.insert_import_session(std::string("motiondb evaluate --protocol fingers: ") + source +
                                    " frames [0, " + std::to_string(split.split_frame) + ")"));
    MOTIONDB_TRY(const SkeletonId skeleton, store.insert_skeleton(split.store_part.skeleton, rig));
    NewTake row;
    row.source_path = source;
    row.name = take_name + "[0," + std::to_string(split.split_frame) + ")";
    row.sha256 = report.dataset_sha256;
    row.format = "bvh";
    row.has_fingers = take_has_finger_motion(split.store_part, rig);
    MOTIONDB_TRY(report.store_take_id, store.insert_take(session, row, skeleton, split.store_part));
    MOTIONDB_TRY_STATUS(
        segment_stored_take(store, report.store_take_id, split.store_part, rig, ctx.segmentation));
    MOTIONDB_TRY_STATUS(transaction.commit());
  }
  MOTIONDB_TRY(const TakeRecord store_take, store.get_take(report.store_take_id));
  ctx.skeleton_id = store_take.skeleton_id;
  MOTIONDB_TRY(report.store_segments, store.count_segments(Scheme::kFivePhase));

  ctx.captured = split.held_out;
  ctx.query_body = split.held_out;
  for (int s = 0; s < 2; ++s) {
    for (int joint : rig.arms[s].finger_joints()) {
      const Joint& j = ctx.query_body.skeleton.joints[joint];
      for (size_t c = 0; c < j.channels.size(); ++c) {
        if (is_rotation(j.channels[c])) {
          ctx.query_body.channels.col(j.first_channel + static_cast<int>(c)).setZero();
        }
      }
    }
  }
  MOTIONDB_TRY(ctx.query_described, describe_take(ctx.query_body, rig, ctx.segmentation));
  for (const DescribedSegment& d : ctx.query_described) {
    if (d.scheme == Scheme::kFivePhase) ctx.query_five.push_back(d.segment);
  }
  report.query_segments = static_cast<int>(ctx.query_five.size());

  std::optional<std::int64_t> labelled_model;
  if (labelled != nullptr) {
    MOTIONDB_TRY(labelled_model, labelled->latest_model());
    report.labelled_store = labelled->path().string();
  }
  auto wanted = [&](const std::string& name) {
    return options.methods.empty() ||
           std::find(options.methods.begin(), options.methods.end(), name) != options.methods.end();
  };

  for (const std::string& name : finger_evaluation_methods()) {
    if (!wanted(name)) continue;
    FingerMethodResult result;
    result.name = name;
    result.query_segments = report.query_segments;
    const auto start = std::chrono::steady_clock::now();
    Result<Output> output = invalid("not run");
    ctx.synthesis = options.synthesis;
    if (name == "finger-motion") ctx.synthesis = plain_synthesis(options.synthesis);
    if (name == "oracle-all" || name == "oracle-top-k") {
      result.kind = "bound";
      result.description =
          name == "oracle-all"
              ? "bound: per segment the best single store segment of its phase and hand, chosen "
                "with the captured fingers"
              : "bound: per segment the best of the default's top k, chosen with the captured "
                "fingers";
      HandMatches pools;
      if (name == "oracle-all") {
        MOTIONDB_TRY(pools, whole_phase_pools(ctx));
      } else {
        MOTIONDB_TRY(const Model model, train_finger_motion(store, options, false));
        result.spec = model.spec().to_string();
        MOTIONDB_TRY(pools, retrieve(ctx, model));
      }
      output = run_oracle(ctx, pools);
    } else if (name == "finger-neighbours") {
      TrainOptions train;
      train.spec = finger_model_spec(options.spec);
      train.spec.rbm.seed = options.seed;
      train.spec.triplets.seed = options.seed;
      train.spec.metric.seed = options.seed;
      train.triplets = TripletSource::kFingerMotion;
      result.kind = "method";
      result.description =
          "133 features, RBM units beside them, metric from finger-space target neighbours, C and "
          "k by inner folds on finger error";
      MOTIONDB_TRY(const StoreTrainingSet data, store_training_set(store, train));
      MOTIONDB_TRY(const Model model, Model::train(data.data, train.spec));
      result.spec = train.spec.to_string();
      for (const auto& [phase, metric] : model.metrics()) {
        if (!metric.selection.empty()) {
          report.notes.push_back(name + " " + phase_name(phase) + ": " + metric.selection);
        }
      }
      output = run_model(ctx, model);
    } else if (name == "default" || name == "finger-motion" || name == "euclidean") {
      result.kind = "method";
      result.description =
          name == "euclidean"
              ? "69 standardized features, equal weights, same search and synthesis"
          : name == "default"
              ? "what motiondb query does: the finger-motion model, re-centred synthesis"
              : "69 features, RBM, metric learned from finger-motion triplets of this store, "
                "candidates played as they are (no re-centring)";
      MOTIONDB_TRY(const Model model, train_finger_motion(store, options, name == "euclidean"));
      result.spec = model.spec().to_string();
      output = run_model(ctx, model);
    } else if (name == "transfer") {
      result.kind = "method";
      if (labelled == nullptr || !labelled_model) {
        report.notes.push_back(labelled == nullptr
                                   ? "transfer: skipped (no labelled store given: --model-from)"
                                   : "transfer: skipped (" + labelled->path().string() +
                                         " has no model; run `motiondb index` there)");
        continue;
      }
      MOTIONDB_TRY(const Model model, labelled->load_model(*labelled_model));
      result.description = "the model of " + labelled->path().string() + " (model " +
                           std::to_string(*labelled_model) + "), labelled triplets, Sect. 6.3";
      result.spec = model.spec().to_string();
      output = run_model(ctx, model);
    } else if (name == "mean-pose") {
      result.kind = "baseline";
      result.description = "the store's mean finger pose in every frame";
      output = run_mean_pose(ctx);
    } else if (name == "random-segment") {
      result.kind = "baseline";
      result.description = "a random store segment of the same phase (and hand) per query segment";
      output = run_random_segment(ctx);
    } else if (name == "jorg2012") {
      result.kind = "baseline";
      result.description =
          "Joerg et al. 2012: two-phase segments, wrist position + orientation, top-k + transition "
          "cost";
      output = run_jorg(ctx);
    } else if (name == "frame-knn") {
      result.kind = "baseline";
      result.description =
          "per-frame k-NN regression from arm features (k = " + std::to_string(options.knn_k) +
          "), mean of the neighbours' fingers";
      output = run_frame_knn(ctx);
    }
    if (!output.ok()) return output.error();
    MOTIONDB_TRY(result.metrics,
                 compare_finger_rotations(ctx.captured, rig, output.value().rotations,
                                          output.value().seams, options.metrics));
    result.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    result.per_phase = per_phase_errors(ctx, result.metrics);
    report.results.push_back(std::move(result));
  }
  if (!options.sweep.empty()) {
    MOTIONDB_TRY(const Model model, train_finger_motion(store, options, false));
    MOTIONDB_TRY(const HandMatches matches, retrieve(ctx, model));
    for (const SynthesisSetting& setting : options.sweep) {
      FingerMethodResult result;
      result.name = setting.name;
      result.kind = "setting";
      result.description = "the default model's candidates, synthesized with " + setting.name;
      result.spec = model.spec().to_string();
      result.query_segments = report.query_segments;
      const auto start = std::chrono::steady_clock::now();
      ctx.synthesis = setting.synthesis;
      MOTIONDB_TRY(const Output output, synthesize(ctx, matches));
      MOTIONDB_TRY(result.metrics, compare_finger_rotations(ctx.captured, rig, output.rotations,
                                                            output.seams, options.metrics));
      result.seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      result.per_phase = per_phase_errors(ctx, result.metrics);
      report.sweep.push_back(std::move(result));
    }
  }
  return report;
}

// ---------------------------------------------------------------------------------------------
// Reports.

namespace {

std::string json_text(const std::string& text) {
  std::string out = "\"";
  for (unsigned char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
      out += buffer;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

std::string number(double value) {
  if (!std::isfinite(value)) return "null";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

std::string verdict(const FingerMetrics& m, double mean_pose_error) {
  const bool accurate = mean_pose_error > 0 && m.error_mean_deg <= mean_pose_error;
  const bool lively = m.liveliness >= 0.8 && m.liveliness <= 1.25;
  const bool smooth = m.seam_max_step_deg <= m.captured_max_step_deg;
  std::string out;
  out += accurate ? "acc" : "ACC-miss";
  out += lively ? " live" : " LIVE-miss";
  out += smooth ? " smooth" : " SEAM-miss";
  return out;
}

}  // namespace

std::string finger_method_json(const FingerMethodResult& r) {
  const FingerMetrics& m = r.metrics;
  std::ostringstream out;
  out << "{\"method\": " << json_text(r.name) << ", \"kind\": " << json_text(r.kind)
      << ", \"description\": " << json_text(r.description) << ", \"spec\": " << json_text(r.spec)
      << ", \"query_segments\": " << r.query_segments << ", \"frames\": " << m.frames
      << ", \"moving_joints\": " << m.moving_joints
      << ", \"error_deg\": {\"mean\": " << number(m.error_mean_deg)
      << ", \"p50\": " << number(m.error_p50_deg) << ", \"p90\": " << number(m.error_p90_deg)
      << ", \"p99\": " << number(m.error_p99_deg)
      << "}, \"tip_error_cm\": {\"mean\": " << number(m.tip_error_mean_cm)
      << ", \"p90\": " << number(m.tip_error_p90_cm)
      << "}, \"liveliness\": {\"ratio\": " << number(m.liveliness)
      << ", \"output_rad_s\": " << number(m.output_speed_rad_s)
      << ", \"captured_rad_s\": " << number(m.captured_speed_rad_s)
      << "}, \"smoothness\": {\"seams\": " << m.seams
      << ", \"seam_max_step_deg\": " << number(m.seam_max_step_deg)
      << ", \"output_max_step_deg\": " << number(m.output_max_step_deg)
      << ", \"captured_max_step_deg\": " << number(m.captured_max_step_deg)
      << ", \"seam_ratio\": " << number(m.seam_ratio) << "}, \"distribution\": {"
      << "\"speed_hellinger\": " << number(m.speed_hellinger)
      << ", \"acceleration_hellinger\": " << number(m.acceleration_hellinger)
      << ", \"jerk_ratio\": " << number(m.jerk_ratio) << "}, \"per_phase\": {";
  bool first = true;
  for (const auto& [phase, p] : r.per_phase) {
    out << (first ? "" : ", ") << "\"" << phase_name(phase) << "\": {\"segments\": " << p.segments
        << ", \"frames\": " << p.frames << ", \"error_mean_deg\": " << number(p.error_mean_deg)
        << "}";
    first = false;
  }
  out << "}, \"seconds\": " << number(r.seconds) << "}";
  return out.str();
}

std::string finger_report_json(const FingerEvaluationReport& report) {
  std::ostringstream out;
  const FingerEvaluationOptions& o = report.options;
  out << "{\"protocol\": \"fingers\", \"take\": " << json_text(report.take)
      << ", \"source\": " << json_text(report.source) << ", \"frames\": " << report.frames
      << ", \"split_frame\": " << report.split_frame
      << ", \"store_fraction\": " << number(report.store_fraction)
      << ", \"frame_time\": " << number(report.frame_time)
      << ", \"store_take_id\": " << report.store_take_id
      << ", \"store_segments\": " << report.store_segments
      << ", \"query_segments\": " << report.query_segments
      << ", \"dataset_sha256\": " << json_text(report.dataset_sha256) << ", \"labelled_store\": "
      << (report.labelled_store ? json_text(*report.labelled_store) : std::string("null"))
      << ", \"settings\": {\"k\": " << o.k
      << ", \"transition_weight\": " << number(o.synthesis.transition_weight)
      << ", \"blend_seconds\": " << number(o.synthesis.blend_seconds)
      << ", \"time_warp\": " << number(o.synthesis.time_warp)
      << ", \"anchor_weight\": " << number(o.synthesis.anchor_weight)
      << ", \"anchor_confidence\": " << number(o.synthesis.anchor_confidence)
      << ", \"pose_average\": " << o.synthesis.pose_average
      << ", \"motion_gain\": " << number(o.synthesis.motion_gain)
      << ", \"match_speed\": " << number(o.synthesis.match_speed)
      << ", \"same_hand\": " << (o.same_hand ? "true" : "false") << ", \"knn_k\": " << o.knn_k
      << ", \"seed\": " << o.seed << ", \"seam_radius_frames\": " << o.metrics.seam_radius_frames
      << ", \"moving_threshold_rad\": " << number(o.metrics.moving_threshold)
      << "}, \"results\": [";
  for (size_t i = 0; i < report.results.size(); ++i) {
    out << (i ? ", " : "") << finger_method_json(report.results[i]);
  }
  out << "], \"sweep\": [";
  for (size_t i = 0; i < report.sweep.size(); ++i) {
    out << (i ? ", " : "") << finger_method_json(report.sweep[i]);
  }
  out << "], \"notes\": [";
  for (size_t i = 0; i < report.notes.size(); ++i) {
    out << (i ? ", " : "") << json_text(report.notes[i]);
  }
  out << "]}\n";
  return out.str();
}

std::string finger_report_text(const FingerEvaluationReport& report) {
  std::ostringstream out;
  char line[512];
  std::snprintf(line, sizeof(line),
                "finger accuracy: %s, store frames [0, %d), held out [%d, %d) (%.1f s), %lld store "
                "segments, %d query segments\n",
                report.take.c_str(), report.split_frame, report.split_frame, report.frames,
                (report.frames - report.split_frame) * report.frame_time,
                static_cast<long long>(report.store_segments), report.query_segments);
  out << line;
  double mean_pose = 0;
  for (const FingerMethodResult& r : report.results) {
    if (r.name == "mean-pose") mean_pose = r.metrics.error_mean_deg;
  }
  out << "\nmethod            kind      err mean   p50    p90    p99  | tip cm mean  p90 | "
         "liveliness | speed H  jerk  | seam max  captured max  (ratio) | target\n";
  for (const FingerMethodResult& r : report.results) {
    const FingerMetrics& m = r.metrics;
    std::snprintf(line, sizeof(line),
                  "%-17s %-8s  %7.2f %6.2f %6.2f %6.2f  | %6.2f %6.2f     | %6.3f     | %6.3f %5.2f  "
                  "| %7.2f  %9.2f   (%5.2f)  | %s\n",
                  r.name.c_str(), r.kind.c_str(), m.error_mean_deg, m.error_p50_deg,
                  m.error_p90_deg, m.error_p99_deg, m.tip_error_mean_cm, m.tip_error_p90_cm,
                  m.liveliness, m.speed_hellinger, m.jerk_ratio, m.seam_max_step_deg, m.captured_max_step_deg, m.seam_ratio,
                  r.kind == "bound" ? "(bound, not a method)"
                  : mean_pose > 0   ? verdict(m, mean_pose).c_str()
                                    : "-");
    out << line;
  }
  if (!report.sweep.empty()) {
    out << "\nsynthesis sweep (the default model's candidates; target as above):\n";
    out << "setting                          err mean  liveliness  speed H  jerk  seam max | target\n";
    for (const FingerMethodResult& r : report.sweep) {
      const FingerMetrics& m = r.metrics;
      std::snprintf(line, sizeof(line), "%-32s %7.2f   %8.3f   %6.3f %5.2f  %7.2f | %s\n",
                    r.name.c_str(), m.error_mean_deg, m.liveliness, m.speed_hellinger,
                    m.jerk_ratio, m.seam_max_step_deg,
                    mean_pose > 0 ? verdict(m, mean_pose).c_str() : "-");
      out << line;
    }
  }
  out << "\nerror by query phase (mean degrees; segments):\n";
  out << "method           ";
  for (int p = 1; p <= kNumPhases; ++p) {
    std::snprintf(line, sizeof(line), "  %-12s", phase_name(static_cast<Phase>(p)));
    out << line;
  }
  out << "\n";
  for (const FingerMethodResult& r : report.results) {
    std::snprintf(line, sizeof(line), "%-17s", r.name.c_str());
    out << line;
    for (int p = 1; p <= kNumPhases; ++p) {
      const auto it = r.per_phase.find(static_cast<Phase>(p));
      if (it == r.per_phase.end()) {
        std::snprintf(line, sizeof(line), "  %-12s", "-");
      } else {
        std::snprintf(line, sizeof(line), "  %6.2f (%3d)", it->second.error_mean_deg,
                      it->second.segments);
      }
      out << line;
    }
    out << "\n";
  }
  if (!report.results.empty()) {
    std::snprintf(line, sizeof(line),
                  "\n%d moving finger joints; captured mean finger speed %.3f rad/s; "
                  "target: error <= mean-pose, liveliness 0.8-1.25, seam max <= captured max\n",
                  report.results.front().metrics.moving_joints,
                  report.results.front().metrics.captured_speed_rad_s);
    out << line;
  }
  for (const std::string& note : report.notes) out << "note: " << note << "\n";
  return out.str();
}

std::vector<EvaluationRecord> finger_evaluation_records(const FingerEvaluationReport& report) {
  std::vector<EvaluationRecord> out;
  for (const FingerMethodResult& r : report.results) {
    EvaluationRecord record;
    record.protocol = "fingers";
    record.configuration = r.name;
    record.spec = r.spec;
    record.dataset_sha256 = report.dataset_sha256;
    record.segments = r.query_segments;
    record.result_json = finger_method_json(r);
    out.push_back(std::move(record));
  }
  return out;
}

}  // namespace motiondb
