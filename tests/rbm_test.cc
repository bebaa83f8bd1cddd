#include "motiondb/rbm.h"

#include <Eigen/Core>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "../libmotiondb/src/learning/learning_random.h"
#include "../libmotiondb/src/learning/rbm_sampling.h"
#include "motiondb/sha256.h"

namespace {

using Catch::Matchers::Contains;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using motiondb::ErrorCode;
using motiondb::Rbm;
using motiondb::RbmOptions;
using motiondb::RbmTrainingState;

// rows samples from `clusters` Gaussian clusters in `dims` dimensions: centres uniform in
// [-3, 3]^dims, unit spread; features also get different offsets and scales, so that the
// standardization has work to do.
MatrixXd clustered_data(int rows, int dims, int clusters, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> centre(-3.0, 3.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  MatrixXd centres(clusters, dims);
  for (int k = 0; k < clusters; ++k) {
    for (int d = 0; d < dims; ++d) centres(k, d) = centre(rng);
  }
  MatrixXd data(rows, dims);
  for (int r = 0; r < rows; ++r) {
    for (int d = 0; d < dims; ++d) {
      data(r, d) = (centres(r % clusters, d) + 0.5 * noise(rng)) * (1.0 + d) + 10.0 * d;
    }
  }
  return data;
}

RbmOptions small_options() {
  RbmOptions options;
  options.hidden = 16;
  options.epochs = 5;
  options.batch_size = 10;
  return options;
}

double sigm(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// Mean-field CD-k by scalar loops, written independently of rbm.cc (the reference for the test).
struct HandStep {
  MatrixXd w, w_velocity;
  VectorXd b, c, b_velocity, c_velocity;
  double error = 0.0;
};
HandStep hand_cd(const MatrixXd& v0, const RbmTrainingState& s, const RbmOptions& o) {
  const int rows = static_cast<int>(v0.rows()), nv = static_cast<int>(v0.cols());
  const int nh = static_cast<int>(s.parameters.hidden_bias.size());
  const MatrixXd& w = s.parameters.weights;
  auto up = [&](const MatrixXd& v) {
    MatrixXd h(rows, nh);
    for (int n = 0; n < rows; ++n) {
      for (int j = 0; j < nh; ++j) {
        double x = s.parameters.hidden_bias(j);
        for (int i = 0; i < nv; ++i) x += v(n, i) * w(i, j);
        h(n, j) = sigm(x);
      }
    }
    return h;
  };
  auto down = [&](const MatrixXd& h) {
    MatrixXd v(rows, nv);
    for (int n = 0; n < rows; ++n) {
      for (int i = 0; i < nv; ++i) {
        double x = s.parameters.visible_bias(i);
        for (int j = 0; j < nh; ++j) x += h(n, j) * w(i, j);
        v(n, i) = x;
      }
    }
    return v;
  };
  const MatrixXd h0 = up(v0);
  MatrixXd h = h0, v, hk;
  HandStep out;
  for (int step = 1; step <= o.cd_k; ++step) {
    v = down(h);
    if (step == 1) {
      for (int n = 0; n < rows; ++n) {
        for (int i = 0; i < nv; ++i) out.error += (v0(n, i) - v(n, i)) * (v0(n, i) - v(n, i));
      }
    }
    hk = up(v);
    h = hk;
  }
  out.w = w;
  out.w_velocity = s.velocity.weights;
  for (int i = 0; i < nv; ++i) {
    for (int j = 0; j < nh; ++j) {
      double positive = 0.0, negative = 0.0;
      for (int n = 0; n < rows; ++n) {
        positive += v0(n, i) * h0(n, j);
        negative += v(n, i) * hk(n, j);
      }
      const double gradient = (positive - negative) / rows - o.weight_cost * w(i, j);
      out.w_velocity(i, j) = o.momentum * out.w_velocity(i, j) + o.weight_learning_rate * gradient;
      out.w(i, j) += out.w_velocity(i, j);
    }
  }
  out.b = s.parameters.visible_bias;
  out.b_velocity = s.velocity.visible_bias;
  for (int i = 0; i < nv; ++i) {
    double gradient = 0.0;
    for (int n = 0; n < rows; ++n) gradient += (v0(n, i) - v(n, i)) / rows;
    out.b_velocity(i) = o.momentum * out.b_velocity(i) + o.bias_learning_rate * gradient;
    out.b(i) += out.b_velocity(i);
  }
  out.c = s.parameters.hidden_bias;
  out.c_velocity = s.velocity.hidden_bias;
  for (int j = 0; j < nh; ++j) {
    double gradient = 0.0;
    for (int n = 0; n < rows; ++n) gradient += (h0(n, j) - hk(n, j)) / rows;
    out.c_velocity(j) = o.momentum * out.c_velocity(j) + o.bias_learning_rate * gradient;
    out.c(j) += out.c_velocity(j);
  }
  return out;
}

RbmTrainingState tiny_state() {
  RbmTrainingState s;
  s.parameters.weights.resize(3, 2);
  s.parameters.weights << 0.3, -0.2, 0.1, 0.5, -0.4, 0.25;
  s.parameters.visible_bias = Eigen::Vector3d(0.1, -0.05, 0.2);
  s.parameters.hidden_bias = Eigen::Vector2d(-0.1, 0.3);
  s.velocity.weights.resize(3, 2);
  s.velocity.weights << 0.01, 0.0, -0.02, 0.03, 0.0, -0.01;
  s.velocity.visible_bias = Eigen::Vector3d(0.0, 0.01, -0.01);
  s.velocity.hidden_bias = Eigen::Vector2d(0.02, 0.0);
  return s;
}

std::string put_u32(std::string blob, std::size_t at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i)
    blob[at + static_cast<std::size_t>(i)] = static_cast<char>(value >> (8 * i));
  return blob;
}

// Replaces the trailing SHA-256 with the digest of the (edited) body.
std::string redigest(std::string blob) {
  const std::string body = blob.substr(0, blob.size() - 32);
  const motiondb::Sha256Digest digest = motiondb::sha256(body);
  return body + std::string(reinterpret_cast<const char*>(digest.data()), digest.size());
}

}  // namespace

TEST_CASE("RbmOptions defaults are the paper's Table 2 choices but a stable lr1", "[rbm]") {
  const RbmOptions options;
  CHECK(options.hidden == 750);
  CHECK(options.weight_learning_rate == 0.01);
  CHECK(options.bias_learning_rate == 0.1);
  CHECK(options.momentum == 0.1);
  CHECK(options.weight_cost == 2e-5);
  const RbmOptions paper = motiondb::paper_table2_options();
  CHECK(paper.hidden == 750);
  CHECK(paper.weight_learning_rate == 0.05);
  CHECK(paper.bias_learning_rate == 0.1);
  CHECK(paper.momentum == 0.1);
  CHECK(paper.weight_cost == 2e-5);
}

TEST_CASE("The paper's lr1 = 0.05 diverges at 750 hidden units, the default 0.01 does not",
          "[rbm]") {
  const MatrixXd data = clustered_data(128, 69, 8, 9);
  RbmOptions paper = motiondb::paper_table2_options();
  paper.epochs = 2;
  auto diverged = Rbm::train(data, paper);
  REQUIRE_FALSE(diverged.ok());
  CHECK(diverged.error().code() == ErrorCode::kInvalidInput);
  CHECK_THAT(diverged.error().what(), Contains("diverged at epoch 1"));
  CHECK_THAT(diverged.error().what(), Contains("weight_learning_rate 0.05"));
  RbmOptions stable;
  stable.epochs = 2;
  auto trained = Rbm::train(data, stable);
  REQUIRE(trained.ok());
  for (const double error : trained.value().reconstruction_errors()) CHECK(error < 2.0);
}

TEST_CASE("rbm_cd_update equals a hand-computed mean-field CD-1 step", "[rbm]") {
  RbmOptions options;
  options.sample_hidden = false;
  options.cd_k = GENERATE(1, 2);
  options.weight_learning_rate = 0.05;
  options.bias_learning_rate = 0.1;
  options.momentum = 0.5;
  options.weight_cost = 0.01;
  INFO("cd_k " << options.cd_k);
  MatrixXd batch(2, 3);
  batch << 0.5, -1.0, 2.0, -0.3, 0.8, 0.1;
  RbmTrainingState state = tiny_state();
  const HandStep expected = hand_cd(batch, state, options);
  std::mt19937_64 rng(7);
  const std::mt19937_64 rng_before = rng;
  const double error = motiondb::rbm_cd_update(batch, options, state, rng);
  CHECK(rng == rng_before);  // mean-field draws nothing
  CHECK(error == Approx(expected.error).epsilon(1e-12));
  CHECK(state.parameters.weights.isApprox(expected.w, 1e-12));
  CHECK(state.velocity.weights.isApprox(expected.w_velocity, 1e-12));
  CHECK(state.parameters.visible_bias.isApprox(expected.b, 1e-12));
  CHECK(state.velocity.visible_bias.isApprox(expected.b_velocity, 1e-12));
  CHECK(state.parameters.hidden_bias.isApprox(expected.c, 1e-12));
  CHECK(state.velocity.hidden_bias.isApprox(expected.c_velocity, 1e-12));
  // The update moved the parameters (the check above is not vacuous).
  CHECK_FALSE(state.parameters.weights.isApprox(tiny_state().parameters.weights, 1e-6));
}

TEST_CASE("rbm_cd_update samples hidden states as u < P(h|v)", "[rbm]") {
  // Saturated units (P exactly 0 or 1) make Bernoulli states equal to their probabilities, so the
  // sampled update must equal the mean-field one while still consuming the random stream.
  RbmOptions sampled;
  RbmOptions mean_field;
  mean_field.sample_hidden = false;
  MatrixXd batch(2, 3);
  batch << 1.0, -1.0, 2.0, -2.0, 1.5, 1.0;
  RbmTrainingState a = tiny_state();
  a.parameters.weights *= 5000.0;
  RbmTrainingState b = a;
  std::mt19937_64 rng(3);
  const std::mt19937_64 rng_before = rng;
  const double error_a = motiondb::rbm_cd_update(batch, sampled, a, rng);
  std::mt19937_64 unused(3);
  const double error_b = motiondb::rbm_cd_update(batch, mean_field, b, unused);
  CHECK(rng != rng_before);
  CHECK(error_a == error_b);
  CHECK(a.parameters.weights == b.parameters.weights);

  // Unsaturated: the same stream gives the same update, another stream a different one.
  RbmTrainingState c = tiny_state(), d = tiny_state(), e = tiny_state();
  std::mt19937_64 r1(11), r2(11), r3(12);
  for (int i = 0; i < 5; ++i) {
    (void)motiondb::rbm_cd_update(batch, sampled, c, r1);
    (void)motiondb::rbm_cd_update(batch, sampled, d, r2);
    (void)motiondb::rbm_cd_update(batch, sampled, e, r3);
  }
  CHECK(c.parameters.weights == d.parameters.weights);
  CHECK(c.parameters.weights != e.parameters.weights);
}

TEST_CASE("Rbm::train lowers the reconstruction error on clustered data", "[rbm]") {
  const MatrixXd data = clustered_data(400, 20, 4, 1);
  RbmOptions options;  // the paper's lr2, momentum and cost; lr1 0.01
  options.hidden = 64;
  options.epochs = 20;
  std::vector<double> seen;
  auto rbm = Rbm::train(data, options, [&](int epoch, double error) {
    CHECK(epoch == static_cast<int>(seen.size()) + 1);
    seen.push_back(error);
  });
  REQUIRE(rbm.ok());
  const std::vector<double>& errors = rbm.value().reconstruction_errors();
  REQUIRE(errors.size() == 20);
  CHECK(errors == seen);
  INFO("first " << errors.front() << " last " << errors.back());
  CHECK(errors.front() > 0.5);  // standardized data: reconstructing by the mean costs ~1
  CHECK(errors.back() < 0.5 * errors.front());
  double best_early = errors[0];
  for (int e = 0; e < 5; ++e)
    best_early = std::min(best_early, errors[static_cast<std::size_t>(e)]);
  CHECK(errors.back() < best_early);
}

TEST_CASE("Rbm::train keeps the standardization statistics", "[rbm]") {
  MatrixXd data = clustered_data(50, 4, 2, 2);
  data.col(2).setConstant(7.5);  // constant feature: std 1
  auto rbm = Rbm::train(data, small_options());
  REQUIRE(rbm.ok());
  const Rbm& m = rbm.value();
  CHECK(m.visible() == 4);
  CHECK(m.hidden() == 16);
  CHECK(m.training_rows() == 50);
  for (int d = 0; d < 4; ++d) {
    double mean = 0.0;
    for (int r = 0; r < 50; ++r) mean += data(r, d) / 50.0;
    double var = 0.0;
    for (int r = 0; r < 50; ++r) var += (data(r, d) - mean) * (data(r, d) - mean) / 50.0;
    CHECK(m.mean()(d) == Approx(mean).epsilon(1e-12));
    CHECK(m.stddev()(d) == Approx(d == 2 ? 1.0 : std::sqrt(var)).epsilon(1e-12));
  }
}

TEST_CASE("Rbm::train is deterministic for a seed", "[rbm]") {
  const MatrixXd data = clustered_data(120, 8, 3, 3);
  RbmOptions options = small_options();
  options.sample_visible = GENERATE(false, true);
  options.cd_k = GENERATE(1, 3);
  auto first = Rbm::train(data, options);
  auto second = Rbm::train(data, options);
  REQUIRE(first.ok());
  REQUIRE(second.ok());
  CHECK(first.value().serialize() == second.value().serialize());
  options.seed = 2;
  auto other = Rbm::train(data, options);
  REQUIRE(other.ok());
  CHECK(first.value().serialize() != other.value().serialize());
}

TEST_CASE("Rbm::transform gives hidden probabilities of the standardized input", "[rbm]") {
  const MatrixXd data = clustered_data(80, 6, 2, 4);
  auto rbm = Rbm::train(data, small_options());
  REQUIRE(rbm.ok());
  const Rbm& m = rbm.value();
  auto out = m.transform(data.topRows(7));
  REQUIRE(out.ok());
  const MatrixXd& h = out.value();
  REQUIRE(h.rows() == 7);
  REQUIRE(h.cols() == 16);
  CHECK((h.array() > 0.0).all());
  CHECK((h.array() < 1.0).all());
  // Row 3, hidden 5 by hand.
  double x = m.parameters().hidden_bias(5);
  for (int i = 0; i < 6; ++i) {
    x += (data(3, i) - m.mean()(i)) / m.stddev()(i) * m.parameters().weights(i, 5);
  }
  CHECK(h(3, 5) == Approx(sigm(x)).epsilon(1e-12));

  auto wrong = m.transform(MatrixXd::Zero(2, 5));
  REQUIRE_FALSE(wrong.ok());
  CHECK(wrong.error().code() == ErrorCode::kInvalidInput);
  MatrixXd nan_row = data.topRows(1);
  nan_row(0, 2) = std::nan("");
  auto nan = m.transform(nan_row);
  REQUIRE_FALSE(nan.ok());
  CHECK(nan.error().code() == ErrorCode::kInvalidInput);
}

TEST_CASE("Rbm::train refuses bad data and options", "[rbm]") {
  const MatrixXd data = clustered_data(20, 3, 2, 5);
  auto expect_invalid = [&](const MatrixXd& d, const RbmOptions& o, const std::string& text) {
    auto rbm = Rbm::train(d, o);
    REQUIRE_FALSE(rbm.ok());
    CHECK(rbm.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(rbm.error().to_string(), Contains(text));
  };
  expect_invalid(MatrixXd(0, 3), small_options(), "at least one row");
  MatrixXd nan = data;
  nan(4, 1) = std::numeric_limits<double>::infinity();
  expect_invalid(nan, small_options(), "NaN or infinity");
  RbmOptions o = small_options();
  o.hidden = 0;
  expect_invalid(data, o, "hidden");
  o = small_options();
  o.weight_learning_rate = -1.0;
  expect_invalid(data, o, "weight_learning_rate");
  o = small_options();
  o.momentum = 1.0;
  expect_invalid(data, o, "momentum");
  o = small_options();
  o.batch_size = 0;
  expect_invalid(data, o, "batch_size");
  o = small_options();
  o.cd_k = 0;
  expect_invalid(data, o, "cd_k");
  o = small_options();
  o.epochs = 0;
  expect_invalid(data, o, "epochs");
  o = small_options();
  o.weight_cost = std::nan("");
  expect_invalid(data, o, "weight_cost");

  o = small_options();
  o.hidden = Rbm::kMaxUnits + 1;
  auto big = Rbm::train(data, o);
  REQUIRE_FALSE(big.ok());
  CHECK(big.error().code() == ErrorCode::kLimitExceeded);
}

TEST_CASE("Rbm::train reports divergence instead of returning a broken model", "[rbm]") {
  const MatrixXd data = clustered_data(200, 20, 4, 6);
  RbmOptions options = small_options();
  options.hidden = 200;
  options.weight_learning_rate = 5.0;
  options.bias_learning_rate = 5.0;
  options.momentum = 0.9;
  options.epochs = 30;
  auto rbm = Rbm::train(data, options);
  REQUIRE_FALSE(rbm.ok());
  CHECK(rbm.error().code() == ErrorCode::kInvalidInput);
  CHECK_THAT(rbm.error().what(), Contains("diverged at epoch"));
}

TEST_CASE("Rbm serialize/deserialize round-trips exactly", "[rbm]") {
  const MatrixXd data = clustered_data(60, 5, 2, 7);
  RbmOptions options = small_options();
  options.seed = 0xfeedfacecafebeefull;
  options.sample_visible = true;
  auto rbm = Rbm::train(data, options);
  REQUIRE(rbm.ok());
  const std::string blob = rbm.value().serialize();
  CHECK(blob.size() == 104 + 8 * (3 * 5 + 5 * 16 + 16 + 5) + 32);
  auto back = Rbm::deserialize(blob, "test blob");
  REQUIRE(back.ok());
  const Rbm& m = back.value();
  CHECK(m.serialize() == blob);
  CHECK(m.options().seed == options.seed);
  CHECK(m.options().sample_visible);
  CHECK(m.options().hidden == 16);
  CHECK(m.reconstruction_errors() == rbm.value().reconstruction_errors());
  CHECK(m.transform(data).value() == rbm.value().transform(data).value());
}

TEST_CASE("Rbm::deserialize refuses damaged blobs with kCorrupt", "[rbm]") {
  const MatrixXd data = clustered_data(30, 3, 2, 8);
  RbmOptions options = small_options();
  options.hidden = 4;
  auto rbm = Rbm::train(data, options);
  REQUIRE(rbm.ok());
  const std::string blob = rbm.value().serialize();

  for (std::size_t size = 0; size < blob.size(); ++size) {
    INFO("truncated to " << size);
    auto r = Rbm::deserialize(std::string_view(blob).substr(0, size), "model 3");
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().code() == ErrorCode::kCorrupt);
    CHECK(r.error().where() == "model 3");
  }
  std::string magic = blob;
  magic[0] = 'X';
  auto bad_magic = Rbm::deserialize(magic, "model 3");
  REQUIRE_FALSE(bad_magic.ok());
  CHECK(bad_magic.error().code() == ErrorCode::kCorrupt);
  CHECK_THAT(bad_magic.error().to_string(), Contains("model 3: RBM blob: bad magic"));

  auto trailing = Rbm::deserialize(blob + '\0', "model 3");
  REQUIRE_FALSE(trailing.ok());
  CHECK(trailing.error().code() == ErrorCode::kCorrupt);

  for (std::size_t at = 8; at < blob.size(); at += 13) {
    INFO("flipped byte " << at);
    std::string flipped = blob;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x20);
    auto r = Rbm::deserialize(flipped, "model 3");
    REQUIRE_FALSE(r.ok());
    CHECK((r.error().code() == ErrorCode::kCorrupt || r.error().code() == ErrorCode::kUnsupported));
  }

