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
#include "motiondb/model_spec.h"
#include "motiondb/rbm.h"
#include "motiondb/segmentation.h"

namespace motiondb {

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
