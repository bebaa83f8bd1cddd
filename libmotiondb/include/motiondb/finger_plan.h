// From a query's matches to what finger synthesis plays (issue 25, item 4), per hand, in frame
// order, tiling the hand's segments:
//   - a query gesture instance whose best store match is confident enough (its alignment cost
//     over the store's calibration: InstanceCalibration) is one piece: its matches carried frame
//     by frame along their alignment paths (FingerCandidate::source_frames), leaning toward the
//     anchor (re-centring's mean pose) the less confident they are;
//   - a rest (is_rest_segment) is played from store rests at their own speed, chained: it is cut
//     into pieces no longer than its typical candidate, each filled by a candidate at least that
//     long, so that a 20-second rest never plays a half-second rest stretched 40 times;
//   - any other segment is time-warped from its own top k as before, cut into pieces where its
//     candidates would be stretched more than max_stretch.
// Synthesis (synthesis.h) then chooses one candidate per piece (Viterbi over match and seam
// costs) and cross-fades at every seam.
#ifndef MOTIONDB_FINGER_PLAN_H_
#define MOTIONDB_FINGER_PLAN_H_

#include <array>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/instance_matching.h"
#include "motiondb/motion.h"
#include "motiondb/query.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"
#include "motiondb/synthesis.h"

namespace motiondb {

struct FingerPlanOptions {
  bool whole_gestures = true;  // false: the per-segment plan alone (rests and stretch still apply)
  // Confidence of an instance match, r = its cost / the calibration's median cost: at most
  // confident_ratio, played as captured (anchor weight 0); up to usable_ratio, leaning linearly
  // toward the anchor up to lean_max; beyond, not used.
  // confident_ratio and lean_max were chosen on a dev session (doc/finger_evaluation.md, "Results,
  // issue 25"): the lowest error whose seams stay no rougher than the captured motion.
  double confident_ratio = 1.5;
  double usable_ratio = 2.0;
  double lean_max = 0.45;
  int instance_candidates = 3;  // matches offered per instance piece
  // An alignment path is smoothed by a Gaussian of this standard deviation before it is played
  // (its 15-per-second steps would otherwise change the source's speed in jumps); 0: as aligned.
  double path_smoothing_seconds = 0.1;
  double max_stretch = 2.0;  // no segment candidate is stretched more than this
};

// Ok if 0 < confident_ratio <= usable_ratio, lean_max in [0, 1], instance_candidates >= 1,
// path_smoothing_seconds in [0, 10] and max_stretch >= 1; else kInvalidInput naming the option.
Status check_finger_plan_options(const FingerPlanOptions& options);

// The pieces of both hands (index = Side) for synthesize_fingers. Frame rates of the source takes
// are read through `cache`. Segments without matches are left out (synthesis continues the piece
// before them), as are instances without a calibration.
Result<std::array<std::vector<QuerySegmentMatches>, 2>> plan_fingers(
    const Store& store, const QueryResult& result, double query_frame_time,
    const SegmentationOptions& segmentation, const InstanceCalibration& calibration,
    const FingerPlanOptions& options, TakeCache* cache);

}  // namespace motiondb

#endif  // MOTIONDB_FINGER_PLAN_H_