  // A huge declared hidden count is refused before anything is allocated.
  auto huge = Rbm::deserialize(redigest(put_u32(blob, 16, 0xffffffffu)), "model 3");
  REQUIRE_FALSE(huge.ok());
  CHECK(huge.error().code() == ErrorCode::kCorrupt);
  // Consistent digest, bad values: a NaN mean.
  std::string nan = blob;
  const double bad = std::nan("");
  std::uint64_t bits = 0;
  std::memcpy(&bits, &bad, 8);
  for (int i = 0; i < 8; ++i)
    nan[104 + static_cast<std::size_t>(i)] = static_cast<char>(bits >> (8 * i));
  auto nan_mean = Rbm::deserialize(redigest(nan), "model 3");
  REQUIRE_FALSE(nan_mean.ok());
  CHECK(nan_mean.error().code() == ErrorCode::kCorrupt);
  // Another format version with a valid digest: kUnsupported, naming the version.
  auto v2 = Rbm::deserialize(redigest(put_u32(blob, 8, 2)), "model 3");
  REQUIRE_FALSE(v2.ok());
  CHECK(v2.error().code() == ErrorCode::kUnsupported);
  CHECK_THAT(v2.error().what(), Contains("version 2"));
}

TEST_CASE("Mt19937_64Blocks draws std::mt19937_64's sequence, block after block", "[rbm]") {
  for (const std::uint64_t seed : {std::uint64_t{1}, std::uint64_t{5489}, std::uint64_t{0},
                                   ~std::uint64_t{0}, std::uint64_t{0x9e3779b97f4a7c15}}) {
    INFO("seed " << seed);
    std::mt19937_64 reference(seed);
    motiondb::learning_random::Mt19937_64Blocks blocks(seed);
    for (int i = 0; i < 5000; ++i) REQUIRE(blocks() == reference());
    // The helpers draw the same values through either generator.
    std::vector<int> a(50), b(50);
    for (int i = 0; i < 50; ++i) a[i] = b[i] = i;
    motiondb::learning_random::shuffle(a, reference);
    motiondb::learning_random::shuffle(b, blocks);
    CHECK(a == b);
    CHECK(motiondb::learning_random::standard_normal(blocks) ==
          motiondb::learning_random::standard_normal(reference));
    CHECK(blocks() == reference());
  }
  // The standard's check value: the 10000th draw of a default-seeded engine.
  motiondb::learning_random::Mt19937_64Blocks standard(5489);
  for (int i = 1; i < 10000; ++i) (void)standard();
  CHECK(standard() == 9981545732273789042ULL);
}

