// Sampling a candidate's finger rotations in the query's terms: the linear time warp onto its
// query segment and, when the options ask for it, re-centring (SynthesisOptions, "Re-centring").
// Sampling works on the source take, not on a copy of the segment, so a warp can run past the
// segment's ends. That is what the blend uses (synthesize_hand): around a seam both neighbours
// are evaluated on the same query frames.
#include <algorithm>
#include <cmath>
#include <set>

#include "motiondb/finger_retarget.h"
#include "synthesis_internal.h"

namespace motiondb {
namespace synthesis_internal {

std::vector<Slot> hand_slots(const HandRig& rig, Side side) {
  std::vector<Slot> slots;
  const ArmRig& arm = rig.arm(side);
  for (int f = 0; f < kNumFingers; ++f) {
    for (size_t k = 0; k < arm.fingers[f].size(); ++k) {
      slots.push_back({arm.fingers[f][k], f, static_cast<int>(k)});
    }
  }
  return slots;
}

CarriedJoints source_joints_for(const Skeleton& query, const ArmRig& query_arm,
                                const TakeContext& source, Side source_side, const HandMap& map,
                                bool rest_correction) {
  const Skeleton& source_skeleton = source.motion->skeleton;
  const ArmRig& source_arm = source.rig->arm(source_side);
  const std::vector<FingerJointPair> pairs =
      retarget_finger_joints(query, query_arm, source_skeleton, source_arm);
  CarriedJoints joints;
  for (const FingerJointPair& pair : pairs) joints.source.push_back(pair.source_joint);
  if (rest_correction) {
    joints.rest =
        rest_corrections(query, query_arm, source_skeleton, source_arm, pairs, map.vectors());
    if (std::all_of(joints.rest.begin(), joints.rest.end(),
                    [](const RestCorrection& c) { return c.identity; })) {
      joints.rest.clear();
    }
  }
  return joints;
}

Warp make_warp(const Sampler& sampler, const Segment& segment, const FingerCandidate& candidate,
               double query_frame_time, double time_warp) {
  Warp warp;
  warp.sampler = &sampler;
  warp.anchor = segment.first_frame;
  const int query_span = segment.last_frame - segment.first_frame;
  const int source_span = candidate.last_frame - candidate.first_frame;
  const double real_time = query_frame_time / sampler.frame_time();
  if (!candidate.source_frames.empty()) {
    warp.frames = &candidate.source_frames;
    warp.slope = real_time;
    return warp;
  }
  if (query_span > 0) {
    warp.u0 = candidate.first_frame;
    warp.slope =
        time_warp * (static_cast<double>(source_span) / query_span) + (1 - time_warp) * real_time;
  } else {
    // One query frame: the candidate's temporal middle, real-time speed around it.
    warp.u0 = candidate.first_frame + 0.5 * source_span;
    warp.slope = query_frame_time / sampler.frame_time();
  }
  return warp;
}

namespace {

Pose mean_pose(const std::vector<Pose>& poses, const std::vector<double>& weights) {
  Pose mean(poses.empty() ? 0 : poses[0].size());
  std::vector<Eigen::Quaterniond> column(poses.size());
  for (size_t k = 0; k < mean.size(); ++k) {
    for (size_t n = 0; n < poses.size(); ++n) column[n] = poses[n][k];
    mean[k] = mean_rotation(column, weights);
  }
  return mean;
}

// The mean pose of a warped candidate over its query segment (9 evenly spaced times from its
// first to its last frame; one for a one-frame segment).
Pose segment_mean_pose(const Warp& warp, const Segment& segment) {
  const int span = segment.last_frame - segment.first_frame;
  const int samples = span == 0 ? 1 : 9;
  std::vector<Pose> poses(static_cast<size_t>(samples));
  for (int n = 0; n < samples; ++n) {
    const double x = samples == 1
                         ? segment.first_frame
                         : segment.first_frame + span * static_cast<double>(n) / (samples - 1);
    warp.sampler->sample(warp.source_frame(x), &poses[n]);
  }
  return mean_pose(poses, std::vector<double>(poses.size(), 1.0));
}

}  // namespace

bool recentres(const SynthesisOptions& options) {
  return options.anchor_weight > 0 || options.anchor_confidence > 0 || options.pose_average > 1 ||
         options.motion_gain != 1 || options.match_speed > 0;
}

// Mean over (step, slot) of the rotation between consecutive poses, per second.
double mean_speed(const std::vector<Pose>& track, double frame_time) {
  double sum = 0;
  std::int64_t count = 0;
  for (size_t f = 1; f < track.size(); ++f) {
    for (size_t k = 0; k < track[f].size(); ++k) {
      sum += rotation_angle(track[f - 1][k], track[f][k]);
      ++count;
    }
  }
  return count == 0 ? 0.0 : sum / (static_cast<double>(count) * frame_time);
}

// The mean finger speed of the source takes (at most 2,000 steps each), weighted by frames.
double source_speed(const std::vector<std::unique_ptr<Sampler>>& samplers) {
  double sum = 0, weight = 0;
  for (const std::unique_ptr<Sampler>& sampler : samplers) {
    const int steps = std::min(sampler->num_frames() - 1, 2000);
    if (steps < 1) continue;
    std::vector<Pose> track(static_cast<size_t>(steps) + 1);
    for (int n = 0; n <= steps; ++n) sampler->sample(n, &track[n]);
    sum += mean_speed(track, sampler->frame_time()) * sampler->num_frames();
    weight += sampler->num_frames();
  }
  return weight > 0 ? sum / weight : 0.0;
}

namespace {

// Fills each chosen warp's target and mean_inverse (SynthesisOptions, "Re-centring").
void recentre_warps(const std::vector<QuerySegmentMatches>& matches, const HandSetup& setup,
                    const std::vector<int>& chosen, double frame_time,
                    const SynthesisOptions& options, const Pose& anchor, std::vector<Warp>* warps) {
  const size_t m = matches.size();
  std::vector<std::vector<Pose>> means(m);
  std::vector<double> distances;
  for (size_t i = 0; i < m; ++i) {
    for (size_t c = 0; c < matches[i].candidates.size(); ++c) {
      const Warp warp = make_warp(*setup.samplers[i][c], matches[i].segment,
                                  matches[i].candidates[c], frame_time, options.time_warp);
      means[i].push_back(segment_mean_pose(warp, matches[i].segment));
      distances.push_back(matches[i].candidates[c].distance);
    }
  }
  const double scale = std::max(median(distances), 1e-12);
  for (size_t i = 0; i < m; ++i) {
    const int c = chosen[i];
    std::vector<Pose> poses{means[i][c]};
    std::vector<double> weights{1.0 / (0.1 + matches[i].candidates[c].distance / scale)};
    for (size_t o = 0;
         o < matches[i].candidates.size() && static_cast<int>(poses.size()) < options.pose_average;
         ++o) {
      if (static_cast<int>(o) == c) continue;
      poses.push_back(means[i][o]);
      weights.push_back(1.0 / (0.1 + matches[i].candidates[o].distance / scale));
    }
    const Pose centre = mean_pose(poses, weights);
    const FingerCandidate& candidate = matches[i].candidates[c];
    const double beta = std::clamp(candidate.anchor_weight.value_or(options.anchor_weight) +
                                       options.anchor_confidence * (candidate.distance / scale - 1),
                                   0.0, 1.0);
    Warp& warp = (*warps)[i];
    warp.fixed_gain = candidate.as_captured;
    warp.gain = warp.fixed_gain ? 1.0 : options.motion_gain;
    warp.target.resize(centre.size());
    warp.mean_inverse.resize(centre.size());
    for (size_t k = 0; k < centre.size(); ++k) {
      warp.target[k] = slerp_shortest(centre[k], anchor[k], beta);
      warp.mean_inverse[k] = means[i][c][k].conjugate();
    }
  }
}

}  // namespace

Pose source_mean_pose(const std::vector<std::unique_ptr<Sampler>>& samplers) {
  std::vector<Pose> poses;
  std::vector<double> weights;
  for (const std::unique_ptr<Sampler>& sampler : samplers) {
    const int frames = sampler->num_frames();
    const int samples = std::min(frames, 2000);
    std::vector<Pose> own(static_cast<size_t>(samples));
    for (int n = 0; n < samples; ++n) {
      sampler->sample(samples == 1 ? 0.0 : static_cast<double>(n) * (frames - 1) / (samples - 1),
                      &own[n]);
    }
    poses.push_back(mean_pose(own, std::vector<double>(own.size(), 1.0)));
    weights.push_back(frames);
  }
  return mean_pose(poses, weights);
}

std::vector<Warp> hand_warps(const std::vector<QuerySegmentMatches>& matches,
                             const HandSetup& setup, const std::vector<int>& chosen,
                             double frame_time, const SynthesisOptions& options,
                             const Pose& anchor) {
  std::vector<Warp> warps(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    const int c = chosen[i];
    warps[i] = make_warp(*setup.samplers[i][c], matches[i].segment, matches[i].candidates[c],
                         frame_time, options.time_warp);
  }
  if (recentres(options)) {
    recentre_warps(matches, setup, chosen, frame_time, options, anchor, &warps);
  }
  return warps;
}

}  // namespace synthesis_internal

using synthesis_internal::CarriedJoints;
using synthesis_internal::HandMap;
using synthesis_internal::HandMaps;
using synthesis_internal::invalid;
using synthesis_internal::kWhere;
using synthesis_internal::make_warp;
using synthesis_internal::Sampler;
using synthesis_internal::source_joints_for;
using synthesis_internal::SourceCache;
using synthesis_internal::TakeContext;
using synthesis_internal::Warp;

struct CandidateRotations::State {
  std::function<Result<FingerSource>(std::int64_t)> fetch;
  SourceCache cache;
  const Motion* query;
  const HandRig* query_rig;
  HandMaps maps;
  double time_warp;
  bool rest_correction;
  std::map<std::tuple<std::int64_t, int, int>, CarriedJoints> joints;

