// Finger synthesis (doc/synthesis.md). Per hand: a Viterbi pass over the ranked candidates picks
// one per query segment; each chosen source segment is sampled through a linear time warp with
// slerp between source frames; neighbouring segments are cross-faded around their seam; the local
// rotations are written back as the joints' Euler channels. This file checks the inputs and runs
// the pieces (synthesis_internal.h): the hand alignment (synthesis_align.cc), attaching chains
// (synthesis_attach.cc), warps and re-centring (synthesis_warp.cc), the path and the track
// (synthesis_track.cc).
#include "motiondb/synthesis.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "synthesis_internal.h"

namespace motiondb {

namespace synthesis_internal {

Status check_motion(const Motion& motion, const std::string& where) {
  MOTIONDB_TRY_STATUS(motion.skeleton.validate(where));
  if (motion.channels.cols() != motion.skeleton.num_channels()) {
    return invalid(where, "channel matrix has " + std::to_string(motion.channels.cols()) +
                              " columns, the skeleton " +
                              std::to_string(motion.skeleton.num_channels()) + " channels");
  }
  if (motion.num_frames() < 1) return invalid(where, "motion has no frames");
  MOTIONDB_TRY_STATUS(check_frame_time(motion.frame_time, where));
  if (!motion.channels.allFinite()) return invalid(where, "motion has non-finite channel values");
  return {};
}

Status check_rig(const HandRig& rig, const Skeleton& skeleton, const std::string& where) {
  const int n = skeleton.num_joints();
  auto bad = [&](int joint) {
    return joint < -1 || joint >= n || (joint >= 0 && skeleton.joints[joint].end_site);
  };
  if (rig.root < 0 || rig.root >= n) {
    return invalid(where, "rig root " + std::to_string(rig.root) + " is not a joint");
  }
  for (int s = 0; s < 2; ++s) {
    const ArmRig& arm = rig.arms[s];
    const std::string side = side_name(static_cast<Side>(s));
    for (int joint : {arm.shoulder, arm.elbow, arm.wrist}) {
      if (bad(joint))
        return invalid(
            where, "rig " + side + " arm names joint " + std::to_string(joint) + ", not a joint");
    }
    for (const std::vector<int>& chain : arm.fingers) {
      for (int joint : chain) {
        if (joint < 0 || bad(joint)) {
          return invalid(where, "rig " + side + " finger chain names joint " +
                                    std::to_string(joint) + ", not a joint");
        }
      }
    }
    if (arm.has_fingers() && arm.wrist < 0) {
      return invalid(where, "rig has " + side + " fingers but no " + side + " wrist");
    }
  }
  return {};
}

Result<TakeContext*> SourceCache::get(std::int64_t take_id, const std::string& where) {
  const auto found = takes_.find(take_id);
  if (found != takes_.end()) return found->second.get();
  if (!fetch_) return Error(ErrorCode::kNotFound, where, "no source callback given");
  MOTIONDB_TRY(const FingerSource source, fetch_(take_id));
  const std::string take_where = where + ", take " + std::to_string(take_id);
  if (source.motion == nullptr || source.rig == nullptr) {
    return invalid(take_where, "source callback returned no motion or rig");
  }
  MOTIONDB_TRY_STATUS(check_motion(*source.motion, take_where));
  MOTIONDB_TRY_STATUS(check_rig(*source.rig, source.motion->skeleton, take_where));
  auto take = std::make_unique<TakeContext>(source.motion, source.rig);
  TakeContext* out = take.get();
  takes_.emplace(take_id, std::move(take));
  return out;
}

}  // namespace synthesis_internal

namespace {

using synthesis_internal::AttachPlan;
using synthesis_internal::check_motion;
using synthesis_internal::check_rig;
using synthesis_internal::choose_for_hand;
using synthesis_internal::HandMap;
using synthesis_internal::HandMaps;
using synthesis_internal::HandResult;
using synthesis_internal::HandSetup;
using synthesis_internal::invalid;
using synthesis_internal::kWhere;
using synthesis_internal::other;
using synthesis_internal::Pose;
using synthesis_internal::RotationWriter;
using synthesis_internal::Sampler;
using synthesis_internal::Slot;
using synthesis_internal::SourceCache;
using synthesis_internal::synthesize_hand;
using synthesis_internal::TakeContext;
using synthesis_internal::Warp;

std::string segment_where(Side side, size_t segment) {
  return std::string(kWhere) + ": " + side_name(side) + " hand, query segment " +
         std::to_string(segment);
}

std::string candidate_where(Side side, size_t segment, size_t candidate) {
  return segment_where(side, segment) + ", candidate " + std::to_string(candidate);
}

Status check_segments(const std::vector<QuerySegmentMatches>& matches, Side side, int num_frames) {
  int previous_last = -1;
  for (size_t i = 0; i < matches.size(); ++i) {
    const Segment& segment = matches[i].segment;
    const std::string where = segment_where(side, i);
    if (segment.hand != side) {
      return invalid(where,
                     std::string("segment belongs to the ") + side_name(segment.hand) + " hand");
    }
    if (segment.first_frame < 0 || segment.last_frame < segment.first_frame ||
        segment.last_frame >= num_frames) {
      return invalid(where, "frames " + std::to_string(segment.first_frame) + ".." +
                                std::to_string(segment.last_frame) +
                                " are not inside the query's " + std::to_string(num_frames) +
                                " frames");
    }
    if (segment.first_frame <= previous_last) {
      return invalid(where, "segment starts at frame " + std::to_string(segment.first_frame) +
                                ", not after the previous segment's last frame " +
                                std::to_string(previous_last));
    }
    previous_last = segment.last_frame;
    if (matches[i].candidates.empty()) return invalid(where, "segment has no candidates");
    for (size_t c = 0; c < matches[i].candidates.size(); ++c) {
      const FingerCandidate& candidate = matches[i].candidates[c];
      if (!std::isfinite(candidate.distance) || candidate.distance < 0) {
        return invalid(candidate_where(side, i, c), "distance must be finite and >= 0, got " +
                                                        std::to_string(candidate.distance));
      }
      if (candidate.first_frame < 0 || candidate.last_frame < candidate.first_frame) {
        return invalid(candidate_where(side, i, c),
                       "bad frame range " + std::to_string(candidate.first_frame) + ".." +
                           std::to_string(candidate.last_frame));
      }
      if (!candidate.source_frames.empty() &&
          static_cast<int>(candidate.source_frames.size()) != segment.num_frames()) {
        return invalid(candidate_where(side, i, c),
                       "has " + std::to_string(candidate.source_frames.size()) +
                           " source frames for a segment of " +
                           std::to_string(segment.num_frames()));
      }
      for (const double u : candidate.source_frames) {
        if (!(u >= candidate.first_frame && u <= candidate.last_frame)) {
          return invalid(candidate_where(side, i, c),
                         "source frame " + number_text(u) + " lies outside its frames " +
                             std::to_string(candidate.first_frame) + ".." +
                             std::to_string(candidate.last_frame));
        }
      }
      if (candidate.anchor_weight &&
          !(*candidate.anchor_weight >= 0 && *candidate.anchor_weight <= 1)) {
        return invalid(candidate_where(side, i, c), "anchor_weight must be in [0, 1], got " +
                                                        number_text(*candidate.anchor_weight));
      }
    }
  }
  return {};
}

// The checks of synthesize_fingers' arguments that need no source take.
Status check_request(const Motion& query, const HandRig& query_rig,
                     const std::array<std::vector<QuerySegmentMatches>, 2>& matches,
                     const SynthesisOptions& options) {
  MOTIONDB_TRY_STATUS(options.validate());
  MOTIONDB_TRY_STATUS(check_motion(query, std::string(kWhere) + ": query"));
  MOTIONDB_TRY_STATUS(check_rig(query_rig, query.skeleton, std::string(kWhere) + ": query rig"));
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    if (!matches[s].empty() && query_rig.arms[s].wrist < 0) {
      return invalid(kWhere, std::string("query rig has no ") + side_name(side) +
                                 " wrist, but that hand has segments");
    }
    MOTIONDB_TRY_STATUS(check_segments(matches[s], side, query.num_frames()));
  }
  return {};
}

// Every candidate's take, checked against the candidate.
Status check_candidates(const std::array<std::vector<QuerySegmentMatches>, 2>& matches,
                        SourceCache* cache) {
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    for (size_t i = 0; i < matches[s].size(); ++i) {
      for (size_t c = 0; c < matches[s][i].candidates.size(); ++c) {
        const FingerCandidate& candidate = matches[s][i].candidates[c];
        const std::string where = candidate_where(side, i, c);
        MOTIONDB_TRY(const TakeContext* take, cache->get(candidate.take_id, where));
        if (candidate.last_frame >= take->motion->num_frames()) {
          return invalid(where, "frames " + std::to_string(candidate.first_frame) + ".." +
                                    std::to_string(candidate.last_frame) + " outside take " +
                                    std::to_string(candidate.take_id) + " (" +
                                    std::to_string(take->motion->num_frames()) + " frames)");
        }
        if (!take->rig->arm(candidate.hand).has_fingers()) {
          return invalid(where, "take " + std::to_string(candidate.take_id) + " has no " +
                                    side_name(candidate.hand) + " finger joints");
        }
      }
    }
  }
  return {};
}