TEST_CASE("draw_words32 splits each draw into its low and high 32 bits, block after block",
          "[rbm]") {
  // Odd and even counts, and runs that cross the 312-word blocks of Mt19937_64Blocks.
  for (const std::size_t n : {std::size_t{1}, std::size_t{2}, std::size_t{7}, std::size_t{623},
                              std::size_t{624}, std::size_t{625}, std::size_t{2000}}) {
    INFO("n " << n);
    std::mt19937_64 reference(42), standard(42);
    motiondb::learning_random::Mt19937_64Blocks blocks(42);
    (void)blocks();  // start the blocks engine mid-block, the reference alike
    (void)reference();
    (void)standard();
    std::vector<std::uint32_t> from_blocks(n), from_standard(n);
    motiondb::learning_random::draw_words32(blocks, from_blocks.data(), n);
    motiondb::learning_random::draw_words32(standard, from_standard.data(), n);
    CHECK(from_blocks == from_standard);
    for (std::size_t i = 0; i < n; i += 2) {
      const std::uint64_t draw = reference();
      REQUIRE(from_blocks[i] == static_cast<std::uint32_t>(draw));
      if (i + 1 < n) REQUIRE(from_blocks[i + 1] == static_cast<std::uint32_t>(draw >> 32));
    }
    CHECK(blocks() == reference());  // an odd n used one whole draw for its last word
  }
}

