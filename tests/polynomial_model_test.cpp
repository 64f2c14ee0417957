#include "core/polynomial_model.hpp"

#include <cmath>
#include <complex>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "core/polynomial_filter.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::core {
namespace {

using rigloop::testing::AllNearAbs;

Eigen::VectorXd V(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double x : values) v(i++) = x;
  return v;
}

Eigen::VectorXd Gaussian(Eigen::Index n, unsigned seed, double sigma = 1.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> dist(0.0, sigma);
  Eigen::VectorXd x(n);
  for (Eigen::Index t = 0; t < n; ++t) x(t) = dist(rng);
  return x;
}

// A general model with every polynomial present.
PolynomialModel GeneralModel() {
  return PolynomialModel::Siso(V({1.0, -0.5}), V({0.8, 0.3}), V({1.0, 0.4}), V({1.0, -0.6}),
                               V({1.0, -0.9, 0.2}), 2);
}

TEST(PolynomialModelTest, SimulateFollowsTheDifferenceEquation) {
  // OE: y(t) = 1.5 y(t-1) - 0.7 y(t-2) + u(t-1) + 0.5 u(t-2).
  const PolynomialModel m = PolynomialModel::Siso(V({1.0}), V({1.0, 0.5}), V({1.0}), V({1.0}),
                                                  V({1.0, -1.5, 0.7}), 1);
  const Eigen::VectorXd u = Gaussian(300, 1);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(300);
  for (Eigen::Index t = 0; t < 300; ++t) {
    if (t >= 1) y(t) += 1.5 * y(t - 1) + u(t - 1);
    if (t >= 2) y(t) += -0.7 * y(t - 2) + 0.5 * u(t - 2);
  }
  EXPECT_TRUE(AllNearAbs(m.Simulate(u), y, 1e-10));
  EXPECT_EQ(m.StructureName(), "OE");
  EXPECT_THROW(m.Simulate(Eigen::MatrixXd::Zero(10, 2)), std::invalid_argument);
}

TEST(PolynomialModelTest, ResidualsRecoverTheInnovations) {
  const PolynomialModel m = GeneralModel();
  const Eigen::Index n = 2000;
  const Eigen::VectorXd u = Gaussian(n, 2);
  const Eigen::VectorXd e = Gaussian(n, 3, 0.2);
  // y = G u + H e with G = B q^-2 / (A F), H = C / (A D), from rest.
  const Eigen::VectorXd y =
      m.Simulate(u) + Filter(m.c(), PolyMultiply(m.a(), m.d()), e);
  EXPECT_TRUE(AllNearAbs(m.Residuals(y, u), e, 1e-9));
  // One-step prediction is y - e; a horizon beyond the data is simulation.
  EXPECT_TRUE(AllNearAbs(m.Predict(y, u, 1), y - e, 1e-9));
  EXPECT_TRUE(AllNearAbs(m.Predict(y, u, PolynomialModel::kInfiniteHorizon), m.Simulate(u), 1e-12));
  EXPECT_EQ(m.StructureName(), "PEM");
  EXPECT_THROW(m.Predict(y, u, 0), std::invalid_argument);
}

TEST(PolynomialModelTest, TwoStepPredictionOfFirstOrderArx) {
  // y(t) = a y(t-1) + b u(t-1) + e(t): yhat(t|t-2) = a^2 y(t-2) + a b u(t-2) + b u(t-1).
  const double a = 0.7;
  const double b = 1.3;
  const PolynomialModel m =
      PolynomialModel::Siso(V({1.0, -a}), V({b}), V({1.0}), V({1.0}), V({1.0}), 1);
  const Eigen::Index n = 400;
  const Eigen::VectorXd u = Gaussian(n, 4);
  const Eigen::VectorXd y = m.Simulate(u) + Filter(V({1.0}), m.a(), Gaussian(n, 5, 0.3));
  const Eigen::VectorXd p2 = m.Predict(y, u, 2);
  for (Eigen::Index t = 2; t < n; ++t) {
    const double expected = a * a * y(t - 2) + a * b * u(t - 2) + b * u(t - 1);
    ASSERT_NEAR(p2(t), expected, 1e-10) << "t=" << t;
  }
}

