#include "motiondb/rbm.h"

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "learning_codec.h"
#include "learning_random.h"
#include "rbm_sampling.h"

namespace motiondb {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using learning_codec::ByteReader;
using learning_codec::ByteWriter;
using learning_codec::str;

constexpr char kMagic[8] = {'M', 'D', 'B', 'R', 'B', 'M', '\r', '\n'};
// magic, 8 x u32 (version, visible, hidden, epochs, batch_size, cd_k, flags, error count),
// 2 x u64 (seed, training rows), 6 x f64 (rates, momentum, cost, init stddev, threshold).
constexpr std::size_t kHeaderBytes = 8 + 8 * 4 + 2 * 8 + 6 * 8;
constexpr std::uint32_t kFlagSampleHidden = 1u << 0;
constexpr std::uint32_t kFlagSampleVisible = 1u << 1;
// W may hold at most this many entries (1 GiB of doubles).
constexpr std::int64_t kMaxWeights = std::int64_t{1} << 27;
constexpr int kMaxEpochs = 1000000;
constexpr int kMaxCdSteps = 10000;

// Every column j of values set to bias_j: the destination a product then accumulates into, so the
// product needs no zeroed buffer and the bias no pass of its own.
template <class Block, class Bias>
void fill_columns(Block&& values, const Bias& bias) {
  for (Index j = 0; j < values.cols(); ++j) values.col(j).setConstant(bias(j));
}

// The logistic function in place. Eigen's logistic() is, for float, a rational approximation
// accurate to a few ulps that vectorizes without exp (about 3x cheaper than 1 / (1 + exp(-x))).
template <class Block>
void logistic_in_place(Block&& activation) {
  activation.array() = activation.array().logistic();
}

MatrixXd sigmoid(const MatrixXd& activation) {
  return (1.0 + (-activation.array()).exp()).inverse().matrix();
}

// Bernoulli states of probabilities: state 1 where u < p, u a uniform on the 2^24 multiples of
// 2^-24 in [0, 1) (float's resolution there), one per entry in column-major order, two from each
// 64-bit draw (learning_random::draw_words32). One draw per state was the epoch's largest cost
// after its products (doc/performance.md, section 4); the comparison vectorizes.
template <class Probabilities, class States, class Rng>
void sample_bernoulli(const Probabilities& p, States& states, std::vector<std::uint32_t>& words,
                      Rng& rng) {
  assert(p.rows() == states.rows() && p.cols() == states.cols());
  words.resize(static_cast<std::size_t>(p.size()));
  learning_random::draw_words32(rng, words.data(), words.size());
  const std::uint32_t* u = words.data();
  const Index rows = p.rows();
  for (Index j = 0; j < p.cols(); ++j, u += rows) {
    rbm_sampling::bernoulli_states(p.data() + j * p.outerStride(), u,
                                   states.data() + j * states.outerStride(),
                                   static_cast<std::size_t>(rows));
  }
}

template <class Values, class Rng>
void add_standard_normal(Values&& values, Rng& rng) {
  using S = typename std::decay_t<Values>::Scalar;
  for (Index j = 0; j < values.cols(); ++j) {
    for (Index i = 0; i < values.rows(); ++i) {
      values(i, j) += static_cast<S>(learning_random::standard_normal(rng));
    }
  }
}

// CD training state in the precision S of the products (float in Rbm::train, double in the
// exposed rbm_cd_update), and the buffers one update writes, allocated once per batch size.
template <class S>
struct CdWork {
  using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  Matrix weights, weights_velocity;
  Vector visible_bias, hidden_bias, visible_velocity, hidden_velocity;
  // visible: rows [0, b) the batch v0, rows [b, 2b) the reconstruction vk (negated for the
  // gradient); hidden: rows [0, b) P(h | v0), rows [b, 2b) P(h | vk). Stacked, the statistics
  // of Eq. 9 are one product visible^T hidden with 2b terms instead of two with b.
  Matrix visible, hidden, states;
  std::vector<std::uint32_t> uniform_words;  // sample_bernoulli's draws

