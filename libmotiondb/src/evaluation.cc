// Folds, per-fold training and nearest-neighbour estimation of evaluation.h. The report formats
// (JSON, text, SVG) are in evaluation_report.cc.
#include "motiondb/evaluation.h"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>
#include <utility>

#include <time.h>

#include "motiondb/features.h"
#include "motiondb/kinematics.h"
#include "motiondb/sha256.h"

namespace motiondb {

const char* protocol_name(Protocol protocol) {
  switch (protocol) {
    case Protocol::kLeaveOneTakeOut:
      return "loto";
    case Protocol::kLeaveOneOut:
      return "loo";
    case Protocol::kTakeFolds:
      return "kfold";
    case Protocol::kGroups:
      return "groups";
  }
  return "?";
}

Result<Protocol> parse_protocol(std::string_view name) {
  if (name == "loto") return Protocol::kLeaveOneTakeOut;
  if (name == "loo") return Protocol::kLeaveOneOut;
  if (name == "kfold") return Protocol::kTakeFolds;
  if (name == "groups") return Protocol::kGroups;
  return Error(ErrorCode::kInvalidInput, "evaluation",
               "unknown protocol '" + std::string(name) + "' (loto, loo, kfold or groups)");
}

int EvaluationData::takes() const {
  return static_cast<int>(std::set<std::int64_t>(take_ids.begin(), take_ids.end()).size());
}

Status EvaluationData::validate() const {
  const auto n = static_cast<size_t>(segment_ids.size());
  if (take_ids.size() != n || phases.size() != n || hands.size() != n || labels.size() != n ||
      static_cast<size_t>(features.rows()) != n) {
    return Error(ErrorCode::kInvalidInput, "evaluation data",
                 "features, segment ids, take ids, phases, hands and labels must have one entry "
                 "per row");
  }
  if (n == 0 || features.cols() == 0) {
    return Error(ErrorCode::kInvalidInput, "evaluation data", "no segments to evaluate");
  }
  for (size_t i = 0; i < n; ++i) {
    if (labels[i] < 0 || labels[i] >= static_cast<int>(label_names.size())) {
      return Error(ErrorCode::kInvalidInput, "evaluation data",
                   "segment " + std::to_string(segment_ids[i]) + " has no valid label");
    }
    if (i > 0 && segment_ids[i] <= segment_ids[i - 1]) {
      return Error(ErrorCode::kInvalidInput, "evaluation data",
                   "segment ids must be strictly increasing (row " + std::to_string(i) + ")");
    }
  }
  if (!features.allFinite()) {
    return Error(ErrorCode::kInvalidInput, "evaluation data", "features contain NaN or infinity");
  }
  return {};
}

std::string EvaluationData::sha256() const {
  Sha256 hash;
  hash.update(feature_set_name(feature_set));
  hash.update(scheme_name(scheme));
  const std::int64_t rows_count = features.rows();
  const std::int64_t cols = features.cols();
  hash.update(&rows_count, sizeof(rows_count));
  hash.update(&cols, sizeof(cols));
  for (size_t r = 0; r < segment_ids.size() && static_cast<std::int64_t>(r) < rows_count; ++r) {
    hash.update(&segment_ids[r], sizeof(std::int64_t));
    if (r < take_ids.size()) hash.update(&take_ids[r], sizeof(std::int64_t));
    if (r < phases.size()) hash.update(phase_name(phases[r]));
    if (r < hands.size()) hash.update(side_name(hands[r]));
    if (r < labels.size()) hash.update(&labels[r], sizeof(int));
    for (Eigen::Index c = 0; c < cols; ++c) {
      const double value = features(static_cast<Eigen::Index>(r), c);
      hash.update(&value, sizeof(value));
    }
  }
  for (const std::string& name : label_names) hash.update(name.c_str(), name.size() + 1);
  return to_hex(hash.finish());
}

namespace {

// Jörg features of every record of one take, in the records' order.
Status jorg_rows(const Store& store, TakeId take, const std::vector<const SegmentRecord*>& records,
                 std::vector<Eigen::VectorXd>* out) {
  MOTIONDB_TRY(const StoredTake stored, store.load_take(take));
  const PoseTrack poses = root_relative(forward_kinematics(stored.motion));
  std::map<Side, HandTrack> tracks;
  for (const SegmentRecord* record : records) {
    const Side side = record->segment.hand;
    auto track = tracks.find(side);
    if (track == tracks.end()) {
      MOTIONDB_TRY(HandTrack extracted, extract_hand_track(stored.motion, poses, stored.rig, side));
      track = tracks.emplace(side, std::move(extracted)).first;
    }
    auto features = jorg_features(track->second, record->segment);
    if (!features.ok()) {
      return Error(features.error().code(),
                   store.path().string() + ": segment " + std::to_string(record->id),
                   features.error().to_string());
    }
    out->push_back(std::move(features).value());
  }
  return {};
}

}  // namespace

Result<EvaluationData> load_evaluation_data(const Store& store, FeatureSet feature_set,
                                            Scheme scheme) {
  MOTIONDB_TRY(std::vector<SegmentRecord> all, store.list_segments(scheme));
  std::vector<const SegmentRecord*> records;
  for (const SegmentRecord& record : all) {
    if (record.gesture.has_value() && !record.gesture->empty()) records.push_back(&record);
  }
  if (records.empty()) {
    return Error(ErrorCode::kNotFound, store.path().string(),
                 std::string("no labelled segments of scheme ") + scheme_name(scheme) +
                     " (import with --labels or --label-pattern)");
  }
  std::stable_sort(records.begin(), records.end(),
                   [](const SegmentRecord* a, const SegmentRecord* b) { return a->id < b->id; });

  EvaluationData data;
  data.feature_set = feature_set;
  data.scheme = scheme;
  std::set<std::string> names;
  for (const SegmentRecord* record : records) names.insert(*record->gesture);
  data.label_names.assign(names.begin(), names.end());
  std::map<std::string, int> index_of;
  for (size_t i = 0; i < data.label_names.size(); ++i) {
    index_of[data.label_names[i]] = static_cast<int>(i);
  }
  const auto n = static_cast<Eigen::Index>(records.size());
  for (const SegmentRecord* record : records) {
    data.segment_ids.push_back(record->id);
    data.take_ids.push_back(record->take_id);
    data.take_names.push_back(record->take_name);
    data.phases.push_back(record->segment.phase);
    data.hands.push_back(record->segment.hand);
    data.labels.push_back(index_of[*record->gesture]);
  }

  if (feature_set != FeatureSet::kJorgWrist) {
    data.features.resize(n, feature_set_dimension(feature_set));
    for (Eigen::Index r = 0; r < n; ++r) {
      const SegmentRecord& record = *records[static_cast<size_t>(r)];
      auto row = feature_row(feature_set, record.features, record.extra);
      if (!row.ok()) {
        return Error(row.error().code(),
                     store.path().string() + ": segment " + std::to_string(record.id),
                     row.error().what());
      }
      data.features.row(r) = row.value();
    }
  } else {
    std::map<TakeId, std::vector<size_t>> rows_of_take;
    for (size_t r = 0; r < records.size(); ++r) rows_of_take[records[r]->take_id].push_back(r);
    data.features.resize(n, kNumJorgFeatures);
    for (const auto& [take, rows] : rows_of_take) {
      std::vector<const SegmentRecord*> take_records;
      for (size_t r : rows) take_records.push_back(records[r]);
      std::vector<Eigen::VectorXd> features;
      MOTIONDB_TRY_STATUS(jorg_rows(store, take, take_records, &features));
      for (size_t i = 0; i < rows.size(); ++i) {
        data.features.row(static_cast<Eigen::Index>(rows[i])) = features[i].transpose();
      }
    }
  }
  MOTIONDB_TRY_STATUS(data.validate());
  return data;
}

namespace {

// The label of a take: the most frequent label of its rows (ties: the smallest index).
int majority(const std::vector<int>& votes, int labels) {
  std::vector<int> counts(static_cast<size_t>(labels), 0);
  for (int vote : votes) {
    if (vote >= 0 && vote < labels) ++counts[static_cast<size_t>(vote)];
  }
  int best = -1;
  for (int label = 0; label < labels; ++label) {
    if (counts[static_cast<size_t>(label)] == 0) continue;
    if (best < 0 || counts[static_cast<size_t>(label)] > counts[static_cast<size_t>(best)]) {
      best = label;
    }
  }
  return best;
}

std::map<std::int64_t, std::vector<int>> rows_by_take(const EvaluationData& data) {
  std::map<std::int64_t, std::vector<int>> out;
  for (int r = 0; r < data.rows(); ++r) out[data.take_ids[static_cast<size_t>(r)]].push_back(r);
  return out;
}

}  // namespace

std::vector<TakeVote> take_votes(const EvaluationData& data, const std::vector<int>& estimated) {
  const int labels = static_cast<int>(data.label_names.size());
  std::vector<TakeVote> out;
  for (const auto& [take, rows] : rows_by_take(data)) {
    std::vector<int> truths, votes;
    for (int r : rows) {
      truths.push_back(data.labels[static_cast<size_t>(r)]);
      if (static_cast<size_t>(r) < estimated.size()) votes.push_back(estimated[static_cast<size_t>(r)]);
    }
    out.push_back({take, majority(truths, labels), majority(votes, labels)});
  }
  return out;
}

Result<std::vector<int>> row_groups(const EvaluationData& data, const std::string& pattern,
                                    std::vector<std::string>* names) {
  std::regex expression;
  try {
    expression = std::regex(pattern, std::regex::ECMAScript);
  } catch (const std::regex_error& e) {
    return Error(ErrorCode::kInvalidInput, "--group-pattern",
                 "'" + pattern + "' is not a regular expression: " + e.what());
  }
  if (expression.mark_count() < 1) {
    return Error(ErrorCode::kInvalidInput, "--group-pattern",
                 "'" + pattern + "' has no capture group: the first group names the take's group");
  }
  std::map<std::string, int> index_of;
  std::vector<std::string> group_of_row;
  group_of_row.reserve(data.take_names.size());
  for (size_t r = 0; r < data.take_names.size(); ++r) {
    const std::string& take = data.take_names[r];
    std::smatch match;
    if (!std::regex_search(take, match, expression) || !match[1].matched) {
      return Error(ErrorCode::kInvalidInput, "--group-pattern",
                   "take '" + take + "' does not match '" + pattern + "'");
    }
    group_of_row.push_back(match[1].str());
    index_of.emplace(match[1].str(), 0);
  }
  int next = 0;
  for (auto& [name, index] : index_of) index = next++;
  if (names != nullptr) {
    names->clear();
    for (const auto& [name, index] : index_of) names->push_back(name);
  }
  std::vector<int> out;
  out.reserve(group_of_row.size());
  for (const std::string& name : group_of_row) out.push_back(index_of.at(name));
  return out;
}

Result<std::vector<std::vector<int>>> make_folds(const EvaluationData& data, Protocol protocol,
                                                 int folds, const std::vector<int>& groups) {
  MOTIONDB_TRY_STATUS(data.validate());
  std::vector<std::vector<int>> out;
  const auto takes = rows_by_take(data);
  switch (protocol) {
    case Protocol::kGroups: {
      if (groups.size() != static_cast<size_t>(data.rows())) {
        return Error(ErrorCode::kInvalidInput, "evaluation",
                     "the groups protocol needs one group per row (--group-pattern)");
      }
      std::map<int, std::vector<int>> rows_of_group;
      for (int r = 0; r < data.rows(); ++r) rows_of_group[groups[static_cast<size_t>(r)]].push_back(r);
      if (rows_of_group.size() < 2) {
        return Error(ErrorCode::kInvalidInput, "evaluation",
                     "the groups protocol needs at least two groups, the pattern gives " +
                         std::to_string(rows_of_group.size()));
      }
      for (auto& [group, rows] : rows_of_group) out.push_back(rows);
      break;
    }
    case Protocol::kLeaveOneOut:
      for (int r = 0; r < data.rows(); ++r) out.push_back({r});
      break;
    case Protocol::kLeaveOneTakeOut:
      for (const auto& [take, rows] : takes) out.push_back(rows);
      break;
    case Protocol::kTakeFolds: {
      if (folds < 2 || folds > static_cast<int>(takes.size())) {
        return Error(ErrorCode::kInvalidInput, "evaluation",
                     "--folds must be between 2 and the number of takes (" +
                         std::to_string(takes.size()) + "), got " + std::to_string(folds));
      }
      std::vector<std::pair<int, std::int64_t>> order;  // (label of the take, take id)
      for (const auto& [take, rows] : takes) {
        std::vector<int> labels;
        for (int r : rows) labels.push_back(data.labels[static_cast<size_t>(r)]);
        order.emplace_back(majority(labels, static_cast<int>(data.label_names.size())), take);
      }
      std::sort(order.begin(), order.end());
      out.resize(static_cast<size_t>(folds));
      for (size_t i = 0; i < order.size(); ++i) {
        std::vector<int>& fold = out[i % static_cast<size_t>(folds)];
        const std::vector<int>& rows = takes.at(order[i].second);
        fold.insert(fold.end(), rows.begin(), rows.end());
      }
      for (std::vector<int>& fold : out) std::sort(fold.begin(), fold.end());
      break;
    }
  }
  return out;
}

namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Seed of one random stream (1 RBM, 2 triplets, 3 metric) of one fold.
std::uint64_t fold_seed(std::uint64_t seed, int fold, std::uint64_t stream) {
  return splitmix64(splitmix64(seed) ^ splitmix64(static_cast<std::uint64_t>(fold) * 4 + stream));
}

// CPU seconds used by the calling thread so far (0 where the clock is missing).
double thread_cpu_seconds() {
#ifdef CLOCK_THREAD_CPUTIME_ID
  timespec now{};
  if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now) == 0) {
    return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
  }
