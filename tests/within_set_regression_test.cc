#include "motiondb/eval/within_set_regression.h"

#include <catch2/catch.hpp>
#include <random>

namespace {

// Sets of `n` alternatives with three columns; y = 2 x0 - x2 + an offset per set (which the fit
// must ignore) + small noise; column 1 carries nothing.
void make_sets(int sets, int n, std::vector<Eigen::MatrixXd>* x, std::vector<Eigen::VectorXd>* y) {
  std::mt19937_64 random(7);
  std::normal_distribution<double> normal;
  for (int s = 0; s < sets; ++s) {
    Eigen::MatrixXd f(n, 3);
    Eigen::VectorXd t(n);
    const double offset = 100.0 * normal(random);
    for (int a = 0; a < n; ++a) {
      for (int c = 0; c < 3; ++c) f(a, c) = normal(random);
      t[a] = 2.0 * f(a, 0) - f(a, 2) + offset + 0.01 * normal(random);
    }
    x->push_back(f);
    y->push_back(t);
  }
}

}  // namespace

TEST_CASE("fit_within_sets recovers a linear relation whatever each set's offset",
          "[within_set_regression]") {
  std::vector<Eigen::MatrixXd> x;
  std::vector<Eigen::VectorXd> y;
  make_sets(200, 5, &x, &y);
  auto model = motiondb::fit_within_sets(x, y, 0.0);
  REQUIRE(model.ok());
  const Eigen::VectorXd raw = model.value().weights.cwiseQuotient(model.value().scale);
  CHECK(raw[0] == Approx(2.0).margin(0.01));
  CHECK(raw[1] == Approx(0.0).margin(0.01));
  CHECK(raw[2] == Approx(-1.0).margin(0.01));
  // Within a set, predictions differ as the targets do (the offset is not predicted).
  const Eigen::VectorXd p = model.value().predict(x[0]);
  CHECK(p[1] - p[0] == Approx(y[0][1] - y[0][0]).margin(0.05));

  // The ridge shrinks the weights; `use` fits a subset.
  auto shrunk = motiondb::fit_within_sets(x, y, 1.0);
  REQUIRE(shrunk.ok());
  CHECK(std::abs(shrunk.value().weights[0]) < 0.6 * std::abs(model.value().weights[0]));
  auto half = motiondb::fit_within_sets(x, y, 0.0, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
  REQUIRE(half.ok());
  CHECK(half.value().weights[0] / half.value().scale[0] == Approx(2.0).margin(0.05));
}

TEST_CASE("fit_within_sets gives a constant column no weight", "[within_set_regression]") {
  std::vector<Eigen::MatrixXd> x;
  std::vector<Eigen::VectorXd> y;
  make_sets(50, 4, &x, &y);
  for (Eigen::MatrixXd& f : x) f.col(1).setConstant(3.0);
  auto model = motiondb::fit_within_sets(x, y, 0.0);
  REQUIRE(model.ok());
  CHECK(model.value().scale[1] == 1.0);
  CHECK(model.value().weights[1] == Approx(0.0).margin(1e-9));
}

TEST_CASE("fit_within_sets refuses mismatched or non-finite input", "[within_set_regression]") {
  std::vector<Eigen::MatrixXd> x;
  std::vector<Eigen::VectorXd> y;
  make_sets(3, 4, &x, &y);
  CHECK(motiondb::fit_within_sets(x, {y[0]}, 0.0).error().code() ==
        motiondb::ErrorCode::kInvalidInput);
  CHECK_FALSE(motiondb::fit_within_sets(x, y, -1.0).ok());
  CHECK_FALSE(motiondb::fit_within_sets(x, y, 0.0, {7}).ok());
  std::vector<Eigen::VectorXd> short_y = y;
  short_y[1].conservativeResize(3);
  auto mismatched = motiondb::fit_within_sets(x, short_y, 0.0);
  REQUIRE_FALSE(mismatched.ok());
  CHECK_THAT(mismatched.error().to_string(), Catch::Contains("set 1"));
  std::vector<Eigen::MatrixXd> wide = x;
  wide[2].conservativeResize(4, 4);
  wide[2].col(3).setZero();
  CHECK_FALSE(motiondb::fit_within_sets(wide, y, 0.0).ok());
  std::vector<Eigen::MatrixXd> bad = x;
  bad[0](0, 0) = std::nan("");
  CHECK_FALSE(motiondb::fit_within_sets(bad, y, 0.0).ok());
  CHECK_FALSE(motiondb::fit_within_sets({}, {}, 0.0).ok());
}