  void resize_batch(Index rows) {
    if (visible.rows() == 2 * rows) return;
    visible.resize(2 * rows, weights.rows());
    hidden.resize(2 * rows, weights.cols());
    states.resize(rows, weights.cols());
  }
};

template <class S>
CdWork<S> make_work(const RbmTrainingState& state) {
  CdWork<S> work;
  work.weights = state.parameters.weights.cast<S>();
  work.weights_velocity = state.velocity.weights.cast<S>();
  work.visible_bias = state.parameters.visible_bias.cast<S>();
  work.hidden_bias = state.parameters.hidden_bias.cast<S>();
  work.visible_velocity = state.velocity.visible_bias.cast<S>();
  work.hidden_velocity = state.velocity.hidden_bias.cast<S>();
  return work;
}

template <class S>
void store_work(const CdWork<S>& work, RbmTrainingState& state) {
  state.parameters.weights = work.weights.template cast<double>();
  state.velocity.weights = work.weights_velocity.template cast<double>();
  state.parameters.visible_bias = work.visible_bias.template cast<double>();
  state.parameters.hidden_bias = work.hidden_bias.template cast<double>();
  state.velocity.visible_bias = work.visible_velocity.template cast<double>();
  state.velocity.hidden_bias = work.hidden_velocity.template cast<double>();
}

// One CD-k update (doc/learning.md) of the batch in work.visible.topRows(rows), after
// work.resize_batch(rows). Returns the summed squared error of the first reconstruction.
template <class S, class Rng>
double cd_update(CdWork<S>& work, Index rows, const RbmOptions& options, Rng& rng) {
  const auto& w = work.weights;
  auto v0 = work.visible.topRows(rows);
  auto vk = work.visible.bottomRows(rows);
  auto h0 = work.hidden.topRows(rows);
  auto hk = work.hidden.bottomRows(rows);

  // Positive phase: P(h | v0) (Eq. 4) on the data.
  fill_columns(h0, work.hidden_bias);
  h0.noalias() += v0 * w;
  logistic_in_place(h0);
  if (options.sample_hidden) sample_bernoulli(h0, work.states, work.uniform_words, rng);
  double error = 0.0;
  for (int step = 1; step <= options.cd_k; ++step) {
    // Gaussian visible units, unit variance: E[v | h] = W h + b. The chain's hidden states are
    // the samples (or, mean-field, the probabilities of the step before).
    fill_columns(vk, work.visible_bias);
    if (options.sample_hidden) {
      vk.noalias() += work.states * w.transpose();
    } else if (step == 1) {
      vk.noalias() += h0 * w.transpose();
    } else {
      vk.noalias() += hk * w.transpose();
    }
    if (options.sample_visible) add_standard_normal(vk, rng);
    if (step == 1) error = static_cast<double>((v0 - vk).squaredNorm());
    fill_columns(hk, work.hidden_bias);
    hk.noalias() += vk * w;
    logistic_in_place(hk);
    if (step < options.cd_k && options.sample_hidden) {
      sample_bernoulli(hk, work.states, work.uniform_words, rng);
    }
  }

  // Eq. 9: <v h>_0 - <v h>_k, with probabilities for h in both statistics, plus weight decay.
  // The statistics product accumulates straight into the velocity (no gradient buffer).
  const S scale = S(1) / static_cast<S>(rows);
  const auto m = static_cast<S>(options.momentum);
  const auto lr_w = static_cast<S>(options.weight_learning_rate);
  const auto lr_b = static_cast<S>(options.bias_learning_rate);
  work.visible_velocity =
      m * work.visible_velocity + (lr_b * scale) * (v0 - vk).colwise().sum().transpose();
  work.hidden_velocity = m * work.hidden_velocity +
                         (lr_b * scale) * (h0.colwise().sum() - hk.colwise().sum()).transpose();
  vk = -vk;
  work.weights_velocity =
      m * work.weights_velocity - (lr_w * static_cast<S>(options.weight_cost)) * work.weights;
  work.weights_velocity.noalias() += (lr_w * scale) * (work.visible.transpose() * work.hidden);
  work.weights += work.weights_velocity;
  work.visible_bias += work.visible_velocity;
  work.hidden_bias += work.hidden_velocity;
  return error;
}

bool finite_positive(double value) { return std::isfinite(value) && value > 0.0; }
bool finite_nonnegative(double value) { return std::isfinite(value) && value >= 0.0; }

// Empty string if the options are usable, else what is wrong with them.
std::string check_options(const RbmOptions& options) {
  if (options.hidden < 1) return "hidden must be >= 1, got " + std::to_string(options.hidden);
  if (!finite_positive(options.weight_learning_rate)) {
    return "weight_learning_rate must be finite and > 0, got " + str(options.weight_learning_rate);
  }
  if (!finite_nonnegative(options.bias_learning_rate)) {
    return "bias_learning_rate must be finite and >= 0, got " + str(options.bias_learning_rate);
  }
  if (!(options.momentum >= 0.0 && options.momentum < 1.0)) {
    return "momentum must be in [0, 1), got " + str(options.momentum);
  }
  if (!finite_nonnegative(options.weight_cost)) {
    return "weight_cost must be finite and >= 0, got " + str(options.weight_cost);
  }
  if (options.epochs < 1 || options.epochs > kMaxEpochs) {
    return "epochs must be in [1, " + std::to_string(kMaxEpochs) + "], got " +
           std::to_string(options.epochs);
  }
  if (options.batch_size < 1) {
    return "batch_size must be >= 1, got " + std::to_string(options.batch_size);
  }
  if (options.cd_k < 1 || options.cd_k > kMaxCdSteps) {
    return "cd_k must be in [1, " + std::to_string(kMaxCdSteps) + "], got " +
           std::to_string(options.cd_k);
  }
  if (!finite_nonnegative(options.init_weight_stddev)) {
    return "init_weight_stddev must be finite and >= 0, got " + str(options.init_weight_stddev);
  }
  if (!(options.divergence_threshold > 0.0)) {
    return "divergence_threshold must be > 0, got " + str(options.divergence_threshold);
  }
  return {};
}

bool parameters_finite(const RbmParameters& p) {
  return p.weights.allFinite() && p.visible_bias.allFinite() && p.hidden_bias.allFinite();
}

}  // namespace