#endif
  return 0.0;
}

struct FoldOutcome {
  std::vector<int> rows;  // held-out rows
  std::vector<int> estimated;
  std::vector<std::int64_t> neighbour;
  std::vector<double> distance;
  double train_seconds = 0;
  double train_cpu_seconds = 0;
  std::vector<ConfigurationResult::MetricChoice> choices;
};

Eigen::MatrixXd gather(const Eigen::MatrixXd& features, const std::vector<int>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), features.cols());
  for (size_t i = 0; i < rows.size(); ++i) {
    out.row(static_cast<Eigen::Index>(i)) = features.row(rows[i]);
  }
  return out;
}

// Nearest training row (rows of `train`, in increasing segment id order) of each row of `test`:
// the first row with the smallest squared distance, i.e. ties go to the smaller segment id.
void nearest(const Eigen::MatrixXd& train, const Eigen::MatrixXd& test, std::vector<int>* index,
             std::vector<double>* distance) {
  index->assign(static_cast<size_t>(test.rows()), -1);
  distance->assign(static_cast<size_t>(test.rows()), std::numeric_limits<double>::infinity());
  for (Eigen::Index q = 0; q < test.rows(); ++q) {
    double best = std::numeric_limits<double>::infinity();
    int best_row = -1;
    for (Eigen::Index t = 0; t < train.rows(); ++t) {
      const double d = (train.row(t) - test.row(q)).squaredNorm();
      if (d < best) {
        best = d;
        best_row = static_cast<int>(t);
      }
    }
    (*index)[static_cast<size_t>(q)] = best_row;
    (*distance)[static_cast<size_t>(q)] = best_row < 0 ? best : std::sqrt(best);
  }
}

