// The hand-motion features of one segment (Mousas & Anagnostopoulos 2017, Table 1): 23 base
// features of the wrist, elbow and shoulder, root-relative, plus their 23 squares and 23
// exponentials: 69 values. Definitions and units: doc/features.md (normative).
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

struct FeatureDef {
  int index;               // 0-based; the paper's f_{index+1}
  std::string name;        // "wrist_path_length", ..., "sq_wrist_path_length", "exp_..."
  std::string unit;        // "arm", "rad", "arm/s", ...
  std::string definition;  // one sentence
};

// The 69 definitions in order (the store's feature_def table is filled from this).
const std::vector<FeatureDef>& feature_defs();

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

// One segment of a take with its features, as the store keeps it.
struct DescribedSegment {
  Scheme scheme = Scheme::kFivePhase;
  Segment segment;
  FeatureVector features;
};

// Both segmentations (five-phase and two-phase) of every hand the rig has an arm for, with the
// features of every segment: what import stores for a take. Hands in order left, right; within a
// hand and scheme, segments in frame order. Empty if the rig has no arm.
Result<std::vector<DescribedSegment>> describe_take(const Motion& motion, const HandRig& rig,
                                                    const SegmentationOptions& options);

// Below this wrist speed (arm lengths/s) curvature is not defined and counts as 0.
constexpr double kCurvatureMinSpeed = 0.05;
// Curvature is clamped to this (1/arm): a turn of radius 1% of the arm.
constexpr double kCurvatureMax = 100.0;

}  // namespace motiondb

#endif  // MOTIONDB_FEATURES_H_
