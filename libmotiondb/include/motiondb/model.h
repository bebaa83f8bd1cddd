// The learned model of Mousas & Anagnostopoulos 2017 Sect. 4 as one artefact: standardization of
// the segment features, the optional RBM transform, and one metric (weights a >= 0) per phase.
// embed() maps raw segment features of one phase to the space a phase index searches, where the
// Euclidean distance equals the learned weighted distance: sqrt(a) ⊙ rbm(standardize(x)).
//
// Data flow: store segments -> TrainingSet -> Model::train -> store (model, metric tables)
// -> Model::embed -> phase indices / evaluation.
#ifndef MOTIONDB_MODEL_H_
#define MOTIONDB_MODEL_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/features.h"
#include "motiondb/metric.h"
#include "motiondb/rbm.h"
#include "motiondb/segmentation.h"

namespace motiondb {

// Which description of a segment the model reads.
enum class FeatureSet {
  kPaper69,    // the 69 features of features.h
  kJorgWrist,  // Jörg et al. 2012: wrist position and orientation (jorg_features in features.h)
  kPaper69Context,  // the 69 and the context family (the other hand, where both wrists are)
  kExtended,        // the 69, context and wrist_pose: 133 values (doc/features.md)
};
// "paper69", "jorg_wrist", "paper69+context", "paper69+context+wrist_pose"
const char* feature_set_name(FeatureSet set);
Result<FeatureSet> parse_feature_set(std::string_view name);
// Number of values per segment.
int feature_set_dimension(FeatureSet set);

// The row a model of feature set `set` reads for one segment: the 69, then the set's families in
// the order of features.h (context, wrist_pose). kNotFound if the set needs the extra families
// and `extra` is empty (a store from before they existed: `motiondb segment` computes them);
// kInvalidInput for kJorgWrist, which is computed from the take, not stored.
Result<Eigen::RowVectorXd> feature_row(FeatureSet set, const FeatureVector& features,
                                       const std::optional<ExtraFeatureVector>& extra);

// How the metric's triplets are formed from gesture labels.
enum class TripletRule {
  kUniform,     // the paper's: (f, g) pairs drawn uniformly (labelled_triplets)
  kNeighbours,  // target neighbours and impostors (neighbour_triplets)
  // target neighbours in finger space, impostors the arm space ranks above them
  // (finger_neighbour_triplets; TrainingSet::finger); C and k scored by finger error
  kFingerNeighbours,
};
// "uniform", "neighbours", "finger-neighbours"
const char* triplet_rule_name(TripletRule rule);
Result<TripletRule> parse_triplet_rule(std::string_view name);

// The a0 of the metric's regularizer 1/2 ||a - a0||^2 (MetricOptions::prior_ones).
enum class WeightPrior {
  kZero,       // the paper's 1/2 ||a||^2
  kEuclidean,  // a0 = 1 on the standardized inputs (on the hidden units when they are all the
               // metric sees), 0 on RBM hidden units next to the inputs
};
const char* weight_prior_name(WeightPrior prior);  // "zero", "euclidean"
Result<WeightPrior> parse_weight_prior(std::string_view name);

RbmOptions pipeline_rbm_options();
TripletOptions pipeline_triplet_options();

struct ModelSpec {
  FeatureSet feature_set = FeatureSet::kPaper69;
  Scheme scheme = Scheme::kFivePhase;
  bool use_rbm = true;        // false: standardized features go to the metric directly
  bool learn_weights = true;  // false: every weight is 1 (plain Euclidean on the transform)
  // Standardized features z = (x - mean) / stddev are clipped to [-feature_clip, feature_clip]
  // before the RBM or the metric sees them; 0 = no clipping. The 69 features are heavy-tailed
  // (|z| up to 51 on the Bandai captures): unclipped, one outlier row drives the Gaussian RBM's
  // reconstruction error past its divergence threshold and gives the SVM triplets with huge
  // delta, which the dual solver crawls over. doc/evaluation.md has the measurements. A stored
  // spec without this key (written before it existed) parses as 0, its old behaviour.
  double feature_clip = 3.0;
  // The pipeline's RBM defaults differ from RbmOptions' (the paper's Table 2 but for lr1 0.01) in
  // the learning rates: the paper's 0.05 / 0.1 diverge on standardized features with Gaussian
  // visible units (measured on the default set: reconstruction error 2e72 after one epoch), and
  // lr1 = 0.01 still diverged on a fold of the default set (epoch 3); pipeline_rbm_options() has
  // lr1 0.005 and lr2 0.01, which train stably on clipped features (doc/evaluation.md).
  RbmOptions rbm = pipeline_rbm_options();
  MetricOptions metric;
  // 20000 triplets per phase: training time stays in seconds at 750 dimensions.
  TripletOptions triplets = pipeline_triplet_options();
  int min_phase_segments = 3;  // phases with fewer training segments get no metric
  // The RBM trains on at most this many rows: a uniform sample without replacement, seeded by
  // rbm.seed, kept in row order (0 = every row). Its cost is linear in the rows (50 epochs x 53 us
  // per row at 750 hidden units), and 50,000 rows of 69 features already fix its 52,500 weights
  // many times over; a one-million-segment store then trains in minutes, not hours
  // (doc/performance.md, section 6). Standardization statistics and metric triplets still use
  // every row. A stored spec without this key (written before it existed) parses as 0.
  std::int64_t rbm_max_rows = 50000;

