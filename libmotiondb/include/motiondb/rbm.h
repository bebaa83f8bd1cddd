// Restricted Boltzmann machine feature transform (Mousas & Anagnostopoulos 2017, Sect. 4.1,
// Eq. 1-9): the unsupervised pre-processing between the 69 segment features and the learned
// metric. A Gaussian-Bernoulli RBM: real-valued visible units with unit variance on standardized
// features, sigmoid hidden units. Trained by CD-k (Eq. 9) with mini-batches, momentum, weight
// decay (the paper's "cost") and separate learning rates for weights (lr1) and biases (lr2).
// The transform of a feature vector x is the hidden probability vector
//   P(h = 1 | v) = sigmoid(W^T v + c),  v = (x - mean) / stddev          (paper Eq. 4)
// whose dimension (hidden units) is the new feature space. doc/learning.md describes the model,
// the defaults and the serialized layout (normative).
//
// Data flow: store (training features) -> Rbm::train -> Rbm::serialize -> store (model.rbm blob);
// index/query: Rbm::deserialize -> Rbm::transform -> metric scaling -> phase index.
#ifndef MOTIONDB_RBM_H_
#define MOTIONDB_RBM_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"

namespace motiondb {

// Training options. Defaults are the "chosen values" of the paper's Table 2 (hidNum 750, lr2 0.1,
// momentum 0.1, cost 2e-5) except lr1: the paper's 0.05 (and 0.02) diverges with Gaussian
// visible units and 750 hidden units on standardized features (measured on the Bandai and ZEGGS
// captures and on synthetic clusters), 0.01 is stable; paper_table2_options() has the paper's
// exact values. The paper does not give epochs, batch size, k or the weight initialisation, so
// those are ours (doc/learning.md says why).
struct RbmOptions {
  int hidden = 750;                    // hidNum: dimension of the transformed feature space
  double weight_learning_rate = 0.01;  // lr1, for W (paper: 0.05, which diverges here)
  double bias_learning_rate = 0.1;     // lr2, for the visible and hidden biases b, c
  double momentum = 0.1;               // velocity <- momentum * velocity + rate * gradient
  double weight_cost = 2e-5;           // "cost": L2 weight decay on W (not on the biases)
  int epochs = 50;                     // full passes over the training rows
  int batch_size = 32;  // rows per CD update; the last batch of an epoch may be short
  int cd_k = 1;         // Gibbs steps per update (CD-k)
  // true: hidden states in the Gibbs chain are sampled h ~ Bernoulli(P(h|v)) (standard CD).
  // false: the chain uses the probabilities themselves (deterministic mean-field CD; tests).
  bool sample_hidden = true;
  // false (default): the reconstruction is the mean W h + b of the Gaussian p(v|h).
  // true: v ~ N(W h + b, I) is sampled (noisier; the textbook Gibbs step).
  bool sample_visible = false;
  double init_weight_stddev = 0.01;  // W starts N(0, init^2); b and c start at 0
  // Training stops with kInvalidInput as soon as a mini-batch's mean squared reconstruction error
  // exceeds this or is not finite (the error of standardized data reconstructed by its mean is
  // about 1), or a parameter is not finite at the end of an epoch.
  double divergence_threshold = 1e3;
  std::uint64_t seed = 1;  // seeds the std::mt19937_64 for initialisation, shuffling and sampling
};

// The paper's Table 2 exactly (lr1 = 0.05), for reproducing its setting; expect Rbm::train to
// report divergence with it at 750 hidden units.
RbmOptions paper_table2_options();

// The trainable parameters, in the standardized visible space. W is visible x hidden.
struct RbmParameters {
  Eigen::MatrixXd weights;       // W, w_ij joins visible i and hidden j
  Eigen::VectorXd visible_bias;  // b (the paper's a_i)
  Eigen::VectorXd hidden_bias;   // c (the paper's b_j)
};

// Momentum state of training: one velocity per parameter, same shapes as RbmParameters.
struct RbmTrainingState {
  RbmParameters parameters;
  RbmParameters velocity;
};

// One CD-k update on one mini-batch of standardized rows (batch.cols() == visible), in place.
// Exposed so that tests can check an update against a hand computation: Rbm::train runs the same
// code (one template) in single precision once per batch, this is it in double. With
// options.sample_hidden == false and options.sample_visible == false it
// draws nothing from rng and is deterministic. Returns the batch's summed squared reconstruction
// error sum (v0 - v1)^2, v1 being the first reconstruction of the chain. Shapes must agree
// (asserted: this is an internal step, Rbm::train validates its input).
double rbm_cd_update(const Eigen::Ref<const Eigen::MatrixXd>& batch, const RbmOptions& options,
                     RbmTrainingState& state, std::mt19937_64& rng);

class Rbm {
 public:
  // Trains on data (rows = samples, cols = features; at least 1 row and 1 column, all finite).
  // Column mean and population standard deviation come from data and are kept in the model; a
  // column with standard deviation <= 1e-12 * max(1, |mean|) (constant) uses 1. on_epoch, if set,
  // is called after every epoch with the 1-based epoch number and its reconstruction error.
  // Fails with kInvalidInput for bad data or options, kLimitExceeded beyond kMaxUnits units, and
  // kInvalidInput naming the epoch and batch if training diverges (see
  // RbmOptions::divergence_threshold). The CD products run in single precision (doc/learning.md,
  // "Cost"); the statistics and the stored model are double. Same data + options -> identical
  // serialize() bytes for the same build and thread count: Eigen's matrix product blocks
  // differently with one thread than with several, which changes the rounding.
  static Result<Rbm> train(const Eigen::MatrixXd& data, const RbmOptions& options,
                           const std::function<void(int epoch, double error)>& on_epoch = {});

  // Hidden probabilities of the standardized rows: result is data.rows() x hidden(), every entry
  // in [0, 1] (in (0, 1) unless an activation saturates double precision). kInvalidInput if
  // data.cols() != visible() or an entry is not finite.
  Result<Eigen::MatrixXd> transform(const Eigen::MatrixXd& data) const;

  int visible() const { return static_cast<int>(mean_.size()); }
  int hidden() const { return static_cast<int>(parameters_.hidden_bias.size()); }
  const RbmOptions& options() const { return options_; }
  const RbmParameters& parameters() const { return parameters_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& stddev() const { return stddev_; }
  std::int64_t training_rows() const { return training_rows_; }
  // Mean squared reconstruction error per visible unit of each epoch (standardized units), in
  // epoch order; its size is the number of epochs run.
  const std::vector<double>& reconstruction_errors() const { return errors_; }

  // Versioned little-endian blob (doc/learning.md): magic "MDBRBM\r\n", version, dims, options,
  // seed, mean/stddev, W, b, c, errors, SHA-256 of all preceding bytes.
  std::string serialize() const;
  // Parses serialize()'s output. Every count is bounded by the blob size before anything is
  // allocated; kCorrupt naming `where` for a wrong magic, truncation, trailing bytes, a digest
  // mismatch or non-finite values, kUnsupported for another format version.
  static Result<Rbm> deserialize(std::string_view bytes, std::string_view where);

  static constexpr int kMaxUnits = 1 << 20;  // per layer
  static constexpr std::uint32_t kFormatVersion = 1;

 private:
  Rbm() = default;

  RbmOptions options_;
  RbmParameters parameters_;
  Eigen::VectorXd mean_, stddev_;
  std::int64_t training_rows_ = 0;
  std::vector<double> errors_;
};

}  // namespace motiondb

#endif  // MOTIONDB_RBM_H_
