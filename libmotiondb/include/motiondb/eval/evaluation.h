// Gesture-estimation evaluation (Mousas & Anagnostopoulos 2017, Sect. 6): hold segments out of
// the labelled data, train a model on the rest, and estimate each held-out segment's gesture as
// the gesture of its nearest training segment of the same phase under the model's metric (the
// paper's Sect. 5 search, exact). Configurations compared side by side (the compared presets of
// model_spec.h):
//   full                the default model (ModelSpec{}: 69 + context + wrist_pose,
//                       standardized inputs and RBM hidden units weighed together, target-
//                       neighbour triplets, Euclidean prior, C and k by inner cross-validation)
//   paper               the paper's: 69 features, RBM, uniform triplets, 1/2 ||a||^2, C by inner CV
//   no-rbm              full without the RBM
//   jorg2012            wrist position + orientation, two-phase segments, equal weights
//                       (Jörg et al. 2012)
//   euclidean           plain Euclidean distance on the 69 standardized features
//   euclidean-extended  plain Euclidean distance on full's standardized features
// Protocols: leave-one-take-out (every segment of a take held out together), leave-one-out (the
// paper's: one segment at a time) and K take-grouped folds. Folds run on several threads with
// results that do not depend on the thread count. doc/evaluation.md describes the protocol, the
// JSON layout and measured numbers.
//
// Data flow: store (labelled segments, takes) -> load_evaluation_data -> evaluate_configuration
// (Model::train + Model::embed per fold) -> ConfigurationResult -> report_json / report_text /
// confusion_svg -> store (evaluation table, one row per configuration).
#ifndef MOTIONDB_EVALUATION_H_
#define MOTIONDB_EVALUATION_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/model.h"
#include "motiondb/segmentation.h"
#include "motiondb/store.h"

namespace motiondb {

enum class Protocol {
  kLeaveOneTakeOut,  // "loto": one fold per take; a take's segments never train its own estimate
  kLeaveOneOut,      // "loo": one fold per segment (Sect. 6.2); the take's other segments train
  kTakeFolds,        // "kfold": K folds of whole takes, stratified by gesture (see make_folds)
  kGroups,  // "groups": one fold per group of takes (EvaluationOptions::group_pattern), e.g.
            // leave-one-style-out
  kShots,   // "shots": a store of N takes per gesture of one group, queried with the other
            // groups' takes (evaluation_shots.h; make_folds refuses it)
};
const char* protocol_name(Protocol protocol);  // "loto", "loo", "kfold", "groups", "shots"
Result<Protocol> parse_protocol(std::string_view name);

// The labelled segments of one scheme with one description, one row per segment, ordered by
// segment id. Every label is >= 0; label_names are sorted, so label order is alphabetical.
struct EvaluationData {
  FeatureSet feature_set = FeatureSet::kPaper69;
  Scheme scheme = Scheme::kFivePhase;
  Eigen::MatrixXd features;               // rows = segments
  std::vector<std::int64_t> segment_ids;  // per row, increasing
  std::vector<std::int64_t> take_ids;     // per row
  std::vector<std::string> take_names;    // per row (may be empty: no group patterns then)
  std::vector<Phase> phases;              // per row
  std::vector<Side> hands;                // per row
  std::vector<int> labels;                // per row: index into label_names
  std::vector<std::string> label_names;   // sorted gesture names