RbmOptions paper_table2_options() {
  RbmOptions options;
  options.hidden = 750;
  options.weight_learning_rate = 0.05;
  options.bias_learning_rate = 0.1;
  options.momentum = 0.1;
  options.weight_cost = 2e-5;
  return options;
}

double rbm_cd_update(const Eigen::Ref<const MatrixXd>& batch, const RbmOptions& options,
                     RbmTrainingState& state, std::mt19937_64& rng) {
  assert(batch.cols() == state.parameters.weights.rows());
  assert(state.parameters.weights.cols() == state.parameters.hidden_bias.size());
  assert(batch.rows() >= 1);
  CdWork<double> work = make_work<double>(state);
  work.resize_batch(batch.rows());
  work.visible.topRows(batch.rows()) = batch;
  const double error = cd_update(work, batch.rows(), options, rng);
  store_work(work, state);
  return error;
}

Result<Rbm> Rbm::train(const MatrixXd& data, const RbmOptions& options,
                       const std::function<void(int epoch, double error)>& on_epoch) {
  const std::string where = "Rbm::train";
  if (const std::string problem = check_options(options); !problem.empty()) {
    return Error(ErrorCode::kInvalidInput, where, problem);
  }
  if (data.rows() < 1 || data.cols() < 1) {
    return Error(ErrorCode::kInvalidInput, where,
                 "training data must have at least one row and one column, got " +
                     std::to_string(data.rows()) + " x " + std::to_string(data.cols()));
  }
  if (data.cols() > kMaxUnits || options.hidden > kMaxUnits ||
      data.cols() * static_cast<std::int64_t>(options.hidden) > kMaxWeights) {
    return Error(ErrorCode::kLimitExceeded, where,
                 std::to_string(data.cols()) + " visible x " + std::to_string(options.hidden) +
                     " hidden units exceed the limit of " + std::to_string(kMaxWeights) +
                     " weights");
  }
  if (!data.allFinite()) {
    return Error(ErrorCode::kInvalidInput, where, "training data contains NaN or infinity");
  }

  const Index n = data.rows();
  const Index visible = data.cols();
  Rbm rbm;
  rbm.options_ = options;
  rbm.training_rows_ = static_cast<std::int64_t>(n);
  rbm.mean_ = data.colwise().mean().transpose();
  const MatrixXd centered = data.rowwise() - rbm.mean_.transpose();
  rbm.stddev_ = (centered.colwise().squaredNorm() / static_cast<double>(n)).cwiseSqrt().transpose();
  for (Index i = 0; i < visible; ++i) {
    if (!(rbm.stddev_(i) > 1e-12 * std::max(1.0, std::abs(rbm.mean_(i))))) rbm.stddev_(i) = 1.0;
  }
  // The products run in single precision (twice the SIMD width of double; doc/learning.md,
  // "Cost"); statistics, the parameters' initial draw and the stored model stay double.
  // Row-major: each batch gathers whole rows in shuffled order.
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> standardized =
      (centered.array().rowwise() / rbm.stddev_.transpose().array()).matrix().cast<float>();

  // std::mt19937_64's draws for the seed, a block at a time (learning_random.h).
  learning_random::Mt19937_64Blocks rng(options.seed);
  RbmTrainingState state;
  state.parameters.weights.resize(visible, options.hidden);
  double* w = state.parameters.weights.data();
  for (Index i = 0; i < state.parameters.weights.size(); ++i) {
    w[i] = options.init_weight_stddev * learning_random::standard_normal(rng);
  }
  state.parameters.visible_bias = VectorXd::Zero(visible);
  state.parameters.hidden_bias = VectorXd::Zero(options.hidden);
  state.velocity.weights = MatrixXd::Zero(visible, options.hidden);
  state.velocity.visible_bias = VectorXd::Zero(visible);
  state.velocity.hidden_bias = VectorXd::Zero(options.hidden);
  CdWork<float> work = make_work<float>(state);

  std::vector<Index> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), Index{0});
  const Index batch_size = std::min<Index>(options.batch_size, n);
  const double units = static_cast<double>(n) * static_cast<double>(visible);
  auto diverged = [&](int epoch, Index batch_number, double error) {
    return Error(ErrorCode::kInvalidInput, where,
                 "training diverged at epoch " + std::to_string(epoch) + ", batch " +
                     std::to_string(batch_number) + ": reconstruction error " + str(error) +
                     " (threshold " + str(options.divergence_threshold) +
                     ") with weight_learning_rate " + str(options.weight_learning_rate) +
                     " and bias_learning_rate " + str(options.bias_learning_rate) + ", " +
                     std::to_string(options.hidden) +
                     " hidden units; use smaller learning rates (doc/learning.md)");
  };
  for (int epoch = 1; epoch <= options.epochs; ++epoch) {
    learning_random::shuffle(order, rng);
    double squared_error = 0.0;
    for (Index first = 0; first < n; first += batch_size) {
      const Index rows = std::min(batch_size, n - first);
      work.resize_batch(rows);
      for (Index r = 0; r < rows; ++r) {
        work.visible.row(r) = standardized.row(order[static_cast<std::size_t>(first + r)]);
      }
      const double batch_error = cd_update(work, rows, options, rng);
      const double per_unit =
          batch_error / (static_cast<double>(rows) * static_cast<double>(visible));
      if (!std::isfinite(per_unit) || per_unit > options.divergence_threshold) {
        return diverged(epoch, first / batch_size + 1, per_unit);
      }
      squared_error += batch_error;
    }
    const double error = squared_error / units;
    if (!work.weights.allFinite() || !work.visible_bias.allFinite() ||
        !work.hidden_bias.allFinite()) {
      return diverged(epoch, 0, error);
    }
    rbm.errors_.push_back(error);
    if (on_epoch) on_epoch(epoch, error);
  }
  store_work(work, state);
  rbm.parameters_ = std::move(state.parameters);
  return rbm;
}