using TrainObserver = std::function<void(const FoldTraining&)>;

Result<FoldOutcome> run_fold(const EvaluationData& data, const std::vector<int>& test_rows,
                             const ModelSpec& spec, int fold, const EvaluationOptions& options,
                             const std::vector<int>& groups, const TrainObserver& on_train) {
  const std::uint64_t seed = options.seed;
  const bool match_hand = options.match_hand;
  const std::string where = "fold " + std::to_string(fold + 1);
  std::vector<char> held_out(static_cast<size_t>(data.rows()), 0);
  for (int r : test_rows) held_out[static_cast<size_t>(r)] = 1;
  std::vector<int> train_rows;
  for (int r = 0; r < data.rows(); ++r) {
    if (!held_out[static_cast<size_t>(r)]) train_rows.push_back(r);
  }
  if (train_rows.empty()) {
    return Error(ErrorCode::kInvalidInput, where, "no training segments outside the fold");
  }

  TrainingSet training;
  training.features = gather(data.features, train_rows);
  training.label_names = data.label_names;
  for (int r : train_rows) {
    const auto i = static_cast<size_t>(r);
    training.phases.push_back(data.phases[i]);
    training.labels.push_back(data.labels[i]);
    // Target neighbours come from other groups and the inner folds hold out whole groups: the
    // protocol's groups where it has them, else takes.
    training.groups.push_back(groups.empty() ? static_cast<int>(data.take_ids[i]) : groups[i]);
    training.partitions.push_back(static_cast<int>(data.hands[i]));
  }
  ModelSpec fold_spec = spec;
  fold_spec.rbm.seed = fold_seed(seed, fold, 1);
  fold_spec.triplets.seed = fold_seed(seed, fold, 2);
  fold_spec.metric.seed = fold_seed(seed, fold, 3);
  fold_spec.same_hand = match_hand;

  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_seconds();
  auto model = Model::train(training, fold_spec);
  FoldOutcome outcome;
  outcome.train_cpu_seconds = thread_cpu_seconds() - cpu_start;
  outcome.train_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!model.ok()) return Error(model.error().code(), where, model.error().to_string());
  if (on_train) on_train({fold, test_rows, train_rows, training, fold_spec, model.value()});
  if (spec.learn_weights) {
    for (const auto& [phase, metric] : model.value().metrics()) {
      // No triplet: the weights are the prior's (C = 0 in the report).
      const bool prior_only = metric.report.triplets == 0 && metric.options.prior_ones > 0;
      outcome.choices.push_back({fold + 1, phase, prior_only ? 0.0 : metric.options.c,
                                 metric.targets});
    }
  }

  // Search groups: the phase, and the hand too when matching hands (-1: any hand).
  using Group = std::pair<Phase, int>;
  auto group_of = [&](int r) {
    const auto i = static_cast<size_t>(r);
    return Group(data.phases[i], match_hand ? static_cast<int>(data.hands[i]) : -1);
  };
  std::map<Group, std::vector<int>> train_of_group, test_of_group;
  for (int r : train_rows) train_of_group[group_of(r)].push_back(r);
  for (int r : test_rows) test_of_group[group_of(r)].push_back(r);
  for (const auto& [group, rows] : test_of_group) {
    const Phase phase = group.first;
    const auto candidates = train_of_group.find(group);
    if (candidates == train_of_group.end()) {
      for (int r : rows) {
        outcome.rows.push_back(r);
        outcome.estimated.push_back(-1);
        outcome.neighbour.push_back(-1);
        outcome.distance.push_back(std::numeric_limits<double>::infinity());
      }
      continue;
    }
    const Eigen::MatrixXd train_raw = gather(data.features, candidates->second);
    const Eigen::MatrixXd test_raw = gather(data.features, rows);
    const bool weighted = model.value().has_metric(phase);
    auto train_space =
        weighted ? model.value().embed(train_raw, phase) : model.value().transform(train_raw);
    auto test_space =
        weighted ? model.value().embed(test_raw, phase) : model.value().transform(test_raw);
    if (!train_space.ok()) return Error(train_space.error().code(), where, train_space.error().to_string());
    if (!test_space.ok()) return Error(test_space.error().code(), where, test_space.error().to_string());
    std::vector<int> index;
    std::vector<double> distance;
    nearest(train_space.value(), test_space.value(), &index, &distance);
    for (size_t i = 0; i < rows.size(); ++i) {
      const int train_row = candidates->second[static_cast<size_t>(index[i])];
      outcome.rows.push_back(rows[i]);
      outcome.estimated.push_back(data.labels[static_cast<size_t>(train_row)]);
      outcome.neighbour.push_back(data.segment_ids[static_cast<size_t>(train_row)]);
      outcome.distance.push_back(distance[i]);
    }
  }
  return outcome;
}

