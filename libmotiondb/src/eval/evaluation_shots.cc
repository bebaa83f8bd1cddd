// evaluate_shots (evaluation_shots.h): the one-shot protocol.
#include "motiondb/eval/evaluation_shots.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "evaluation_fold.h"

namespace motiondb {

namespace {

using evaluation_fold::fold_spec;
using evaluation_fold::gather;
using evaluation_fold::training_set;

// One fold: the store's rows and takes, and the query takes' rows.
struct ShotFold {
  std::string group;
  std::vector<int> store_rows;
  std::set<std::int64_t> store_takes;
  std::set<int> store_labels;
  std::vector<int> query_rows;
};

// The folds on `data`: per group (in group order), the first `shots` takes by name of each label.
std::vector<ShotFold> shot_folds(const EvaluationData& data, const std::vector<int>& groups,
                                 const std::vector<std::string>& group_names, int shots) {
  // Each take's group, label and name (the take's first row).
  struct TakeInfo {
    int group;
    int label;
    std::string name;
  };
  std::map<std::int64_t, TakeInfo> takes;
  for (int r = 0; r < data.rows(); ++r) {
    const auto i = static_cast<size_t>(r);
    takes.emplace(data.take_ids[i], TakeInfo{groups[i], data.labels[i], data.take_names[i]});
  }
  std::vector<ShotFold> folds;
  for (int g = 0; g < static_cast<int>(group_names.size()); ++g) {
    ShotFold fold;
    fold.group = group_names[static_cast<size_t>(g)];
    std::map<int, std::vector<std::pair<std::string, std::int64_t>>> by_label;
    for (const auto& [id, info] : takes) {
      if (info.group == g) by_label[info.label].emplace_back(info.name, id);
    }
    for (auto& [label, named] : by_label) {
      std::sort(named.begin(), named.end());
      for (int n = 0; n < shots && n < static_cast<int>(named.size()); ++n) {
        fold.store_takes.insert(named[static_cast<size_t>(n)].second);
      }
      fold.store_labels.insert(label);
    }
    for (int r = 0; r < data.rows(); ++r) {
      const auto i = static_cast<size_t>(r);
      if (fold.store_takes.count(data.take_ids[i]) > 0) fold.store_rows.push_back(r);
      if (groups[i] != g) fold.query_rows.push_back(r);
    }
    folds.push_back(std::move(fold));
  }
  return folds;
}

// A query row's k nearest store rows of its phase (and hand), nearest first.
struct Retrieval {
  std::map<int, std::vector<int>> neighbours;  // query row -> store rows
};

Result<Retrieval> retrieve(const EvaluationData& data, const ShotFold& fold, const ModelSpec& spec,
                           int fold_index, const ShotsOptions& options) {
  const std::string where = "fold " + std::to_string(fold_index + 1) + " (" + fold.group + ")";
  if (fold.store_rows.empty()) {
    return Error(ErrorCode::kInvalidInput, where, "the store holds no segment");
  }
  const TrainingSet training = training_set(data, fold.store_rows, {});
  const ModelSpec trained_spec = fold_spec(spec, options.seed, fold_index, options.match_hand);
  Result<Model> model = Model::train(training, trained_spec);
  if (!model.ok()) return Error(model.error().code(), where, model.error().to_string());
  using Group = std::pair<Phase, int>;
  const auto group_of = [&](int r) {
    const auto i = static_cast<size_t>(r);
    return Group(data.phases[i], options.match_hand ? static_cast<int>(data.hands[i]) : -1);
  };
  std::map<Group, std::vector<int>> store_of, query_of;
  for (int r : fold.store_rows) store_of[group_of(r)].push_back(r);
  for (int r : fold.query_rows) query_of[group_of(r)].push_back(r);
  Retrieval out;
  for (const auto& [group, rows] : query_of) {
    const auto candidates = store_of.find(group);
    if (candidates == store_of.end()) continue;
    const Phase phase = group.first;
    const bool weighted = model.value().has_metric(phase);
    const Eigen::MatrixXd s_raw = gather(data.features, candidates->second);
    const Eigen::MatrixXd q_raw = gather(data.features, rows);
    MOTIONDB_TRY(const Eigen::MatrixXd s,
                 weighted ? model.value().embed(s_raw, phase) : model.value().transform(s_raw));
    MOTIONDB_TRY(const Eigen::MatrixXd q,
                 weighted ? model.value().embed(q_raw, phase) : model.value().transform(q_raw));
    for (Eigen::Index a = 0; a < q.rows(); ++a) {
      std::vector<std::pair<double, int>> ranked;
      for (Eigen::Index b = 0; b < s.rows(); ++b) {
        ranked.emplace_back((s.row(b) - q.row(a)).squaredNorm(), static_cast<int>(b));
      }
      const size_t keep = std::min(ranked.size(), static_cast<size_t>(options.k));
      std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(keep),
                        ranked.end());
      std::vector<int>& nearest = out.neighbours[rows[static_cast<size_t>(a)]];
      for (size_t n = 0; n < keep; ++n) {
        nearest.push_back(candidates->second[static_cast<size_t>(ranked[n].second)]);
      }
    }
  }
  return out;
}

// Everything a fold's votes read besides the data: segments' frames, the instances, the tracks.
struct Context {
  const Store* store = nullptr;
  std::map<std::int64_t, Segment> segments;  // five-phase, by id
  TakeCache cache;
};

int label_of(const EvaluationData& data, const std::optional<std::string>& gesture) {
  if (!gesture) return -1;
  const auto at = std::lower_bound(data.label_names.begin(), data.label_names.end(), *gesture);
  return at != data.label_names.end() && *at == *gesture
             ? static_cast<int>(at - data.label_names.begin())
             : -1;
}

// The vote of one query take by its instances: hits of its segments propose (kInstances) or every
// store instance competes (kAllInstances).
Result<int> instance_vote(const EvaluationData& data, const ShotFold& fold,
                          const Retrieval* retrieval, std::int64_t take,
                          const std::vector<int>& take_rows, const ShotsConfiguration& config,
                          const ShotsOptions& options, Context* context) {
  const Store& store = *context->store;
  MOTIONDB_TRY(const ArmTracks* tracks, context->cache.arm_tracks(store, take));
  MOTIONDB_TRY(const std::vector<InstanceRecord>* own, context->cache.instances(store, take));
  std::vector<ProposalHit> hits;
  if (retrieval != nullptr) {
    for (int r : take_rows) {
      const auto found = retrieval->neighbours.find(r);
      if (found == retrieval->neighbours.end()) continue;
      const Segment& query_segment = context->segments.at(data.segment_ids[static_cast<size_t>(r)]);
      for (size_t n = 0; n < found->second.size(); ++n) {
        const int s = found->second[n];
        const Segment& hit = context->segments.at(data.segment_ids[static_cast<size_t>(s)]);
        hits.push_back({query_segment, static_cast<int>(n) + 1,
                        data.take_ids[static_cast<size_t>(s)], hit.hand, hit.first_frame,
                        hit.last_frame});
      }
    }
  }
  std::vector<InstanceProposal> every;
  if (config.vote == ShotsConfiguration::Vote::kAllInstances) {
    for (std::int64_t store_take : fold.store_takes) {
      MOTIONDB_TRY(const std::vector<InstanceRecord>* rows,
                   context->cache.instances(store, store_take));
      for (const InstanceRecord& r : *rows) every.push_back({&r, 0.0});
    }
  }
  std::vector<QueryInstance> matched;
  for (const InstanceRecord& record : *own) {
    QueryInstance q;
    q.instance = record.instance;
    std::vector<InstanceProposal> proposals = every;
    AlignmentOptions alignment = options.instances.alignment;
    if (config.vote == ShotsConfiguration::Vote::kInstances) {
      MOTIONDB_TRY(proposals, propose_instances(store, record.instance, hits,
                                                options.instances.proposals, &context->cache));
    } else {
      alignment.position_weight = alignment.orientation_weight = alignment.velocity_weight = 1;
    }
    const double vote_weight =
        config.vote == ShotsConfiguration::Vote::kInstances ? options.instances.vote_weight : 0.0;
    MOTIONDB_TRY(q.matches, align_instance(store, *tracks, record.instance, proposals, alignment, 1,
                                           &context->cache, vote_weight));
    matched.push_back(std::move(q));
  }
  return label_of(data, instance_gesture_vote(matched));
}

// The label most of `estimates` carry (ties: the smaller label), -1 for none.
int majority(const std::vector<int>& estimates, int labels) {
  std::vector<int> count(static_cast<size_t>(labels), 0);
  for (int e : estimates) {
    if (e >= 0) ++count[static_cast<size_t>(e)];
  }
  int best = -1;
  for (int l = 0; l < labels; ++l) {
    if (count[static_cast<size_t>(l)] > 0 && (best < 0 || count[l] > count[best])) best = l;
  }
  return best;
}

void add(Tally* tally, bool correct) {
  ++tally->count;
  tally->correct += correct ? 1 : 0;
}

// One configuration over one fold, added to `result`.
Status run_fold(const EvaluationData& data, const ShotFold& fold, int fold_index,
                const ShotsConfiguration& config, const ShotsOptions& options, Context* context,
                ConfigurationResult* result) {
  const int labels = static_cast<int>(data.label_names.size());
  std::optional<Retrieval> retrieval;
  if (config.vote != ShotsConfiguration::Vote::kAllInstances) {
    MOTIONDB_TRY(retrieval, retrieve(data, fold, config.spec, fold_index, options));
  }
  std::map<std::int64_t, std::vector<int>> rows_of_take;
  for (int r : fold.query_rows) {
    if (fold.store_labels.count(data.labels[static_cast<size_t>(r)]) == 0) continue;
    rows_of_take[data.take_ids[static_cast<size_t>(r)]].push_back(r);
  }
  for (const auto& [take, rows] : rows_of_take) {
    std::vector<int> estimates;
    for (int r : rows) {
      int estimate = -1;
      if (retrieval) {
        const auto found = retrieval->neighbours.find(r);
        if (found != retrieval->neighbours.end() && !found->second.empty()) {
          estimate = data.labels[static_cast<size_t>(found->second.front())];
        }
      }
      estimates.push_back(estimate);
      const int truth = data.labels[static_cast<size_t>(r)];
      if (retrieval) {
        add(&result->segments, estimate == truth);
        add(&result->per_gesture[static_cast<size_t>(truth)], estimate == truth);
        add(&result->per_phase[data.phases[static_cast<size_t>(r)]], estimate == truth);
        ++result->confusion[static_cast<size_t>(truth)]
                           [static_cast<size_t>(estimate < 0 ? labels : estimate)];
        if (estimate < 0) ++result->unestimated;
      }
    }
    int vote = majority(estimates, labels);
    if (config.vote != ShotsConfiguration::Vote::kSegments) {
      MOTIONDB_TRY(const int by_instances,
                   instance_vote(data, fold, retrieval ? &*retrieval : nullptr, take, rows, config,
                                 options, context));
      if (by_instances >= 0 || config.vote == ShotsConfiguration::Vote::kAllInstances) {
        vote = by_instances;
      }
    }
    const int truth = data.labels[static_cast<size_t>(rows.front())];
    add(&result->takes, vote == truth);
    add(&result->per_gesture_takes[static_cast<size_t>(truth)], vote == truth);
  }
  return {};
}

}  // namespace

