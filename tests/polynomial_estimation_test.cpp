// Acceptance tests of the polynomial estimators on data simulated from known systems (seeded):
// estimates within 3 estimated standard deviations of the truth, estimated standard deviations
// that agree with the Monte Carlo spread, and losses at the true prediction-error optimum.
#include "core/polynomial_estimation.hpp"

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "core/polynomial_filter.hpp"

namespace rigloop::core {
namespace {

Eigen::VectorXd V(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double x : values) v(i++) = x;
  return v;
}

struct KnownSystem {
  std::string name;
  PolynomialModel truth;
  PolynomialOrders orders;
  double noise_std;
};

// The systems of the acceptance tests: a second-order resonant G with one zero, and noise
// models typical of each structure.
std::vector<KnownSystem> Systems() {
  const Eigen::VectorXd one = V({1.0});
  const Eigen::VectorXd a = V({1.0, -1.5, 0.7});
  const Eigen::VectorXd b = V({1.0, 0.5});
  return {
      {"ARX", PolynomialModel::Siso(a, b, one, one, one, 1), PolynomialOrders::Arx(2, 2, 1), 0.5},
      {"ARMAX", PolynomialModel::Siso(a, b, V({1.0, -0.5, 0.2}), one, one, 1),
       PolynomialOrders::Armax(2, 2, 2, 1), 0.5},
      {"ARARX", PolynomialModel::Siso(a, b, one, V({1.0, -0.6}), one, 1),
       PolynomialOrders::Ararx(2, 2, 1, 1), 0.5},
      {"OE", PolynomialModel::Siso(one, b, one, one, a, 1), PolynomialOrders::Oe(2, 2, 1), 0.5},
      {"BJ", PolynomialModel::Siso(one, b, V({1.0, 0.4}), V({1.0, -0.7}), a, 1),
       PolynomialOrders::Bj(2, 1, 1, 2, 1), 0.5},
  };
}

// y = G u + H e from rest, u and e white Gaussian.
IoData Simulate(const PolynomialModel& truth, Eigen::Index n, double noise_std, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> dist(0.0, 1.0);
  Eigen::VectorXd u(n);
  Eigen::VectorXd e(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    u(t) = dist(rng);
    e(t) = noise_std * dist(rng);
  }
  const Eigen::VectorXd y =
      truth.Simulate(u) + Filter(truth.c(), PolyMultiply(truth.a(), truth.d()), e);
  return IoData::Siso(u, y);
}

PolynomialEstimate Fit(const KnownSystem& s, const IoData& data) {
  return EstimatePem(data, s.orders);
}

TEST(PolynomialEstimationTest, EstimatesLieWithinThreeStdOfTruth) {
  for (const KnownSystem& s : Systems()) {
    const IoData data = Simulate(s.truth, 3000, s.noise_std, 101);
    const PolynomialEstimate est = Fit(s, data);
    EXPECT_EQ(est.summary.status, EstimationStatus::kConverged) << s.name << ": "
                                                                << est.summary.BriefReport();
    EXPECT_EQ(est.model.StructureName(), s.name);
    const Eigen::VectorXd theta = est.model.Parameters();
    const Eigen::VectorXd truth = s.truth.Parameters();
    const Eigen::VectorXd sd = est.model.parameter_covariance().diagonal().cwiseSqrt();
    ASSERT_EQ(theta.size(), truth.size()) << s.name;
    for (Eigen::Index i = 0; i < theta.size(); ++i) {
      EXPECT_LE(std::abs(theta(i) - truth(i)), 3.0 * sd(i))
          << s.name << " parameter " << i << ": " << theta(i) << " vs " << truth(i) << " +- "
          << sd(i);
      EXPECT_GT(sd(i), 0.0) << s.name;
    }
    // The noise variance estimate is the innovation variance (sampling error ~ sqrt(2/N)).
    EXPECT_NEAR(est.model.noise_variance() / (s.noise_std * s.noise_std), 1.0, 0.08) << s.name;
  }
}

TEST(PolynomialEstimationTest, EstimatedStdAgreesWithMonteCarloSpread) {
  constexpr int kRuns = 60;
  constexpr Eigen::Index kSamples = 1000;
  for (const KnownSystem& s : Systems()) {
    const Eigen::Index d = s.truth.NumParameters();
    Eigen::MatrixXd estimates(kRuns, d);
    Eigen::VectorXd mean_sd = Eigen::VectorXd::Zero(d);
    for (int run = 0; run < kRuns; ++run) {
      const IoData data = Simulate(s.truth, kSamples, s.noise_std, 1000u + static_cast<unsigned>(run));
      const PolynomialEstimate est = Fit(s, data);
      estimates.row(run) = est.model.Parameters().transpose();
      mean_sd += est.model.parameter_covariance().diagonal().cwiseSqrt() / kRuns;
    }
    const Eigen::RowVectorXd mean = estimates.colwise().mean();
    const Eigen::RowVectorXd spread =
        ((estimates.rowwise() - mean).array().square().colwise().sum() / (kRuns - 1)).sqrt();
    const Eigen::VectorXd truth = s.truth.Parameters();
    for (Eigen::Index i = 0; i < d; ++i) {
      // 60 runs give the sample std a relative standard error of ~9%: 30% is ~3.3 of those.
      EXPECT_NEAR(mean_sd(i) / spread(i), 1.0, 0.30)
          << s.name << " parameter " << i << ": estimated " << mean_sd(i) << ", spread "
          << spread(i);
      // Unbiased to within the Monte Carlo error of the mean.
      EXPECT_LE(std::abs(mean(i) - truth(i)), 4.0 * spread(i) / std::sqrt(kRuns))
          << s.name << " parameter " << i;
    }
  }
}

TEST(PolynomialEstimationTest, LossesReachTheTrueOptimum) {
  for (const KnownSystem& s : Systems()) {
    if (s.name == "ARX") continue;  // least squares: the optimum in closed form
    const IoData data = Simulate(s.truth, 2000, s.noise_std, 202);
    const PolynomialEstimate est = Fit(s, data);
    const PolynomialEstimate from_truth = RefinePem(data, s.truth);
    EXPECT_EQ(from_truth.summary.status, EstimationStatus::kConverged) << s.name;
    // A restart from the truth finds no lower loss (relative 1e-9 is far below the loss
    // differences between distinct local minima).
    EXPECT_GE(from_truth.summary.loss, est.summary.loss * (1.0 - 1e-9))
        << s.name << ": estimate " << est.summary.BriefReport() << "; from truth "
        << from_truth.summary.BriefReport();
    // And a restart from the estimate stays there.
    const PolynomialEstimate again = RefinePem(data, est.model);
    EXPECT_NEAR(again.summary.loss / est.summary.loss, 1.0, 1e-9) << s.name;
    EXPECT_LE(again.summary.iterations, 2) << s.name;
    // The loss of the truth itself is higher: the optimum fits the noise realisation.
    EXPECT_LE(est.summary.loss, PredictionErrorLoss(s.truth, data)) << s.name;
  }
}

TEST(PolynomialEstimationTest, EstimatedInitialStateOnARecordThatStartsMidSignal) {
  // The last 800 samples of a 1600-sample BJ run: the filters are far from rest at the start.
  for (const KnownSystem& s : Systems()) {
    if (s.name == "ARX") continue;  // least squares: no initial-state estimation
    const IoData full = Simulate(s.truth, 1600, s.noise_std, 505);
    const IoData data = full.Range(800, 1600);
    PemOptions est_ic;
    est_ic.initial_condition = InitialCondition::kEstimate;
    const PolynomialEstimate zero = EstimatePem(data, s.orders);
    const PolynomialEstimate est = EstimatePem(data, s.orders, est_ic);
    EXPECT_EQ(est.summary.status, EstimationStatus::kConverged) << s.name;
    // Estimating the start-up transient lowers the loss...
    EXPECT_LT(est.summary.loss, zero.summary.loss) << s.name;
    // ...to the loss of the model with its least-squares initial state, and no restart from
    // the truth does better.
    EXPECT_NEAR(PredictionErrorLoss(est.model, data, InitialCondition::kEstimate) /
                    est.summary.loss, 1.0, 1e-6) << s.name;
    const PolynomialEstimate from_truth = RefinePem(data, s.truth, est_ic);
    EXPECT_GE(from_truth.summary.loss, est.summary.loss * (1.0 - 1e-9)) << s.name;
    const Eigen::VectorXd theta = est.model.Parameters();
    const Eigen::VectorXd truth = s.truth.Parameters();
    const Eigen::VectorXd sd = est.model.parameter_covariance().diagonal().cwiseSqrt();
    for (Eigen::Index i = 0; i < theta.size(); ++i) {
      EXPECT_LE(std::abs(theta(i) - truth(i)), 3.0 * sd(i)) << s.name << " parameter " << i;
    }
  }
}

TEST(PolynomialEstimationTest, Iv4IsConsistentUnderColouredNoiseWhereArxIsBiased) {
  // OE data (white output noise) fitted with the ARX structure [2 2 1]: least squares is biased,
  // IV4 is not.
  const KnownSystem oe = Systems()[3];
  const IoData data = Simulate(oe.truth, 20000, 1.0, 303);
  const PolynomialOrders orders = PolynomialOrders::Arx(2, 2, 1);
  const PolynomialEstimate arx = EstimateArx(data, orders);
  const PolynomialEstimate iv = EstimateIv4(data, orders);
  const Eigen::VectorXd truth = V({-1.5, 0.7, 1.0, 0.5});
  const double arx_error = (arx.model.Parameters() - truth).norm();
  const double iv_error = (iv.model.Parameters() - truth).norm();
  EXPECT_GT(arx_error, 0.1);
  EXPECT_LT(iv_error, 0.05);
  const Eigen::VectorXd sd = iv.model.parameter_covariance().diagonal().cwiseSqrt();
  for (Eigen::Index i = 0; i < 4; ++i) {
    EXPECT_LE(std::abs(iv.model.Parameters()(i) - truth(i)), 3.0 * sd(i)) << i;
  }
}

TEST(PolynomialEstimationTest, MisoOeRecoversBothPaths) {
  const Eigen::Index n = 4000;
  std::mt19937 rng(404);
  std::normal_distribution<double> dist(0.0, 1.0);
  Eigen::MatrixXd u(n, 2);
  Eigen::VectorXd e(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    u(t, 0) = dist(rng);
    u(t, 1) = dist(rng);
    e(t) = 0.3 * dist(rng);
  }
  const PolynomialModel truth(V({1.0}), {V({1.0, 0.5}), V({-0.7})}, V({1.0}), V({1.0}),
                              {V({1.0, -1.5, 0.7}), V({1.0, -0.8})}, {1, 2});
  const IoData data(u, truth.Simulate(u) + e, 1.0);
  PolynomialOrders orders{0, {2, 1}, 0, 0, {2, 1}, {1, 2}};
  const PolynomialEstimate est = EstimatePem(data, orders);
  EXPECT_EQ(est.summary.status, EstimationStatus::kConverged) << est.summary.BriefReport();
  const Eigen::VectorXd theta = est.model.Parameters();
  const Eigen::VectorXd sd = est.model.parameter_covariance().diagonal().cwiseSqrt();
  const Eigen::VectorXd expected = truth.Parameters();
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    EXPECT_LE(std::abs(theta(i) - expected(i)), 3.0 * sd(i)) << i;
  }
}