// run_fold with every exception (std::bad_alloc from Eigen, ...) turned into an Error.
Result<FoldOutcome> run_fold_guarded(const EvaluationData& data, const std::vector<int>& rows,
                                     const ModelSpec& spec, int fold,
                                     const EvaluationOptions& options,
                                     const std::vector<int>& groups,
                                     const TrainObserver& on_train) {
  try {
    return run_fold(data, rows, spec, fold, options, groups, on_train);
  } catch (const std::exception& e) {
    return Error(ErrorCode::kInternal, "fold " + std::to_string(fold + 1), e.what());
  } catch (...) {
    return Error(ErrorCode::kInternal, "fold " + std::to_string(fold + 1), "unknown exception");
  }
}

// Sets Eigen's thread count to 1 for its lifetime (fold threads must not start their own).
class EigenSingleThread {
 public:
  EigenSingleThread() : previous_(Eigen::nbThreads()) { Eigen::setNbThreads(1); }
  ~EigenSingleThread() { Eigen::setNbThreads(previous_); }
  EigenSingleThread(const EigenSingleThread&) = delete;
  EigenSingleThread& operator=(const EigenSingleThread&) = delete;

 private:
  int previous_;
};

// Runs every fold on up to `threads` threads; outcomes in fold order.
std::vector<std::optional<Result<FoldOutcome>>> run_folds(
    const EvaluationData& data, const std::vector<std::vector<int>>& folds, const ModelSpec& spec,
    const EvaluationOptions& options, const std::vector<int>& groups) {
  const int total = static_cast<int>(folds.size());
  std::vector<std::optional<Result<FoldOutcome>>> outcomes(folds.size());
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  std::mutex progress_mutex;
  int done = 0;
  std::mutex observer_mutex;
  TrainObserver on_train;
  if (options.on_train) {
    on_train = [&](const FoldTraining& training) {
      std::lock_guard<std::mutex> lock(observer_mutex);
      options.on_train(training);
    };
  }
  auto worker = [&]() {
    for (;;) {
      const int fold = next.fetch_add(1);
      if (fold >= total || failed.load()) return;
      Result<FoldOutcome> outcome =
          run_fold_guarded(data, folds[static_cast<size_t>(fold)], spec, fold, options, groups,
                           on_train);
      if (!outcome.ok()) failed.store(true);
      outcomes[static_cast<size_t>(fold)] = std::move(outcome);
      std::lock_guard<std::mutex> lock(progress_mutex);
      ++done;
      if (options.on_fold) options.on_fold(done, total);
    }
  };
  const EigenSingleThread eigen_single_thread;
  std::vector<std::thread> helpers;
  const int threads = std::max(1, std::min(options.threads, total));
  for (int t = 1; t < threads; ++t) {
    try {
      helpers.emplace_back(worker);
    } catch (const std::system_error&) {
      break;  // fewer threads; the results are the same
    }
  }
  worker();
  for (std::thread& helper : helpers) helper.join();
  return outcomes;
}

