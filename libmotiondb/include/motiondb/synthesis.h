// Finger motion for body-only motion, from ranked matches (Mousas & Anagnostopoulos 2017 Sect. 5,
// motion-graph style; transition cost as Jörg et al. 2012): per hand, choose one candidate per
// query segment by dynamic programming over the top-k (match cost + transition cost = finger-pose
// difference at the seam), time-warp each chosen finger segment to its query segment's length
// (quaternion slerp), blend across the seams over a short window, and write the query's body
// motion plus finger channels. If the query skeleton has no fingers, the matched store skeleton's
// finger chains are attached under the query's wrists, offsets scaled by the ratio of the two
// skeletons' forearm lengths. Algorithm, costs and numbers: doc/synthesis.md.
#ifndef MOTIONDB_SYNTHESIS_H_
#define MOTIONDB_SYNTHESIS_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/motion.h"
#include "motiondb/segmentation.h"

namespace motiondb {

// One candidate finger segment for a query segment.
struct FingerCandidate {
  std::int64_t take_id = 0;  // store take the fingers come from
  Side hand = Side::kRight;  // which hand of that take
  int first_frame = 0;       // inclusive, in the source take
  int last_frame = 0;
  double distance = 0;  // match cost (learned distance), >= 0
  // Empty: the candidate is time-warped onto its query segment (SynthesisOptions::time_warp).
  // Otherwise one source frame (fractional, in the source take) per frame of the query segment,
  // e.g. an alignment path (InstanceMatch::source_frames): played frame by frame; before and after
  // the segment (blends) the source continues at its own speed.
  std::vector<double> source_frames;
  // Set: this candidate's SynthesisOptions::anchor_weight (how far re-centring leans on the
  // anchor), e.g. from the confidence of its match.
  std::optional<double> anchor_weight;
  // true: played at its captured amplitude: re-centring's motion gain (motion_gain, match_speed)
  // is not applied to it, e.g. a whole gesture carried along its alignment, which keeps its own
  // pace.
  bool as_captured = false;
};

// One query segment (of one hand) with its ranked candidates (best first, at least one).
struct QuerySegmentMatches {
  Segment segment;  // in the query's frames; hand = the query hand
  std::vector<FingerCandidate> candidates;
};

// A source take as synthesis needs it: its motion and rig (from Store::load_take).
struct FingerSource {
  const Motion* motion = nullptr;
  const HandRig* rig = nullptr;
};

// A default SynthesisOptions is the recommended synthesis, what `motiondb query --synthesize` and
// FingerFiller use: re-centring with anchor_weight 0.6 and match_speed 1.0, chosen on the shared
// ZEGGS 70/30 split as the lowest finger error among the settings with liveliness 0.8-1.25 and
// seams no rougher than captured (doc/finger_evaluation.md, "Re-centring"). Match costs are divided
// by their median over all candidates and seam costs by theirs, so that the two terms are
// comparable whatever the metric's scale.
struct SynthesisOptions {
  double transition_weight = 1.0;  // weight of the seam cost against the match cost
  // > 0: finger-space voting. Each candidate's match cost also gets consensus_weight times its
  // mean pose distance to the other candidates of its segment (at the segment's first and last
  // frames), normalized by the median of those: a retrieval whose fingers agree with the others'
  // is preferred. 0 (default): off.
  double consensus_weight = 0.0;
  // Total width of the cross-fade window centred on each seam (clamped to half of each adjacent
  // segment); below one frame the seam is a hard cut. 0.2 s: on the ZEGGS 70/30 split the
  // largest seam step fell from 33.0 to 23.8 degrees (captured: 26.1) with 0.1 s -> 0.2 s, at a
  // liveliness of 0.83 instead of 0.87 (doc/finger_evaluation.md).
  double blend_seconds = 0.2;
  // How strongly a candidate is time-warped onto its query segment, in [0, 1]: 1 stretches it so
  // that its first and last frames meet the segment's (normalized time, the paper's time warp);
  // 0 plays it at its own speed from its first frame on (running past its end, or stopping short,
  // in the source take); in between, the playback speed is interpolated linearly.
  double time_warp = 1.0;
  // Confidence-aware pose (issue 13; doc/synthesis.md, "Re-centring"). Each chosen candidate keeps
  // its motion about its own mean pose M over the segment, scaled by motion_gain, around a
  // target pose T:  out(j) = T * pow(P(j) * M^-1, motion_gain)  (per finger joint; P the warped
  // candidate). T = slerp(C, A, beta): C is the weighted mean pose of the chosen candidate and the
  // best-ranked others, `pose_average` in all (weights 1 / (0.1 + d / median d)); A, the anchor,
  // is the mean finger pose over every frame of the takes (and hands) the candidates come from,
  // carried to the query hand (with one store take, the store's mean pose); beta =
  // clamp(anchor_weight + anchor_confidence * (d / median d - 1), 0, 1) with d the chosen
  // candidate's match distance: a poor match leans on the anchor. (0, 0, 1, 1) and match_speed 0
  // play each candidate as it is (without_recentring).
  double anchor_weight = 0.6;
  double anchor_confidence = 0.0;
  int pose_average = 1;
  double motion_gain = 1.0;
  // > 0: motion_gain is chosen per hand instead (in [0.25, 4]) so that the output's mean finger
  // speed is `match_speed` times the mean finger speed of the takes the candidates come from (the
  // performer's own pace; seams and re-centring slow a retrieval down). The output's speed is
  // measured at gains 0 and 1 and taken as linear in between.
  double match_speed = 1.0;
  // Rest-pose-aware retargeting (doc/synthesis.md, "Rest-pose correction"): when source and
  // query skeletons differ, each carried local rotation is also corrected for where the two rigs'
  // finger bones point at rest (rest_corrections in rest_correction.h). false carries local
  // rotations through the wrist alignment alone, as before that correction (for comparisons).
  bool rest_correction = true;