Result<MatrixXd> Rbm::transform(const MatrixXd& data) const {
  if (data.cols() != visible()) {
    return Error(ErrorCode::kInvalidInput, "Rbm::transform",
                 "input has " + std::to_string(data.cols()) + " columns, the RBM has " +
                     std::to_string(visible()) + " visible units");
  }
  if (!data.allFinite()) {
    return Error(ErrorCode::kInvalidInput, "Rbm::transform", "input contains NaN or infinity");
  }
  const MatrixXd standardized =
      ((data.rowwise() - mean_.transpose()).array().rowwise() / stddev_.transpose().array())
          .matrix();
  return sigmoid((standardized * parameters_.weights).rowwise() +
                 parameters_.hidden_bias.transpose());
}

std::string Rbm::serialize() const {
  ByteWriter out;
  out.bytes(std::string_view(kMagic, sizeof kMagic));
  out.u32(kFormatVersion);
  out.u32(static_cast<std::uint32_t>(visible()));
  out.u32(static_cast<std::uint32_t>(hidden()));
  out.u32(static_cast<std::uint32_t>(options_.epochs));
  out.u32(static_cast<std::uint32_t>(options_.batch_size));
  out.u32(static_cast<std::uint32_t>(options_.cd_k));
  out.u32((options_.sample_hidden ? kFlagSampleHidden : 0u) |
          (options_.sample_visible ? kFlagSampleVisible : 0u));
  out.u32(static_cast<std::uint32_t>(errors_.size()));
  out.u64(options_.seed);
  out.u64(static_cast<std::uint64_t>(training_rows_));
  out.f64(options_.weight_learning_rate);
  out.f64(options_.bias_learning_rate);
  out.f64(options_.momentum);
  out.f64(options_.weight_cost);
  out.f64(options_.init_weight_stddev);
  out.f64(options_.divergence_threshold);
  assert(out.size() == kHeaderBytes);
  for (Index i = 0; i < mean_.size(); ++i) out.f64(mean_(i));
  for (Index i = 0; i < stddev_.size(); ++i) out.f64(stddev_(i));
  const MatrixXd& w = parameters_.weights;
  for (Index i = 0; i < w.rows(); ++i) {
    for (Index j = 0; j < w.cols(); ++j) out.f64(w(i, j));  // row-major: visible unit by unit
  }
  for (Index i = 0; i < parameters_.visible_bias.size(); ++i) out.f64(parameters_.visible_bias(i));
  for (Index j = 0; j < parameters_.hidden_bias.size(); ++j) out.f64(parameters_.hidden_bias(j));
  for (const double e : errors_) out.f64(e);
  return out.finish_with_digest();
}