std::vector<ShotsConfiguration> shots_configurations(const ModelSpec& base) {
  std::vector<ShotsConfiguration> out;
  const auto named = [&](const char* name) { return standard_configuration(name, base).value(); };
  const Configuration full = named("full");
  out.push_back({"full", full.spec, ShotsConfiguration::Vote::kInstances});
  out.push_back({"segment-knn", full.spec, ShotsConfiguration::Vote::kSegments});
  out.push_back({"jorg2012", named("jorg2012").spec, ShotsConfiguration::Vote::kSegments});
  out.push_back({"euclidean", named("euclidean").spec, ShotsConfiguration::Vote::kSegments});
  out.push_back({"instances-unweighted", full.spec, ShotsConfiguration::Vote::kAllInstances});
  return out;
}

Result<EvaluationReport> evaluate_shots(const Store& store,
                                        const std::vector<ShotsConfiguration>& configurations,
                                        const ShotsOptions& options) {
  if (options.shots < 1) {
    return Error(ErrorCode::kInvalidInput, "shots", "--shots must be at least 1");
  }
  if (options.group_pattern.empty()) {
    return Error(ErrorCode::kInvalidInput, "shots", "the shots protocol needs --group-pattern RE");
  }
  if (options.k < 1) return Error(ErrorCode::kInvalidInput, "shots", "k must be at least 1");
  MOTIONDB_TRY_STATUS(check_instance_match_options(options.instances));
  Context context;
  context.store = &store;
  MOTIONDB_TRY(const std::vector<SegmentRecord> records, store.list_segments(Scheme::kFivePhase));
  for (const SegmentRecord& r : records) context.segments.emplace(r.id, r.segment);
  MOTIONDB_TRY(const std::vector<SegmentRecord> two, store.list_segments(Scheme::kTwoPhase));
  for (const SegmentRecord& r : two) context.segments.emplace(r.id, r.segment);

  EvaluationReport report;
  report.store = store.path().string();
  report.protocol = Protocol::kShots;
  report.seed = options.seed;
  report.match_hand = options.match_hand;
  std::map<std::pair<int, int>, EvaluationData> data_sets;
  int done = 0;
  int total = 0;
  for (const ShotsConfiguration& config : configurations) {
    const auto key = std::make_pair(static_cast<int>(config.spec.feature_set),
                                    static_cast<int>(config.spec.scheme));
    if (data_sets.count(key) == 0) {
      MOTIONDB_TRY(EvaluationData loaded,
                   load_evaluation_data(store, config.spec.feature_set, config.spec.scheme));
      report.data.push_back(summarize(loaded));
      data_sets.emplace(key, std::move(loaded));
    }
    const EvaluationData& data = data_sets.at(key);
    std::vector<std::string> group_names;
    MOTIONDB_TRY(const std::vector<int> groups,
                 row_groups(data, options.group_pattern, &group_names));
    if (group_names.size() < 2) {
      return Error(ErrorCode::kInvalidInput, options.group_pattern,
                   "the shots protocol needs at least two groups of takes");
    }
    const std::vector<ShotFold> folds = shot_folds(data, groups, group_names, options.shots);
    if (total == 0) total = static_cast<int>(folds.size() * configurations.size());
    ConfigurationResult result;
    result.name = config.name;
    result.spec = config.spec;
    result.protocol = Protocol::kShots;
    result.folds = static_cast<int>(folds.size());
    result.seed = options.seed;
    result.match_hand = options.match_hand;
    result.group_pattern = options.group_pattern;
    result.dataset_sha256 = data.sha256();
    result.label_names = data.label_names;
    const size_t labels = data.label_names.size();
    result.per_gesture.assign(labels, Tally{});
    result.per_gesture_takes.assign(labels, Tally{});
    result.confusion.assign(labels, std::vector<std::int64_t>(labels + 1, 0));
    const auto start = std::chrono::steady_clock::now();
    for (size_t f = 0; f < folds.size(); ++f) {
      MOTIONDB_TRY_STATUS(
          run_fold(data, folds[f], static_cast<int>(f), config, options, &context, &result));
      if (options.on_fold) options.on_fold(++done, total);
    }
    result.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    report.configurations.push_back(std::move(result));
  }
  return report;
}

}  // namespace motiondb
