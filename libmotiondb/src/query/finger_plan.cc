#include "motiondb/finger_plan.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace motiondb {

Status check_finger_plan_options(const FingerPlanOptions& o) {
  const auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "finger plan", what);
  };
  if (!(o.confident_ratio > 0 && o.confident_ratio <= o.usable_ratio)) {
    return bad("need 0 < confident_ratio <= usable_ratio");
  }
  if (!(o.lean_max >= 0 && o.lean_max <= 1)) return bad("lean_max must lie in [0, 1]");
  if (o.instance_candidates < 1) return bad("instance_candidates must be at least 1");
  if (!(o.path_smoothing_seconds >= 0 && o.path_smoothing_seconds <= 10)) {
    return bad("path_smoothing_seconds must lie in [0, 10]");
  }
  if (!(o.max_stretch >= 1)) return bad("max_stretch must be at least 1");
  return {};
}

namespace {

// How far a match of confidence ratio r leans on the anchor; none when it is not to be used.
std::optional<double> lean(double r, const FingerPlanOptions& o) {
  if (!(r <= o.usable_ratio)) return std::nullopt;
  if (r <= o.confident_ratio) return 0.0;
  return o.lean_max * (r - o.confident_ratio) / (o.usable_ratio - o.confident_ratio);
}

// `path` smoothed by a Gaussian of `sigma` frames (cut at 3 sigma; beyond its ends the path is
// continued point-symmetrically about them, so that a steady pace stays exactly as it is up to the
// ends), kept non-decreasing and within [first, last].
std::vector<double> smoothed_path(const std::vector<double>& path, double sigma, double first,
                                  double last) {
  if (!(sigma > 0) || path.size() < 3) return path;
  const int n = static_cast<int>(path.size());
  const int radius = std::min(n - 1, static_cast<int>(std::ceil(3 * sigma)));
  const auto at = [&](int i) {
    if (i < 0) return 2 * path.front() - path[static_cast<size_t>(-i)];
    if (i >= n) return 2 * path.back() - path[static_cast<size_t>(2 * (n - 1) - i)];
    return path[static_cast<size_t>(i)];
  };
  std::vector<double> kernel;
  double total = 0;
  for (int k = -radius; k <= radius; ++k) {
    kernel.push_back(std::exp(-0.5 * k * k / (sigma * sigma)));
    total += kernel.back();
  }
  std::vector<double> out(path.size());
  double running = first;
  for (int i = 0; i < n; ++i) {
    double sum = 0;
    for (int k = -radius; k <= radius; ++k)
      sum += kernel[static_cast<size_t>(k + radius)] * at(i + k);
    running = std::max(running, std::clamp(sum / total, first, last));
    out[static_cast<size_t>(i)] = running;
  }
  return out;
}

// Instance pieces of one hand: [first, last] -> candidates.
std::vector<QuerySegmentMatches> instance_pieces(const QueryResult& result, Side hand,
                                                 double query_frame_time,
                                                 const InstanceCalibration& calibration,
                                                 const FingerPlanOptions& options) {
  const double sigma = options.path_smoothing_seconds / query_frame_time;
  std::vector<QuerySegmentMatches> out;
  if (!options.whole_gestures || !calibration.median_cost || !(*calibration.median_cost > 0)) {
    return out;
  }
  for (const QueryInstance& i : result.instances) {
    if (!instance_has_hand(i.instance.hands, hand) || i.matches.empty()) continue;
    QuerySegmentMatches piece;
    piece.segment.hand = hand;
    piece.segment.phase = Phase::kP1;
    piece.segment.first_frame = i.instance.first_frame;
    piece.segment.last_frame = i.instance.last_frame;
    for (const InstanceMatch& m : i.matches) {
      if (static_cast<int>(piece.candidates.size()) == options.instance_candidates) break;
      if (!instance_has_hand(m.hands, hand)) continue;  // that hand rests in the store instance
      const std::optional<double> weight = lean(m.cost / *calibration.median_cost, options);
      if (!weight) continue;
      FingerCandidate c;
      c.take_id = m.take_id;
      c.hand = hand;
      c.first_frame = m.first_frame;
      c.last_frame = m.last_frame;
      c.distance = m.cost;
      c.source_frames = smoothed_path(m.source_frames, sigma, m.first_frame, m.last_frame);
      c.anchor_weight = *weight;
      c.as_captured = true;
      piece.candidates.push_back(std::move(c));
    }
    if (!piece.candidates.empty()) out.push_back(std::move(piece));
  }
  return out;
}

// A candidate's length in query frames.
double query_frames_of(const FingerCandidate& c, double source_frame_time,
                       double query_frame_time) {
  return (c.last_frame - c.first_frame + 1) * source_frame_time / query_frame_time;
}

double median_of(std::vector<double> values) {
  if (values.empty()) return 0;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2),
                   values.end());
  return values[values.size() / 2];
}

// `segment` cut into `pieces` equal parts, each with `candidates`.
void cut(const Segment& segment, int pieces, const std::vector<FingerCandidate>& candidates,
         std::vector<QuerySegmentMatches>* out) {
  const int n = segment.num_frames();
  pieces = std::clamp(pieces, 1, n);
  for (int p = 0; p < pieces; ++p) {
    QuerySegmentMatches piece;
    piece.segment = segment;
    piece.segment.first_frame = segment.first_frame + p * n / pieces;
    piece.segment.last_frame = segment.first_frame + (p + 1) * n / pieces - 1;
    piece.candidates = candidates;
    out->push_back(std::move(piece));
  }
}