  // Ok if every option is in its range (the comments above); else kInvalidInput naming the
  // option and its value. synthesize_fingers checks this first; callers that train before they
  // synthesize (the finger protocol) check it before they start.
  Status validate() const;
  // Every option as key=value, joined by ';', numbers in their shortest form:
  // "transition_weight=1;consensus_weight=0;...;rest_correction=1" (the keys are the names above).
  std::string to_string() const;
  // Changes the options `settings` names ("key=value" items separated by ';', to_string's keys;
  // rest_correction 0 or 1), then validate(); kInvalidInput naming the item that is unknown or
  // does not parse, or the option out of range. Unchanged on failure.
  Status set(std::string_view settings);
};

// `options` without re-centring: each chosen candidate played as it is (anchor_weight and
// anchor_confidence 0, pose_average 1, motion_gain 1, match_speed 0), the synthesis before issue
// 13; for comparisons, and for tests of the warp, the seams and the retargeting alone.
SynthesisOptions without_recentring(SynthesisOptions options = {});

struct SynthesisReport {
  // Per hand (index = Side), the chosen candidate index per query segment.
  std::array<std::vector<int>, 2> chosen;
  // Sum over both hands of the chosen paths' costs (normalized match costs, with the consensus
  // term when consensus_weight > 0, + transition_weight * normalized seam costs).
  double total_cost = 0;
  // Per hand: the divisors applied to match and seam costs (1 when the median is zero), and
  // whether finger chains were attached to the query skeleton.
  std::array<double, 2> match_cost_scale{1.0, 1.0};
  std::array<double, 2> seam_cost_scale{1.0, 1.0};
  std::array<bool, 2> attached{false, false};
  // Per hand: the motion gain applied (SynthesisOptions::motion_gain, or the one match_speed
  // chose).
  std::array<double, 2> motion_gain{1.0, 1.0};
};

struct SynthesisResult {
  Motion motion;  // the query's body motion (unchanged channels) plus finger channels
  HandRig rig;    // rig of `motion` (finger chains included)
  SynthesisReport report;
};

// matches: per hand (index = Side), the query segments of that hand in frame order (segment.hand
// = that side; each segment after the previous one; normally they tile the query's frames, a gap
// continues the previous segment's source motion); a hand with no entries keeps its fingers as
// they are (or at rest if attached). sources(take_id) returns the stored take a candidate refers
// to (kNotFound if unknown); its pointers must stay valid for the duration of the call.
//
// Finger joints are paired between source and query through the rigs (finger and phalanx:
// retarget_finger_joints in finger_retarget.h), never by name; local rotations are carried over
// through the rest-geometry alignment of the two hands (doc/synthesis.md), mirrored when the
// candidate's hand is the other side, and corrected for the two rigs' rest finger bones
// (SynthesisOptions::rest_correction). A query finger joint with no counterpart in the source
// stays at rest. If the query has no finger joints
// on a side, the chains of the first candidate's take (of that side's first segment, else of the
// other side's) are attached under the query's wrist, replacing its End Site. Body channels are
// copied bit for bit. Fails with kInvalidInput (naming hand, segment and candidate) on bad
// segments, candidates, options or rigs; passes on the error of `sources`.
Result<SynthesisResult> synthesize_fingers(
    const Motion& query, const HandRig& query_rig,
    const std::array<std::vector<QuerySegmentMatches>, 2>& matches,
    const std::function<Result<FingerSource>(std::int64_t take_id)>& sources,
    const SynthesisOptions& options);

// The finger rotations single candidates give a query segment, as synthesize_fingers carries them
// (time warp, rest-geometry alignment, mirroring across hands), without seams or re-centring:
// for bounds (the finger protocol's oracle rows) and finger-space supervision. Takes and hand
// alignments are cached across calls; `sources` as for synthesize_fingers and must outlive the
// object.
class CandidateRotations {
 public:
  CandidateRotations(const Motion& query, const HandRig& query_rig,
                     std::function<Result<FingerSource>(std::int64_t take_id)> sources,
                     double time_warp = 1.0, bool rest_correction = true);
  ~CandidateRotations();
  CandidateRotations(const CandidateRotations&) = delete;
  CandidateRotations& operator=(const CandidateRotations&) = delete;

