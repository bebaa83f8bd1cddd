// Per-fold training and nearest-neighbour estimation of evaluation.h: evaluate_configuration and
// the threads that run its folds. The data and folds are in evaluation_data.cc, the named
// configurations and the grid in evaluation_configurations.cc, a whole run in evaluation_run.cc,
// the report formats (JSON, text, SVG) in evaluation_report.cc.
#include "motiondb/eval/evaluation.h"

#include <time.h>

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

#include "evaluation_fold.h"
#include "motiondb/features.h"
#include "motiondb/kinematics.h"
#include "motiondb/sha256.h"

namespace motiondb {

namespace evaluation_fold {

namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

std::uint64_t fold_seed(std::uint64_t seed, int fold, std::uint64_t stream) {
  return splitmix64(splitmix64(seed) ^ splitmix64(static_cast<std::uint64_t>(fold) * 4 + stream));
}

ModelSpec fold_spec(const ModelSpec& spec, std::uint64_t seed, int fold, bool match_hand) {
  ModelSpec out = spec;
  out.rbm.seed = fold_seed(seed, fold, 1);
  out.triplets.seed = fold_seed(seed, fold, 2);
  out.metric.seed = fold_seed(seed, fold, 3);
  out.same_hand = match_hand;
  return out;
}

Eigen::MatrixXd gather(const Eigen::MatrixXd& features, const std::vector<int>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), features.cols());
  for (size_t i = 0; i < rows.size(); ++i) {
    out.row(static_cast<Eigen::Index>(i)) = features.row(rows[i]);
  }
  return out;
}

TrainingSet training_set(const EvaluationData& data, const std::vector<int>& rows,
                         const std::vector<int>& groups) {
  TrainingSet training;
  training.features = gather(data.features, rows);
  training.label_names = data.label_names;
  for (int r : rows) {
    const auto i = static_cast<size_t>(r);
    training.phases.push_back(data.phases[i]);
    training.labels.push_back(data.labels[i]);
    training.groups.push_back(groups.empty() ? static_cast<int>(data.take_ids[i]) : groups[i]);
    training.partitions.push_back(static_cast<int>(data.hands[i]));
  }
  return training;
}

}  // namespace evaluation_fold

namespace {

using evaluation_fold::gather;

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

  // Target neighbours come from other groups and the inner folds hold out whole groups: the
  // protocol's groups where it has them, else takes.
  const TrainingSet training = evaluation_fold::training_set(data, train_rows, groups);
  const ModelSpec fold_spec = evaluation_fold::fold_spec(spec, seed, fold, match_hand);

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
      outcome.choices.push_back(
          {fold + 1, phase, prior_only ? 0.0 : metric.options.c, metric.targets});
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
    if (!train_space.ok())
      return Error(train_space.error().code(), where, train_space.error().to_string());
    if (!test_space.ok())
      return Error(test_space.error().code(), where, test_space.error().to_string());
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
      Result<FoldOutcome> outcome = run_fold_guarded(data, folds[static_cast<size_t>(fold)], spec,
                                                     fold, options, groups, on_train);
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
    for (Tally* tally :
         {&result->takes, &result->per_gesture_takes[static_cast<size_t>(take.label)]}) {
      ++tally->count;
      tally->correct += correct ? 1 : 0;
    }
  }
}

}  // namespace

Result<ConfigurationResult> evaluate_configuration(const EvaluationData& data,
                                                   const std::string& name, const ModelSpec& spec,
                                                   const EvaluationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.threads < 1) {
    return Error(ErrorCode::kInvalidInput, "evaluation", "--threads must be at least 1");
  }
  if (spec.feature_set != data.feature_set || spec.scheme != data.scheme) {
    return Error(ErrorCode::kInvalidInput, "evaluation",
                 "configuration '" + name + "' needs " + scheme_name(spec.scheme) + "/" +
                     feature_set_name(spec.feature_set) + " data, got " + scheme_name(data.scheme) +
                     "/" + feature_set_name(data.feature_set));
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
  result.spec.same_hand = options.match_hand;  // what every fold trains with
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

}  // namespace motiondb
