// The finger-accuracy protocol's method table (doc/finger_evaluation.md, "Methods"): the method's
// variants, the bounds and the baselines, each a function from the shared context to the fingers
// of the held-out part. The method's variants search in-memory exact indices built from the
// model, so the ranking is what `motiondb query --exact` returns for that model; nothing on disk
// changes. Baselines that do not go through synthesis (mean pose, per-frame regression) produce
// rotations directly, with no Euler round trip.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include "finger_evaluation_internal.h"
#include "motiondb/analysis.h"
#include "motiondb/features.h"
#include "motiondb/finger_plan.h"
#include "motiondb/finger_retarget.h"
#include "motiondb/indexing.h"
#include "motiondb/kinematics.h"
#include "motiondb/query.h"
#include "motiondb/rest_correction.h"
#include "synthesis/synthesis_internal.h"

namespace motiondb {
namespace finger_evaluation_internal {

Result<const StoredTake*> Context::take(TakeId id) {
  auto it = takes.find(id);
  if (it == takes.end()) {
    MOTIONDB_TRY(StoredTake loaded, store->load_take(id));
    it = takes.emplace(id, std::move(loaded)).first;
  }
  return &it->second;
}

Result<const LoadedIndices*> Context::default_retrieval() {
  if (!default_indices) {
    MOTIONDB_TRY(Model model, train_finger_motion(*store, *options, false));
    MOTIONDB_TRY(LoadedIndices indices, in_memory_indices(*store, std::move(model)));
    default_indices = std::move(indices);
  }
  return &*default_indices;
}

Result<Model> train_finger_motion(const Store& store, const FingerEvaluationOptions& options,
                                  bool euclidean) {
  TrainOptions train;
  MOTIONDB_TRY(train.spec, apply_model_preset(options.spec, "finger-motion"));
  if (euclidean) MOTIONDB_TRY_STATUS(train.spec.set("use_rbm=0;learn_weights=0"));
  train.spec.rbm.seed = options.seed;
  train.spec.triplets.seed = options.seed;
  train.spec.metric.seed = options.seed;
  train.finger = options.finger;
  train.finger.seed = options.seed;
  train.triplets = TripletSource::kFingerMotion;
  MOTIONDB_TRY(const StoreTrainingSet data, store_training_set(store, train));
  return Model::train(data.data, train.spec);
}

namespace {

std::array<std::vector<int>, 2> seams_of(const HandMatches& m) {
  std::array<std::vector<int>, 2> seams;
  for (int s = 0; s < 2; ++s) {
    for (size_t i = 1; i < m[s].size(); ++i) seams[s].push_back(m[s][i].segment.first_frame);
  }
  return seams;
}

}  // namespace

Result<LoadedIndices> in_memory_indices(const Store& store, Model model) {
  LoadedIndices loaded{0, std::move(model), {}, 0, {}};
  for (const auto& [phase, metric] : loaded.model.metrics()) {
    if (phase == Phase::kMotion || phase == Phase::kHold) continue;
    MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
                 store.list_segments(Scheme::kFivePhase, phase));
    if (segments.empty()) continue;
    const FeatureSet features = loaded.model.spec().feature_set;
    Eigen::MatrixXd raw(static_cast<Eigen::Index>(segments.size()),
                        feature_set_dimension(features));
    std::vector<std::int64_t> ids;
    for (size_t i = 0; i < segments.size(); ++i) {
      MOTIONDB_TRY(raw.row(static_cast<Eigen::Index>(i)),
                   feature_row(features, segments[i].features, segments[i].extra));
      ids.push_back(segments[i].id);
    }
    MOTIONDB_TRY(const Eigen::MatrixXd embedded, loaded.model.embed(raw, phase));
    IndexIdentity identity;
    identity.phase = static_cast<std::uint32_t>(phase);
    IndexBuildOptions build;
    build.algorithm = IndexAlgorithm::kLinear;
    MOTIONDB_TRY(PhaseIndex index,
                 PhaseIndex::build(embedded.cast<float>(), std::move(ids), identity, build));
    loaded.indices.emplace(phase, std::move(index));
  }
  return loaded;
}

Result<Output> synthesize(Context& ctx, const HandMatches& m) {
  auto sources = [&](std::int64_t take_id) -> Result<FingerSource> {
    MOTIONDB_TRY(const StoredTake* take, ctx.take(take_id));
    return FingerSource{&take->motion, &take->rig};
  };
  MOTIONDB_TRY(const SynthesisResult result,
               synthesize_fingers(ctx.query_body, ctx.rig, m, sources, ctx.synthesis));
  Output out;
  out.rotations = finger_rotations(result.motion, result.rig);
  out.seams = seams_of(m);
  // A hand without any segment keeps the query's (zeroed) fingers: counts as the rest pose.
  return out;
}

Result<HandMatches> retrieve_from(const Store& store, const LoadedIndices& indices,
                                  const Motion& body, const HandRig& rig, int k, bool same_hand) {
  QueryOptions query;
  query.k = same_hand ? 4 * k : k;
  query.exact = true;
  MOTIONDB_TRY(const QueryResult result, query_motion(store, indices, body, rig, query));
  HandMatches matches;
  for (const QuerySegment& s : result.segments) {
    if (s.matches.empty()) continue;
    QuerySegmentMatches m;
    m.segment = s.segment;
    for (const QueryMatch& q : s.matches) {
      if (same_hand && q.hand != s.segment.hand) continue;
      if (static_cast<int>(m.candidates.size()) == k) break;
      m.candidates.push_back({q.take_id, q.hand, q.first_frame, q.last_frame, q.distance, {}, {}});
    }
    if (m.candidates.empty()) continue;
    matches[static_cast<int>(s.segment.hand)].push_back(std::move(m));
  }
  return matches;
}

Result<HandMatches> retrieve(Context& ctx, const LoadedIndices& indices) {
  return retrieve_from(*ctx.store, indices, ctx.query_body, ctx.rig, ctx.options->k,
                       ctx.options->same_hand);
}

Result<HandMatches> retrieve(Context& ctx, const Model& model) {
  MOTIONDB_TRY(const LoadedIndices indices, in_memory_indices(*ctx.store, model));
  return retrieve(ctx, indices);
}

double segment_finger_error(const HandRotations& rotations, const HandRotations& truth,
                            int first_frame, const std::vector<int>& moving) {
  double sum = 0;
  for (size_t j = 0; j < rotations.size(); ++j) {
    const auto& captured = truth[static_cast<size_t>(first_frame) + j];
    for (const int slot : moving) sum += geodesic_angle(rotations[j][slot], captured[slot]);
  }
  return sum / static_cast<double>(rotations.size() * moving.size()) * 180.0 / M_PI;
}

namespace {

Result<Output> run_model(Context& ctx, const Model& model) {
  MOTIONDB_TRY(const HandMatches matches, retrieve(ctx, model));
  return synthesize(ctx, matches);
}

// A bound, not a method (issue 13): per query segment, the one candidate of `pools` whose fingers,
// warped onto the segment, are closest to the captured ones (mean geodesic angle over the
// segment's frames and the hand's moving joints); then the same synthesis without re-centring.
Result<Output> run_oracle(Context& ctx, const HandMatches& pools) {
  auto sources = [&ctx](std::int64_t take_id) -> Result<FingerSource> {
    MOTIONDB_TRY(const StoredTake* take, ctx.take(take_id));
    return FingerSource{&take->motion, &take->rig};
  };
  CandidateRotations warped(ctx.query_body, ctx.rig, sources, ctx.synthesis.time_warp,
                            ctx.synthesis.rest_correction);
  const std::array<HandRotations, 2> captured = finger_rotations(ctx.captured, ctx.rig);
  HandMatches best;
  for (int s = 0; s < 2; ++s) {
    const std::vector<int> moving = moving_slots(ctx.captured, ctx.rig, static_cast<Side>(s),
                                                 ctx.options->metrics.moving_threshold);
    for (const QuerySegmentMatches& pool : pools[s]) {
      double lowest = std::numeric_limits<double>::infinity();
      size_t chosen = 0;
      for (size_t c = 0; c < pool.candidates.size() && !moving.empty(); ++c) {
        MOTIONDB_TRY(const HandRotations rotations,
                     warped.rotations(pool.segment, pool.candidates[c]));
        const double error =
            segment_finger_error(rotations, captured[s], pool.segment.first_frame, moving);
        if (error < lowest) {
          lowest = error;
          chosen = c;
        }
      }
      best[s].push_back({pool.segment, {pool.candidates[chosen]}});
    }
  }
  ctx.synthesis = without_recentring(ctx.synthesis);
  return synthesize(ctx, best);
}

// Every store segment of the query segment's phase and hand, as candidates.
Result<HandMatches> whole_phase_pools(Context& ctx) {
  MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
               ctx.store->list_segments(Scheme::kFivePhase));
  HandMatches pools;
  for (const Segment& q : ctx.query_five) {
    QuerySegmentMatches m;
    m.segment = q;
    for (const SegmentRecord& s : segments) {
      if (s.segment.phase != q.phase || s.segment.hand != q.hand) continue;
      m.candidates.push_back(
          {s.take_id, s.segment.hand, s.segment.first_frame, s.segment.last_frame, 0.0, {}, {}});
    }
    if (!m.candidates.empty()) pools[static_cast<int>(q.hand)].push_back(std::move(m));
  }
  return pools;
}

Result<Output> run_random_segment(Context& ctx) {
  MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
               ctx.store->list_segments(Scheme::kFivePhase));
  std::mt19937_64 random(ctx.options->seed);
  HandMatches matches;
  for (const Segment& q : ctx.query_five) {
    std::vector<const SegmentRecord*> same_hand, any_hand;
    for (const SegmentRecord& s : segments) {
      if (s.segment.phase != q.phase) continue;
      any_hand.push_back(&s);
      if (s.segment.hand == q.hand) same_hand.push_back(&s);
    }
    const std::vector<const SegmentRecord*>& pool = same_hand.empty() ? any_hand : same_hand;
    if (pool.empty()) continue;
    std::uniform_int_distribution<size_t> pick(0, pool.size() - 1);
    const SegmentRecord& chosen = *pool[pick(random)];
    QuerySegmentMatches m;
    m.segment = q;
    m.candidates.push_back({chosen.take_id,
                            chosen.segment.hand,
                            chosen.segment.first_frame,
                            chosen.segment.last_frame,
                            0.0,
                            {},
                            {}});
    matches[static_cast<int>(q.hand)].push_back(std::move(m));
  }
  return synthesize(ctx, matches);
}

