// The hand-motion features of one segment, in three families (doc/features.md, normative):
//  - paper69: Mousas & Anagnostopoulos 2017, Table 1: 23 base features of the wrist, elbow and
//    shoulder, root-relative, plus their 23 squares and 23 exponentials: 69 values;
//  - context (37): the other hand's 23 base features over the overlapping frames and 14 values of
//    where both wrists are and how far they travel;
//  - wrist_pose (27): the wrist's position relative to the shoulder and its root-relative
//    orientation at the segment's first, middle and last frame (Jörg et al. 2012, in a continuous
//    form).
//
// Scale: every length is divided by the arm length (HandTrack::arm_length), so features compare
// across skeletons of different size and unit. The exponential of feature f is exp(-f) with f
// clamped to [-30, 30]: bounded in (0, e^30] whatever the data, saturating for large f.
#ifndef MOTIONDB_FEATURES_H_
#define MOTIONDB_FEATURES_H_

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/motion.h"
#include "motiondb/segmentation.h"

namespace motiondb {

constexpr int kNumBaseFeatures = 23;
constexpr int kNumFeatures = 3 * kNumBaseFeatures;  // 69

using FeatureVector = Eigen::Matrix<double, kNumFeatures, 1>;

// The extra families, stored next to the 69: [context (37), wrist_pose (27)].
constexpr int kNumContextFeatures = 37;    // other hand's 23 base features + 14 context values
constexpr int kNumWristPoseFeatures = 27;  // 3 frames x (3 position + 6 orientation)
constexpr int kNumExtraFeatures = kNumContextFeatures + kNumWristPoseFeatures;  // 64
constexpr int kNumAllFeatures = kNumFeatures + kNumExtraFeatures;               // 133
// Per hand: the 7 context values of hand_context(); context = [other's 23, self 7, other 7].
constexpr int kNumHandContextValues = 7;

using BaseFeatureVector = Eigen::Matrix<double, kNumBaseFeatures, 1>;
using ExtraFeatureVector = Eigen::Matrix<double, kNumExtraFeatures, 1>;  // [context, wrist_pose]
using ContextFeatureVector = Eigen::Matrix<double, kNumContextFeatures, 1>;
using WristPoseFeatureVector = Eigen::Matrix<double, kNumWristPoseFeatures, 1>;
using HandContextVector = Eigen::Matrix<double, kNumHandContextValues, 1>;

struct FeatureDef {
  int index;               // 0-based; 0..68 the paper's f_{index+1}, 69..132 the extra families
  std::string name;        // "wrist_path_length", ..., "sq_...", "exp_...", "ctx_...", "pose_..."
  std::string unit;        // "arm", "rad", "arm/s", "1", ...
  std::string definition;  // one sentence
  std::string family;      // "paper69", "context" or "wrist_pose"
};

// All 133 definitions in order: 0..68 paper69, 69..105 context, 106..132 wrist_pose (the store's
// feature_def table is filled from this).
const std::vector<FeatureDef>& feature_defs();
// The 64 definitions of the extra families (feature_defs() from index kNumFeatures on), in
// ExtraFeatureVector order: extra_feature_defs()[i].index == kNumFeatures + i.
const std::vector<FeatureDef>& extra_feature_defs();

// Frame-wise derived signals of a whole track, computed once per take and hand, so that every
// segment reads derivatives computed with the take's neighbouring frames (central differences up
// to the segment ends; one-sided only at the ends of the take).
struct TrackDerivatives {
  std::vector<Eigen::Vector3d> velocity, acceleration;                  // wrist, arm/s, arm/s^2
  std::vector<Eigen::Vector3d> angular_velocity, angular_acceleration;  // wrist, rad/s, rad/s^2
  std::vector<double> curvature;                                        // 1/arm; 0 when slow
  std::vector<double> speed, acceleration_norm, angular_speed, angular_acceleration_norm;
  std::vector<double> height;  // wrist above shoulder, arm lengths
};
TrackDerivatives track_derivatives(const HandTrack& track);

// Features of frames [segment.first_frame, segment.last_frame] of the track. kInvalidInput if the
// segment lies outside the track.
Result<FeatureVector> compute_features(const HandTrack& track, const TrackDerivatives& derivatives,
                                       const Segment& segment);
// Convenience: computes the derivatives too (use the other overload for many segments).
Result<FeatureVector> compute_features(const HandTrack& track, const Segment& segment);

// The wrist-only description of Jörg et al. 2012, for the baseline: the wrist's position relative
// to the shoulder (arm lengths) and its root-relative orientation (unit quaternion w, x, y, z with
// w >= 0) at the segment's first, middle and last frame: 3 x (3 + 4) = 21 values.
constexpr int kNumJorgFeatures = 21;
Result<Eigen::VectorXd> jorg_features(const HandTrack& track, const Segment& segment);

// --- Extra families (doc/features.md, "Context features" and "Wrist pose features") ------------
//
// Every position is expressed in the root-relative frame of kinematics.h with its horizontal axes
// oriented per take: multiplied by `lateral_sign` (take_lateral_sign()) in x and z, a 180-degree
// turn about Y when the sign is -1, so that rigs facing either way agree. Lengths are in the
// track's own arm lengths. Non-finite values become 0.

// +1 if the right shoulder's mean root-relative x over the take is >= 0, else -1. Without a right
// track: +1 if the left shoulder's mean x is <= 0, else -1. Without either (or with no frames): +1.
double take_lateral_sign(const HandTrack* left, const HandTrack* right);

// The 7 context values of one hand over frames [first_frame, last_frame] of its track: wrist path
// length; mean wrist height, lateral and forward position relative to the shoulder; |p_last -
// p_first| of the wrist; range (max - min) of the wrist's height and of its lateral position
// relative to the shoulder. kInvalidInput if the frames lie outside the track.
Result<HandContextVector> hand_context(const HandTrack& track, int first_frame, int last_frame,
                                       double lateral_sign);

// The wrist pose at frames first, (first + last) / 2 and last: per frame the wrist's position
// relative to the shoulder (lateral, height, forward) and the first two columns of its
// root-relative rotation matrix (x0, y0, z0, x1, y1, z1), both in the oriented frame.
// kInvalidInput if the segment lies outside the track.
Result<WristPoseFeatureVector> wrist_pose_features(const HandTrack& track, const Segment& segment,
                                                   double lateral_sign);

// One segment of a take with its features, as the store keeps it.
struct DescribedSegment {
  Scheme scheme = Scheme::kFivePhase;
  Segment segment;
  FeatureVector features;
  ExtraFeatureVector extra = ExtraFeatureVector::Zero();  // [context, wrist_pose]
};

// The first 23 features (the base features) of the segments of `segments` with this scheme and
// hand that overlap frames [first_frame, last_frame], averaged with weights = their numbers of
// overlapping frames. Zeros if none overlaps.
BaseFeatureVector overlap_weighted_base_features(const std::vector<DescribedSegment>& segments,
                                                 Scheme scheme, Side hand, int first_frame,
                                                 int last_frame);

// The 37 context features of a segment of `track`: [other_base (23, see
// overlap_weighted_base_features), hand_context of track (7), hand_context of `other` over the
// same frames (7)]. `other` may be null (a rig with one arm): its 7 values are then zeros, and the
// caller passes zeros for other_base. kInvalidInput if the segment lies outside either track.
Result<ContextFeatureVector> context_features(const HandTrack& track, const HandTrack* other,
                                              const Segment& segment,
                                              const BaseFeatureVector& other_base,
                                              double lateral_sign);

// Both segmentations (five-phase and two-phase) of every hand the rig has an arm for, with the
// features of every segment (the 69 and the extra families): what import stores for a take. Hands
// in order left, right; within a hand and scheme, segments in frame order. Empty if the rig has no
// arm.
Result<std::vector<DescribedSegment>> describe_take(const Motion& motion, const HandRig& rig,
                                                    const SegmentationOptions& options);

// Below this wrist speed (arm lengths/s) curvature is not defined and counts as 0.
constexpr double kCurvatureMinSpeed = 0.05;
// Curvature is clamped to this (1/arm): a turn of radius 1% of the arm.
constexpr double kCurvatureMax = 100.0;

}  // namespace motiondb

#endif  // MOTIONDB_FEATURES_H_