void tally_results(const EvaluationData& data, ConfigurationResult* result) {
  const int labels = static_cast<int>(data.label_names.size());
  result->per_gesture.assign(static_cast<size_t>(labels), Tally{});
  result->per_gesture_takes.assign(static_cast<size_t>(labels), Tally{});
  result->confusion.assign(static_cast<size_t>(labels),
                           std::vector<std::int64_t>(static_cast<size_t>(labels) + 1, 0));
  for (int r = 0; r < data.rows(); ++r) {
    const auto i = static_cast<size_t>(r);
    const int truth = data.labels[i];
    const int estimate = result->estimated[i];
    const bool correct = estimate == truth;
    for (Tally* tally : {&result->segments, &result->per_gesture[static_cast<size_t>(truth)],
                         &result->per_phase[data.phases[i]]}) {
      ++tally->count;
      tally->correct += correct ? 1 : 0;
    }
    const int column = estimate < 0 ? labels : estimate;
    ++result->confusion[static_cast<size_t>(truth)][static_cast<size_t>(column)];
    if (estimate < 0) ++result->unestimated;
  }
  for (const TakeVote& take : take_votes(data, result->estimated)) {
    const bool correct = take.vote == take.label;
    for (Tally* tally : {&result->takes, &result->per_gesture_takes[static_cast<size_t>(take.label)]}) {
      ++tally->count;
      tally->correct += correct ? 1 : 0;
    }
  }
}

}  // namespace

