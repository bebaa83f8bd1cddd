#include "motiondb/instance_matching.h"

#include <algorithm>
#include <utility>

namespace motiondb {

Status check_instance_match_options(const InstanceMatchOptions& options) {
  const auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "instance matching", what);
  };
  if (options.proposals < 1 || options.proposals > 1000) {
    return bad("proposals must lie in 1..1000, got " + std::to_string(options.proposals));
  }
  if (!(options.vote_weight >= 0 && options.vote_weight < 1)) {
    return bad("vote_weight must lie in [0, 1), got " + number_text(options.vote_weight));
  }
  if (options.matches < 1 || options.matches > options.proposals) {
    return bad("matches must lie in 1..proposals, got " + std::to_string(options.matches));
  }
  return check_alignment_options(options.alignment);
}

struct TakeCache::Entry {
  std::optional<StoredTake> take;
  std::optional<ArmTracks> tracks;
  std::optional<std::vector<InstanceRecord>> instances;
};

TakeCache::TakeCache() = default;
TakeCache::~TakeCache() = default;
TakeCache::TakeCache(TakeCache&&) noexcept = default;
TakeCache& TakeCache::operator=(TakeCache&&) noexcept = default;

TakeCache::Entry& TakeCache::entry(TakeId id) {
  std::unique_ptr<Entry>& slot = entries_[id];
  if (!slot) slot = std::make_unique<Entry>();
  return *slot;
}

Result<const StoredTake*> TakeCache::take(const Store& store, TakeId id) {
  Entry& e = entry(id);
  if (!e.take) {
    MOTIONDB_TRY(StoredTake loaded, store.load_take(id));
    e.take = std::move(loaded);
  }
  return &*e.take;
}

Result<const ArmTracks*> TakeCache::arm_tracks(const Store& store, TakeId id) {
  MOTIONDB_TRY(const StoredTake* stored, take(store, id));
  Entry& e = entry(id);
  if (!e.tracks) {
    MOTIONDB_TRY(ArmTracks tracks, extract_arm_tracks(stored->motion, stored->rig));
    e.tracks = std::move(tracks);
  }
  return &*e.tracks;
}

Result<const std::vector<InstanceRecord>*> TakeCache::instances(const Store& store, TakeId id) {
  Entry& e = entry(id);
  if (!e.instances) {
    MOTIONDB_TRY(std::vector<InstanceRecord> rows, store.list_gesture_instances(id));
    e.instances = std::move(rows);
  }
  return &*e.instances;
}

std::size_t TakeCache::size() const { return entries_.size(); }
void TakeCache::clear() { entries_.clear(); }

namespace {

bool overlaps(int a_first, int a_last, int b_first, int b_last) {
  return a_first <= b_last && b_first <= a_last;
}

// The store instance a store segment belongs to: of its take, one that includes its hand and
// overlaps its frames the most.
const InstanceRecord* owner(const std::vector<InstanceRecord>& instances, const ProposalHit& hit) {
  const InstanceRecord* best = nullptr;
  int best_overlap = 0;
  for (const InstanceRecord& r : instances) {
    if (!instance_has_hand(r.instance.hands, hit.hand)) continue;
    const int overlap = std::min(r.instance.last_frame, hit.last_frame) -
                        std::max(r.instance.first_frame, hit.first_frame) + 1;
    if (overlap > best_overlap) {
      best_overlap = overlap;
      best = &r;
    }
  }
  return best;
}

}  // namespace

Result<std::vector<InstanceProposal>> propose_instances(const Store& store,
                                                        const GestureInstance& instance,
                                                        const std::vector<ProposalHit>& hits,
                                                        int wanted, TakeCache* cache) {
  std::map<std::int64_t, InstanceProposal> by_id;
  for (const ProposalHit& hit : hits) {
    if (!instance_has_hand(instance.hands, hit.segment.hand)) continue;
    if (!overlaps(hit.segment.first_frame, hit.segment.last_frame, instance.first_frame,
                  instance.last_frame)) {
      continue;
    }
    MOTIONDB_TRY(const std::vector<InstanceRecord>* instances,
                 cache->instances(store, hit.take_id));
    const InstanceRecord* record = owner(*instances, hit);
    if (record == nullptr) continue;  // a hit on a rest or a fidget
    InstanceProposal& p = by_id[record->id];
    p.record = record;
    p.votes += 1.0 / hit.rank;
  }
  std::vector<InstanceProposal> out;
  for (const auto& entry : by_id) out.push_back(entry.second);
  std::stable_sort(
      out.begin(), out.end(),
      [](const InstanceProposal& a, const InstanceProposal& b) { return a.votes > b.votes; });
  if (static_cast<int>(out.size()) > wanted) out.resize(static_cast<size_t>(wanted));
  return out;
}

