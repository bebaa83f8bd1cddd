// Splits each hand's motion into phases (Mousas & Anagnostopoulos 2017, Sect. 3.1): the wrist's
// distance from its rest position d(t) and its speed u(t) are smoothed, the take is cut at their
// local extrema, and each piece is labelled by how d and u change from its first to its last frame:
//   P1 d up, u up;  P2 d up, u down;  P3 d and u static;  P4 d down, u up;  P5 d down, u down.
// Also the two-phase split of Jörg et al. 2012 (motion vs hold by wrist speed), for the baseline.
//
// Units: d in arm lengths (shoulder-elbow + elbow-wrist at rest), u in arm lengths per second, so
// every threshold below means the same on any skeleton. Positions are root-relative (kinematics.h).
#ifndef MOTIONDB_SEGMENTATION_H_
#define MOTIONDB_SEGMENTATION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/kinematics.h"
#include "motiondb/motion.h"

namespace motiondb {

enum class Phase { kP1 = 1, kP2, kP3, kP4, kP5, kMotion, kHold };
constexpr int kNumPhases = 5;  // the five-phase scheme; kMotion/kHold belong to the two-phase one

// "P1".."P5", "motion", "hold".
const char* phase_name(Phase phase);
// Parses phase_name's output; kInvalidInput otherwise.
Result<Phase> parse_phase(std::string_view name);

enum class Scheme { kFivePhase, kTwoPhase };
const char* scheme_name(Scheme scheme);  // "five_phase", "two_phase"

// One arm's motion, root-relative, for segmentation and features. Index = frame.
struct HandTrack {
  Side side = Side::kRight;
  double frame_time = 1.0 / 30.0;
  double arm_length = 1.0;  // skeleton units: |shoulder-elbow| + |elbow-wrist| at rest
  std::vector<Eigen::Vector3d> shoulder, elbow, wrist;  // positions
  std::vector<Eigen::Quaterniond> shoulder_orientation, elbow_orientation, wrist_orientation;
  std::vector<Eigen::Quaterniond> shoulder_local, elbow_local, wrist_local;  // joint rotations

  int num_frames() const { return static_cast<int>(wrist.size()); }
};

// Extracts one side's track. kNotFound (naming the side) if the rig has no arm on that side.
Result<HandTrack> extract_hand_track(const Motion& motion, const PoseTrack& root_relative_poses,
                                     const HandRig& rig, Side side);

// Both arms of a take: one HandTrack per arm the rig has (index = Side), from the forward
// kinematics of the arms' joints alone, root-relative.
struct ArmTracks {
  std::array<std::optional<HandTrack>, 2> arms;
  double frame_time = 0;
  int num_frames = 0;

  const HandTrack* arm(Side side) const {
    const std::optional<HandTrack>& t = arms[static_cast<int>(side)];
    return t.has_value() ? &*t : nullptr;
  }
};
Result<ArmTracks> extract_arm_tracks(const Motion& motion, const HandRig& rig);

// What segmentation_audit (doc/schema.md) and Segment::rest_frames call a rest: at least this
// long with the smoothed wrist speed under SegmentationOptions::static_speed (issue 25).
constexpr double kAuditRestSeconds = 1.0;

// Every threshold of both segmentations. Defaults measured on ../shared/data (doc/segmentation.md).
struct SegmentationOptions {
  double smoothing_seconds = 0.05;    // Gaussian sigma applied to d and u
  double distance_prominence = 0.08;  // arm lengths: smaller swings of d are not extrema
  double speed_prominence = 0.3;      // arm lengths/s: smaller swings of u are not extrema
  double distance_tolerance = 0.02;   // |d_N - d_1| below this is "d static"
  double speed_tolerance = 0.05;      // |u_N - u_1| below this is "u static"
  double static_speed = 0.15;         // arm lengths/s: a "d static" piece slower than this is P3
  double min_segment_seconds = 0.2;   // no segment shorter than this (except a take shorter)
  double rest_height_fraction = 0.2;  // rest = median of the lowest this-fraction of wrist frames
  double hold_speed = 0.25;           // two-phase: below this speed the wrist holds
  // Rests are rests (issue 25). A run of frames whose smoothed speed stays under static_speed for
  // at least rest_seconds is a rest: it is cut off from the motion beside it as one P3 segment
  // (runs closer than min_segment_seconds to each other or to an end of the take are joined to
  // it). Any other piece with at least still_fraction of its frames under static_speed is P3 too.
  // 0 turns either rule off (the segmentation before issue 25).
  double rest_seconds = 1.0;
  double still_fraction = 0.9;
  // Capture glitches: the wrist positions of a burst of at most glitch_seconds whose frame-to-
  // frame speed exceeds glitch_speed (arm lengths/s, beyond what an arm does) are bridged
  // linearly before d and u are computed. 0 turns it off.
  double glitch_speed = 5.0;
  double glitch_seconds = 0.05;
  // Gesture instances (gesture_instance.h): a P3 segment within rest_distance of the rest position
  // at both ends (arm lengths) is a rest between gestures, one farther out a hold inside one; a
  // stretch between rests that never reaches gesture_reach from rest is a fidget, not a gesture.
  double rest_distance = 0.25;
  double gesture_reach = 0.15;

