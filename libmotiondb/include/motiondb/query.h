// New body motion against a store: segments the query's hands (with the store's own segmentation
// settings), computes the 69 features, applies the stored model, and searches the index of each
// segment's phase for the top-k finger segments. Ranked by (distance, segment id).
#ifndef MOTIONDB_QUERY_H_
#define MOTIONDB_QUERY_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/hand_rig.h"
#include "motiondb/indexing.h"
#include "motiondb/motion.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"
#include "motiondb/synthesis.h"

namespace motiondb {

struct QueryOptions {
  int k = 5;
  std::optional<Side> hand;  // none: both hands the query rig has
  // true: rank every point of the phase's index by brute force (what an exact scan returns),
  // whatever the index's algorithm.
  bool exact = false;
  // Which store segments may match a query segment of one hand: kModel follows the model
  // (ModelSpec::same_hand: same hand only when its metric learned same-hand comparisons), kSame
  // and kAny force it.
  enum class HandMatch { kModel, kSame, kAny };
  HandMatch hand_match = HandMatch::kModel;
};

struct QueryMatch {
  int rank = 0;  // 1-based
  double distance = 0;
  std::int64_t segment_id = 0;
  std::int64_t take_id = 0;
  std::string take;
  std::optional<std::string> gesture;
  Phase phase = Phase::kP1;
  Side hand = Side::kRight;
  int first_frame = 0;
  int last_frame = 0;
};

struct QuerySegment {
  Segment segment;  // in the query's frames
  std::vector<QueryMatch> matches;
  // Why there are no matches (e.g. the model has no index for this phase); empty otherwise.
  std::string note;
};

struct QueryResult {
  std::vector<QuerySegment> segments;  // left hand first, then right, each in frame order
  // The gesture most of the segments' best matches carry (ties: alphabetical); none if unlabelled.
  std::optional<std::string> gesture_vote;
  std::string segmentation_settings;
};

Result<QueryResult> query_motion(const Store& store, const LoadedIndices& indices,
                                 const Motion& query, const HandRig& rig,
                                 const QueryOptions& options);

// The matches of a query as synthesize_fingers() takes them: per query hand (index = Side), every
// segment that has matches, with its matches as candidates in rank order.
std::array<std::vector<QuerySegmentMatches>, 2> finger_candidates(const QueryResult& result);

// Brute-force top-k over an index's points, ranked by (distance, segment id): the reference an
// exact search must equal.
std::vector<Neighbour> brute_force_search(const PhaseIndex& index,
                                          const Eigen::Ref<const Eigen::RowVectorXf>& query, int k);

}  // namespace motiondb

#endif  // MOTIONDB_QUERY_H_