// Store takes that can give fingers to the query rig frame by frame: same skeleton, moving
// fingers.
// The store's finger takes on the query's skeleton; where it has none (a whole take queried
// against takes of other rigs), all its finger takes.
Result<std::vector<const StoredTake*>> finger_source_takes(Context& ctx) {
  MOTIONDB_TRY(const std::vector<TakeRecord> takes, ctx.store->list_takes());
  std::vector<const StoredTake*> same, all;
  for (const TakeRecord& t : takes) {
    if (!t.has_fingers) continue;
    MOTIONDB_TRY(const StoredTake* take, ctx.take(t.id));
    all.push_back(take);
    if (t.skeleton_id == ctx.skeleton_id) same.push_back(take);
  }
  return same.empty() ? all : same;
}

// A stored take's finger rotations in the query rig's layout: its own where it has the query's
// skeleton, else each query joint takes the local rotation of its partner by finger and phalanx
// (retarget_finger_joints; a query joint without a partner at rest), carried as synthesis carries
// it (doc/synthesis.md): through the alignment of the two wrist frames (HandMap, same side) and
// the rest-pose correction (rest_correction.h). With SynthesisOptions::rest_correction off, the
// local rotations are copied as they are (no wrist alignment either), as before that correction.
std::array<HandRotations, 2> rotations_on_query_rig(const Context& ctx, const StoredTake& take) {
  std::array<HandRotations, 2> own = finger_rotations(take.motion, take.rig);
  if (take.record.skeleton_id == ctx.skeleton_id) return own;
  synthesis_internal::TakeContext source(&take.motion, &take.rig);
  synthesis_internal::TakeContext query(&ctx.query_body, &ctx.rig);
  std::array<HandRotations, 2> out;
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    // Off (or a hand without fingers): the identity map and no correction, so carry() copies.
    const bool aligned = ctx.options->synthesis.rest_correction && ctx.rig.arms[s].has_fingers() &&
                         take.rig.arms[s].has_fingers();
    synthesis_internal::HandMap map;
    if (aligned) map = synthesis_internal::make_hand_map(&source, side, &query, side);
    const synthesis_internal::CarriedJoints joints = synthesis_internal::source_joints_for(
        ctx.query_body.skeleton, ctx.rig.arms[s], source, side, map, aligned);
    const std::vector<int> source_joints = take.rig.arms[s].finger_joints();
    // partner[k]: the position of query joint k's partner in the source's layout, or -1.
    std::vector<std::ptrdiff_t> partner(joints.source.size(), -1);
    for (size_t k = 0; k < joints.source.size(); ++k) {
      const auto at = std::find(source_joints.begin(), source_joints.end(), joints.source[k]);
      if (joints.source[k] >= 0 && at != source_joints.end()) {
        partner[k] = at - source_joints.begin();
      }
    }
    out[s].resize(own[s].size());
    for (size_t f = 0; f < own[s].size(); ++f) {
      out[s][f].assign(partner.size(), Eigen::Quaterniond::Identity());
      for (size_t k = 0; k < partner.size(); ++k) {
        if (partner[k] < 0) continue;
        const Eigen::Quaterniond& local = own[s][f][static_cast<size_t>(partner[k])];
        out[s][f][k] = joints.carry(k, map, local);
      }
    }
  }
  return out;
}

