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
#include "motiondb/metric.h"
#include "motiondb/rbm.h"
#include "motiondb/segmentation.h"

namespace motiondb {

// Which description of a segment the model reads.
enum class FeatureSet {
  kPaper69,    // the 69 features of features.h
  kJorgWrist,  // Jörg et al. 2012: wrist position and orientation (jorg_features in features.h)
};
const char* feature_set_name(FeatureSet set);  // "paper69", "jorg_wrist"
Result<FeatureSet> parse_feature_set(std::string_view name);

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

  // One line of text: "feature_set=paper69;scheme=five_phase;use_rbm=1;hidden=750;...".
  std::string to_string() const;
  static Result<ModelSpec> parse(std::string_view text);
};

// Rows of one model's training data: raw features with the phase and label of each row.
struct TrainingSet {
  Eigen::MatrixXd features;              // rows = segments
  std::vector<Phase> phases;             // per row
  std::vector<int> labels;               // per row: index into label_names, -1 = unlabelled
  std::vector<std::string> label_names;  // gesture names
  // Optional triplets per phase, used instead of label triplets (e.g. from
  // finger-motion similarity for stores without gesture labels). Indices count the rows of that
  // phase only, in their order in `features`.
  std::map<Phase, std::vector<Triplet>> triplets;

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

 private:
  Model() = default;

  ModelSpec spec_;
  // Standardized and clipped raw features (spec_.feature_clip), the RBM's input.
  Eigen::MatrixXd standardize(const Eigen::MatrixXd& raw) const;

  Eigen::VectorXd mean_, stddev_;  // of the raw features
  std::optional<Rbm> rbm_;
  std::map<Phase, MetricWeights> metrics_;
};

}  // namespace motiondb

#endif  // MOTIONDB_MODEL_H_
