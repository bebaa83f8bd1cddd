#include "motiondb/query.h"

#include <algorithm>
#include <array>
#include <map>

#include "motiondb/features.h"

namespace motiondb {

std::vector<Neighbour> brute_force_search(const PhaseIndex& index,
                                          const Eigen::Ref<const Eigen::RowVectorXf>& query,
                                          int k) {
  const IndexMatrix& points = index.points();
  const std::vector<std::int64_t>& ids = index.segment_ids();
  std::vector<Neighbour> all(static_cast<size_t>(points.rows()));
  const Eigen::RowVectorXd q = query.cast<double>();
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const double d = (points.row(i).cast<double>() - q).norm();
    all[static_cast<size_t>(i)] = {ids[static_cast<size_t>(i)], static_cast<float>(d)};
  }
  std::sort(all.begin(), all.end(), [](const Neighbour& a, const Neighbour& b) {
    return a.distance != b.distance ? a.distance < b.distance : a.segment_id < b.segment_id;
  });
  if (static_cast<int>(all.size()) > k) all.resize(static_cast<size_t>(std::max(0, k)));
  return all;
}

Result<HandRig> query_rig(const Skeleton& skeleton, std::string_view where,
                          const RigOverrides& overrides) {
  MOTIONDB_TRY(HandRig rig, find_hand_rig(skeleton, overrides));
  if (!rig.arm(Side::kLeft).has_arm() && !rig.arm(Side::kRight).has_arm()) {
    return Error(ErrorCode::kInvalidInput, std::string(where),
                 "no arm (shoulder, elbow, wrist) found in the skeleton; name its joints with "
                 "--rig-overrides FILE (lines 'joint_name role', e.g. 'RArm right.elbow')");
  }
  return rig;
}

Result<SegmentationOptions> store_segmentation_options(const Store& store) {
  MOTIONDB_TRY(const std::optional<std::string> settings, store.segmentation_settings());
  SegmentationOptions segmentation;
  if (settings.has_value()) {
    MOTIONDB_TRY(segmentation, SegmentationOptions::parse(*settings));
  }
  return segmentation;
}

Result<QueryResult> query_motion(const Store& store, const LoadedIndices& indices,
                                 const Motion& query, const HandRig& rig,
                                 const QueryOptions& options) {
  MOTIONDB_TRY(const SegmentationOptions segmentation, store_segmentation_options(store));
  return query_motion(store, indices, query, rig, options, segmentation);
}

Result<QueryResult> query_motion(const Store& store, const LoadedIndices& indices,
                                 const Motion& query, const HandRig& rig,
                                 const QueryOptions& options,
                                 const SegmentationOptions& segmentation) {
  TakeCache cache;
  return query_motion(store, indices, query, rig, options, segmentation, &cache);
}

namespace {

// The whole-gesture stage: the query's instances, proposed by its segments' matches.
Status add_instances(const Store& store, const Motion& query, const HandRig& rig,
                     const QueryOptions& options, const SegmentationOptions& segmentation,
                     TakeCache* cache, QueryResult* result) {
  std::array<std::vector<Segment>, 2> segments;
  std::vector<ProposalHit> hits;
  for (const QuerySegment& s : result->segments) {
    segments[static_cast<int>(s.segment.hand)].push_back(s.segment);
    for (const QueryMatch& m : s.matches) {
      hits.push_back({s.segment, m.rank, m.take_id, m.hand, m.first_frame, m.last_frame});
    }
  }
  MOTIONDB_TRY(const ArmTracks tracks, extract_arm_tracks(query, rig));
  MOTIONDB_TRY(result->instances, match_instances(store, tracks, segments, hits, segmentation,
                                                  options.instances, cache));
  if (const auto vote = instance_gesture_vote(result->instances)) result->gesture_vote = vote;
  return {};
}

}  // namespace