Result<Output> run_mean_pose(Context& ctx) {
  MOTIONDB_TRY(const std::vector<const StoredTake*> takes, finger_source_takes(ctx));
  std::vector<std::array<HandRotations, 2>> keep;
  keep.reserve(takes.size());
  for (const StoredTake* take : takes) keep.push_back(rotations_on_query_rig(ctx, *take));
  Output out;
  for (int s = 0; s < 2; ++s) {
    const size_t joints = ctx.rig.arms[s].finger_joints().size();
    std::vector<Eigen::Quaterniond> mean(joints, Eigen::Quaterniond::Identity());
    for (size_t k = 0; k < joints; ++k) {
      std::vector<Eigen::Quaterniond> all;
      for (const auto& rotations : keep) {
        for (const auto& frame : rotations[s]) {
          if (k < frame.size()) all.push_back(frame[k]);
        }
      }
      mean[k] = mean_rotation(all);
    }
    out.rotations[s].assign(static_cast<size_t>(ctx.captured.num_frames()), mean);
  }
  return out;
}

// Root-relative hand tracks of a motion (both sides, where the rig has an arm).
std::array<std::optional<HandTrack>, 2> hand_tracks(const Motion& motion, const HandRig& rig) {
  const PoseTrack relative = root_relative(forward_kinematics(motion));
  std::array<std::optional<HandTrack>, 2> out;
  for (int s = 0; s < 2; ++s) {
    if (!rig.arms[s].has_arm()) continue;
    Result<HandTrack> track = extract_hand_track(motion, relative, rig, static_cast<Side>(s));
    if (track.ok()) out[s] = std::move(track).value();
  }
  return out;
}

