// Private to libmotiondb: what finger synthesis's files share (synthesis.h, doc/synthesis.md).
// synthesis_align.cc carries rotations from a source hand to a query hand (HandMap);
// synthesis_attach.cc gives a finger-less query side the source's chains; synthesis_warp.cc
// samples a candidate through its time warp and re-centres it; synthesis_track.cc chooses the
// candidates (Viterbi), blends the chosen warps into a track and writes it as Euler channels;
// synthesis.cc checks the inputs and runs the pieces per hand.
#ifndef MOTIONDB_SRC_SYNTHESIS_INTERNAL_H_
#define MOTIONDB_SRC_SYNTHESIS_INTERNAL_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "motiondb/kinematics.h"
#include "motiondb/rest_correction.h"
#include "motiondb/synthesis.h"

namespace motiondb::synthesis_internal {

constexpr const char* kWhere = "synthesize_fingers";

inline Error invalid(const std::string& where, const std::string& what) {
  return Error(ErrorCode::kInvalidInput, where, what);
}

inline Side other(Side side) { return side == Side::kLeft ? Side::kRight : Side::kLeft; }

Status check_motion(const Motion& motion, const std::string& where);
Status check_rig(const HandRig& rig, const Skeleton& skeleton, const std::string& where);

// ---------------------------------------------------------------------------------------------
// Takes: the query and the sources (fetched once each).

// Mean root-relative orientation of `joint` over the fifth of the frames in which it is lowest:
// where the arm hangs at the side, the most alike posture of any two takes.
Eigen::Quaterniond mean_lowest_orientation(const Motion& motion, int joint);

// A take as the hand alignment needs it: motion, rig, rest pose and, computed on first use, the
// mean root-relative orientation of each wrist where it hangs lowest.
struct TakeContext {
  const Motion* motion = nullptr;
  const HandRig* rig = nullptr;
  PoseTrack rest;

  TakeContext(const Motion* m, const HandRig* r)
      : motion(m), rig(r), rest(rest_pose(m->skeleton)) {}

  const Eigen::Quaterniond& mean_wrist(Side side) {
    std::optional<Eigen::Quaterniond>& mean = mean_wrist_[static_cast<int>(side)];
    if (!mean) mean = mean_lowest_orientation(*motion, rig->arm(side).wrist);
    return *mean;
  }

 private:
  std::array<std::optional<Eigen::Quaterniond>, 2> mean_wrist_;
};

// The source takes by id, fetched through the callback once each and checked.
class SourceCache {
 public:
  explicit SourceCache(const std::function<Result<FingerSource>(std::int64_t)>& fetch)
      : fetch_(fetch) {}

  Result<TakeContext*> get(std::int64_t take_id, const std::string& where);

 private:
  const std::function<Result<FingerSource>(std::int64_t)>& fetch_;
  std::map<std::int64_t, std::unique_ptr<TakeContext>> takes_;
};

// ---------------------------------------------------------------------------------------------
// Carrying local finger rotations from a source hand to a query hand (synthesis_align.cc).

// Source wrist-local -> query wrist-local. A local rotation L of a source finger joint becomes
// align * mirror(L) * align^-1, where mirror(L) = M L M with M the reflection through the source's
// sagittal plane (only when the two hands are different sides). Offsets (rest vectors in world
// coordinates of the source) become `linear` * v in the query's.
struct HandMap {
  Eigen::Quaterniond align = Eigen::Quaterniond::Identity();
  bool mirror = false;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();  // mirror plane normal, source wrist-local
  Eigen::Matrix3d linear = Eigen::Matrix3d::Identity();
  double scale = 1.0;  // query forearm length / source forearm length (for attached offsets)

  Eigen::Quaterniond apply(const Eigen::Quaterniond& local) const {
    Eigen::Quaterniond q = local;
    if (mirror) {
      const Eigen::Vector3d v = local.vec();
      q.vec() = 2.0 * v.dot(normal) * normal - v;  // M R M for a reflection M = I - 2 n n^T
    }
    return align * q * align.conjugate();
  }

  // T: a vector in the source wrist frame, in the query wrist frame (align times the reflection M
  // when mirrored), so that apply(L) = T L T^-1 (rest_correction.h).
  Eigen::Matrix3d vectors() const {
    Eigen::Matrix3d reflection = Eigen::Matrix3d::Identity();
    if (mirror) reflection -= 2.0 * normal * normal.transpose();
    return align.toRotationMatrix() * reflection;
  }
};

// The alignment of doc/synthesis.md from the source's `source_side` to the query's `query_side`.
HandMap make_hand_map(TakeContext* source, Side source_side, TakeContext* query, Side query_side);

// One alignment per (take, source side, query side), made on first use against the query's own
// arms (attaching fingers leaves them as they are).
class HandMaps {
 public:
  HandMaps(const Motion& query, const HandRig& query_rig) : query_(&query, &query_rig) {}