Result<std::vector<InstanceMatch>> align_instance(const Store& store, const ArmTracks& query,
                                                  const GestureInstance& instance,
                                                  const std::vector<InstanceProposal>& candidates,
                                                  const AlignmentOptions& alignment, int keep,
                                                  TakeCache* cache, double vote_weight) {
  std::vector<InstanceMatch> out;
  if (candidates.empty()) return out;
  double total_votes = 0;
  for (const InstanceProposal& p : candidates) total_votes += p.votes;
  MOTIONDB_TRY(const DescriptorSequence q,
               instance_descriptors(query, instance.first_frame, instance.last_frame, alignment));
  for (const InstanceProposal& p : candidates) {
    const InstanceRecord& r = *p.record;
    MOTIONDB_TRY(const ArmTracks* tracks, cache->arm_tracks(store, r.take_id));
    if (r.instance.last_frame >= tracks->num_frames) {
      return Error(ErrorCode::kCorrupt,
                   store.path().string() + ": gesture_instance " + std::to_string(r.id),
                   "frames beyond its take's " + std::to_string(tracks->num_frames));
    }
    MOTIONDB_TRY(
        const DescriptorSequence s,
        instance_descriptors(*tracks, r.instance.first_frame, r.instance.last_frame, alignment));
    const std::optional<Alignment> aligned = align_subsequence(q.rows, s.rows);
    if (!aligned) continue;
    // Symmetric: the store instance must explain the query and the query the store instance (a
    // store gesture with more in it than the query costs more); one-sided where the query is too
    // short to hold the store instance.
    const std::optional<Alignment> reverse = align_subsequence(s.rows, q.rows);
    InstanceMatch m;
    m.cost = reverse ? 0.5 * (aligned->cost + reverse->cost) : aligned->cost;
    m.rank_cost = total_votes > 0 ? m.cost * (1.0 - vote_weight * p.votes / total_votes) : m.cost;
    m.votes = p.votes;
    m.instance_id = r.id;
    m.take_id = r.take_id;
    m.take = r.take_name;
    m.gesture = r.gesture;
    m.hands = r.instance.hands;
    m.first_frame = r.instance.first_frame;
    m.last_frame = r.instance.last_frame;
    m.source_frames = aligned_frames(*aligned, q, s);
    out.push_back(std::move(m));
  }
  std::stable_sort(out.begin(), out.end(), [](const InstanceMatch& a, const InstanceMatch& b) {
    return a.rank_cost != b.rank_cost ? a.rank_cost < b.rank_cost : a.instance_id < b.instance_id;
  });
  if (static_cast<int>(out.size()) > keep) out.resize(static_cast<size_t>(keep));
  for (size_t i = 0; i < out.size(); ++i) out[i].rank = static_cast<int>(i) + 1;
  return out;
}

Result<std::vector<QueryInstance>> match_instances(
    const Store& store, const ArmTracks& query, const std::array<std::vector<Segment>, 2>& segments,
    const std::vector<ProposalHit>& hits, const SegmentationOptions& segmentation,
    const InstanceMatchOptions& options, TakeCache* cache) {
  MOTIONDB_TRY_STATUS(check_instance_match_options(options));
  MOTIONDB_TRY(const std::vector<GestureInstance> instances,
               find_gesture_instances(segments, segmentation));
  std::vector<QueryInstance> out;
  for (const GestureInstance& instance : instances) {
    QueryInstance matched;
    matched.instance = instance;
    MOTIONDB_TRY(const std::vector<InstanceProposal> proposals,
                 propose_instances(store, instance, hits, options.proposals, cache));
    MOTIONDB_TRY(matched.matches,
                 align_instance(store, query, instance, proposals, options.alignment,
                                options.matches, cache, options.vote_weight));
    out.push_back(std::move(matched));
  }
  return out;
}

std::optional<std::string> instance_gesture_vote(const std::vector<QueryInstance>& instances) {
  std::map<std::string, long> frames;
  for (const QueryInstance& i : instances) {
    if (i.matches.empty() || !i.matches.front().gesture) continue;
    frames[*i.matches.front().gesture] += i.instance.num_frames();
  }
  std::optional<std::string> vote;
  long best = 0;
  for (const auto& [gesture, count] : frames) {
    if (count > best) {
      best = count;
      vote = gesture;
    }
  }
  return vote;
}

}  // namespace motiondb