TEST(PolynomialEstimationTest, CallerMistakesThrow) {
  const KnownSystem s = Systems()[0];
  const IoData data = Simulate(s.truth, 50, 0.1, 5);
  // Orders too large for 50 samples.
  EXPECT_THROW(EstimatePem(data, PolynomialOrders::Bj(10, 10, 10, 10, 1)), std::invalid_argument);
  EXPECT_THROW(EstimateArx(data, PolynomialOrders::Oe(2, 2, 1)), std::invalid_argument);
  EXPECT_THROW(EstimateArx(data, PolynomialOrders::Arx(-1, 2, 1)), std::invalid_argument);
  const IoData constant = IoData::Siso(Eigen::VectorXd::Ones(50), data.output(0));
  EXPECT_THROW(EstimatePem(constant, PolynomialOrders::Oe(2, 2, 1)), std::invalid_argument);
  PemOptions bad;
  bad.max_iterations = -1;
  EXPECT_THROW(bad.Validate(), std::invalid_argument);
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("max_iterations"), std::string::npos);
  EXPECT_THROW(EstimatePem(data, PolynomialOrders::Oe(2, 2, 1), bad), std::invalid_argument);
}

TEST(PolynomialEstimationTest, IterationLimitIsReportedNotThrown) {
  const KnownSystem s = Systems()[4];
  const IoData data = Simulate(s.truth, 1000, s.noise_std, 7);
  PemOptions opts;
  opts.max_iterations = 1;
  opts.second_start = false;
  const PolynomialEstimate est = EstimatePem(data, s.orders, opts);
  EXPECT_EQ(est.summary.status, EstimationStatus::kMaxIterations);
  EXPECT_EQ(est.summary.iterations, 1);
  EXPECT_NE(est.summary.BriefReport().find("max_iterations"), std::string::npos);
}

TEST(PolynomialEstimationTest, ArxOrderSelectionFindsTheTrueStructure) {
  const KnownSystem s = Systems()[0];  // ARX [2 2 1]
  const IoData est = Simulate(s.truth, 3000, s.noise_std, 11);
  const IoData val = Simulate(s.truth, 3000, s.noise_std, 12);
  const auto candidates = ArxStructureSearch(est, val, 1, 4, 1, 4, 0, 3);
  EXPECT_EQ(candidates.size(), 4u * 4u * 4u);
  const ArxCandidate best = SelectArxStructure(candidates, val.samples(), OrderCriterion::kMdl);
  EXPECT_EQ(best.na, 2);
  EXPECT_EQ(best.nb, 2);
  EXPECT_EQ(best.nk, 1);
  EXPECT_THROW(SelectArxStructure({}, 10, OrderCriterion::kAic), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::core