  const HandMap& get(std::int64_t take_id, TakeContext* take, Side source_side, Side query_side);

 private:
  TakeContext query_;
  std::map<std::tuple<std::int64_t, int, int>, std::unique_ptr<HandMap>> maps_;
};

// ---------------------------------------------------------------------------------------------
// Attaching finger chains to a query side that has none (synthesis_attach.cc).

struct AttachPlan {
  const TakeContext* source = nullptr;
  Side source_side = Side::kRight;
  const HandMap* map = nullptr;
};

struct AttachedSkeleton {
  Motion motion;
  HandRig rig;
};

// The query skeleton with, under each planned wrist, the source's chains instead of the wrist's
// End Sites, rebuilt depth-first; body channel columns copied bit for bit, new ones zero.
Result<AttachedSkeleton> attach_fingers(const Motion& query, const HandRig& query_rig,
                                        const std::array<std::optional<AttachPlan>, 2>& plans);

// ---------------------------------------------------------------------------------------------
// Sampling a candidate's finger rotations, in the query's terms (synthesis_warp.cc).

// One query finger joint: output joint index and its place in the rig.
struct Slot {
  int joint = -1;
  int finger = 0;
  int position = 0;
};

std::vector<Slot> hand_slots(const HandRig& rig, Side side);

using Pose = std::vector<Eigen::Quaterniond>;  // one local rotation per slot

// Per query finger joint of one arm: its source joint and rest-pose correction.
struct CarriedJoints {
  std::vector<int> source;
  std::vector<RestCorrection> rest;  // empty: no correction

  // Query joint k's local rotation for its source joint's `local`: carried by `map`, then
  // corrected for the rest poses.
  Eigen::Quaterniond carry(size_t k, const HandMap& map, const Eigen::Quaterniond& local) const {
    return rest.empty() ? map.apply(local) : rest[k].apply(map.apply(local));
  }
};

class Sampler {
 public:
  // joints: per slot, the source joint paired with it (finger_retarget.h), or -1, and its rest-pose
  // correction (rest_correction.h).
  Sampler(const TakeContext& source, CarriedJoints joints, const HandMap& map)
      : motion_(source.motion), map_(map), joints_(std::move(joints)) {}

  int num_frames() const { return motion_->num_frames(); }
  double frame_time() const { return motion_->frame_time; }

  // Rotations at fractional source frame u (clamped to the take): slerp between frames floor(u)
  // and floor(u) + 1, then carried to the query hand. A slot with no source joint is at rest.
  void sample(double u, Pose* pose) const {
    const int last = motion_->num_frames() - 1;
    u = std::clamp(u, 0.0, static_cast<double>(last));
    const int a = std::min(static_cast<int>(std::floor(u)), last);
    const double alpha = a < last ? u - a : 0.0;
    const double* row_a = motion_->channels.row(a).data();
    const double* row_b = alpha > 0 ? motion_->channels.row(a + 1).data() : row_a;
    pose->resize(joints_.source.size());
    for (size_t k = 0; k < joints_.source.size(); ++k) {
      const int j = joints_.source[k];
      if (j < 0) {
        (*pose)[k] = Eigen::Quaterniond::Identity();
        continue;
      }
      const Joint& joint = motion_->skeleton.joints[j];
      Eigen::Quaterniond q = joint_rotation(joint, row_a);
      if (alpha > 0) q = slerp_shortest(q, joint_rotation(joint, row_b), alpha);
      (*pose)[k] = joints_.carry(k, map_, q);
    }
  }

 private:
  const Motion* motion_;
  const HandMap& map_;
  CarriedJoints joints_;
};

// The source joint of every query finger joint of `query_arm` (-1: none, stays at rest), by
// finger and phalanx (finger_retarget.h), and, with `rest_correction`, each one's correction for
// the two rigs' rest poses under `map` (rest_corrections; left empty when every one is the
// identity, as for two skeletons of the same rest geometry).
CarriedJoints source_joints_for(const Skeleton& query, const ArmRig& query_arm,
                                const TakeContext& source, Side source_side, const HandMap& map,
                                bool rest_correction);

// Linear time warp of one chosen candidate onto its query segment: query frame j reads source
// frame u(j) = u0 + slope * (j - anchor). The segment's first and last frames map onto the
// candidate's, i.e. normalized time is preserved whatever the two frame rates; outside the
// segment the same line continues (used by blends and gaps).
struct Warp {
  const Sampler* sampler = nullptr;
  double u0 = 0;
  double slope = 0;
  int anchor = 0;
  // Set: the source frame of each query frame from `anchor` on (FingerCandidate::source_frames);
  // before and after them the source goes on at `slope` (its own speed). Owned by the candidate.
  const std::vector<double>* frames = nullptr;
  // Re-centring (SynthesisOptions::anchor_weight ...): per slot, out = target * pow(P * mean^-1,
  // gain); empty: none.
  Pose target, mean_inverse;
  double gain = 1;
  bool fixed_gain = false;  // FingerCandidate::as_captured: gain stays 1

