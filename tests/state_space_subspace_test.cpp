// Subspace identification against SLICOT's reference (CD-player arm) and known systems; the
// state-space model's simulation, prediction, frequency response and the Kalman gain.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include "core/state_space_model.hpp"
#include "core/state_space_riccati.hpp"
#include "core/state_space_subspace.hpp"
#include "tests/state_space_test_data.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::core {
namespace {

using Eigen::MatrixXd;
using rigloop::testing::SimulateInnovations;
using Eigen::VectorXd;
using rigloop::testing::DataPath;

const std::string kSlicotDir = "reference/slicot_ib01_octave-forge/";

// A known 2-input-free 4th-order SISO innovations model: poles 0.95 e^{+-0.3i}, 0.8 e^{+-1.2i}.
StateSpaceModel KnownFourthOrder() {
  const auto pair = [](double r, double th) {
    MatrixXd blk(2, 2);
    blk << r * std::cos(th), -r * std::sin(th), r * std::sin(th), r * std::cos(th);
    return blk;
  };
  MatrixXd a = MatrixXd::Zero(4, 4);
  a.topLeftCorner(2, 2) = pair(0.95, 0.3);
  a.bottomRightCorner(2, 2) = pair(0.8, 1.2);
  a(0, 2) = 0.3;  // couple the modes so no basis is special
  MatrixXd b(4, 1);
  b << 1.0, 0.5, -0.7, 1.2;
  MatrixXd c(1, 4);
  c << 0.6, -0.4, 0.9, 0.3;
  MatrixXd k(4, 1);
  k << 0.3, 0.1, -0.2, 0.15;
  return StateSpaceModel(a, b, c, MatrixXd::Zero(1, 1), k);
}

class CdPlayerArm : public ::testing::Test {
 protected:
  void SetUp() override {
    const MatrixXd data = rigloop::testing::ReadNumericCsv(DataPath("daisy_cd_player_arm.csv"));
    u_ = data.leftCols(2);
    y_ = data.rightCols(2);
  }
  MatrixXd u_, y_;
};

// SLICOT IB01AD (METH = 'M' MOESP, ALG = 'C', NOBR = 15, all 2048 samples) and IB01BD
// (A and C by MOESP) at n = 8: tolerance 1% relative, as the issue asks.
TEST_F(CdPlayerArm, SingularValuesAndPolesMatchSlicotMoesp) {
  SubspaceOptions options;
  options.order = 8;
  options.horizon = 15;
  options.weighting = SubspaceWeighting::kMoesp;
  options.feedthrough = true;
  const SubspaceResult result = EstimateSubspace(u_, y_, options);
  ASSERT_EQ(result.singular_values.size(), 30);
  const VectorXd sv_ref =
      rigloop::testing::ReadResNumbers(DataPath(kSlicotDir + "IB01AD_CD.res"),
                                       "singular values", 30);
  // All 30 printed values (4 decimals); the smallest is 0.0135, so use a floor of 1e-3.
  EXPECT_TRUE(rigloop::testing::AllNearRel(result.singular_values, sv_ref, 0.01, 1e-3));
  EXPECT_TRUE(rigloop::testing::AllNearRel(result.singular_values.head(8), sv_ref.head(8), 0.01));
  const MatrixXd a_ref =
      rigloop::testing::ReadDiaryMatrix(DataPath(kSlicotDir + "CD_player_arm_dat_sident.dia"), "A");
  ASSERT_EQ(a_ref.rows(), 8);
  ASSERT_EQ(a_ref.cols(), 8);
  const Eigen::VectorXcd poles_ref = a_ref.eigenvalues();
  const double worst = rigloop::testing::WorstRelativePoleError(poles_ref, result.model.Poles());
  EXPECT_LT(worst, 0.01) << "worst relative eigenvalue error " << worst;
  RecordProperty("worst_pole_error", std::to_string(worst));
  // Order selection by the largest logarithmic gap gives SLICOT's n = 2 on these values.
  SubspaceOptions auto_order = options;
  auto_order.order = 0;
  EXPECT_EQ(EstimateSubspace(u_, y_, auto_order).order, 2);
}

// B and D: SLICOT's come from the N4SID formulas (IB01BD METH = 'C'); ours minimise the
// simulation error with A and C fixed, jointly with x0. On the same A (up to 1e-4) ours must
// simulate the record at least as well as SLICOT's A, B, C, D with its x0 (IB01CD).
TEST_F(CdPlayerArm, SimulatesAtLeastAsWellAsSlicot) {
  SubspaceOptions options;
  options.order = 8;
  options.horizon = 15;
  options.weighting = SubspaceWeighting::kMoesp;
  options.feedthrough = true;
  const SubspaceResult result = EstimateSubspace(u_, y_, options);
  const std::string dia = DataPath(kSlicotDir + "CD_player_arm_dat_sident.dia");
  const MatrixXd a = rigloop::testing::ReadDiaryMatrix(dia, "A");
  const MatrixXd b = rigloop::testing::ReadDiaryMatrix(dia, "B");
  const MatrixXd c = rigloop::testing::ReadDiaryMatrix(dia, "C");
  const MatrixXd d = rigloop::testing::ReadDiaryMatrix(dia, "D");
  const StateSpaceModel ref(a, b, c, d);
  const StateSpaceModel& est = result.model;
  // Our B, D minimise the simulation error given A, C, so they must simulate at least as well.
  const double sse_est = (y_ - est.Simulate(u_)).squaredNorm();
  StateSpaceModel ref_x0 = ref;
  const MatrixXd x0 = rigloop::testing::ReadDiaryMatrix(
      DataPath(kSlicotDir + "CD_player_arm_dat_findBD.dia"), "x0");
  ref_x0.set_x0(x0.col(0));
  const double sse_ref = (y_ - ref_x0.Simulate(u_)).squaredNorm();
  EXPECT_LE(sse_est, sse_ref * (1.0 + 1e-9));
  RecordProperty("sse_ours", std::to_string(sse_est));
  RecordProperty("sse_slicot", std::to_string(sse_ref));
}

class KnownSystem : public ::testing::TestWithParam<SubspaceWeighting> {};

// N = 4000, noise std 0.1 against a unit-variance input: every weighting gets the four poles
// within 1% relative.
TEST_P(KnownSystem, RecoversPolesWithinOnePercent) {
  const StateSpaceModel truth = KnownFourthOrder();
  MatrixXd u, y;
  SimulateInnovations(truth, 4000, 0.1, 42, &u, &y);
  SubspaceOptions options;
  options.order = 4;
  options.weighting = GetParam();
  const SubspaceResult result = EstimateSubspace(u, y, options);
  EXPECT_EQ(result.order, 4);
  const double worst = rigloop::testing::WorstRelativePoleError(truth.Poles(), result.model.Poles());
  EXPECT_LT(worst, 0.01) << ToString(GetParam()) << ": worst relative pole error " << worst;
  // The innovation variance is estimated near the truth (0.01) and K gives a stable predictor.
  EXPECT_NEAR(result.residual_covariance(0, 0), 0.01, 0.0015);
  EXPECT_LT(result.model.PredictorSpectralRadius(), 1.0);
}

INSTANTIATE_TEST_SUITE_P(Weightings, KnownSystem,
                         ::testing::Values(SubspaceWeighting::kN4sid, SubspaceWeighting::kMoesp,
                                           SubspaceWeighting::kCva),
                         [](const auto& info) { return ToString(info.param); });

TEST(Subspace, ChoosesTheTrueOrderFromTheSingularValues) {
  const StateSpaceModel truth = KnownFourthOrder();
  MatrixXd u, y;
  SimulateInnovations(truth, 4000, 0.01, 7, &u, &y);
  SubspaceOptions options;
  options.weighting = SubspaceWeighting::kMoesp;
  EXPECT_EQ(EstimateSubspace(u, y, options).order, 4);
}

TEST(Subspace, MimoTwoByTwoRecoversPoles) {
  MatrixXd a(3, 3);
  a << 0.9, 0.2, 0.0, -0.2, 0.9, 0.1, 0.0, 0.0, 0.6;
  MatrixXd b(3, 2);
  b << 1.0, 0.0, 0.5, 1.0, 0.0, 0.8;
  MatrixXd c(2, 3);
  c << 1.0, 0.0, 0.5, 0.0, 1.0, -0.3;
  MatrixXd d(2, 2);
  d << 0.2, 0.0, 0.0, -0.1;
  const StateSpaceModel truth(a, b, c, d, MatrixXd::Zero(3, 2));
  MatrixXd u, y;
  SimulateInnovations(truth, 3000, 0.05, 3, &u, &y);
  SubspaceOptions options;
  options.order = 3;
  options.feedthrough = true;
  const SubspaceResult result = EstimateSubspace(u, y, options);
  EXPECT_LT(rigloop::testing::WorstRelativePoleError(truth.Poles(), result.model.Poles()), 0.01);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(result.model.d(), d, 0.01));
}