  int rows() const { return static_cast<int>(segment_ids.size()); }
  // Number of distinct takes.
  int takes() const;
  // kInvalidInput naming the problem if the vectors disagree in size, a label is out of range, a
  // feature is not finite or the segment ids are not strictly increasing.
  Status validate() const;
  // SHA-256 (hex) over the feature set, scheme and every row (id, take, phase, hand, label,
  // features) and the label names: identifies the data an evaluation ran on.
  std::string sha256() const;
};

// Reads every labelled segment of `scheme` from the store. kPaper69: the 69 stored features;
// kPaper69Context, kExtended: the 69 and the stored families after them (kNotFound naming the
// segment and the command to run when a store from before them lacks them).
// kJorgWrist: jorg_features (features.h) computed from the stored takes, each take loaded once
// and its hand tracks extracted once. Unlabelled segments are left out. kNotFound if the store
// has no labelled segment of the scheme; errors of the store or of a take are passed on.
Result<EvaluationData> load_evaluation_data(const Store& store, FeatureSet feature_set,
                                            Scheme scheme);

// The group of every row: the first capture group of `pattern` (ECMAScript) searched in the
// row's take name, numbered by the groups' names in ascending order (the names, if wanted, in
// *names). For Bandai take names like dataset-2_wave-left-hand_active_001, '_([a-z-]+)_[0-9]+$'
// groups by style. kInvalidInput for a bad pattern, one without a capture group, or a take that
// does not match (naming it).
Result<std::vector<int>> row_groups(const EvaluationData& data, const std::string& pattern,
                                    std::vector<std::string>* names = nullptr);

// The held-out rows of every fold. Each row is in exactly one fold; a fold's training rows are
// all rows of the other folds. kLeaveOneTakeOut: one fold per take, in take-id order.
// kLeaveOneOut: one fold per row, in row order. kTakeFolds: takes sorted by (label of the take,
// take id) are dealt round-robin into `folds` folds, so every fold holds takes of every gesture
// with enough takes and no take is split; kInvalidInput unless 2 <= folds <= takes. kGroups: one
// fold per group of `groups` (one entry per row, row_groups), in group order; kInvalidInput
// without groups or with fewer than two.
Result<std::vector<std::vector<int>>> make_folds(const EvaluationData& data, Protocol protocol,
                                                 int folds = 0,
                                                 const std::vector<int>& groups = {});

// The take vote: per take (in take-id order), its label (the most frequent label of its rows) and
// the label most of its rows were estimated as; estimates < 0 do not vote, and ties in either go to
// the smaller label index, i.e. the alphabetically first gesture. vote = -1 if no row of the take
// was estimated. `estimated` has one entry per row of data.
struct TakeVote {
  std::int64_t take_id = 0;
  int label = -1;
  int vote = -1;
};
std::vector<TakeVote> take_votes(const EvaluationData& data, const std::vector<int>& estimated);

// What one fold trained on (EvaluationOptions::on_train), for tests and audits of leakage: the
// rows held out (indices into the EvaluationData), the training rows (the other folds' rows, in
// increasing order), the TrainingSet given to Model::train (row i is training_rows[i]; its
// standardization, RBM, triplets, metric and the inner cross-validation of C and k see only these
// rows; training.groups and training.partitions are the rows' groups and hands) and the trained
// model. fold counts from 0.
struct FoldTraining {
  int fold;
  const std::vector<int>& held_out;
  const std::vector<int>& training_rows;
  const TrainingSet& training;
  const ModelSpec& spec;  // with the fold's seeds
  const Model& model;
};

struct EvaluationOptions {
  Protocol protocol = Protocol::kLeaveOneTakeOut;
  int folds = 0;    // kTakeFolds only: number of folds
  int threads = 1;  // folds trained at once (std::thread); results do not depend on it
  // false (the paper): the nearest training segment of the same phase. true (the default): of
  // the same phase and the same hand (a left-hand segment is only matched with left-hand
  // segments), and the metric learns from triplets whose three segments are of one hand
  // (ModelSpec::same_hand is set to this for every fold), the comparison the search then makes.
  bool match_hand = true;
  // Non-empty: row_groups(data, group_pattern) groups the takes. The kGroups protocol holds out
  // one group per fold; under every protocol target neighbours then come from other groups and
  // the inner folds hold out whole groups (instead of takes).
  std::string group_pattern;
  // Fold f trains with RBM, triplet and metric seeds derived from (seed, f) by SplitMix64; the
  // seeds in the spec are replaced.
  std::uint64_t seed = 1;
  // Called after each finished fold with (done, total), from worker threads one at a time.
  std::function<void(int done, int total)> on_fold;
  // Called once per fold after Model::train succeeded, from worker threads one at a time; the
  // references are valid during the call only.
  std::function<void(const FoldTraining&)> on_train;
};

// Counts of a group of estimates.
struct Tally {
  std::int64_t count = 0;
  std::int64_t correct = 0;
  double accuracy() const {
    return count == 0 ? 0.0 : static_cast<double>(correct) / static_cast<double>(count);
  }
};

// The outcome of one configuration under one protocol.
struct ConfigurationResult {
  std::string name;  // "full", "no-rbm", "jorg2012", "euclidean", or a grid point's name
  ModelSpec spec;    // as trained: as given, same_hand = match_hand (fold seeds not included)
  Protocol protocol = Protocol::kLeaveOneTakeOut;
  int folds = 0;  // number of folds run
  std::uint64_t seed = 1;
  bool match_hand = false;
  std::string group_pattern;
  std::string dataset_sha256;  // EvaluationData::sha256()
  std::vector<std::string> label_names;