  // --- Learning the metric beyond the paper (doc/learning.md). The struct's defaults are the
  // paper's pipeline as it was first configured; default_model_spec() is what `motiondb index`
  // trains. A stored spec without these keys parses with the defaults here. ---
  TripletRule triplet_rule = TripletRule::kUniform;
  int targets = 3;     // neighbours: k target neighbours per reference
  int impostors = 10;  // neighbours: impostors per reference
  WeightPrior prior = WeightPrior::kZero;
  // With an RBM: the metric weighs the standardized inputs and the hidden units side by side
  // ([z, h]), so that the learned weights choose between them; false: the hidden units only.
  bool rbm_inputs = false;
  // Triplets only among segments of one hand, and the search then compares same-hand segments.
  bool same_hand = false;
  // C (and k, for neighbour triplets) chosen per phase by cross-validation over the training
  // rows, grouped (TrainingSet::groups): each candidate is scored by the 1-nearest-neighbour
  // gesture accuracy on the held-out groups. 0 inner folds: metric.c and targets as given.
  int inner_folds = 0;
  std::vector<double> c_grid = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1};
  std::vector<int> k_grid = {1, 3, 5};
  // The metric of a phase learns from a seeded sample of at most this many of its rows (0: all):
  // neighbour triplets and the inner folds cost rows x rows.
  std::int64_t metric_max_rows = 20000;

  // One line of text: "feature_set=paper69;scheme=five_phase;use_rbm=1;hidden=750;...".
  std::string to_string() const;
  static Result<ModelSpec> parse(std::string_view text);
  // kInvalidInput naming the first setting out of range.
  Status validate() const;
};

// The paper's configuration: 69 features, RBM, uniform label triplets, the paper's regularizer
// 1/2 ||a||^2, C chosen by inner cross-validation. The metric sees the standardized 69 and the
// RBM's hidden units side by side (the SVM weights choose among them, as in the default); with
// rbm_inputs false (the hidden units alone, the literal reading of Sect. 4.1) it scores below
// plain Euclidean distance on the Bandai gestures (doc/evaluation.md, "paper-hidden-only").
ModelSpec paper_model_spec();
// What `motiondb index` trains and `motiondb evaluate` calls "full": the 69, context and
// wrist_pose features; the metric over the standardized inputs and the RBM's hidden units
// together with the Euclidean prior; target-neighbour triplets from other takes of the same hand;
// C and k by inner cross-validation (doc/learning.md has the measurements behind each choice).
ModelSpec default_model_spec();

