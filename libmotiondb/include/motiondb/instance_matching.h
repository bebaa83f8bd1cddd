// Whole-gesture matching (issue 25): the per-phase indices propose, an alignment decides. Each
// gesture instance of the query (gesture_instance.h, found from its five-phase segments) collects
// the store instances that its segments' top-k matches belong to, weighted by rank; the most
// voted are aligned against it (gesture_alignment.h) and ranked by alignment cost. The best
// matches' alignment paths carry their fingers frame by frame (finger_plan.h), and a labelled
// store's take vote comes from them.
#ifndef MOTIONDB_INSTANCE_MATCHING_H_
#define MOTIONDB_INSTANCE_MATCHING_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/gesture_alignment.h"
#include "motiondb/gesture_instance.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"

namespace motiondb {

struct InstanceMatchOptions {
  bool enabled = true;
  int proposals = 8;  // store instances aligned per query instance, the most voted first
  int matches = 3;    // kept per query instance, best alignment first
  // In [0, 1): how far the proposals' votes (the learned segment metric's evidence) lower a
  // candidate's rank cost: rank by cost * (1 - vote_weight * votes / the proposals' total votes).
  // 0 ranks by alignment alone. 0.25 was chosen on bandai1's shots run (0: 56.9% of takes, 0.25:
  // 61.4%, 0.5: 61.1%, 0.75: 60.3%) and then measured on bandai2 (doc/evaluation.md).
  double vote_weight = 0.25;
  AlignmentOptions alignment;
};

// Ok if the options are in range (proposals and matches in 1..1000, matches <= proposals, the
// alignment's own checks); else kInvalidInput naming the option.
Status check_instance_match_options(const InstanceMatchOptions& options);

// One store instance aligned with a query instance.
struct InstanceMatch {
  int rank = 0;          // 1-based, by cost
  double cost = 0;       // the alignment's mean descriptor distance (align_instance)
  double rank_cost = 0;  // what the matches are ranked by: cost, lowered by votes (vote_weight)
  double votes = 0;      // the proposal weight: sum over the query segments' matches of 1 / rank
  std::int64_t instance_id = 0;
  std::int64_t take_id = 0;
  std::string take;
  std::optional<std::string> gesture;
  InstanceHands hands = InstanceHands::kRight;
  int first_frame = 0;  // the store instance's frames
  int last_frame = 0;
  // Per frame of the query instance, the store frame (fractional) the alignment pairs it with:
  // non-decreasing, within [first_frame, last_frame].
  std::vector<double> source_frames;
};

// One gesture instance of the query, with its matches (best first; empty when no proposal could
// be aligned, e.g. every proposed instance shorter than half of it).
struct QueryInstance {
  GestureInstance instance;
  std::vector<InstanceMatch> matches;
};

// Store takes as whole-gesture matching and synthesis read them, each loaded once: motion and rig,
// and on first use its arm tracks and instances. Not thread-safe: one per worker. Pointers stay
// valid until clear().
class TakeCache {
 public:
  TakeCache();
  ~TakeCache();
  TakeCache(TakeCache&&) noexcept;
  TakeCache& operator=(TakeCache&&) noexcept;

  Result<const StoredTake*> take(const Store& store, TakeId id);
  Result<const ArmTracks*> arm_tracks(const Store& store, TakeId id);
  Result<const std::vector<InstanceRecord>*> instances(const Store& store, TakeId id);
  std::size_t size() const;
  void clear();

 private:
  struct Entry;
  Entry& entry(TakeId id);
  std::map<TakeId, std::unique_ptr<Entry>> entries_;
};

// One query segment's ranked store segments, as instance matching reads them.
struct ProposalHit {
  Segment segment;  // the query segment
  int rank = 0;     // 1-based
  std::int64_t take_id = 0;
  Side hand = Side::kRight;
  int first_frame = 0;  // of the store segment
  int last_frame = 0;
};

// A store instance proposed for a query instance, with its weight.
struct InstanceProposal {
  const InstanceRecord* record = nullptr;  // owned by the TakeCache
  double votes = 0;
};

// The store instances that the hits of the query instance's segments (of its hands, overlapping
// its frames) belong to: each hit votes 1 / rank for the instance of its take that includes its
// hand and overlaps its frames most; the `wanted` most voted, ties by id.
Result<std::vector<InstanceProposal>> propose_instances(const Store& store,
                                                        const GestureInstance& instance,
                                                        const std::vector<ProposalHit>& hits,
                                                        int wanted, TakeCache* cache);

// The query instance aligned against each candidate (align_subsequence of their descriptors):
// its cost is the mean of the query aligned inside the store instance and the store instance
// inside the query (the first alone where the query is too short for the second), its
// source_frames follow the first. Candidates that cannot hold the query are left out; the `keep`
// lowest costs (ties: instance id), ranked from 1.
Result<std::vector<InstanceMatch>> align_instance(const Store& store, const ArmTracks& query,
                                                  const GestureInstance& instance,
                                                  const std::vector<InstanceProposal>& candidates,
                                                  const AlignmentOptions& alignment, int keep,
                                                  TakeCache* cache, double vote_weight = 0.0);

// The instances of the query (from its five-phase segments per hand) matched against the store:
// proposals from `hits`, alignments of the query's arm tracks against the proposed instances' takes
// (loaded through `cache`). Query instances in frame order.
Result<std::vector<QueryInstance>> match_instances(
    const Store& store, const ArmTracks& query, const std::array<std::vector<Segment>, 2>& segments,
    const std::vector<ProposalHit>& hits, const SegmentationOptions& segmentation,
    const InstanceMatchOptions& options, TakeCache* cache);

// The gesture of the query by its instances: each instance with a labelled best match votes for
// that gesture with its length in frames; the most frames win (ties: alphabetical). None when no
// instance has a labelled match.
std::optional<std::string> instance_gesture_vote(const std::vector<QueryInstance>& instances);

}  // namespace motiondb

#endif  // MOTIONDB_INSTANCE_MATCHING_H_
