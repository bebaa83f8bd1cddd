// What the fingers do in a segment, as a vector: for stores without gesture labels, the metric
// learns from finger motion itself (beyond the paper): a triplet (r, f, g) says that segment f's
// finger motion is nearer to r's than g's is, within one phase, so that the metric learns which arm
// features predict finger motion. Also the finger-error measures of the evaluation.
#ifndef MOTIONDB_FINGER_MOTION_H_
#define MOTIONDB_FINGER_MOTION_H_

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/metric.h"
#include "motiondb/motion.h"

namespace motiondb {

// The hand's finger joints' local rotations, as rotation vectors (axis * angle, radians), at
// `samples` evenly spaced times of frames [first, last] (time-normalized): samples * 3 * joints
// values. kNotFound if the rig has no finger joints on that side.
Result<Eigen::VectorXd> finger_descriptor(const Motion& motion, const HandRig& rig, Side side,
                                          int first_frame, int last_frame, int samples = 5);

struct FingerTripletOptions {
  int candidates_per_reference = 40;  // random other segments of the phase looked at per r
  // f is drawn from the nearest `near_fraction` of the candidates by finger distance, g from the
  // farthest `far_fraction`: clear comparisons only.
  double near_fraction = 0.2;
  double far_fraction = 0.5;
  int triplets_per_reference = 20;
  std::uint64_t seed = 1;
};

// Triplets over rows of `descriptors` (one per segment of one phase), by the rule above;
// deterministic for a seed. Rows with an empty descriptor take part in none.
std::vector<Triplet> finger_triplets(const std::vector<Eigen::VectorXd>& descriptors,
                                     const FingerTripletOptions& options);

}  // namespace motiondb

#endif  // MOTIONDB_FINGER_MOTION_H_