Result<Rbm> Rbm::deserialize(std::string_view bytes, std::string_view where_view) {
  const learning_codec::BlobChecks check(bytes, where_view, "RBM", "an RBM");
  auto corrupt = [&check](const std::string& what) { return check.corrupt(what); };
  MOTIONDB_TRY(ByteReader in,
               check.header_reader(std::string_view(kMagic, sizeof kMagic), kHeaderBytes));
  std::uint32_t version = 0, visible = 0, hidden = 0, epochs = 0, batch_size = 0, cd_k = 0;
  std::uint32_t flags = 0, error_count = 0;
  std::uint64_t seed = 0, training_rows = 0;
  RbmOptions options;
  // The header fits (checked above), so these reads cannot fail.
  (void)(in.u32(&version) && in.u32(&visible) && in.u32(&hidden) && in.u32(&epochs) &&
         in.u32(&batch_size) && in.u32(&cd_k) && in.u32(&flags) && in.u32(&error_count) &&
         in.u64(&seed) && in.u64(&training_rows) && in.f64(&options.weight_learning_rate) &&
         in.f64(&options.bias_learning_rate) && in.f64(&options.momentum) &&
         in.f64(&options.weight_cost) && in.f64(&options.init_weight_stddev) &&
         in.f64(&options.divergence_threshold));
  if (version != kFormatVersion) return check.unsupported_version(version, kFormatVersion);
  if (visible < 1 || visible > static_cast<std::uint32_t>(kMaxUnits) || hidden < 1 ||
      hidden > static_cast<std::uint32_t>(kMaxUnits)) {
    return corrupt("dimensions " + std::to_string(visible) + " x " + std::to_string(hidden) +
                   " out of range");
  }
  // visible, hidden <= 2^20 and error_count < 2^32: no overflow in 64 bits.
  const std::uint64_t values =
      3ull * visible + std::uint64_t{visible} * hidden + hidden + std::uint64_t{error_count};
  const std::uint64_t expected = kHeaderBytes + 8 * values + learning_codec::kDigestBytes;
  if (auto problem = check.declared_size(expected)) return *problem;

  options.hidden = static_cast<int>(hidden);
  options.epochs = static_cast<int>(std::min<std::uint32_t>(epochs, INT32_MAX));
  options.batch_size = static_cast<int>(std::min<std::uint32_t>(batch_size, INT32_MAX));
  options.cd_k = static_cast<int>(std::min<std::uint32_t>(cd_k, INT32_MAX));
  options.sample_hidden = (flags & kFlagSampleHidden) != 0;
  options.sample_visible = (flags & kFlagSampleVisible) != 0;
  options.seed = seed;
  if ((flags & ~(kFlagSampleHidden | kFlagSampleVisible)) != 0) {
    return corrupt("unknown flags " + std::to_string(flags));
  }
  if (const std::string problem = check_options(options); !problem.empty()) {
    return corrupt("options: " + problem);
  }
  if (error_count > epochs || training_rows < 1 || training_rows > INT64_MAX) {
    return corrupt("inconsistent epoch or row counts");
  }

  Rbm rbm;
  rbm.options_ = options;
  rbm.training_rows_ = static_cast<std::int64_t>(training_rows);
  auto read_vector = [&in](Index size, VectorXd* out) {
    out->resize(size);
    for (Index i = 0; i < size; ++i) (void)in.f64(&(*out)(i));
  };
  read_vector(visible, &rbm.mean_);
  read_vector(visible, &rbm.stddev_);
  rbm.parameters_.weights.resize(visible, hidden);
  for (Index i = 0; i < Index{visible}; ++i) {
    for (Index j = 0; j < Index{hidden}; ++j) (void)in.f64(&rbm.parameters_.weights(i, j));
  }
  read_vector(visible, &rbm.parameters_.visible_bias);
  read_vector(hidden, &rbm.parameters_.hidden_bias);
  rbm.errors_.resize(error_count);
  for (double& e : rbm.errors_) (void)in.f64(&e);
  assert(in.remaining() == learning_codec::kDigestBytes);

  if (!rbm.mean_.allFinite() || !parameters_finite(rbm.parameters_)) {
    return corrupt("non-finite mean or parameters");
  }
  if (!rbm.stddev_.allFinite() || !(rbm.stddev_.array() > 0.0).all()) {
    return corrupt("standard deviations must be finite and > 0");
  }
  for (const double e : rbm.errors_) {
    if (!std::isfinite(e) || e < 0.0) return corrupt("bad reconstruction error " + str(e));
  }
  return rbm;
}

}  // namespace motiondb
