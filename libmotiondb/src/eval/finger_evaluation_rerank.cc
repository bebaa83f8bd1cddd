// The finger-error re-ranker (issue 13, item 1): the default model's top k of every query segment,
// re-ordered by a linear prediction of each candidate's finger error, learned from the store
// itself. Every store take with fingers is queried (body only) against the store; candidates from
// the same take within kExcludeSeconds of the segment are left out (they are the segment's own
// neighbourhood, not other data); each candidate's finger error against the take's captured
// fingers is the supervision. Features of a (segment, candidate) pair need no captured fingers:
// the match distance, the candidate's rank, how far its fingers lie from the mean of all
// candidates' fingers, how far from the other candidates of its segment, how fast they move, the
// duration ratio and whether it is the other hand mirrored. The fit is least squares within each
// segment's candidate set (each set's means removed, ridge on standardized columns), so it learns
// what makes one candidate better than another of the same segment, which is all the choice needs.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>

#include "finger_evaluation_internal.h"
#include "motiondb/eval/within_set_regression.h"
#include "motiondb/kinematics.h"
#include "synthesis/synthesis_internal.h"

namespace motiondb {
namespace finger_evaluation_internal {

namespace {

constexpr int kPairFeatures = 7;
constexpr double kExcludeSeconds = 5.0;
constexpr int kExtraCandidates = 80;  // searched beyond k so that the exclusion leaves k
constexpr double kRidge = 1e-2;

const char* const kFeatureNames[kPairFeatures] = {
    "distance", "rank", "atypicality", "disagreement", "speed", "duration", "mirrored"};

// One segment with its candidates and their fingers warped onto it.
struct CandidateSet {
  Segment segment;
  std::vector<FingerCandidate> candidates;
  std::vector<HandRotations> rotations;  // [candidate][frame][slot]
};

double mean_angle(const HandRotations& a, const HandRotations& b) {
  double sum = 0;
  size_t n = 0;
  for (size_t j = 0; j < a.size(); ++j) {
    for (size_t k = 0; k < a[j].size(); ++k, ++n) sum += geodesic_angle(a[j][k], b[j][k]);
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

// Per slot, the mean of every candidate's fingers over every set.
std::vector<Eigen::Quaterniond> pool_mean(const std::vector<CandidateSet>& sets) {
  std::vector<std::vector<Eigen::Quaterniond>> by_slot;
  for (const CandidateSet& set : sets) {
    for (const HandRotations& rotations : set.rotations) {
      for (const auto& frame : rotations) {
        if (by_slot.size() < frame.size()) by_slot.resize(frame.size());
        for (size_t k = 0; k < frame.size(); ++k) by_slot[k].push_back(frame[k]);
      }
    }
  }
  std::vector<Eigen::Quaterniond> mean;
  for (const auto& slot : by_slot) mean.push_back(mean_rotation(slot));
  return mean;
}

// One row per candidate of the set. `distance_scale` is the median match distance of the hand.
Result<Eigen::MatrixXd> pair_features(Context& ctx, const CandidateSet& set,
                                      const std::vector<Eigen::Quaterniond>& mean,
                                      double distance_scale, double frame_time) {
  const size_t n = set.candidates.size();
  Eigen::MatrixXd x(static_cast<Eigen::Index>(n), kPairFeatures);
  const double own_seconds = (set.segment.last_frame - set.segment.first_frame + 1) * frame_time;
  for (size_t c = 0; c < n; ++c) {
    const FingerCandidate& candidate = set.candidates[c];
    const HandRotations& r = set.rotations[c];
    double atypical = 0, speed = 0;
    size_t frames = 0, steps = 0;
    for (size_t j = 0; j < r.size(); ++j) {
      for (size_t k = 0; k < r[j].size() && k < mean.size(); ++k) {
        atypical += geodesic_angle(r[j][k], mean[k]);
        ++frames;
        if (j + 1 < r.size()) {
          speed += geodesic_angle(r[j][k], r[j + 1][k]);
          ++steps;
        }
      }
    }
    double disagreement = 0;
    for (size_t o = 0; o < n; ++o) {
      if (o != c) disagreement += mean_angle(r, set.rotations[o]);
    }
    MOTIONDB_TRY(const StoredTake* source, ctx.take(candidate.take_id));
    const double source_seconds =
        (candidate.last_frame - candidate.first_frame + 1) * source->motion.frame_time;
    const auto row = static_cast<Eigen::Index>(c);
    x(row, 0) = distance_scale > 0 ? candidate.distance / distance_scale : candidate.distance;
    x(row, 1) = static_cast<double>(c);
    x(row, 2) = frames > 0 ? atypical / static_cast<double>(frames) : 0.0;
    x(row, 3) = n > 1 ? disagreement / static_cast<double>(n - 1) : 0.0;
    x(row, 4) = steps > 0 ? speed / static_cast<double>(steps) / frame_time : 0.0;
    x(row, 5) = std::abs(std::log(source_seconds / own_seconds));
    x(row, 6) = candidate.hand != set.segment.hand ? 1.0 : 0.0;
  }
  return x;
}

// The sets of one motion's hand, one per entry of `matches`: its retrieved candidates (minus those
// `keep` refuses, at most k kept; possibly none) and their fingers warped onto the segment.
Result<std::vector<CandidateSet>> candidate_sets(
    Context& ctx, const Motion& body, const HandRig& rig,
    const std::vector<QuerySegmentMatches>& matches, int k,
    const std::function<bool(const Segment&, const FingerCandidate&)>& keep) {
  auto sources = [&ctx](std::int64_t take_id) -> Result<FingerSource> {
    MOTIONDB_TRY(const StoredTake* take, ctx.take(take_id));
    return FingerSource{&take->motion, &take->rig};
  };
  CandidateRotations warped(body, rig, sources, ctx.synthesis.time_warp,
                            ctx.synthesis.rest_correction);
  std::vector<CandidateSet> sets;
  for (const QuerySegmentMatches& m : matches) {
    CandidateSet set;
    set.segment = m.segment;
    for (const FingerCandidate& c : m.candidates) {
      if (static_cast<int>(set.candidates.size()) == k) break;
      if (!keep(m.segment, c)) continue;
      MOTIONDB_TRY(HandRotations r, warped.rotations(m.segment, c));
      set.candidates.push_back(c);
      set.rotations.push_back(std::move(r));
    }
    sets.push_back(std::move(set));
  }
  return sets;
}

double median_distance(const std::vector<CandidateSet>& sets) {
  std::vector<double> all;
  for (const CandidateSet& set : sets) {
    for (const FingerCandidate& c : set.candidates) all.push_back(c.distance);
  }
  return synthesis_internal::median(std::move(all));
}

struct Training {
  std::vector<Eigen::MatrixXd> features;  // per set
  std::vector<Eigen::VectorXd> errors;    // per set
  std::vector<double> mean_pose_errors;   // per set: the candidates' mean pose held all along
};

// The store queried against itself, both hands of every finger take.
Result<Training> store_training(Context& ctx, const LoadedIndices& indices) {
  Training training;
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, ctx.store->list_takes());
  const int k = ctx.options->k;
  for (const TakeRecord& record : takes) {
    if (!record.has_fingers) continue;
    MOTIONDB_TRY(const StoredTake* take, ctx.take(record.id));
    MOTIONDB_TRY(const HandMatches matches,
                 retrieve_from(*ctx.store, indices, take->motion, take->rig, k + kExtraCandidates,
                               ctx.options->same_hand));
    const double frame_time = take->motion.frame_time;
    const auto keep = [&](const Segment& segment, const FingerCandidate& c) {
      return c.take_id != record.id ||
             std::abs(c.first_frame - segment.first_frame) * frame_time >= kExcludeSeconds;
    };
    const std::array<HandRotations, 2> truth = finger_rotations(take->motion, take->rig);
    for (int s = 0; s < 2; ++s) {
      const std::vector<int> moving = moving_slots(take->motion, take->rig, static_cast<Side>(s),
                                                   ctx.options->metrics.moving_threshold);
      if (moving.empty()) continue;
      MOTIONDB_TRY(std::vector<CandidateSet> sets,
                   candidate_sets(ctx, take->motion, take->rig, matches[s], k, keep));
      const std::vector<Eigen::Quaterniond> mean = pool_mean(sets);
      const double scale = median_distance(sets);
      for (CandidateSet& set : sets) {
        if (set.candidates.size() < 2) continue;
        Eigen::VectorXd y(static_cast<Eigen::Index>(set.candidates.size()));
        for (size_t c = 0; c < set.candidates.size(); ++c) {
          y[static_cast<Eigen::Index>(c)] =
              segment_finger_error(set.rotations[c], truth[s], set.segment.first_frame, moving);
        }
        const HandRotations held(set.rotations[0].size(), mean);
        training.mean_pose_errors.push_back(
            segment_finger_error(held, truth[s], set.segment.first_frame, moving));
        MOTIONDB_TRY(Eigen::MatrixXd x, pair_features(ctx, set, mean, scale, frame_time));
        training.features.push_back(std::move(x));
        training.errors.push_back(std::move(y));
      }
    }
  }
  return training;
}

Eigen::Index argmin(const Eigen::VectorXd& v) {
  Eigen::Index best = 0;
  v.minCoeff(&best);
  return best;
}

// Two-fold check of the fit on the store (sets alternately in blocks of 20 sets, i.e. blocks of
// time; a store of fewer than 40 sets in two halves), as a note: mean error of rank 1 by
// distance, by the ranker, the best of k, the mean candidate.
std::string cross_check(const Training& t) {
  std::vector<size_t> folds[2];
  const size_t block = std::clamp<size_t>(t.features.size() / 2, 1, 20);
  for (size_t i = 0; i < t.features.size(); ++i) folds[(i / block) % 2].push_back(i);
  double by_distance = 0, by_ranker = 0, best = 0, average = 0, held = 0;
  size_t n = 0;
  for (int f = 0; f < 2; ++f) {
    if (folds[0].empty() || folds[1].empty()) return "too few store segments for a check";
    Result<WithinSetModel> fitted = fit_within_sets(t.features, t.errors, kRidge, folds[1 - f]);
    if (!fitted.ok()) return "no check: " + fitted.error().to_string();
    const WithinSetModel& ranker = fitted.value();
    for (size_t i : folds[f]) {
      const Eigen::VectorXd& y = t.errors[i];
      by_distance += y[0];
      by_ranker += y[argmin(ranker.predict(t.features[i]))];
      best += y.minCoeff();
      average += y.mean();
      held += t.mean_pose_errors[i];
      ++n;
    }
  }
  const auto mean = [n](double v) { return std::to_string(v / static_cast<double>(n)); };
  return "store self-queries, 2 folds over " + std::to_string(n) +
         " segments: rank-1 error by distance " + mean(by_distance) + ", by the ranker " +
         mean(by_ranker) + ", best of k " + mean(best) + ", mean candidate " + mean(average) +
         ", the candidates' mean pose " + mean(held);
}

}  // namespace

Result<std::optional<Output>> run_finger_rerank(Context& ctx, FingerMethodResult* result) {
  MOTIONDB_TRY(const LoadedIndices* indices, ctx.default_retrieval());
  result->spec = indices->model.spec().to_string();
  MOTIONDB_TRY(const Training training, store_training(ctx, *indices));
  if (training.features.empty()) return invalid("finger-rerank: no store segment to learn from");
  MOTIONDB_TRY(const WithinSetModel ranker,
               fit_within_sets(training.features, training.errors, kRidge));
  std::string weights = "finger-rerank weights (per standardized feature, degrees):";
  for (int c = 0; c < kPairFeatures; ++c) {
    weights += std::string(" ") + kFeatureNames[c] + " " + std::to_string(ranker.weights[c]);
  }
  ctx.notes->push_back(weights);
  ctx.notes->push_back("finger-rerank " + cross_check(training));

  MOTIONDB_TRY(HandMatches matches, retrieve(ctx, *indices));
  const auto keep_all = [](const Segment&, const FingerCandidate&) { return true; };
  for (int s = 0; s < 2; ++s) {
    MOTIONDB_TRY(
        const std::vector<CandidateSet> sets,
        candidate_sets(ctx, ctx.query_body, ctx.rig, matches[s], ctx.options->k, keep_all));
    const std::vector<Eigen::Quaterniond> mean = pool_mean(sets);
    const double scale = median_distance(sets);
    for (size_t i = 0; i < sets.size(); ++i) {
      if (sets[i].candidates.empty()) continue;
      MOTIONDB_TRY(const Eigen::MatrixXd x,
                   pair_features(ctx, sets[i], mean, scale, ctx.query_body.frame_time));
      const Eigen::VectorXd predicted = ranker.predict(x);
      const double lowest = predicted.minCoeff();
      for (size_t c = 0; c < matches[s][i].candidates.size(); ++c) {
        matches[s][i].candidates[c].distance =
            predicted[static_cast<Eigen::Index>(c)] - lowest + 1e-6;
      }
    }
  }
  MOTIONDB_TRY(Output output, synthesize(ctx, matches));
  return std::optional<Output>(std::move(output));
}

}  // namespace finger_evaluation_internal
}  // namespace motiondb
