// What the fingers do in a segment, as a vector: for stores without gesture labels, the metric
// learns from finger motion itself (beyond the paper): a triplet (r, f, g) says that segment f's
// finger motion is nearer to r's than g's is, within one phase, so that the metric learns which arm
// features predict finger motion. Also the finger-error measures of the evaluation.
#ifndef MOTIONDB_FINGER_MOTION_H_
#define MOTIONDB_FINGER_MOTION_H_

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/finger_retarget.h"
#include "motiondb/hand_rig.h"
#include "motiondb/metric.h"
#include "motiondb/motion.h"

namespace motiondb {

// The hand's finger joints' local rotations, as rotation vectors (axis * angle, radians), at
// `samples` evenly spaced times of frames [first, last] (time-normalized): samples * 3 * joints
// values. With a `layout`, the values of each sample follow the layout's slots instead of the
// rig's joints: a slot the rig lacks is at rest (zero), a joint whose slot is not in the layout is
// left out, so that descriptors of different rigs compare by finger and phalanx (the pairing
// synthesis uses). kNotFound if the rig has no finger joints on that side.
Result<Eigen::VectorXd> finger_descriptor(const Motion& motion, const HandRig& rig, Side side,
                                          int first_frame, int last_frame, int samples = 5,
                                          const std::vector<FingerSlot>* layout = nullptr);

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

// Target-neighbour triplets for the finger objective (issue 13): for every reference r with a
// finger descriptor (a row of `finger` with a finite first value), f runs over the `targets` rows
// nearest to r in finger space (Euclidean distance between descriptors) and g over the rows that
// the arm space ranks above f although their fingers are farther from r's than f's: among the
// `impostors` rows nearest to r in `space` (squared Euclidean), those nearer to r than f is and
// farther in finger space. Candidates share r's partition and come from other groups than r's
// (groups: e.g. ten-second blocks of a take, so that a reference does not learn from its own
// neighbourhood). Rows whose first finger value is NaN take part in none. Ordered by (r, f, g);
// deterministic (max_references samples with options.seed). kInvalidInput for size mismatches
// or targets/impostors < 1.
Result<std::vector<Triplet>> finger_neighbour_triplets(const Eigen::MatrixXd& space,
                                                       const Eigen::MatrixXd& finger,
                                                       const std::vector<int>& groups,
                                                       const std::vector<int>& partitions,
                                                       const NeighbourTripletOptions& options);

// Mean over the rows of `test` with a finger descriptor of the finger distance to their nearest
// row of `train` in the space of `rows` scaled by sqrt(weights) (same partition when
// `within_partitions`; candidates with descriptors only): the retrieval's finger error, lower is
// better. Returns the sum and the number of rows scored.
std::pair<double, std::int64_t> nearest_finger_loss(
    const Eigen::MatrixXd& rows, const Eigen::MatrixXd& finger, const std::vector<int>& partitions,
    const std::vector<int>& train, const std::vector<int>& test, const Eigen::VectorXd& weights,
    bool within_partitions);

}  // namespace motiondb

#endif  // MOTIONDB_FINGER_MOTION_H_