TEST_CASE("bernoulli_states: state 1 exactly where the 24-bit uniform is below p", "[rbm]") {
  // u >> 8 = k stands for the uniform k 2^-24; the state is 1 iff k 2^-24 < p.
  const std::uint32_t k_half = 1u << 23;  // 0.5
  // k: 0; 0 (the low 8 bits do not count); 2^24 - 1; 0.5; one below; 0.5; one above; 0.
  const std::vector<std::uint32_t> u = {
      0u, 0xFFu, 0xFFFFFFFFu, k_half << 8, (k_half - 1) << 8, k_half << 8, (k_half + 1) << 8, 0u};
  const std::vector<double> p = {0.0, 1e-9, 1.0, 0.5, 0.5, 0.5 + 0x1p-25, 0.5 + 0x1p-25, 1e-30};
  const std::vector<double> want = {0, 1, 1, 0, 1, 1, 0, 1};
  std::vector<double> states(u.size(), -1.0);
  motiondb::rbm_sampling::bernoulli_states(p.data(), u.data(), states.data(), u.size());
  CHECK(states == want);
  std::vector<float> pf(p.begin(), p.end()), statesf(u.size(), -1.0f);
  pf[5] = pf[6] = 0.5f + 0x1p-24f;  // float: the next value above 0.5
  motiondb::rbm_sampling::bernoulli_states(pf.data(), u.data(), statesf.data(), u.size());
  CHECK(std::vector<double>(statesf.begin(), statesf.end()) == want);
  // Over many draws the frequency of 1 is p.
  std::mt19937_64 rng(9);
  std::vector<std::uint32_t> words(100000);
  motiondb::learning_random::draw_words32(rng, words.data(), words.size());
  std::vector<float> q(words.size(), 0.3f), s(words.size());
  motiondb::rbm_sampling::bernoulli_states(q.data(), words.data(), s.data(), s.size());
  double ones = 0;
  for (const float x : s) ones += x;
  CHECK(ones / static_cast<double>(s.size()) == Approx(0.3).margin(0.005));
}
