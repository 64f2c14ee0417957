// State-space prediction-error refinement (ssest) on a known system and on the CD-player arm.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "core/state_space_model.hpp"
#include "core/state_space_pem.hpp"
#include "core/state_space_subspace.hpp"
#include "tests/state_space_test_data.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::core {
namespace {

using Eigen::MatrixXd;
using rigloop::testing::SimulateInnovations;
using Eigen::VectorXd;

StateSpaceModel ColouredNoiseFourthOrder() {
  MatrixXd a(4, 4);
  a << 1.6, -0.9, 0.0, 0.0,  //
      1.0, 0.0, 0.0, 0.0,    //
      0.0, 0.3, 0.5, -0.6,   //
      0.0, 0.0, 1.0, 0.0;
  MatrixXd b(4, 1);
  b << 1.0, 0.0, 0.5, 0.0;
  MatrixXd c(1, 4);
  c << 0.2, 0.3, 0.5, -0.1;
  MatrixXd k(4, 1);
  k << 0.8, 0.2, -0.4, 0.3;
  return StateSpaceModel(a, b, c, MatrixXd::Zero(1, 1), k);
}

// Coloured noise (a strong K) makes N4SID's finite-horizon estimate suboptimal: ssest must
// not be worse than its start, must reach the true model's loss (the optimum lies at or below
// the truth's loss on the same data), and must keep the poles within 1%.
TEST(StateSpacePem, ImprovesOnSubspaceAndReachesTheTruth) {
  const StateSpaceModel truth = ColouredNoiseFourthOrder();
  MatrixXd u, y;
  SimulateInnovations(truth, 3000, 0.3, 11, &u, &y);
  SubspaceOptions sub;
  sub.order = 4;
  sub.horizon = 8;
  SubspaceResult start;
  const StateSpacePemResult result = EstimateStateSpacePem(u, y, sub, {}, 1.0, &start);
  EXPECT_LE(result.summary.loss, start.loss) << result.summary.BriefReport();
  EXPECT_NEAR(result.summary.initial_loss, start.loss, 1e-12 * start.loss);
  const double truth_loss = PredictionLoss(truth, u, y);
  EXPECT_LE(result.summary.loss, truth_loss * (1.0 + 1e-6)) << result.summary.BriefReport();
  EXPECT_EQ(result.free_parameters, 4 * (1 + 2) + 4);  // n(m + 2l) + x0, D fixed
  EXPECT_NE(result.summary.status, EstimationStatus::kMaxIterations)
      << result.summary.BriefReport();
  EXPECT_LT(rigloop::testing::WorstRelativePoleError(truth.Poles(), result.model.Poles()), 0.01);
  // The model's reported loss is its own prediction loss on the data.
  EXPECT_NEAR(PredictionLoss(result.model, u, y), result.summary.loss, 1e-9 * result.summary.loss);
}

TEST(StateSpacePem, CdPlayerArmMimoLossNotAboveN4sid) {
  const MatrixXd data =
      rigloop::testing::ReadNumericCsv(rigloop::testing::DataPath("daisy_cd_player_arm.csv"));
  const MatrixXd u = data.leftCols(2), y = data.rightCols(2);
  SubspaceOptions sub;
  sub.order = 8;
  sub.horizon = 15;
  sub.feedthrough = true;
  SubspaceResult start;
  StateSpacePemOptions pem;
  pem.max_iterations = 20;
  const StateSpacePemResult result = EstimateStateSpacePem(u, y, sub, pem, 1.0, &start);
  EXPECT_LE(result.summary.loss, start.loss) << result.summary.BriefReport();
  EXPECT_LT(result.summary.loss, 0.9 * start.loss)
      << "PEM should improve clearly: " << result.summary.BriefReport();
  EXPECT_LT(result.model.PredictorSpectralRadius(), 1.0);
}

// A 2x2 system of order 4 (two resonant modes, D != 0) for the comparisons of the two
// sensitivity passes.
StateSpaceModel KnownTwoByTwo() {
  MatrixXd a = MatrixXd::Zero(4, 4);
  a << 0.9 * std::cos(0.3), -0.9 * std::sin(0.3), 0.0, 0.0,  //
      0.9 * std::sin(0.3), 0.9 * std::cos(0.3), 0.0, 0.0,    //
      0.0, 0.0, 0.7, 0.0,                                    //
      0.0, 0.0, 0.2, -0.5;
  MatrixXd b(4, 2);
  b << 1.0, 0.0, 0.3, 0.5, 0.0, 1.0, -0.4, 0.2;
  MatrixXd c(2, 4);
  c << 0.5, 0.1, 0.6, 0.0, -0.2, 0.4, 0.1, 0.7;
  MatrixXd d(2, 2);
  d << 0.1, 0.0, 0.0, -0.2;
  MatrixXd k(4, 2);
  k << 0.3, 0.1, -0.2, 0.2, 0.1, 0.3, 0.0, -0.1;
  return StateSpaceModel(a, b, c, d, k);
}

double RelativeDifference(const MatrixXd& actual, const MatrixXd& expected) {
  return (actual - expected).norm() / std::max(expected.norm(), 1e-300);
}

// The modal pass (filters per mode of A - K C) and the direct pass (the sensitivities of every
// direction) build the same Gauss-Newton model but for rounding, so the minimiser takes the
// same path: the same iterations, the loss to 1e-10 and the parameters to 1e-7 relative (far
// above the 1e-15 seen here and the 1e-12 on the benchmark's 8th-order record), for every
// choice of free blocks; the modal pass is the one used in all of them.
TEST(StateSpacePem, ModalAndDirectPassesTakeTheSamePath) {
  const StateSpaceModel truth = KnownTwoByTwo();
  MatrixXd u, y;
  SimulateInnovations(truth, 2000, 0.2, 5, &u, &y);
  SubspaceOptions sub;
  sub.order = 4;
  sub.horizon = 8;
  sub.feedthrough = true;
  const StateSpaceModel start = EstimateSubspace(u, y, sub).model;
  for (int free = 0; free < 8; ++free) {
    StateSpacePemOptions modal;
    modal.estimate_d = (free & 1) != 0;
    modal.estimate_k = (free & 2) != 0;
    modal.estimate_x0 = (free & 4) != 0;
    StateSpacePemOptions direct = modal;
    direct.modal_sensitivities = false;
    const StateSpacePemResult a = RefineStateSpacePem(start, u, y, modal);
    const StateSpacePemResult b = RefineStateSpacePem(start, u, y, direct);
    SCOPED_TRACE("d " + std::to_string(modal.estimate_d) + ", k " +
                 std::to_string(modal.estimate_k) + ", x0 " + std::to_string(modal.estimate_x0));
    EXPECT_EQ(a.modal_linearizations, a.summary.iterations);
    EXPECT_EQ(b.modal_linearizations, 0);
    EXPECT_GE(a.summary.iterations, 2) << a.summary.BriefReport();
    EXPECT_EQ(a.summary.iterations, b.summary.iterations);
    EXPECT_EQ(a.summary.status, b.summary.status);
    EXPECT_NEAR(a.summary.loss, b.summary.loss, 1e-10 * b.summary.loss);
    EXPECT_LT(RelativeDifference(a.model.a(), b.model.a()), 1e-7);
    EXPECT_LT(RelativeDifference(a.model.b(), b.model.b()), 1e-7);
    EXPECT_LT(RelativeDifference(a.model.c(), b.model.c()), 1e-7);
    EXPECT_LT(RelativeDifference(a.model.d(), b.model.d()), 1e-7);
    EXPECT_LT(RelativeDifference(a.model.k(), b.model.k()), 1e-7);
    EXPECT_LT(RelativeDifference(a.model.x0(), b.model.x0()), 1e-7);
  }
}

// A - K C with a double pole (a Jordan block) has no well-conditioned eigenvector basis: the
// direct pass takes over, and the fit is the one the direct pass alone finds.
TEST(StateSpacePem, DefectivePredictorFallsBackToTheDirectPass) {
  MatrixXd a(2, 2);
  a << 0.8, 1.0, 0.0, 0.8;
  MatrixXd b(2, 1);
  b << 0.0, 1.0;
  MatrixXd c(1, 2);
  c << 1.0, 0.0;
  const StateSpaceModel truth(a, b, c, MatrixXd::Zero(1, 1), MatrixXd::Zero(2, 1));
  MatrixXd u, y;
  SimulateInnovations(truth, 1000, 0.1, 3, &u, &y);
  StateSpacePemOptions modal;
  modal.estimate_k = false;  // A - K C = A, defective at the start
  StateSpacePemOptions direct = modal;
  direct.modal_sensitivities = false;
  const StateSpacePemResult r = RefineStateSpacePem(truth, u, y, modal);
  const StateSpacePemResult ref = RefineStateSpacePem(truth, u, y, direct);
  EXPECT_LT(r.modal_linearizations, r.summary.iterations) << r.summary.BriefReport();
  EXPECT_EQ(r.summary.iterations, ref.summary.iterations);
  EXPECT_NEAR(r.summary.loss, ref.summary.loss, 1e-10 * ref.summary.loss);
  EXPECT_LE(r.summary.loss, r.summary.initial_loss);
}

TEST(StateSpacePem, RejectsMismatchedData) {
  const StateSpaceModel truth = ColouredNoiseFourthOrder();
  MatrixXd u, y;
  SimulateInnovations(truth, 100, 0.1, 1, &u, &y);
  EXPECT_THROW(RefineStateSpacePem(truth, MatrixXd::Zero(100, 2), y), std::invalid_argument);
  EXPECT_THROW(RefineStateSpacePem(truth, u.topRows(5), y.topRows(5)), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::core