// Which take (and side of it) provides the chains attached to a finger-less query side.
std::optional<std::pair<std::int64_t, Side>> attachment_source(
    const std::array<std::vector<QuerySegmentMatches>, 2>& matches, Side side) {
  if (!matches[static_cast<int>(side)].empty()) {
    const FingerCandidate& first = matches[static_cast<int>(side)][0].candidates[0];
    return std::make_pair(first.take_id, first.hand);
  }
  if (!matches[static_cast<int>(other(side))].empty()) {
    const FingerCandidate& first = matches[static_cast<int>(other(side))][0].candidates[0];
    return std::make_pair(first.take_id, first.hand);
  }
  return std::nullopt;
}

// Attach chains where the query side has none (and some candidate can provide them).
Result<std::array<std::optional<AttachPlan>, 2>> plan_attachments(
    const HandRig& query_rig, const std::array<std::vector<QuerySegmentMatches>, 2>& matches,
    SourceCache* cache, HandMaps* maps) {
  std::array<std::optional<AttachPlan>, 2> plans;
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    const ArmRig& arm = query_rig.arms[s];
    if (arm.wrist < 0 || arm.has_fingers()) continue;
    const auto source = attachment_source(matches, side);
    if (!source) continue;
    MOTIONDB_TRY(TakeContext * take, cache->get(source->first, kWhere));
    AttachPlan plan;
    plan.source = take;
    plan.source_side = take->rig->arm(side).has_fingers() ? side : source->second;
    plan.map = &maps->get(source->first, take, plan.source_side, side);
    plans[s] = plan;
  }
  return plans;
}