  // [frame - segment.first_frame][slot] for the segment's frames, slots finger by finger from the
  // hand outwards (the layout of finger_rotations). kInvalidInput if the query hand has no finger
  // joints, the segment lies outside the query or the candidate outside its take; the error of
  // `sources` is passed on.
  Result<std::vector<std::vector<Eigen::Quaterniond>>> rotations(const Segment& segment,
                                                                 const FingerCandidate& candidate);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The building blocks, exposed for tests and for callers with their own costs.

// Viterbi over a chain of candidate sets: one index c_i per step minimizing
//   sum_i match_costs[i][c_i] + transition_weight * sum_i seam_costs[i](c_i, c_{i+1}),
// where seam_costs[i] is match_costs[i].size() x match_costs[i + 1].size(). Ties go to the lower
// candidate index (at each step's predecessor and at the end), so the result is deterministic.
// kInvalidInput on empty steps, mismatched sizes or non-finite values; no steps give an empty path.
struct CandidatePath {
  std::vector<int> chosen;
  double total_cost = 0;
};
Result<CandidatePath> choose_candidates(const std::vector<std::vector<double>>& match_costs,
                                        const std::vector<Eigen::MatrixXd>& seam_costs,
                                        double transition_weight);

// Spherical linear interpolation along the shorter arc: a at t = 0, b at t = 1 (b's sign is flipped
// when a.b < 0). Inputs unit quaternions; t in [0, 1]. Exact for rotations about one axis.
Eigen::Quaterniond slerp_shortest(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b,
                                  double t);

}  // namespace motiondb

#endif  // MOTIONDB_SYNTHESIS_H_