  // Per row of the data: the estimated label (-1: no training segment of the row's phase), the
  // segment id of the nearest training segment (-1 if none) and the distance to it.
  std::vector<int> estimated;
  std::vector<std::int64_t> neighbour;
  std::vector<double> distance;

  Tally segments;                        // segment level, every row
  Tally takes;                           // take vote (see evaluate_configuration)
  std::vector<Tally> per_gesture;        // segment level, by true label
  std::vector<Tally> per_gesture_takes;  // take vote, by true label of the take
  std::map<Phase, Tally> per_phase;      // segment level
  // confusion[true][estimated] counts segments; column label_names.size() counts unestimated.
  std::vector<std::vector<std::int64_t>> confusion;
  std::int64_t unestimated = 0;

  // The C and k each fold's metric of each phase was trained with (chosen by inner
  // cross-validation when the spec has inner folds), in (fold, phase) order.
  struct MetricChoice {
    int fold = 0;  // 1-based
    Phase phase = Phase::kP1;
    double c = 0;     // 0: the prior itself won
    int targets = 0;  // 0: not target-neighbour triplets
  };
  std::vector<MetricChoice> metric_choices;

  double wall_seconds = 0;       // the whole configuration
  double train_seconds_sum = 0;  // Model::train summed over folds
  double train_seconds_max = 0;  // slowest fold's Model::train
  // CPU time of the training threads in Model::train, summed over folds: unlike the wall times it
  // does not grow when other processes share the cores.
  double train_cpu_seconds_sum = 0;
};

// Runs one configuration: for every fold, Model::train on the other folds' rows (spec with the
// fold's seeds), embed the training and held-out rows of each phase, and estimate each held-out
// row from its nearest training row of the same phase (and hand, with options.match_hand;
// squared Euclidean distance of the
// embeddings; ties go to the smaller segment id). A phase without a learned metric (fewer than
// spec.min_phase_segments training rows) is searched in the unweighted transform; a phase with
// no training row leaves the row unestimated (counted as wrong). Take vote: a take is estimated
// as the label most of its held-out rows got (ties: the alphabetically first), compared with
// the take's label. Eigen's own threading is set to 1 while the folds run (Eigen::setNbThreads
// is global: do not run other Eigen work in parallel with this call) and restored afterwards.
// kInvalidInput for invalid data or options; errors of Model::train are passed on, naming the
// fold.
Result<ConfigurationResult> evaluate_configuration(const EvaluationData& data,
                                                   const std::string& name, const ModelSpec& spec,
                                                   const EvaluationOptions& options);

// A named configuration of the comparison.
struct Configuration {
  std::string name;
  ModelSpec spec;
};
// The compared presets (model_spec.h) applied to `base` (normally ModelSpec{} with the caller's
// training settings), in order: full, paper, no-rbm, jorg2012, euclidean, euclidean-extended.
std::vector<Configuration> standard_configurations(const ModelSpec& base);
// The preset called `name` applied to `base` (also evaluate's diagnostics: jorg-five-phase,
// euclidean-two-phase, euclidean-clipped, paper-hidden-only); kInvalidInput for another name.
Result<Configuration> standard_configuration(std::string_view name, const ModelSpec& base);

// One axis of the paper's Table 2 RBM grid, swept with the other settings fixed (Fig. 3).
enum class GridAxis { kHidden, kWeightLearningRate, kBiasLearningRate, kMomentum, kWeightCost };
const char* grid_axis_name(GridAxis axis);  // "hidden", "lr1", "lr2", "momentum", "cost"
Result<GridAxis> parse_grid_axis(std::string_view name);
// Table 2's tested values of the axis.
std::vector<double> paper_grid_values(GridAxis axis);
// spec with the axis set to value; kInvalidInput if the value is out of range for the axis.
Result<ModelSpec> with_grid_value(const ModelSpec& spec, GridAxis axis, double value);

struct GridResult {
  GridAxis axis = GridAxis::kHidden;
  std::string configuration;  // the configuration swept (normally "full")
  std::vector<double> values;
  std::vector<ConfigurationResult> results;  // per value, named "<configuration>/<axis>=<value>"
};
// Evaluates `configuration` once per value of the axis.
Result<GridResult> run_grid(const EvaluationData& data, const Configuration& configuration,
                            GridAxis axis, const std::vector<double>& values,
                            const EvaluationOptions& options);

// A data set as the report names it.
struct DataSummary {
  std::string name;  // "five_phase/paper69", "two_phase/jorg_wrist"
  int segments = 0;
  int takes = 0;
  std::vector<std::string> label_names;
  std::map<Phase, int> per_phase;
  std::string sha256;
};
DataSummary summarize(const EvaluationData& data);

// Everything one `motiondb evaluate` run prints.
struct EvaluationReport {
  std::string store;  // path
  Protocol protocol = Protocol::kLeaveOneTakeOut;
  int folds = 0;  // kTakeFolds: K; otherwise 0
  int threads = 1;
  std::uint64_t seed = 1;
  bool match_hand = false;
  ModelSpec base;  // the training settings of every configuration
  std::vector<DataSummary> data;
  std::vector<ConfigurationResult> configurations;
  std::optional<GridResult> grid;
};

// The JSON of one configuration (the store's result_json and an element of "configurations").
// Layout: doc/evaluation.md.
std::string configuration_json(const ConfigurationResult& result);
// {"protocol", "configurations", "grid" (if any), "settings", "data"}; doc/evaluation.md.
std::string report_json(const EvaluationReport& report);
// Human-readable tables: accuracy per configuration, per gesture, per phase, the confusion
// matrix of the first configuration (with the second's rates in parentheses) and the grid.
std::string report_text(const EvaluationReport& report);
// Rows = true gesture, columns = estimated gesture, cells = row-normalized rates of `primary`,
// with `secondary`'s rate in parentheses when given (same label names required; otherwise it is
// ignored). Rows with no segment show "-".
std::string confusion_text(const ConfigurationResult& primary,
                           const ConfigurationResult* secondary);
// The same matrix as a standalone SVG (the paper's Fig. 4): cells shaded by primary's rate.
std::string confusion_svg(const ConfigurationResult& primary, const ConfigurationResult* secondary,
                          const std::string& title);
// Accuracy against the axis value as a table, and as an SVG line plot (the paper's Fig. 3) with
// the take-vote accuracy as a second line and optional horizontal reference lines (name, value).
std::string grid_text(const GridResult& grid);
std::string grid_svg(const GridResult& grid,
                     const std::vector<std::pair<std::string, double>>& references,
                     const std::string& title);

// One line per row of `data`: configuration, segment id, take id, phase, true and estimated
// gesture ("-" if unestimated), nearest training segment id and distance; with a header line.
// result must come from this data.
std::string estimates_tsv(const EvaluationData& data, const ConfigurationResult& result);

// The evaluation table row of a configuration (result_json = configuration_json).
EvaluationRecord evaluation_record(const ConfigurationResult& result);

}  // namespace motiondb

#endif  // MOTIONDB_EVALUATION_H_