// Jörg et al. 2012: two-phase segments described by the wrist's position and orientation
// (jorg_features), standardized over the store, nearest k of the same phase and hand; then the
// same choice by transition cost and synthesis as the method.
Result<Output> run_jorg(Context& ctx) {
  MOTIONDB_TRY(const std::vector<SegmentRecord> segments,
               ctx.store->list_segments(Scheme::kTwoPhase));
  std::map<TakeId, std::array<std::optional<HandTrack>, 2>> tracks;
  std::vector<Eigen::VectorXd> rows;
  std::vector<const SegmentRecord*> row_segment;
  for (const SegmentRecord& s : segments) {
    MOTIONDB_TRY(const StoredTake* take, ctx.take(s.take_id));
    if (!take->rig.arm(s.segment.hand).has_fingers()) continue;
    auto it = tracks.find(s.take_id);
    if (it == tracks.end())
      it = tracks.emplace(s.take_id, hand_tracks(take->motion, take->rig)).first;
    const std::optional<HandTrack>& track = it->second[static_cast<int>(s.segment.hand)];
    if (!track) continue;
    MOTIONDB_TRY(Eigen::VectorXd f, jorg_features(*track, s.segment));
    rows.push_back(std::move(f));
    row_segment.push_back(&s);
  }
  if (rows.empty()) return invalid("jorg2012: the store has no two-phase segments with fingers");
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(kNumJorgFeatures);
  for (const Eigen::VectorXd& r : rows) mean += r;
  mean /= static_cast<double>(rows.size());
  Eigen::VectorXd var = Eigen::VectorXd::Zero(kNumJorgFeatures);
  for (const Eigen::VectorXd& r : rows) var += (r - mean).cwiseAbs2();
  Eigen::VectorXd scale = (var / static_cast<double>(rows.size())).cwiseSqrt();
  for (Eigen::Index i = 0; i < scale.size(); ++i) {
    if (!(scale[i] > 1e-12)) scale[i] = 1;
  }

  const std::array<std::optional<HandTrack>, 2> query_tracks = hand_tracks(ctx.query_body, ctx.rig);
  HandMatches matches;
  for (const DescribedSegment& d : ctx.query_described) {
    if (d.scheme != Scheme::kTwoPhase) continue;
    const std::optional<HandTrack>& track = query_tracks[static_cast<int>(d.segment.hand)];
    if (!track) continue;
    MOTIONDB_TRY(const Eigen::VectorXd q, jorg_features(*track, d.segment));
    std::vector<std::pair<double, size_t>> ranked;
    for (size_t r = 0; r < rows.size(); ++r) {
      const SegmentRecord& s = *row_segment[r];
      if (s.segment.phase != d.segment.phase || s.segment.hand != d.segment.hand) continue;
      ranked.emplace_back(((rows[r] - q).cwiseQuotient(scale)).norm(), r);
    }
    if (ranked.empty()) continue;
    std::sort(ranked.begin(), ranked.end(), [&](const auto& a, const auto& b) {
      return a.first != b.first ? a.first < b.first
                                : row_segment[a.second]->id < row_segment[b.second]->id;
    });
    QuerySegmentMatches m;
    m.segment = d.segment;
    for (size_t i = 0; i < ranked.size() && static_cast<int>(i) < ctx.options->k; ++i) {
      const SegmentRecord& s = *row_segment[ranked[i].second];
      m.candidates.push_back({s.take_id,
                              s.segment.hand,
                              s.segment.first_frame,
                              s.segment.last_frame,
                              ranked[i].first,
                              {},
                              {}});
    }
    matches[static_cast<int>(d.segment.hand)].push_back(std::move(m));
  }
  return synthesize(ctx, matches);
}