TEST(Subspace, BadInputThrowsNamingTheProblem) {
  const StateSpaceModel truth = KnownFourthOrder();
  MatrixXd u, y;
  SimulateInnovations(truth, 200, 0.1, 1, &u, &y);
  SubspaceOptions options;
  options.order = 30;
  options.horizon = 10;
  try {
    EstimateSubspace(u, y, options);
    FAIL() << "order 30 with horizon 10 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("order 30"), std::string::npos) << e.what();
  }
  options.order = 4;
  options.horizon = 40;
  try {
    EstimateSubspace(u, y, options);
    FAIL() << "200 samples for horizon 40 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("too few"), std::string::npos) << e.what();
  }
  EXPECT_THROW(EstimateSubspace(u.topRows(100), y, SubspaceOptions{}), std::invalid_argument);
  EXPECT_THROW(SubspaceWeightingFromString("pca"), std::invalid_argument);
}

TEST(StateSpaceModel, FrequencyResponseMatchesSteadyStateSine) {
  const StateSpaceModel model = KnownFourthOrder();
  const double omega = 0.7;
  const Eigen::Index n = 3000;
  MatrixXd u(n, 1);
  for (Eigen::Index t = 0; t < n; ++t) u(t, 0) = std::cos(omega * static_cast<double>(t));
  const MatrixXd y = model.Simulate(u);
  const std::complex<double> g = model.FrequencyResponseG(VectorXd::Constant(1, omega))(0);
  // After the transient (|pole| <= 0.95, 2000 samples) y = |G| cos(omega t + arg G).
  double worst = 0.0;
  for (Eigen::Index t = 2000; t < n; ++t) {
    const double expected = std::abs(g) * std::cos(omega * static_cast<double>(t) + std::arg(g));
    worst = std::max(worst, std::abs(y(t, 0) - expected));
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_THROW(StateSpaceModel(MatrixXd::Zero(2, 2), MatrixXd::Zero(2, 2), MatrixXd::Zero(2, 2),
                               MatrixXd::Zero(2, 2))
                   .FrequencyResponseG(VectorXd::Constant(1, 0.1)),
               std::invalid_argument);
}

TEST(StateSpaceModel, PredictionHorizons) {
  const StateSpaceModel model = KnownFourthOrder();
  MatrixXd u, y;
  SimulateInnovations(model, 500, 0.1, 5, &u, &y);
  const MatrixXd p1 = model.Predict(u, y, 1);
  // One-step errors of the true model are the innovations: variance near 0.01.
  const double var = (y - p1).squaredNorm() / 500.0;
  EXPECT_NEAR(var, 0.01, 0.002);
  // A horizon beyond the record is the simulation; a long finite one approaches it.
  EXPECT_TRUE(rigloop::testing::AllNearAbs(model.Predict(u, y, StateSpaceModel::kSimulation),
                                           model.Simulate(u), 1e-12));
  const MatrixXd p200 = model.Predict(u, y, 200);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(p200.bottomRows(100), model.Simulate(u).bottomRows(100),
                                           1e-3));
  // Horizon 2 is the one-step predictor's state advanced once without the measurement:
  // yh(t|t-2) = C (A xh(t-1) + B u(t-1)) + D u(t), with C xh(t-1) = p1(t-1) - D u(t-1).
  const MatrixXd p2 = model.Predict(u, y, 2);
  const Eigen::MatrixXd a_bar = model.a() - model.k() * model.c();
  Eigen::VectorXd xh = model.x0();
  double worst = 0.0;
  for (Eigen::Index t = 0; t + 1 < 500; ++t) {
    // xh is xh(t|t-1); yh(t+1|t-1) = C (A xh + B u(t)) + D u(t+1).
    const double expected = (model.c() * (model.a() * xh + model.b() * u.row(t).transpose()) +
                             model.d() * u.row(t + 1).transpose())(0);
    worst = std::max(worst, std::abs(p2(t + 1, 0) - expected));
    xh = a_bar * xh + model.b() * u(t, 0) + model.k() * y(t, 0);
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_THROW(model.Predict(u, y, 0), std::invalid_argument);
}

// For noise covariances of an innovations model (Q = K Re K', S = K Re, R = Re) the Riccati
// equation's stabilising solution gives back K and Re.
TEST(KalmanGain, RecoversTheInnovationsGain) {
  const StateSpaceModel model = KnownFourthOrder();
  const MatrixXd re = MatrixXd::Constant(1, 1, 0.04);
  const MatrixXd& k = model.k();
  const KalmanGainResult kg = SteadyStateKalmanGain(model.a(), model.c(), k * re * k.transpose(),
                                                    re, k * re);
  ASSERT_TRUE(kg.converged) << kg.message;
  EXPECT_TRUE(rigloop::testing::AllNearAbs(kg.k, k, 1e-8));
  EXPECT_NEAR(kg.innovation_covariance(0, 0), 0.04, 1e-10);
}

}  // namespace
}  // namespace rigloop::core