  State(const Motion& q, const HandRig& rig, std::function<Result<FingerSource>(std::int64_t)> f,
        double warp, bool rest)
      : fetch(std::move(f)),
        cache(fetch),
        query(&q),
        query_rig(&rig),
        maps(q, rig),
        time_warp(warp),
        rest_correction(rest) {}
};

CandidateRotations::CandidateRotations(
    const Motion& query, const HandRig& query_rig,
    std::function<Result<FingerSource>(std::int64_t take_id)> sources, double time_warp,
    bool rest_correction)
    : state_(std::make_unique<State>(query, query_rig, std::move(sources), time_warp,
                                     rest_correction)) {}

CandidateRotations::~CandidateRotations() = default;

Result<std::vector<std::vector<Eigen::Quaterniond>>> CandidateRotations::rotations(
    const Segment& segment, const FingerCandidate& candidate) {
  State& st = *state_;
  const int side = static_cast<int>(segment.hand);
  const std::string where = std::string(kWhere) + ": " + side_name(segment.hand) + " segment " +
                            std::to_string(segment.first_frame) + ".." +
                            std::to_string(segment.last_frame);
  if (!st.query_rig->arm(segment.hand).has_fingers()) {
    return invalid(where, "the query hand has no finger joints");
  }
  if (segment.first_frame < 0 || segment.last_frame < segment.first_frame ||
      segment.last_frame >= st.query->num_frames()) {
    return invalid(where,
                   "outside the query's " + std::to_string(st.query->num_frames()) + " frames");
  }
  MOTIONDB_TRY(TakeContext * take, st.cache.get(candidate.take_id, where));
  if (candidate.first_frame < 0 || candidate.last_frame < candidate.first_frame ||
      candidate.last_frame >= take->motion->num_frames() ||
      !take->rig->arm(candidate.hand).has_fingers()) {
    return invalid(where, "candidate frames " + std::to_string(candidate.first_frame) + ".." +
                              std::to_string(candidate.last_frame) + " of take " +
                              std::to_string(candidate.take_id) +
                              " are outside it or its hand has no fingers");
  }
  const HandMap& map = st.maps.get(candidate.take_id, take, candidate.hand, segment.hand);
  CarriedJoints& joints =
      st.joints[std::make_tuple(candidate.take_id, static_cast<int>(candidate.hand), side)];
  if (joints.source.empty()) {
    joints = source_joints_for(st.query->skeleton, st.query_rig->arm(segment.hand), *take,
                               candidate.hand, map, st.rest_correction);
  }
  const Sampler sampler(*take, joints, map);
  const Warp warp = make_warp(sampler, segment, candidate, st.query->frame_time, st.time_warp);
  std::vector<std::vector<Eigen::Quaterniond>> out(
      static_cast<size_t>(segment.last_frame - segment.first_frame + 1));
  for (int j = segment.first_frame; j <= segment.last_frame; ++j) {
    warp.sample(j, &out[static_cast<size_t>(j - segment.first_frame)]);
  }
  return out;
}

Eigen::Quaterniond slerp_shortest(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b,
                                  double t) {
  Eigen::Vector4d qa = a.coeffs();
  Eigen::Vector4d qb = b.coeffs();
  if (qa.dot(qb) < 0) qb = -qb;
  // The angle between the two 4-vectors, accurate also when they are nearly equal.
  const double angle = 2.0 * std::atan2((qa - qb).norm(), (qa + qb).norm());
  Eigen::Vector4d mixed;
  if (angle < 1e-9) {
    mixed = (1 - t) * qa + t * qb;
  } else {
    const double s = std::sin(angle);
    mixed = (std::sin((1 - t) * angle) / s) * qa + (std::sin(t * angle) / s) * qb;
  }
  Eigen::Quaterniond out;
  out.coeffs() = mixed.normalized();
  return out;
}

}  // namespace motiondb