// Query finger joint <- source joint, by finger and phalanx, once per (take, source hand).
using PairedJoints = std::map<std::pair<std::int64_t, int>, synthesis_internal::CarriedJoints>;

// One sampler per candidate of every segment of the hand.
Result<HandSetup> hand_setup(const std::vector<QuerySegmentMatches>& matches, Side side,
                             const SynthesisResult& result, SourceCache* cache, HandMaps* maps,
                             PairedJoints* paired, bool rest_correction) {
  HandSetup setup;
  setup.slots = synthesis_internal::hand_slots(result.rig, side);
  setup.samplers.resize(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    for (const FingerCandidate& candidate : matches[i].candidates) {
      MOTIONDB_TRY(TakeContext * take, cache->get(candidate.take_id, kWhere));
      const HandMap& map = maps->get(candidate.take_id, take, candidate.hand, side);
      synthesis_internal::CarriedJoints& joints =
          (*paired)[std::make_pair(candidate.take_id, static_cast<int>(candidate.hand))];
      if (joints.source.empty()) {
        joints = synthesis_internal::source_joints_for(result.motion.skeleton, result.rig.arm(side),
                                                       *take, candidate.hand, map, rest_correction);
      }
      setup.samplers[i].push_back(std::make_unique<Sampler>(*take, joints, map));
    }
  }
  return setup;
}

// One sampler per take and hand the hand's candidates come from (the whole take, for the anchor
// and the source speed of re-centring).
Result<std::vector<std::unique_ptr<Sampler>>> whole_take_samplers(
    const std::vector<QuerySegmentMatches>& matches, Side side, SourceCache* cache, HandMaps* maps,
    PairedJoints* paired) {
  std::vector<std::unique_ptr<Sampler>> whole_takes;
  std::set<std::pair<std::int64_t, int>> seen;
  for (const QuerySegmentMatches& segment : matches) {
    for (const FingerCandidate& candidate : segment.candidates) {
      if (!seen.insert({candidate.take_id, static_cast<int>(candidate.hand)}).second) continue;
      MOTIONDB_TRY(TakeContext * take, cache->get(candidate.take_id, kWhere));
      const HandMap& map = maps->get(candidate.take_id, take, candidate.hand, side);
      const synthesis_internal::CarriedJoints& joints =
          (*paired)[std::make_pair(candidate.take_id, static_cast<int>(candidate.hand))];
      whole_takes.push_back(std::make_unique<Sampler>(*take, joints, map));
    }
  }
  return whole_takes;
}