Result<QueryResult> query_motion(const Store& store, const LoadedIndices& indices,
                                 const Motion& query, const HandRig& rig,
                                 const QueryOptions& options,
                                 const SegmentationOptions& segmentation, TakeCache* cache) {
  if (options.k < 1) return Error(ErrorCode::kInvalidInput, "query", "k must be at least 1");
  QueryResult result;
  result.segmentation_settings = segmentation.to_string();
  result.note = indices.note;

  MOTIONDB_TRY(const std::vector<DescribedSegment> described,
               describe_take(query, rig, segmentation));
  std::map<std::string, int> votes;
  const bool same_hand =
      options.hand_match == QueryOptions::HandMatch::kSame ||
      (options.hand_match == QueryOptions::HandMatch::kModel && indices.model.spec().same_hand);
  for (const DescribedSegment& d : described) {
    if (d.scheme != Scheme::kFivePhase) continue;
    if (options.hand.has_value() && d.segment.hand != *options.hand) continue;
    QuerySegment out;
    out.segment = d.segment;
    const auto index = indices.indices.find(d.segment.phase);
    if (index == indices.indices.end()) {
      out.note = std::string("no index for phase ") + phase_name(d.segment.phase);
      result.segments.push_back(std::move(out));
      continue;
    }
    MOTIONDB_TRY(const Eigen::RowVectorXd raw,
                 feature_row(indices.model.spec().feature_set, d.features, d.extra));
    MOTIONDB_TRY(const Eigen::MatrixXd embedded, indices.model.embed(raw, d.segment.phase));
    const Eigen::RowVectorXf point = embedded.row(0).cast<float>();
    // Same-hand matching asks the index for more neighbours than k and keeps those of the
    // query's hand, asking again with four times as many until k are found or the index is
    // exhausted.
    const PhaseIndex& phase_index = index->second;
    const int available = static_cast<int>(phase_index.size());
    int fetch = same_hand || options.exclude_take ? std::min(available, 4 * options.k) : options.k;
    std::vector<std::pair<Neighbour, SegmentRecord>> kept;
    std::map<std::int64_t, SegmentRecord> read;  // each store segment read once per query segment
    for (;;) {
      std::vector<Neighbour> neighbours;
      if (options.exact) {
        neighbours = brute_force_search(phase_index, point, fetch);
      } else {
        MOTIONDB_TRY(neighbours, phase_index.search(point, fetch));
      }
      kept.clear();
      for (const Neighbour& neighbour : neighbours) {
        if (static_cast<int>(kept.size()) == options.k) break;
        auto record = read.find(neighbour.segment_id);
        if (record == read.end()) {
          MOTIONDB_TRY(SegmentRecord fetched, store.get_segment(neighbour.segment_id));
          record = read.emplace(neighbour.segment_id, std::move(fetched)).first;
        }
        if (same_hand && record->second.segment.hand != d.segment.hand) continue;
        if (options.exclude_take && record->second.take_id == *options.exclude_take) continue;
        kept.emplace_back(neighbour, record->second);
      }
      if ((!same_hand && !options.exclude_take) || static_cast<int>(kept.size()) == options.k ||
          fetch >= available) {
        break;
      }
      fetch = std::min(available, fetch * 4);
    }
    for (size_t rank = 0; rank < kept.size(); ++rank) {
      const SegmentRecord& record = kept[rank].second;
      QueryMatch match;
      match.rank = static_cast<int>(rank) + 1;
      match.distance = kept[rank].first.distance;
      match.segment_id = record.id;
      match.take_id = record.take_id;
      match.take = record.take_name;
      match.gesture = record.gesture;
      match.phase = record.segment.phase;
      match.hand = record.segment.hand;
      match.first_frame = record.segment.first_frame;
      match.last_frame = record.segment.last_frame;
      out.matches.push_back(std::move(match));
    }
    if (!out.matches.empty() && out.matches.front().gesture.has_value()) {
      ++votes[*out.matches.front().gesture];
    }
    result.segments.push_back(std::move(out));
  }
  int best = 0;
  for (const auto& [gesture, count] : votes) {  // alphabetical: the first of equal counts wins
    if (count > best) {
      best = count;
      result.segment_vote = gesture;
    }
  }
  result.gesture_vote = result.segment_vote;
  if (options.instances.enabled) {
    MOTIONDB_TRY_STATUS(add_instances(store, query, rig, options, segmentation, cache, &result));
  }
  return result;
}

std::array<std::vector<QuerySegmentMatches>, 2> finger_candidates(const QueryResult& result) {
  std::array<std::vector<QuerySegmentMatches>, 2> matches;
  for (const QuerySegment& s : result.segments) {
    if (s.matches.empty()) continue;
    QuerySegmentMatches m;
    m.segment = s.segment;
    for (const QueryMatch& q : s.matches) {
      m.candidates.push_back({q.take_id, q.hand, q.first_frame, q.last_frame, q.distance, {}, {}});
    }
    matches[static_cast<int>(s.segment.hand)].push_back(std::move(m));
  }
  return matches;
}

Result<InstanceCalibration> calibrate_instances(const Store& store, const LoadedIndices& indices,
                                                const QueryOptions& options, TakeCache* cache,
                                                int max_takes) {
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, store.list_takes());
  MOTIONDB_TRY(const SegmentationOptions segmentation, store_segmentation_options(store));
  InstanceCalibration out;
  if (takes.size() < 2) return out;
  const size_t count = std::min(takes.size(), static_cast<size_t>(std::max(1, max_takes)));
  out.takes_queried = static_cast<int>(count);
  std::vector<double> costs;
  for (size_t n = 0; n < count; ++n) {
    const TakeRecord& take = takes[n * takes.size() / count];
    MOTIONDB_TRY(const StoredTake* stored, cache->take(store, take.id));
    QueryOptions self = options;
    self.instances.enabled = true;
    self.instances.matches = self.instances.proposals;  // every aligned proposal
    self.exclude_take = take.id;
    MOTIONDB_TRY(const QueryResult result, query_motion(store, indices, stored->motion, stored->rig,
                                                        self, segmentation, cache));
    for (const QueryInstance& i : result.instances) {
      // A labelled take's repeats are the instances of its own gesture: the best of those (none
      // in a library of one capture per gesture); an unlabelled take's, its best match.
      const auto repeat = std::find_if(i.matches.begin(), i.matches.end(), [&](const auto& m) {
        return !take.gesture || m.gesture == take.gesture;
      });
      if (repeat != i.matches.end()) costs.push_back(repeat->cost);
    }
  }
  out.instances = static_cast<int>(costs.size());
  if (!costs.empty()) {
    std::nth_element(costs.begin(), costs.begin() + static_cast<std::ptrdiff_t>(costs.size() / 2),
                     costs.end());
    // Above 0 even where repeats are exact copies, so that a ratio to it is defined.
    out.median_cost = std::max(costs[costs.size() / 2], 1e-9);
  }
  return out;
}

Result<InstanceCalibration> record_instance_calibration(Store& store,
                                                        const LoadedIndices& indices) {
  TakeCache cache;
  MOTIONDB_TRY(const InstanceCalibration calibration,
               calibrate_instances(store, indices, QueryOptions{}, &cache));
  MOTIONDB_TRY_STATUS(store.put_instance_calibration(indices.model_id, calibration));
  return calibration;
}

}  // namespace motiondb