Result<ConfigurationResult> evaluate_configuration(const EvaluationData& data,
                                                   const std::string& name,
                                                   const ModelSpec& spec,
                                                   const EvaluationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.threads < 1) {
    return Error(ErrorCode::kInvalidInput, "evaluation", "--threads must be at least 1");
  }
  if (spec.feature_set != data.feature_set || spec.scheme != data.scheme) {
    return Error(ErrorCode::kInvalidInput, "evaluation",
                 "configuration '" + name + "' needs " + scheme_name(spec.scheme) + "/" +
                     feature_set_name(spec.feature_set) + " data, got " +
                     scheme_name(data.scheme) + "/" + feature_set_name(data.feature_set));
  }
  std::vector<int> groups;
  if (!options.group_pattern.empty()) {
    MOTIONDB_TRY(groups, row_groups(data, options.group_pattern));
  }
  MOTIONDB_TRY(const std::vector<std::vector<int>> folds,
               make_folds(data, options.protocol, options.folds, groups));

  ConfigurationResult result;
  result.name = name;
  result.spec = spec;
  result.protocol = options.protocol;
  result.folds = static_cast<int>(folds.size());
  result.seed = options.seed;
  result.match_hand = options.match_hand;
  result.group_pattern = options.group_pattern;
  result.dataset_sha256 = data.sha256();
  result.label_names = data.label_names;
  const auto rows = static_cast<size_t>(data.rows());
  result.estimated.assign(rows, -1);
  result.neighbour.assign(rows, -1);
  result.distance.assign(rows, std::numeric_limits<double>::infinity());

  auto outcomes = run_folds(data, folds, spec, options, groups);
  for (auto& outcome : outcomes) {
    if (outcome.has_value() && !outcome->ok()) {
      return Error(outcome->error().code(), "evaluation of '" + name + "'",
                   outcome->error().to_string());
    }
  }
  for (auto& outcome : outcomes) {
    if (!outcome.has_value()) {
      return Error(ErrorCode::kInternal, "evaluation of '" + name + "'", "a fold did not run");
    }
    const FoldOutcome& fold = outcome->value();
    for (size_t i = 0; i < fold.rows.size(); ++i) {
      const auto r = static_cast<size_t>(fold.rows[i]);
      result.estimated[r] = fold.estimated[i];
      result.neighbour[r] = fold.neighbour[i];
      result.distance[r] = fold.distance[i];
    }
    result.metric_choices.insert(result.metric_choices.end(), fold.choices.begin(),
                                 fold.choices.end());
    result.train_seconds_sum += fold.train_seconds;
    result.train_cpu_seconds_sum += fold.train_cpu_seconds;
    result.train_seconds_max = std::max(result.train_seconds_max, fold.train_seconds);
  }
  tally_results(data, &result);
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