// One hand: samplers, path, track, channels.
Status synthesize_side(const Motion& query, const std::vector<QuerySegmentMatches>& matches,
                       Side side, const SynthesisOptions& options, SourceCache* cache,
                       HandMaps* maps, SynthesisResult* result) {
  const int s = static_cast<int>(side);
  PairedJoints paired;
  MOTIONDB_TRY(const HandSetup setup,
               hand_setup(matches, side, *result, cache, maps, &paired, options.rest_correction));
  MOTIONDB_TRY(const HandResult chosen, choose_for_hand(matches, setup, query.frame_time, options));
  result->report.chosen[s] = chosen.chosen;
  result->report.total_cost += chosen.cost;
  result->report.match_cost_scale[s] = chosen.match_scale;
  result->report.seam_cost_scale[s] = chosen.seam_scale;

  const bool recentres = synthesis_internal::recentres(options);
  Pose anchor;
  std::vector<std::unique_ptr<Sampler>> whole_takes;
  if (recentres) {
    MOTIONDB_TRY(whole_takes, whole_take_samplers(matches, side, cache, maps, &paired));
    anchor = synthesis_internal::source_mean_pose(whole_takes);
  }
  std::vector<Warp> warps = synthesis_internal::hand_warps(matches, setup, chosen.chosen,
                                                           query.frame_time, options, anchor);
  const auto track_at_gain = [&](double gain) {
    for (Warp& warp : warps) warp.gain = warp.fixed_gain ? 1.0 : gain;
    return synthesize_hand(matches, warps, query.num_frames(), query.frame_time,
                           options.blend_seconds);
  };
  double gain = options.motion_gain;
  if (recentres && options.match_speed > 0) {
    using synthesis_internal::mean_speed;
    const double wanted = options.match_speed * synthesis_internal::source_speed(whole_takes);
    const double still = mean_speed(track_at_gain(0), query.frame_time);
    const double moving = mean_speed(track_at_gain(1), query.frame_time);
    gain = moving > still ? std::clamp((wanted - still) / (moving - still), 0.25, 4.0) : 1.0;
  }
  if (recentres) result->report.motion_gain[s] = gain;
  const std::vector<Pose> track = track_at_gain(gain);
  std::vector<RotationWriter> writers;
  for (const Slot& slot : setup.slots) {
    writers.emplace_back(result->motion.skeleton.joints[slot.joint]);
  }
  for (int f = 0; f < query.num_frames(); ++f) {
    double* row = result->motion.channels.row(f).data();
    for (size_t k = 0; k < writers.size(); ++k) writers[k].write(track[f][k], row);
  }
  return {};
}

}  // namespace

Result<SynthesisResult> synthesize_fingers(
    const Motion& query, const HandRig& query_rig,
    const std::array<std::vector<QuerySegmentMatches>, 2>& matches,
    const std::function<Result<FingerSource>(std::int64_t take_id)>& sources,
    const SynthesisOptions& options) {
  MOTIONDB_TRY_STATUS(check_request(query, query_rig, matches, options));
  SourceCache cache(sources);
  MOTIONDB_TRY_STATUS(check_candidates(matches, &cache));
  HandMaps maps(query, query_rig);
  MOTIONDB_TRY(const auto plans, plan_attachments(query_rig, matches, &cache, &maps));
  SynthesisResult result;
  if (plans[0] || plans[1]) {
    MOTIONDB_TRY(synthesis_internal::AttachedSkeleton attached,
                 synthesis_internal::attach_fingers(query, query_rig, plans));
    result.motion = std::move(attached.motion);
    result.rig = std::move(attached.rig);
  } else {
    result.motion = query;
    result.rig = query_rig;
  }
  for (int s = 0; s < 2; ++s) result.report.attached[s] = plans[s].has_value();
  for (int s = 0; s < 2; ++s) {
    if (matches[s].empty()) continue;
    MOTIONDB_TRY_STATUS(
        synthesize_side(query, matches[s], static_cast<Side>(s), options, &cache, &maps, &result));
  }
  return result;
}

}  // namespace motiondb