  // "smoothing_seconds=0.05;distance_prominence=0.03;..." — stored with every segment.
  std::string to_string() const;
  // Parses to_string()'s format (any subset of keys); kInvalidInput names the bad key.
  static Result<SegmentationOptions> parse(std::string_view text);
  // Ok if every setting lies in its range (doc/segmentation.md: from 0 to a bound far beyond any
  // capture's needs, e.g. smoothing_seconds <= 2); else kInvalidInput naming the setting.
  Status validate() const;
};

// A piece of one hand's motion: frames [first_frame, last_frame], inclusive.
struct Segment {
  Side hand = Side::kRight;
  Phase phase = Phase::kP3;
  int first_frame = 0;
  int last_frame = 0;
  double d_first = 0, d_last = 0, u_first = 0, u_last = 0;  // smoothed, arm lengths (/s)
  // Frames of this segment inside a rest (SegmentationOptions::rest_seconds): what the store's
  // segmentation_audit view counts when they lie in a moving phase.
  int rest_frames = 0;

  int num_frames() const { return last_frame - first_frame + 1; }
};

// The smoothed signals the segmentation works on (exposed for plots and tests).
struct WristSignals {
  std::vector<double> distance;                             // d(t), arm lengths
  std::vector<double> speed;                                // u(t), arm lengths / s
  Eigen::Vector3d rest_position = Eigen::Vector3d::Zero();  // root-relative, skeleton units
  int glitch_frames = 0;  // wrist positions bridged as capture glitches
};
WristSignals wrist_signals(const HandTrack& track, const SegmentationOptions& options);

// The wrist positions with capture glitches bridged: every burst of frame-to-frame steps faster
// than `max_speed` (skeleton units / s) that spans at most `max_frames` positions between two
// sound frames has those positions replaced by the straight line between the two (a burst at an
// end of the take holds the sound frame). A longer fast run is motion, kept as it is. Returns how
// many positions were replaced; max_speed <= 0 changes nothing.
int bridge_glitches(std::vector<Eigen::Vector3d>* positions, double frame_time, double max_speed,
                    int max_frames);

// Maximal runs [first, last] of frames with x[t] < threshold lasting at least `min_frames`, in
// order; runs closer than `min_gap` frames to each other are joined, and a run closer than
// `min_gap` to either end of x is extended to it.
struct FrameRun {
  int first = 0;
  int last = 0;
};
std::vector<FrameRun> runs_below(const std::vector<double>& x, double threshold, int min_frames,
                                 int min_gap);

// Cut frames at the alternating extrema of x whose swings are at least `prominence` (a zig-zag with
// hysteresis), in increasing order, excluding the first and last sample. Where an extremum is a
// plateau (neighbours within kPlateauFraction * prominence of it), both of its ends are returned,
// so a flat hold becomes its own piece.
std::vector<int> find_extrema(const std::vector<double>& x, double prominence);
constexpr double kPlateauFraction = 0.05;

// The phase of a piece from its end values, by the documented rule (doc/segmentation.md).
// still_fraction: the share of its frames with u under static_speed; at or above
// options.still_fraction the piece is P3 whatever d and u do between its ends.
Phase classify_phase(double d_first, double d_last, double u_first, double u_last,
                     double mean_speed, double still_fraction, const SegmentationOptions& options);

// Five-phase segmentation. The segments tile [0, track.num_frames()) in order: each rest (a run of
// at least rest_seconds under static_speed) is one P3 segment; the motion between rests is cut at
// the extrema of d and u. kInvalidInput if the track is empty, its frame time outside the physical
// range (motion.h) or an option out of range.
Result<std::vector<Segment>> segment_hand(const HandTrack& track,
                                          const SegmentationOptions& options);
// Jörg et al. 2012: motion (u >= hold_speed) vs hold, runs shorter than min_segment_seconds merged
// into their neighbours. Tiles the take like segment_hand.
Result<std::vector<Segment>> segment_two_phase(const HandTrack& track,
                                               const SegmentationOptions& options);

}  // namespace motiondb

#endif  // MOTIONDB_SEGMENTATION_H_