TEST(PolynomialModelTest, FrequencyResponsesMatchTransformOfImpulseResponse) {
  const PolynomialModel m = GeneralModel();
  const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(7, 0.05, 3.0);
  const Eigen::VectorXd g = m.ImpulseResponseG(3000);
  const Eigen::VectorXd h = ImpulseResponse(m.c(), PolyMultiply(m.a(), m.d()), 3000);
  const Eigen::VectorXcd gw = m.FrequencyResponseG(omega);
  const Eigen::VectorXcd hw = m.FrequencyResponseH(omega);
  for (Eigen::Index i = 0; i < omega.size(); ++i) {
    std::complex<double> gs = 0.0;
    std::complex<double> hs = 0.0;
    for (Eigen::Index k = 0; k < g.size(); ++k) {
      gs += g(k) * std::polar(1.0, -omega(i) * static_cast<double>(k));
      hs += h(k) * std::polar(1.0, -omega(i) * static_cast<double>(k));
    }
    EXPECT_NEAR(std::abs(gw(i) - gs), 0.0, 1e-9) << "omega=" << omega(i);
    EXPECT_NEAR(std::abs(hw(i) - hs), 0.0, 1e-9) << "omega=" << omega(i);
  }
  // Static gain G(1) = B(1) / (A(1) F(1)).
  const Eigen::VectorXcd g0 = m.FrequencyResponseG(Eigen::VectorXd::Zero(1));
  EXPECT_NEAR(g0(0).real(), 1.1 / (0.5 * 0.3), 1e-12);
  EXPECT_THROW(m.FrequencyResponseG(omega, 1), std::invalid_argument);
}

TEST(PolynomialModelTest, PolesZerosAndStability) {
  const PolynomialModel m = GeneralModel();
  // Poles of G: roots of A F = (1 - 0.5 z^-1)(1 - 0.9 z^-1 + 0.2 z^-2): 0.5, 0.5, 0.4.
  Eigen::VectorXd poles = m.Poles().real();
  std::sort(poles.begin(), poles.end());
  EXPECT_TRUE(AllNearAbs(poles, V({0.4, 0.5, 0.5}), 1e-6));
  EXPECT_NEAR(m.Zeros()(0).real(), -0.375, 1e-12);  // 0.8 + 0.3 z^-1
  EXPECT_NEAR(m.NoiseZeros()(0).real(), -0.4, 1e-12);
  EXPECT_TRUE(m.IsStable());
  const PolynomialModel unstable =
      PolynomialModel::Siso(V({1.0, -1.2}), V({1.0}), V({1.0}), V({1.0}), V({1.0}), 1);
  EXPECT_FALSE(unstable.IsStable());
}

