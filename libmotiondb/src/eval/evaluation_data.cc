// The data side of evaluation.h: protocol names, EvaluationData (checks, hash), reading the
// labelled segments of a store (with Jörg's wrist features computed from the takes), take votes,
// row groups and folds, and the summary a report names a data set by.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "motiondb/eval/evaluation.h"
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
    case Protocol::kShots:
      return "shots";
  }
  return "?";
}

Result<Protocol> parse_protocol(std::string_view name) {
  if (name == "loto") return Protocol::kLeaveOneTakeOut;
  if (name == "loo") return Protocol::kLeaveOneOut;
  if (name == "kfold") return Protocol::kTakeFolds;
  if (name == "groups") return Protocol::kGroups;
  if (name == "shots") return Protocol::kShots;
  return Error(ErrorCode::kInvalidInput, "evaluation",
               "unknown protocol '" + std::string(name) + "' (loto, loo, kfold, groups or shots)");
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
      if (static_cast<size_t>(r) < estimated.size())
        votes.push_back(estimated[static_cast<size_t>(r)]);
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
    case Protocol::kShots:
      return Error(ErrorCode::kInvalidInput, "evaluation",
                   "the shots protocol trains on one group and queries the others: "
                   "evaluate_shots (evaluation_shots.h), not make_folds");
    case Protocol::kGroups: {
      if (groups.size() != static_cast<size_t>(data.rows())) {
        return Error(ErrorCode::kInvalidInput, "evaluation",
                     "the groups protocol needs one group per row (--group-pattern)");
      }
      std::map<int, std::vector<int>> rows_of_group;
      for (int r = 0; r < data.rows(); ++r)
        rows_of_group[groups[static_cast<size_t>(r)]].push_back(r);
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