namespace {

Configuration make_configuration(const char* name, const ModelSpec& base, FeatureSet set,
                                 Scheme scheme, bool rbm, bool weights) {
  Configuration configuration{name, base};
  configuration.spec.feature_set = set;
  configuration.spec.scheme = scheme;
  configuration.spec.use_rbm = rbm;
  configuration.spec.learn_weights = weights;
  // The equal-weight baselines are defined on plainly standardized features: no clipping.
  if (!rbm && !weights) configuration.spec.feature_clip = 0.0;
  return configuration;
}

}  // namespace

std::vector<Configuration> diagnostic_configurations(const ModelSpec& base) {
  return {
      make_configuration("jorg-five-phase", base, FeatureSet::kJorgWrist, Scheme::kFivePhase,
                         false, false),
      make_configuration("euclidean-two-phase", base, FeatureSet::kPaper69, Scheme::kTwoPhase,
                         false, false),
      [&] {
        Configuration clipped = make_configuration("euclidean-clipped", base, FeatureSet::kPaper69,
                                                   Scheme::kFivePhase, false, false);
        clipped.spec.feature_clip = base.feature_clip;
        return clipped;
      }(),
  };
}

std::vector<Configuration> standard_configurations(const ModelSpec& base) {
  auto make = [&](const char* name, FeatureSet set, Scheme scheme, bool rbm, bool weights) {
    return make_configuration(name, base, set, scheme, rbm, weights);
  };
  // full: the base as given (default_model_spec() unless the caller changed it).
  Configuration full{"full", base};
  Configuration paper{"paper", base};
  const ModelSpec paper_spec = paper_model_spec();
  paper.spec.feature_set = paper_spec.feature_set;
  paper.spec.use_rbm = true;
  paper.spec.learn_weights = true;
  paper.spec.rbm_inputs = paper_spec.rbm_inputs;
  paper.spec.triplet_rule = paper_spec.triplet_rule;
  paper.spec.prior = paper_spec.prior;
  paper.spec.c_grid = paper_spec.c_grid;
  Configuration no_rbm{"no-rbm", base};
  no_rbm.spec.use_rbm = false;
  no_rbm.spec.rbm_inputs = false;
  return {
      full,
      paper,
      no_rbm,
      make("jorg2012", FeatureSet::kJorgWrist, Scheme::kTwoPhase, false, false),
      make("euclidean", FeatureSet::kPaper69, Scheme::kFivePhase, false, false),
      make("euclidean-extended", base.feature_set, Scheme::kFivePhase, false, false),
  };
}

Result<Configuration> standard_configuration(std::string_view name, const ModelSpec& base) {
  for (const auto& list : {standard_configurations(base), diagnostic_configurations(base)}) {
    for (const Configuration& configuration : list) {
      if (configuration.name == name) return configuration;
    }
  }
  return Error(ErrorCode::kInvalidInput, "evaluation",
               "unknown configuration '" + std::string(name) +
                   "' (full, paper, no-rbm, jorg2012, euclidean, euclidean-extended, jorg-five-phase, "
                   "euclidean-two-phase, euclidean-clipped)");
}

