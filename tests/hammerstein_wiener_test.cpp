// Hammerstein-Wiener estimation: a known saturation before a linear block, a Wiener system with
// a smooth output nonlinearity, the nonlinearities' derivatives and the spec parser.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "core/fit_metrics.hpp"
#include "core/hammerstein_wiener.hpp"
#include "core/state_space_subspace.hpp"
#include "core/static_nonlinearity.hpp"
#include "tests/state_space_test_data.hpp"

namespace rigloop::core {
namespace {

using Eigen::VectorXd;

// The truth: u -> sat[-0.5, 0.7] -> B/F, B = 1 + 0.5 q^-1, F = 1 - 1.5 q^-1 + 0.7 q^-2, nk = 1.
HammersteinWienerModel SaturatedTruth() {
  const StaticNonlinearity sat({NonlinearityKind::kSaturation, 0}, (VectorXd(2) << -0.5, 0.7).finished());
  return HammersteinWienerModel(sat, (VectorXd(2) << 1.0, 0.5).finished(),
                                (VectorXd(2) << -1.5, 0.7).finished(), 1, StaticNonlinearity());
}

void Record(const HammersteinWienerModel& truth, unsigned seed, double noise, VectorXd* u,
            VectorXd* y) {
  std::mt19937 rng(seed);
  *u = rigloop::testing::GaussianNoise(&rng, 3000, 1, 1.0).col(0);
  *y = truth.Simulate(*u) + rigloop::testing::GaussianNoise(&rng, 3000, 1, noise).col(0);
}

// Saturation levels within 5% and a validation fit above every linear candidate: OE(2,2,1)
// (hw with no nonlinearity) and subspace models of order 2..6.
TEST(HammersteinWiener, RecoversInputSaturationAndBeatsLinearModels) {
  const HammersteinWienerModel truth = SaturatedTruth();
  VectorXd u, y, uv, yv;
  Record(truth, 1, 0.05, &u, &y);
  Record(truth, 2, 0.05, &uv, &yv);
  HammersteinWienerOptions options;
  options.input = ParseNonlinearity("sat");
  const HammersteinWienerResult hw = EstimateHammersteinWiener(u, y, options);
  ASSERT_EQ(hw.model.input().theta().size(), 2);
  EXPECT_NEAR(hw.model.input().theta()(0), -0.5, 0.05 * 0.5) << hw.summary.BriefReport();
  EXPECT_NEAR(hw.model.input().theta()(1), 0.7, 0.05 * 0.7) << hw.summary.BriefReport();
  EXPECT_LT(hw.summary.loss, hw.summary.initial_loss);
  const double hw_fit = FitPercent(yv, hw.model.Simulate(uv));

  double best_linear = -1e300;
  HammersteinWienerOptions linear = options;
  linear.input = ParseNonlinearity("none");
  const HammersteinWienerResult oe = EstimateHammersteinWiener(u, y, linear);
  best_linear = std::max(best_linear, FitPercent(yv, oe.model.Simulate(uv)));
  for (Eigen::Index n = 2; n <= 6; ++n) {
    SubspaceOptions sub;
    sub.order = n;
    const SubspaceResult ss = EstimateSubspace(u, y, sub);
    best_linear = std::max(best_linear, FitPercent(yv, ss.model.Simulate(uv).col(0)));
  }
  EXPECT_GT(hw_fit, best_linear + 1.0) << "hw " << hw_fit << "% vs best linear " << best_linear;
  EXPECT_GT(hw_fit, 95.0);
}

// Wiener system with a smooth output nonlinearity (tanh): the paper's structure, a linear block
// with a sigmoid-network output, fits it far better than the linear model.
TEST(HammersteinWiener, SigmoidOutputFitsAWienerSystem) {
  std::mt19937 rng(5);
  const VectorXd u = rigloop::testing::GaussianNoise(&rng, 2000, 1, 1.0).col(0);
  const HammersteinWienerModel lin(StaticNonlinearity(), (VectorXd(1) << 0.5).finished(),
                                   (VectorXd(1) << -0.8).finished(), 1, StaticNonlinearity());
  const VectorXd w = lin.Simulate(u);
  const VectorXd y = w.array().tanh().matrix() +
                     rigloop::testing::GaussianNoise(&rng, 2000, 1, 0.02).col(0);
  HammersteinWienerOptions options;
  options.nb = 1;
  options.nf = 1;
  options.output = ParseNonlinearity("sigmoid:3");
  const HammersteinWienerResult hw = EstimateHammersteinWiener(u, y, options);
  EXPECT_LT(hw.summary.loss, 0.2 * hw.summary.initial_loss) << hw.summary.BriefReport();
  EXPECT_LT(hw.summary.loss, 2.0 * 0.02 * 0.02) << hw.summary.BriefReport();
}

class Nonlinearities : public ::testing::TestWithParam<const char*> {};

// Analytic parameter Jacobian and slope against central differences (relative 1e-5).
TEST_P(Nonlinearities, DerivativesMatchFiniteDifferences) {
  std::mt19937 rng(3);
  const VectorXd x = rigloop::testing::GaussianNoise(&rng, 50, 1, 1.0).col(0);
  StaticNonlinearity nl = StaticNonlinearity::Initial(ParseNonlinearity(GetParam()), x, -0.6, 0.8);
  VectorXd theta = nl.theta();
  for (Eigen::Index i = 0; i < theta.size(); ++i) theta(i) += 0.1 * (i % 3) - 0.05;
  nl.set_theta(theta);
  const Eigen::MatrixXd jac = nl.ParameterJacobian(x);
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    StaticNonlinearity plus = nl, minus = nl;
    VectorXd tp = theta, tm = theta;
    tp(i) += h;
    tm(i) -= h;
    plus.set_theta(tp);
    minus.set_theta(tm);
    const VectorXd fd = (plus.Evaluate(x) - minus.Evaluate(x)) / (2 * h);
    EXPECT_LT((fd - jac.col(i)).norm(), 1e-5 * std::max(1.0, fd.norm())) << GetParam() << " " << i;
  }
  const VectorXd fd_x = (nl.Evaluate(x.array() + h) - nl.Evaluate(x.array() - h)) / (2 * h);
  EXPECT_LT((fd_x - nl.Slope(x)).norm(), 1e-5 * std::max(1.0, fd_x.norm())) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(Kinds, Nonlinearities,
                         ::testing::Values("sat", "deadzone", "pwl:3", "poly:3", "sigmoid:2"));

TEST(StaticNonlinearity, ParserNamesTheBadSpec) {
  EXPECT_EQ(ParseNonlinearity("pwl:4").units, 4);
  EXPECT_EQ(ToString(ParseNonlinearity("sigmoid:10")), "sigmoid:10");
  for (const char* bad : {"tanh", "poly:0", "poly:x", "sat:2", "sigmoid:", "pwl:99"}) {
    try {
      ParseNonlinearity(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace rigloop::core
