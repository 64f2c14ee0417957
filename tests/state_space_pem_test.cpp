// State-space prediction-error refinement (ssest) on a known system and on the CD-player arm.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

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

StateSpaceModel KnownFourthOrder() {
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
  const StateSpaceModel truth = KnownFourthOrder();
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

TEST(StateSpacePem, RejectsMismatchedData) {
  const StateSpaceModel truth = KnownFourthOrder();
  MatrixXd u, y;
  SimulateInnovations(truth, 100, 0.1, 1, &u, &y);
  EXPECT_THROW(RefineStateSpacePem(truth, MatrixXd::Zero(100, 2), y), std::invalid_argument);
  EXPECT_THROW(RefineStateSpacePem(truth, u.topRows(5), y.topRows(5)), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::core