  double source_frame(double j) const {
    if (frames == nullptr || frames->empty()) return u0 + slope * (j - anchor);
    const double x = j - anchor;
    const double last = static_cast<double>(frames->size() - 1);
    if (x <= 0) return frames->front() + slope * x;
    if (x >= last) return frames->back() + slope * (x - last);
    const auto a = static_cast<size_t>(x);
    const double t = x - static_cast<double>(a);
    return (*frames)[a] + t * ((*frames)[a + 1] - (*frames)[a]);
  }

  void sample(int j, Pose* pose) const {
    sampler->sample(source_frame(j), pose);
    if (target.empty()) return;
    for (size_t k = 0; k < pose->size(); ++k) {
      (*pose)[k] = target[k] * rotation_power((*pose)[k] * mean_inverse[k], gain);
    }
  }

  static Eigen::Quaterniond rotation_power(Eigen::Quaterniond q, double gain) {
    if (gain == 1) return q;
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const double s = q.vec().norm();
    if (s < 1e-12) return Eigen::Quaterniond::Identity();
    const double half = gain * std::atan2(s, q.w());
    Eigen::Quaterniond out;
    out.w() = std::cos(half);
    out.vec() = q.vec() * (std::sin(half) / s);
    return out;
  }
};

Warp make_warp(const Sampler& sampler, const Segment& segment, const FingerCandidate& candidate,
               double query_frame_time, double time_warp);

// Whether the options ask for re-centring (SynthesisOptions, "Re-centring").
bool recentres(const SynthesisOptions& options);

// Mean over (step, slot) of the rotation between consecutive poses, per second.
double mean_speed(const std::vector<Pose>& track, double frame_time);

// The mean finger speed of the source takes (at most 2,000 steps each), weighted by frames.
double source_speed(const std::vector<std::unique_ptr<Sampler>>& samplers);

// The anchor of re-centring: the mean pose, carried to the query hand, over the frames (at most
// 2,000 evenly spaced per take) of every take and hand the candidates come from, each take
// weighted by its frame count. With one source take this is that take's mean finger pose.
Pose source_mean_pose(const std::vector<std::unique_ptr<Sampler>>& samplers);

struct HandSetup {
  std::vector<Slot> slots;
  // [segment][candidate]
  std::vector<std::vector<std::unique_ptr<Sampler>>> samplers;
};

// The chosen candidate's warp per segment, re-centred when the options ask for it.
std::vector<Warp> hand_warps(const std::vector<QuerySegmentMatches>& matches,
                             const HandSetup& setup, const std::vector<int>& chosen,
                             double frame_time, const SynthesisOptions& options,
                             const Pose& anchor);

// ---------------------------------------------------------------------------------------------
// One hand's path and track, and its Euler channels (synthesis_track.cc).

// The median; 0 for no values.
double median(std::vector<double> values);

struct HandResult {
  std::vector<int> chosen;
  double cost = 0;
  double match_scale = 1;
  double seam_scale = 1;
};

// The Viterbi choice of one candidate per segment, costs normalized by their medians when the
// options ask for it.
Result<HandResult> choose_for_hand(const std::vector<QuerySegmentMatches>& matches,
                                   const HandSetup& setup, double query_frame_time,
                                   const SynthesisOptions& options);

// The hand's local rotations for every query frame ([frame][slot]). Frame j belongs to the
// segment containing it; frames in a gap, to the segment before; frames before the first segment,
// to the first. Around each seam (centred between the last frame of one owner and the first of
// the next) the two warps are cross-faded with a smoothstep weight over the blend window.
std::vector<Pose> synthesize_hand(const std::vector<QuerySegmentMatches>& matches,
                                  const std::vector<Warp>& warps, int num_frames, double frame_time,
                                  double blend_seconds);

// Where one joint's rotation channels live and how to fill them.
class RotationWriter {
 public:
  explicit RotationWriter(const Joint& joint);

  // Writes the channels of `local` (the joint's local rotation, axis pre-rotation included) into
  // row. Three channels: exact. Fewer: the rotation is projected (two: the third angle of the
  // completed order is dropped; one: the twist about that axis).
  void write(const Eigen::Quaterniond& local, double* row);

 private:
  Eigen::Quaterniond axis_;
  std::vector<int> columns_;
  std::vector<int> axes_;
  Eigen::Vector3d previous_ = Eigen::Vector3d::Zero();
};

}  // namespace motiondb::synthesis_internal

#endif  // MOTIONDB_SRC_SYNTHESIS_INTERNAL_H_