// Rows of one model's training data: raw features with the phase and label of each row.
struct TrainingSet {
  Eigen::MatrixXd features;              // rows = segments
  std::vector<Phase> phases;             // per row
  std::vector<int> labels;               // per row: index into label_names, -1 = unlabelled
  std::vector<std::string> label_names;  // gesture names
  // Optional, one per row: the group of a row (its take, or its style under a group protocol).
  // Target neighbours come from other groups, and the inner folds hold out whole groups. Empty:
  // every row its own group.
  std::vector<int> groups;
  // Optional, one per row: the hand (static_cast<int>(Side)); with spec.same_hand, triplets stay
  // within one hand. Empty: one partition.
  std::vector<int> partitions;
  // Optional triplets per phase, used instead of label triplets (e.g. from
  // finger-motion similarity for stores without gesture labels). Indices count the rows of that
  // phase only, in their order in `features`.
  std::map<Phase, std::vector<Triplet>> triplets;
  // Optional, one per row: the finger descriptor of the segment (finger_descriptor; an empty
  // vector where the hand has no fingers), for TripletRule::kFingerNeighbours.
  std::vector<Eigen::VectorXd> finger;

  // SHA-256 (hex) over the features, phases and labels: identifies what a model was trained on.
  std::string sha256() const;
};

struct TrainingProgress {
  std::string stage;  // "rbm" or "metric P2" ...
  int step = 0;
  int total = 0;
  double value = 0;  // reconstruction error or objective
};

class Model {
 public:
  // Standardizes, trains the RBM (if spec.use_rbm) on rbm_training_rows(), then learns one metric
  // per phase with at least spec.min_phase_segments rows. Only the rows a phase's triplets refer
  // to are transformed for the metric, so memory stays bounded by the triplet budget whatever the
  // store's size. kInvalidInput if the set is empty or malformed.
  static Result<Model> train(const TrainingSet& data, const ModelSpec& spec,
                             const std::function<void(const TrainingProgress&)>& on_progress = {});
  // The rows (ascending) the RBM of `spec` trains on out of `rows`: all of them when rows <=
  // spec.rbm_max_rows or rbm_max_rows is 0, else a seeded uniform sample of rbm_max_rows rows.
  static std::vector<Eigen::Index> rbm_training_rows(Eigen::Index rows, const ModelSpec& spec);
  // A model from stored parts (store_models.cc); checks the dimensions agree.
  static Result<Model> from_parts(ModelSpec spec, Eigen::VectorXd mean, Eigen::VectorXd stddev,
                                  std::optional<Rbm> rbm, std::map<Phase, MetricWeights> metrics,
                                  std::string where);

  // Standardized, clipped (spec.feature_clip) and RBM-transformed (if the model has one) rows:
  // the space the metric weighs.
  Result<Eigen::MatrixXd> transform(const Eigen::MatrixXd& raw) const;
  // transform() scaled by sqrt(a) of the phase: Euclidean distance there = learned distance.
  // kNotFound if the model has no metric for the phase.
  Result<Eigen::MatrixXd> embed(const Eigen::MatrixXd& raw, Phase phase) const;

  const ModelSpec& spec() const { return spec_; }
  int input_dimension() const { return static_cast<int>(mean_.size()); }
  int output_dimension() const;
  bool has_metric(Phase phase) const { return metrics_.count(phase) != 0; }
  const std::map<Phase, MetricWeights>& metrics() const { return metrics_; }
  const std::optional<Rbm>& rbm() const { return rbm_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& stddev() const { return stddev_; }
  // Number of leading output coordinates whose prior weight is 1 (MetricOptions::prior_ones).
  int prior_ones() const;

 private:
  Model() = default;
  // The metric of one phase (rows: the phase's rows of data).
  Result<MetricWeights> learn_phase(const TrainingSet& data, Phase phase,
                                    const std::vector<int>& rows) const;

  ModelSpec spec_;
  // Standardized and clipped raw features (spec_.feature_clip), the RBM's input.
  Eigen::MatrixXd standardize(const Eigen::MatrixXd& raw) const;

  Eigen::VectorXd mean_, stddev_;  // of the raw features
  std::optional<Rbm> rbm_;
  std::map<Phase, MetricWeights> metrics_;
};

}  // namespace motiondb

#endif  // MOTIONDB_MODEL_H_