// A rest: pieces no longer than its median candidate, each played by the candidates at least as
// long at their own speed (the shorter ones stretched, where no candidate is long enough).
Status rest_pieces(const Store& store, const Segment& segment,
                   const std::vector<FingerCandidate>& candidates, double query_frame_time,
                   TakeCache* cache, std::vector<QuerySegmentMatches>* out) {
  std::vector<double> lengths, source_times;
  for (const FingerCandidate& c : candidates) {
    MOTIONDB_TRY(const StoredTake* take, cache->take(store, c.take_id));
    source_times.push_back(take->motion.frame_time);
    lengths.push_back(query_frames_of(c, take->motion.frame_time, query_frame_time));
  }
  const double typical = std::max(1.0, median_of(lengths));
  const int pieces = static_cast<int>(std::ceil(segment.num_frames() / typical));
  std::vector<QuerySegmentMatches> cut_pieces;
  cut(segment, pieces, candidates, &cut_pieces);
  for (QuerySegmentMatches& piece : cut_pieces) {
    const int n = piece.segment.num_frames();
    std::vector<FingerCandidate> own_speed;
    for (size_t k = 0; k < candidates.size(); ++k) {
      if (lengths[k] < n) continue;
      FingerCandidate c = candidates[k];
      // A rest keeps its own subtle motion at its own pace: not sped up by speed matching.
      c.as_captured = true;
      const double step = query_frame_time / source_times[k];
      for (int j = 0; j < n; ++j) {
        c.source_frames.push_back(std::min<double>(c.first_frame + j * step, c.last_frame));
      }
      own_speed.push_back(std::move(c));
    }
    if (!own_speed.empty()) piece.candidates = std::move(own_speed);
    out->push_back(std::move(piece));
  }
  return {};
}

// Any other segment: its candidates warped onto it, cut where they would stretch too far.
Status segment_pieces(const Store& store, const Segment& segment,
                      const std::vector<FingerCandidate>& candidates, double query_frame_time,
                      const FingerPlanOptions& options, TakeCache* cache,
                      std::vector<QuerySegmentMatches>* out) {
  std::vector<double> lengths;
  for (const FingerCandidate& c : candidates) {
    MOTIONDB_TRY(const StoredTake* take, cache->take(store, c.take_id));
    lengths.push_back(query_frames_of(c, take->motion.frame_time, query_frame_time));
  }
  const double longest_stretch = std::max(1.0, median_of(lengths)) * options.max_stretch;
  cut(segment, static_cast<int>(std::ceil(segment.num_frames() / longest_stretch)), candidates,
      out);
  return {};
}

}  // namespace

Result<std::array<std::vector<QuerySegmentMatches>, 2>> plan_fingers(
    const Store& store, const QueryResult& result, double query_frame_time,
    const SegmentationOptions& segmentation, const InstanceCalibration& calibration,
    const FingerPlanOptions& options, TakeCache* cache) {
  MOTIONDB_TRY_STATUS(check_finger_plan_options(options));
  if (!(query_frame_time > 0)) {
    return Error(ErrorCode::kInvalidInput, "finger plan",
                 "the query's frame time must be positive, got " + number_text(query_frame_time));
  }
  std::array<std::vector<QuerySegmentMatches>, 2> plan;
  for (Side hand : {Side::kLeft, Side::kRight}) {
    std::vector<QuerySegmentMatches> pieces =
        instance_pieces(result, hand, query_frame_time, calibration, options);
    const auto covered = [&](int frame) {
      return std::any_of(pieces.begin(), pieces.end(), [&](const QuerySegmentMatches& p) {
        return frame >= p.segment.first_frame && frame <= p.segment.last_frame;
      });
    };
    for (const QuerySegment& s : result.segments) {
      if (s.segment.hand != hand || s.matches.empty()) continue;
      std::vector<FingerCandidate> candidates;
      for (const QueryMatch& q : s.matches) {
        candidates.push_back({q.take_id, q.hand, q.first_frame, q.last_frame, q.distance, {}, {}});
      }
      // The parts of the segment no instance piece covers, each its own segment.
      for (int f = s.segment.first_frame; f <= s.segment.last_frame;) {
        if (covered(f)) {
          ++f;
          continue;
        }
        Segment part = s.segment;
        part.first_frame = f;
        while (f <= s.segment.last_frame && !covered(f)) ++f;
        part.last_frame = f - 1;
        if (is_rest_segment(s.segment, segmentation)) {
          MOTIONDB_TRY_STATUS(
              rest_pieces(store, part, candidates, query_frame_time, cache, &pieces));
        } else {
          MOTIONDB_TRY_STATUS(
              segment_pieces(store, part, candidates, query_frame_time, options, cache, &pieces));
        }
      }
    }
    std::sort(pieces.begin(), pieces.end(),
              [](const QuerySegmentMatches& a, const QuerySegmentMatches& b) {
                return a.segment.first_frame < b.segment.first_frame;
              });
    plan[static_cast<int>(hand)] = std::move(pieces);
  }
  return plan;
}

}  // namespace motiondb