TEST(PolynomialModelTest, ParametersRoundTripAndStd) {
  const PolynomialModel m = GeneralModel();
  const Eigen::VectorXd theta = m.Parameters();
  // a1 | b0 b1 | c1 | d1 | f1 f2
  EXPECT_TRUE(AllNearAbs(theta, V({-0.5, 0.8, 0.3, 0.4, -0.6, -0.9, 0.2}), 0.0));
  const PolynomialModel other = m.WithParameters(2.0 * theta);
  EXPECT_TRUE(AllNearAbs(other.Parameters(), 2.0 * theta, 0.0));
  EXPECT_NEAR(other.f()(2), 0.4, 1e-15);
  EXPECT_THROW(m.WithParameters(theta.head(3)), std::invalid_argument);
  PolynomialModel with_cov = m;
  with_cov.set_parameter_covariance(Eigen::VectorXd::LinSpaced(7, 1.0, 7.0).asDiagonal());
  const PolynomialStd sd = with_cov.ParameterStd();
  EXPECT_NEAR(sd.a(0), 0.0, 0.0);
  EXPECT_NEAR(sd.a(1), 1.0, 1e-15);
  EXPECT_NEAR(sd.b[0](1), std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(sd.f[0](2), std::sqrt(7.0), 1e-15);
  EXPECT_THROW(with_cov.set_parameter_covariance(Eigen::MatrixXd::Identity(3, 3)),
               std::invalid_argument);
  EXPECT_THROW(PolynomialModel::Siso(V({2.0}), V({1.0}), V({1.0}), V({1.0}), V({1.0}), 0),
               std::invalid_argument);
}

TEST(PolynomialModelTest, EstimatedInitialStateRemovesTheStartUpTransient) {
  // A record that starts mid-signal: the second half of a long simulation.
  const PolynomialModel m = GeneralModel();
  const Eigen::Index n = 1200;
  const Eigen::VectorXd u = Gaussian(n, 21);
  const Eigen::VectorXd e = Gaussian(n, 22, 0.1);
  const Eigen::VectorXd g_u = m.Simulate(u);
  const Eigen::VectorXd y = g_u + Filter(m.c(), PolyMultiply(m.a(), m.d()), e);
  const Eigen::Index start = 600;
  const Eigen::VectorXd ys = y.tail(n - start);
  const Eigen::MatrixXd us = u.tail(n - start);
  const Eigen::VectorXd noise_free = g_u.tail(n - start);
  // Simulation: with the estimated state the simulated output differs from the noise-free one
  // only by what the few free-response coefficients pick up of the noise.
  const Eigen::VectorXd sim_zero = m.Predict(ys, us, PolynomialModel::kInfiniteHorizon);
  const Eigen::VectorXd sim_est =
      m.Predict(ys, us, PolynomialModel::kInfiniteHorizon, InitialState::kEstimate);
  const double err_zero = (sim_zero - noise_free).head(50).norm();
  const double err_est = (sim_est - noise_free).head(50).norm();
  EXPECT_GT(err_zero, 1.0);
  EXPECT_LT(err_est, 0.2 * err_zero);
  // Noise-free data: the estimated state reproduces the output exactly.
  const Eigen::VectorXd exact = m.Predict(noise_free, us, PolynomialModel::kInfiniteHorizon,
                                          InitialState::kEstimate);
  EXPECT_TRUE(AllNearAbs(exact, noise_free, 1e-8));
  // One-step prediction: the innovations are recovered except for a short start.
  const Eigen::VectorXd p_est = m.Predict(ys, us, 1, InitialState::kEstimate);
  const Eigen::VectorXd p_zero = m.Predict(ys, us, 1);
  const Eigen::VectorXd e_true = e.tail(n - start);
  EXPECT_LT((ys - p_est - e_true).norm(), 0.2 * (ys - p_zero - e_true).norm());
}

TEST(PolynomialModelTest, MisoSimulationAddsThePaths) {
  const PolynomialModel m(V({1.0, -0.3}), {V({1.0}), V({0.0, 2.0})}, V({1.0}), V({1.0}),
                          {V({1.0, -0.5}), V({1.0})}, {1, 0});
  Eigen::MatrixXd u(500, 2);
  u.col(0) = Gaussian(500, 7);
  u.col(1) = Gaussian(500, 8);
  const Eigen::VectorXd y1 = Filter(V({1.0}), PolyMultiply(V({1.0, -0.3}), V({1.0, -0.5})),
                                    u.col(0), 1);
  const Eigen::VectorXd y2 = Filter(V({0.0, 2.0}), V({1.0, -0.3}), u.col(1), 0);
  EXPECT_TRUE(AllNearAbs(m.Simulate(u), y1 + y2, 1e-10));
  EXPECT_EQ(m.nu(), 2);
  EXPECT_EQ(m.NumParameters(), 1 + 1 + 2 + 1);
}

}  // namespace
}  // namespace rigloop::core