const char* grid_axis_name(GridAxis axis) {
  switch (axis) {
    case GridAxis::kHidden:
      return "hidden";
    case GridAxis::kWeightLearningRate:
      return "lr1";
    case GridAxis::kBiasLearningRate:
      return "lr2";
    case GridAxis::kMomentum:
      return "momentum";
    case GridAxis::kWeightCost:
      return "cost";
  }
  return "?";
}

Result<GridAxis> parse_grid_axis(std::string_view name) {
  for (GridAxis axis : {GridAxis::kHidden, GridAxis::kWeightLearningRate,
                        GridAxis::kBiasLearningRate, GridAxis::kMomentum, GridAxis::kWeightCost}) {
    if (name == grid_axis_name(axis)) return axis;
  }
  return Error(ErrorCode::kInvalidInput, "evaluation",
               "unknown grid axis '" + std::string(name) + "' (hidden, lr1, lr2, momentum, cost)");
}

std::vector<double> paper_grid_values(GridAxis axis) {
  switch (axis) {
    case GridAxis::kHidden:
      return {50, 100, 250, 500, 750, 1000, 1500, 2000};
    case GridAxis::kWeightLearningRate:
    case GridAxis::kBiasLearningRate:
      return {0.02, 0.05, 0.1, 0.25, 0.5};
    case GridAxis::kMomentum:
      return {0.05, 0.1, 0.25};
    case GridAxis::kWeightCost:
      return {0.00002, 0.00005, 0.0001, 0.001, 0.01};
  }
  return {};
}

Result<ModelSpec> with_grid_value(const ModelSpec& spec, GridAxis axis, double value) {
  auto bad = [&](const char* rule) {
    std::ostringstream text;
    text << "grid value " << value << " for " << grid_axis_name(axis) << " " << rule;
    return Error(ErrorCode::kInvalidInput, "evaluation", text.str());
  };
  if (!std::isfinite(value)) return bad("is not finite");
  ModelSpec out = spec;
  switch (axis) {
    case GridAxis::kHidden:
      if (value < 1 || value > Rbm::kMaxUnits || value != std::floor(value)) {
        return bad("must be a whole number of units");
      }
      out.rbm.hidden = static_cast<int>(value);
      break;
    case GridAxis::kWeightLearningRate:
      if (!(value > 0)) return bad("must be positive");
      out.rbm.weight_learning_rate = value;
      break;
    case GridAxis::kBiasLearningRate:
      if (!(value > 0)) return bad("must be positive");
      out.rbm.bias_learning_rate = value;
      break;
    case GridAxis::kMomentum:
      if (value < 0 || value >= 1) return bad("must be in [0, 1)");
      out.rbm.momentum = value;
      break;
    case GridAxis::kWeightCost:
      if (value < 0) return bad("must not be negative");
      out.rbm.weight_cost = value;
      break;
  }
  return out;
}

Result<GridResult> run_grid(const EvaluationData& data, const Configuration& configuration,
                            GridAxis axis, const std::vector<double>& values,
                            const EvaluationOptions& options) {
  if (!configuration.spec.use_rbm) {
    return Error(ErrorCode::kInvalidInput, "evaluation",
                 "the grid sweeps RBM settings; configuration '" + configuration.name +
                     "' has no RBM");
  }
  if (values.empty()) return Error(ErrorCode::kInvalidInput, "evaluation", "no grid values");
  GridResult grid;
  grid.axis = axis;
  grid.configuration = configuration.name;
  for (double value : values) {
    MOTIONDB_TRY(const ModelSpec spec, with_grid_value(configuration.spec, axis, value));
    std::ostringstream name;
    name << configuration.name << "/" << grid_axis_name(axis) << "=" << value;
    MOTIONDB_TRY(ConfigurationResult result,
                 evaluate_configuration(data, name.str(), spec, options));
    grid.values.push_back(value);
    grid.results.push_back(std::move(result));
  }
  return grid;
}

DataSummary summarize(const EvaluationData& data) {
  DataSummary summary;
  summary.name = std::string(scheme_name(data.scheme)) + "/" + feature_set_name(data.feature_set);
  summary.segments = data.rows();
  summary.takes = data.takes();
  summary.label_names = data.label_names;
  for (Phase phase : data.phases) ++summary.per_phase[phase];
  summary.sha256 = data.sha256();
  return summary;
}

}  // namespace motiondb