// Per-frame arm description for the k-NN regression: shoulder-relative wrist and elbow positions
// (arm lengths), the wrist's root-relative orientation (w >= 0) and the wrist velocity (arm
// lengths per second).
constexpr int kFrameFeatures = 13;

Eigen::MatrixXd frame_features(const HandTrack& track) {
  const int n = track.num_frames();
  const std::vector<Eigen::Vector3d> velocity = differentiate(track.wrist, track.frame_time);
  Eigen::MatrixXd out(n, kFrameFeatures);
  for (int f = 0; f < n; ++f) {
    const Eigen::Vector3d w = (track.wrist[f] - track.shoulder[f]) / track.arm_length;
    const Eigen::Vector3d e = (track.elbow[f] - track.shoulder[f]) / track.arm_length;
    Eigen::Quaterniond q = track.wrist_orientation[f];
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const Eigen::Vector3d v = velocity[f] / track.arm_length;
    out.row(f) << w.transpose(), e.transpose(), q.w(), q.x(), q.y(), q.z(), v.transpose();
  }
  return out;
}

Result<Output> run_frame_knn(Context& ctx) {
  MOTIONDB_TRY(const std::vector<const StoredTake*> takes, finger_source_takes(ctx));
  const std::array<std::optional<HandTrack>, 2> query_tracks = hand_tracks(ctx.query_body, ctx.rig);
  const int frames = ctx.captured.num_frames();
  const int k_wanted = std::max(1, ctx.options->knn_k);
  Output out;
  for (int s = 0; s < 2; ++s) {
    const size_t joints = ctx.rig.arms[s].finger_joints().size();
    out.rotations[s].assign(
        static_cast<size_t>(frames),
        std::vector<Eigen::Quaterniond>(joints, Eigen::Quaterniond::Identity()));
    if (joints == 0 || !query_tracks[s]) continue;
    std::vector<Eigen::MatrixXd> features;
    std::vector<std::array<HandRotations, 2>> rotations;
    for (const StoredTake* take : takes) {
      const std::array<std::optional<HandTrack>, 2> t = hand_tracks(take->motion, take->rig);
      if (!t[s]) continue;
      features.push_back(frame_features(*t[s]));
      rotations.push_back(rotations_on_query_rig(ctx, *take));
    }
    Eigen::Index total = 0;
    for (const Eigen::MatrixXd& f : features) total += f.rows();
    if (total == 0) continue;
    Eigen::MatrixXd all(total, kFrameFeatures);
    std::vector<const std::vector<Eigen::Quaterniond>*> pose_of_row;
    Eigen::Index r = 0;
    for (size_t t = 0; t < features.size(); ++t) {
      all.middleRows(r, features[t].rows()) = features[t];
      r += features[t].rows();
      for (const auto& pose : rotations[t][s]) pose_of_row.push_back(&pose);
    }
    const Eigen::RowVectorXd mean = all.colwise().mean();
    Eigen::RowVectorXd scale =
        ((all.rowwise() - mean).array().square().colwise().mean()).sqrt().matrix();
    for (Eigen::Index i = 0; i < scale.size(); ++i) {
      if (!(scale[i] > 1e-12)) scale[i] = 1;
    }
    const Eigen::MatrixXd standardized = (all.rowwise() - mean).array().rowwise() / scale.array();
    const Eigen::MatrixXd query =
        (frame_features(*query_tracks[s]).rowwise() - mean).array().rowwise() / scale.array();
    const int k = std::min<int>(k_wanted, static_cast<int>(total));
    std::vector<std::pair<double, Eigen::Index>> distances(static_cast<size_t>(total));
    for (int f = 0; f < frames; ++f) {
      for (Eigen::Index i = 0; i < total; ++i) {
        distances[static_cast<size_t>(i)] = {(standardized.row(i) - query.row(f)).squaredNorm(), i};
      }
      std::partial_sort(distances.begin(), distances.begin() + k, distances.end());
      for (size_t j = 0; j < joints; ++j) {
        std::vector<Eigen::Quaterniond> picked;
        for (int n = 0; n < k; ++n) picked.push_back((*pose_of_row[distances[n].second])[j]);
        out.rotations[s][f][j] = mean_rotation(picked);
      }
    }
    for (int f = 1; f < frames; ++f) out.seams[s].push_back(f);  // every frame is its own piece
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The table's runners.

Result<std::optional<Output>> ran(Result<Output> output) {
  if (!output.ok()) return output.error();
  return std::optional<Output>(std::move(output).value());
}

Result<std::optional<Output>> run_oracle_all(Context& ctx, FingerMethodResult*) {
  MOTIONDB_TRY(const HandMatches pools, whole_phase_pools(ctx));
  return ran(run_oracle(ctx, pools));
}

Result<std::optional<Output>> run_oracle_top_k(Context& ctx, FingerMethodResult* result) {
  MOTIONDB_TRY(const LoadedIndices* indices, ctx.default_retrieval());
  result->spec = indices->model.spec().to_string();
  MOTIONDB_TRY(const HandMatches pools, retrieve(ctx, *indices));
  return ran(run_oracle(ctx, pools));
}

Result<std::optional<Output>> run_finger_neighbours(Context& ctx, FingerMethodResult* result) {
  const FingerEvaluationOptions& options = *ctx.options;
  TrainOptions train;
  MOTIONDB_TRY(train.spec, apply_model_preset(options.spec, "finger-neighbours"));
  train.spec.rbm.seed = options.seed;
  train.spec.triplets.seed = options.seed;
  train.spec.metric.seed = options.seed;
  train.triplets = TripletSource::kFingerMotion;
  MOTIONDB_TRY(const StoreTrainingSet data, store_training_set(*ctx.store, train));
  MOTIONDB_TRY(const Model model, Model::train(data.data, train.spec));
  result->spec = train.spec.to_string();
  for (const auto& [phase, metric] : model.metrics()) {
    if (!metric.selection.empty()) {
      ctx.notes->push_back(result->name + " " + phase_name(phase) + ": " + metric.selection);
    }
  }
  return ran(run_model(ctx, model));
}

// Retrieval with the default model, each segment's candidates warped onto it (the paper's path).
Result<std::optional<Output>> run_segment_path(Context& ctx, FingerMethodResult* result) {
  MOTIONDB_TRY(const LoadedIndices* indices, ctx.default_retrieval());
  result->spec = indices->model.spec().to_string();
  MOTIONDB_TRY(const HandMatches matches, retrieve(ctx, *indices));
  return ran(synthesize(ctx, matches));
}

// Whole-gesture matching (issue 25): the default model's retrieval, the query's instances
// aligned with the store's, the fingers planned along the alignments where the store's own
// calibration says they are confident, rests chained at their own speed, the rest by segments.
Result<std::optional<Output>> run_whole_gesture(Context& ctx, FingerMethodResult* result) {
  MOTIONDB_TRY(const LoadedIndices* indices, ctx.default_retrieval());
  result->spec = indices->model.spec().to_string();
  TakeCache cache;
  QueryOptions query;
  query.k = ctx.options->k;
  query.exact = true;
  query.hand_match =
      ctx.options->same_hand ? QueryOptions::HandMatch::kSame : QueryOptions::HandMatch::kModel;
  MOTIONDB_TRY(const InstanceCalibration calibration,
               calibrate_instances(*ctx.store, *indices, query, &cache));
  MOTIONDB_TRY(const QueryResult found, query_motion(*ctx.store, *indices, ctx.query_body, ctx.rig,
                                                     query, ctx.segmentation, &cache));
  MOTIONDB_TRY(const HandMatches plan,
               plan_fingers(*ctx.store, found, ctx.query_body.frame_time, ctx.segmentation,
                            calibration, FingerPlanOptions{}, &cache));
  int instance_pieces = 0;
  for (const auto& hand : plan) {
    for (const QuerySegmentMatches& piece : hand) {
      if (!piece.candidates.empty() && !piece.candidates.front().source_frames.empty() &&
          piece.candidates.front().anchor_weight.has_value()) {
        ++instance_pieces;
      }
    }
  }
  ctx.notes->push_back(result->name + ": calibration " +
                       (calibration.median_cost
                            ? "median cost " + number_text(*calibration.median_cost)
                            : std::string("none")) +
                       " over " + std::to_string(calibration.instances) + " store instances; " +
                       std::to_string(found.instances.size()) + " query instances, " +
                       std::to_string(instance_pieces) + " hand pieces played along an alignment");
  return ran(synthesize(ctx, plan));
}

Result<std::optional<Output>> run_finger_motion(Context& ctx, FingerMethodResult* result) {
  ctx.synthesis = without_recentring(ctx.synthesis);
  return run_segment_path(ctx, result);
}

Result<std::optional<Output>> run_euclidean(Context& ctx, FingerMethodResult* result) {
  MOTIONDB_TRY(const Model model, train_finger_motion(*ctx.store, *ctx.options, true));
  result->spec = model.spec().to_string();
  return ran(run_model(ctx, model));
}

Result<std::optional<Output>> run_transfer(Context& ctx, FingerMethodResult* result) {
  if (ctx.labelled == nullptr || !ctx.labelled_model) {
    ctx.notes->push_back(ctx.labelled == nullptr
                             ? "transfer: skipped (no labelled store given: --model-from)"
                             : "transfer: skipped (" + ctx.labelled->path().string() +
                                   " has no model; run `motiondb index` there)");
    return std::optional<Output>();
  }
  MOTIONDB_TRY(const Model model, ctx.labelled->load_model(*ctx.labelled_model));
  result->description = "the model of " + ctx.labelled->path().string() + " (model " +
                        std::to_string(*ctx.labelled_model) + "), labelled triplets, Sect. 6.3";
  result->spec = model.spec().to_string();
  return ran(run_model(ctx, model));
}

Result<std::optional<Output>> run_mean_pose_baseline(Context& ctx, FingerMethodResult*) {
  return ran(run_mean_pose(ctx));
}

Result<std::optional<Output>> run_random_segment_baseline(Context& ctx, FingerMethodResult*) {
  return ran(run_random_segment(ctx));
}

Result<std::optional<Output>> run_jorg_baseline(Context& ctx, FingerMethodResult*) {
  return ran(run_jorg(ctx));
}

Result<std::optional<Output>> run_frame_knn_baseline(Context& ctx, FingerMethodResult* result) {
  result->description =
      "per-frame k-NN regression from arm features (k = " + std::to_string(ctx.options->knn_k) +
      "), mean of the neighbours' fingers";
  return ran(run_frame_knn(ctx));
}

std::vector<FingerMethod> make_table() {
  return {
      {"default", "method",
       "what motiondb query does: the finger-motion model's retrieval, whole gestures aligned and "
       "carried along their paths where the store's own alignment costs say so, rests chained at "
       "their own speed, the rest by segments; re-centred synthesis",
       run_whole_gesture},
      {"segment-path", "method",
       "the default before whole gestures: each segment's top k time-warped onto it, re-centred "
       "synthesis",
       run_segment_path},
      {"oracle-all", "bound",
       "bound: per segment the best single store segment of its phase and hand, chosen with the "
       "captured fingers",
       run_oracle_all},
      {"oracle-top-k", "bound",
       "bound: per segment the best of the default's top k, chosen with the captured fingers",
       run_oracle_top_k},
      {"finger-neighbours", "method",
       "133 features, RBM units beside them, metric from finger-space target neighbours, C and k "
       "by inner folds on finger error",
       run_finger_neighbours},
      {"finger-rerank", "method",
       "the default's top k re-ranked by a linear prediction of finger error learned from the "
       "store queried against itself",
       run_finger_rerank},
      {"finger-motion", "method",
       "69 features, RBM, metric learned from finger-motion triplets of this store, candidates "
       "played as they are (no re-centring)",
       run_finger_motion},
      {"transfer", "method", "", run_transfer},
      {"euclidean", "method", "69 standardized features, equal weights, same search and synthesis",
       run_euclidean},
      {"mean-pose", "baseline", "the store's mean finger pose in every frame",
       run_mean_pose_baseline},
      {"random-segment", "baseline",
       "a random store segment of the same phase (and hand) per query segment",
       run_random_segment_baseline},
      {"jorg2012", "baseline",
       "Joerg et al. 2012: two-phase segments, wrist position + orientation, top-k + transition "
       "cost",
       run_jorg_baseline},
      {"frame-knn", "baseline", "", run_frame_knn_baseline},
  };
}

}  // namespace

const std::vector<FingerMethod>& finger_method_table() {
  static const std::vector<FingerMethod> table = make_table();
  return table;
}

}  // namespace finger_evaluation_internal

const std::vector<std::string>& finger_evaluation_methods() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& method : finger_evaluation_internal::finger_method_table()) {
      out.push_back(method.name);
    }
    return out;
  }();
  return names;
}

}  // namespace motiondb
