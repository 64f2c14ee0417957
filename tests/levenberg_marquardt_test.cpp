// The Levenberg-Marquardt minimiser on problems with known answers: Rosenbrock's valley, NIST
// StRD nonlinear regressions with certified values (Misra1a, lower difficulty; Thurber, higher
// difficulty) from both NIST starts, scored by relative error, a minimisation on the unit circle
// in local coordinates, and each termination: rank deficiency, the iteration limit in both
// units, no progress, an invalid start; the options' validation.
#include "core/levenberg_marquardt.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/support/eigen_compare.hpp"

namespace rigloop::core {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// F = r'r with a dense residual and Jacobian (s = 1); counts the calls.
class LeastSquares : public LevenbergMarquardtProblem {
 public:
  using Residual = std::function<VectorXd(const VectorXd&)>;
  using Jacobian = std::function<MatrixXd(const VectorXd&)>;
  LeastSquares(Residual r, Jacobian j) : r_(std::move(r)), j_(std::move(j)) {}

  bool Evaluate(const VectorXd& x, double* cost) override {
    ++evaluations;
    *cost = r_(x).squaredNorm();
    return true;
  }
  void Linearize(const VectorXd& x, GaussNewtonModel* model) override {
    ++linearizations;
    const MatrixXd j = j_(x);
    model->jtj = j.transpose() * j;
    model->jtr = j.transpose() * r_(x);
    model->scale = 1.0;
  }

  int evaluations = 0;
  int linearizations = 0;

 private:
  Residual r_;
  Jacobian j_;
};

// r = [10 (x1 - x0^2), 1 - x0]: F = 100 (x1 - x0^2)^2 + (1 - x0)^2, minimum 0 at (1, 1).
LeastSquares Rosenbrock() {
  return LeastSquares(
      [](const VectorXd& x) {
        return VectorXd((VectorXd(2) << 10.0 * (x(1) - x(0) * x(0)), 1.0 - x(0)).finished());
      },
      [](const VectorXd& x) {
        return MatrixXd((MatrixXd(2, 2) << -20.0 * x(0), 10.0, -1.0, 0.0).finished());
      });
}

// NIST StRD, https://www.itl.nist.gov/div898/strd/nls/nls_main.shtml: the data (x, y), the two
// starting points and the certified parameters and residual sum of squares.
struct NistProblem {
  std::string name;
  std::vector<double> x, y;
  std::function<double(const VectorXd& b, double x)> model;
  std::function<VectorXd(const VectorXd& b, double x)> gradient;
  VectorXd start1, start2, certified;
  double certified_rss;
  double min_lre;  // correct digits the test asks of every parameter

  LeastSquares Problem() const {
    return LeastSquares(
        [this](const VectorXd& b) {
          VectorXd r(static_cast<Eigen::Index>(x.size()));
          for (std::size_t i = 0; i < x.size(); ++i) r(i) = y[i] - model(b, x[i]);
          return r;
        },
        [this](const VectorXd& b) {
          MatrixXd j(static_cast<Eigen::Index>(x.size()), b.size());
          for (std::size_t i = 0; i < x.size(); ++i) j.row(i) = -gradient(b, x[i]).transpose();
          return j;
        });
  }
};

// Misra1a (lower difficulty): y = b1 (1 - exp(-b2 x)), 14 observations.
NistProblem Misra1a() {
  NistProblem p;
  p.name = "Misra1a";
  p.y = {10.07, 14.73, 17.94, 23.93, 29.61, 35.18, 40.02,
         44.82, 50.76, 55.05, 61.01, 66.40, 75.47, 81.78};
  p.x = {77.6,  114.9, 141.1, 190.8, 239.9, 289.0, 332.8,
         378.4, 434.8, 477.3, 536.8, 593.1, 689.1, 760.0};
  p.model = [](const VectorXd& b, double x) { return b(0) * (1.0 - std::exp(-b(1) * x)); };
  p.gradient = [](const VectorXd& b, double x) {
    const double e = std::exp(-b(1) * x);
    return VectorXd((VectorXd(2) << 1.0 - e, b(0) * x * e).finished());
  };
  p.start1 = (VectorXd(2) << 500.0, 1e-4).finished();
  p.start2 = (VectorXd(2) << 250.0, 5e-4).finished();
  p.certified = (VectorXd(2) << 2.3894212918E+02, 5.5015643181E-04).finished();
  p.certified_rss = 1.2455138894E-01;
  p.min_lre = 9.0;
  return p;
}

// Thurber (higher difficulty): y = (b1 + b2 x + b3 x^2 + b4 x^3) / (1 + b5 x + b6 x^2 + b7 x^3),
// 37 observations.
NistProblem Thurber() {
  NistProblem p;
  p.name = "Thurber";
  p.y = {80.574,   84.248,   87.264,   87.195,   89.076,   89.608,   89.868,   90.101,
         92.405,   95.854,   100.696,  101.060,  401.672,  390.724,  567.534,  635.316,
         733.054,  759.087,  894.206,  990.785,  1090.109, 1080.914, 1122.643, 1178.351,
         1260.531, 1273.514, 1288.339, 1327.543, 1353.863, 1414.509, 1425.208, 1421.384,
         1442.962, 1464.350, 1468.705, 1447.894, 1457.628};
  p.x = {-3.067, -2.981, -2.921, -2.912, -2.840, -2.797, -2.702, -2.699, -2.633, -2.481,
         -2.363, -2.322, -1.501, -1.460, -1.274, -1.212, -1.100, -1.046, -0.915, -0.714,
         -0.566, -0.545, -0.400, -0.309, -0.109, -0.103, 0.010,  0.119,  0.377,  0.790,
         0.963,  1.006,  1.115,  1.572,  1.841,  2.047,  2.200};
  p.model = [](const VectorXd& b, double x) {
    return (b(0) + b(1) * x + b(2) * x * x + b(3) * x * x * x) /
           (1.0 + b(4) * x + b(5) * x * x + b(6) * x * x * x);
  };
  p.gradient = [](const VectorXd& b, double x) {
    const double num = b(0) + b(1) * x + b(2) * x * x + b(3) * x * x * x;
    const double den = 1.0 + b(4) * x + b(5) * x * x + b(6) * x * x * x;
    const double q = num / (den * den);
    return VectorXd((VectorXd(7) << 1.0 / den, x / den, x * x / den, x * x * x / den, -x * q,
                     -x * x * q, -x * x * x * q)
                        .finished());
  };
  p.start1 = (VectorXd(7) << 1000, 1000, 400, 40, 0.7, 0.3, 0.03).finished();
  p.start2 = (VectorXd(7) << 1300, 1500, 500, 75, 1, 0.4, 0.05).finished();
  p.certified = (VectorXd(7) << 1.2881396800E+03, 1.4910792535E+03, 5.8323836877E+02,
                 7.5416644291E+01, 9.6629502864E-01, 3.9797285797E-01, 4.9727297349E-02)
                    .finished();
  p.certified_rss = 5.6427082397E+03;
  p.min_lre = 6.5;
  return p;
}

// Tolerances as tight as the certified values need (the defaults stop near 1e-10 of the cost,
// about 5 significant digits in the parameters of an ill-conditioned model).
LevenbergMarquardtOptions Tight(DampingRule rule) {
  LevenbergMarquardtOptions o;
  o.damping_rule = rule;
  o.max_iterations = 1000;
  o.gradient_tolerance = 1e-20;
  o.step_tolerance = 1e-14;
  return o;
}

class DampingRules : public ::testing::TestWithParam<DampingRule> {};

TEST_P(DampingRules, RosenbrockReachesTheMinimumOfTheValley) {
  LeastSquares problem = Rosenbrock();
  VectorXd x = (VectorXd(2) << -1.2, 1.0).finished();
  LevenbergMarquardtOptions options;
  options.damping_rule = GetParam();
  options.max_iterations = 200;
  const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(options, problem, &x);
  EXPECT_TRUE(s.converged) << s.BriefReport();
  EXPECT_TRUE(rigloop::testing::AllNearAbs(x, VectorXd::Ones(2), 1e-8)) << s.BriefReport();
  EXPECT_LT(s.final_cost, 1e-16) << s.BriefReport();
  EXPECT_NEAR(s.initial_cost, 24.2, 1e-12);  // 100 (1 - 1.44)^2 + 2.2^2
  EXPECT_EQ(s.iterations, s.successful_steps + s.unsuccessful_steps);
  // One evaluation per trial step and the start; one linearisation per accepted point that was
  // stepped from (the start and each accepted step but possibly the last).
  EXPECT_EQ(problem.evaluations, 1 + s.iterations);
  EXPECT_LE(problem.linearizations, 1 + s.successful_steps);
}

// Log relative error (NIST's LRE): the number of correct significant digits.
double Lre(double value, double certified) {
  return -std::log10(std::abs(value - certified) / std::abs(certified));
}

TEST_P(DampingRules, NistCertifiedValuesFromBothStarts) {
  for (const NistProblem& nist : {Misra1a(), Thurber()}) {
    for (const VectorXd& start : {nist.start1, nist.start2}) {
      LeastSquares problem = nist.Problem();
      VectorXd b = start;
      const LevenbergMarquardtSummary s =
          MinimizeLevenbergMarquardt(Tight(GetParam()), problem, &b);
      const std::string where =
          nist.name + " from " + std::to_string(start(0)) + ": " + s.BriefReport();
      // Tolerances this tight end either on one of them or, once no damped step can lower the
      // cost in double precision, with no progress: both at the minimum.
      EXPECT_TRUE(s.converged || s.termination_type == LevenbergMarquardtTermination::kNoProgress)
          << where;
      // The certified values carry 11 digits; NIST calls 4-6 correct ones good. Reached here:
      // 11 (Misra1a) and 7.4-10 (Thurber, whose b7 is the least determined).
      for (Eigen::Index i = 0; i < b.size(); ++i) {
        EXPECT_GE(Lre(b(i), nist.certified(i)), nist.min_lre)
            << where << ", b" << i + 1 << " = " << b(i);
      }
      EXPECT_GE(Lre(s.final_cost, nist.certified_rss), 9.0) << where;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Rules, DampingRules,
                         ::testing::Values(DampingRule::kGainRatio, DampingRule::kFixedFactor),
                         [](const auto& info) { return ToString(info.param); });

// Nearest point to p = (3, 4) on the unit circle, x = (0.6, 0.8): two ambient coordinates, one
// step coordinate (the tangent), Plus retracts onto the circle.
TEST(LevenbergMarquardt, SecantSecondOrderKeepsTheCertifiedValues) {
  for (const NistProblem& nist : {Misra1a(), Thurber()}) {
    for (const VectorXd& start : {nist.start1, nist.start2}) {
      LeastSquares problem = nist.Problem();
      VectorXd b = start;
      LevenbergMarquardtOptions o = Tight(DampingRule::kGainRatio);
      o.secant_second_order = true;
      const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(o, problem, &b);
      const std::string where =
          nist.name + " from " + std::to_string(start(0)) + ": " + s.BriefReport();
      EXPECT_TRUE(s.converged || s.termination_type == LevenbergMarquardtTermination::kNoProgress)
          << where;
      for (Eigen::Index i = 0; i < b.size(); ++i) {
        EXPECT_GE(Lre(b(i), nist.certified(i)), nist.min_lre)
            << where << ", b" << i + 1 << " = " << b(i);
      }
      EXPECT_GE(Lre(s.final_cost, nist.certified_rss), 9.0) << where;
    }
  }
}

// A residual that stays large at the minimum: r_i = exp(x t_i) - y_i, t = 1, 2, 3, y = 2, 4, 4
// (Dennis and Schnabel's example of slow Gauss-Newton, with their third observation lowered).
// Gauss-Newton converges only linearly there; the secant second-order term must reach the same
// minimum with fewer linearisations.
TEST(LevenbergMarquardt, SecantSecondOrderNeedsFewerStepsOnALargeResidual) {
  const auto make = [] {
    return LeastSquares(
        [](const VectorXd& x) {
          VectorXd r(3);
          for (int i = 0; i < 3; ++i)
            r(i) = std::exp(x(0) * (i + 1)) - (i < 2 ? 2.0 * (i + 1) : 4.0);
          return r;
        },
        [](const VectorXd& x) {
          MatrixXd j(3, 1);
          for (int i = 0; i < 3; ++i) j(i, 0) = (i + 1) * std::exp(x(0) * (i + 1));
          return j;
        });
  };
  LevenbergMarquardtOptions o = Tight(DampingRule::kGainRatio);
  o.step_tolerance = 0.0;
  o.gradient_tolerance = 1e-18;
  LeastSquares gauss_newton = make();
  VectorXd x_gn = VectorXd::Constant(1, 1.0);
  const LevenbergMarquardtSummary gn = MinimizeLevenbergMarquardt(o, gauss_newton, &x_gn);
  o.secant_second_order = true;
  LeastSquares secant = make();
  VectorXd x_sec = VectorXd::Constant(1, 1.0);
  const LevenbergMarquardtSummary sec = MinimizeLevenbergMarquardt(o, secant, &x_sec);
  EXPECT_TRUE(gn.converged) << gn.BriefReport();
  // Its quasi-Newton steps get to where no damped step lowers the cost in double precision
  // before the decrement test fires: the no-progress end at the minimum of the tests above.
  EXPECT_TRUE(sec.converged || sec.termination_type == LevenbergMarquardtTermination::kNoProgress)
      << sec.BriefReport();
  // Both stop at a Gauss-Newton decrement of 1e-18 of the cost: x agrees to about 1e-9.
  EXPECT_NEAR(x_sec(0), x_gn(0), 1e-8);
  EXPECT_LT(secant.linearizations, gauss_newton.linearizations)
      << gn.BriefReport() << " / " << sec.BriefReport();
}

class UnitCircle : public LevenbergMarquardtProblem {
 public:
  bool Evaluate(const VectorXd& x, double* cost) override {
    *cost = (x - p_).squaredNorm();
    return true;
  }
  void Linearize(const VectorXd& x, GaussNewtonModel* model) override {
    tangent_ = (VectorXd(2) << -x(1), x(0)).finished();
    // r = x - p along x + t tangent: J = tangent.
    model->jtj = MatrixXd::Constant(1, 1, tangent_.squaredNorm());
    model->jtr = VectorXd::Constant(1, tangent_.dot(x - p_));
  }
  VectorXd Plus(const VectorXd& x, const VectorXd& delta) override {
    const VectorXd moved = x + delta(0) * tangent_;
    return moved / moved.norm();
  }

 private:
  VectorXd p_ = (VectorXd(2) << 3.0, 4.0).finished();
  VectorXd tangent_;
};

TEST(LevenbergMarquardt, MovesInLocalCoordinatesOfAManifold) {
  UnitCircle problem;
  VectorXd x = (VectorXd(2) << -1.0, 0.0).finished();  // the far side: F = 32
  // F = 26 - 10 cos(phi) at the angle phi from the answer resolves phi only down to ~3e-8;
  // the Gauss-Newton decrement 25 sin^2(phi) / F reaches 1e-14 before that.
  LevenbergMarquardtOptions options;
  options.gradient_tolerance = 1e-14;
  const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(options, problem, &x);
  EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kGradientTolerance)
      << s.BriefReport();
  EXPECT_EQ(s.parameters, 1);
  EXPECT_NEAR(x.norm(), 1.0, 1e-15);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(x, (VectorXd(2) << 0.6, 0.8).finished(), 1e-7))
      << s.BriefReport();
  EXPECT_NEAR(s.final_cost, 16.0, 1e-12);
}

// r = (x0 + x1) t - y: only the sum is determined.
TEST(LevenbergMarquardt, RankDeficientProblemEndsIllConditioned) {
  const VectorXd t = VectorXd::LinSpaced(10, 0.0, 1.0);
  const VectorXd y = 3.0 * t + VectorXd::LinSpaced(10, -0.01, 0.01);
  LeastSquares problem(
      [&](const VectorXd& x) {
        VectorXd r = (x(0) + x(1)) * t - y;
        return r;
      },
      [&](const VectorXd&) {
        MatrixXd j(10, 2);
        j << t, t;
        return j;
      });
  LevenbergMarquardtOptions options = Tight(DampingRule::kGainRatio);
  options.check_rank_at_solution = true;
  VectorXd x = VectorXd::Zero(2);
  const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(options, problem, &x);
  EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kIllConditioned) << s.BriefReport();
  EXPECT_TRUE(s.converged) << "the sum converged, the split is arbitrary: " << s.BriefReport();
  EXPECT_EQ(s.rank, 1);
  EXPECT_EQ(ToEstimationStatus(s.termination_type), EstimationStatus::kIllConditioned);
  EXPECT_NE(s.message.find("rank 1 < 2"), std::string::npos) << s.message;
  const double slope = t.dot(y) / t.squaredNorm();  // the least-squares sum
  EXPECT_NEAR(x(0) + x(1), slope, 1e-9);
  // Without the rank test, the same run reports how the iteration ended.
  VectorXd x2 = VectorXd::Zero(2);
  const LevenbergMarquardtSummary plain = MinimizeLevenbergMarquardt({}, problem, &x2);
  EXPECT_TRUE(plain.converged) << plain.BriefReport();
  EXPECT_EQ(plain.rank, -1);
}

TEST(LevenbergMarquardt, IterationLimitInBothUnits) {
  for (IterationUnit unit : {IterationUnit::kTrialStep, IterationUnit::kLinearization}) {
    LeastSquares problem = Rosenbrock();
    VectorXd x = (VectorXd(2) << -1.2, 1.0).finished();
    LevenbergMarquardtOptions options;
    options.max_iterations = 3;
    options.iteration_unit = unit;
    // A start with almost no damping: the first Gauss-Newton steps overshoot the valley and are
    // rejected, so the units differ.
    options.damping_rule = DampingRule::kFixedFactor;
    options.initial_damping = 1e-12;
    const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(options, problem, &x);
    EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kMaxIterations)
        << ToString(unit) << ": " << s.BriefReport();
    EXPECT_EQ(s.iterations, 3) << ToString(unit);
    EXPECT_LE(s.final_cost, s.initial_cost) << ToString(unit);
    if (unit == IterationUnit::kTrialStep) {
      EXPECT_EQ(s.successful_steps + s.unsuccessful_steps, 3);
    } else {
      EXPECT_LT(s.final_cost, s.initial_cost);
      EXPECT_EQ(problem.linearizations, 3);
      EXPECT_EQ(s.successful_steps, 3) << "a linearisation ends with its accepted step";
      EXPECT_GT(s.unsuccessful_steps, 0) << s.BriefReport();
    }
  }
  // No iterations at all: the start comes back.
  LeastSquares problem = Rosenbrock();
  VectorXd x = (VectorXd(2) << -1.2, 1.0).finished();
  LevenbergMarquardtOptions none;
  none.max_iterations = 0;
  const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(none, problem, &x);
  EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kMaxIterations);
  EXPECT_EQ(s.iterations, 0);
  EXPECT_EQ(x(0), -1.2);
  EXPECT_EQ(problem.linearizations, 0);
}

// Every trial point is outside the domain (an "unstable" step): the start is kept.
class NoTrialIsValid : public LeastSquares {
 public:
  NoTrialIsValid() : LeastSquares(Rosenbrock()) {}
  bool Evaluate(const VectorXd& x, double* cost) override {
    if (evaluations++ > 0) return false;
    *cost = (VectorXd(2) << 10.0 * (x(1) - x(0) * x(0)), 1.0 - x(0)).finished().squaredNorm();
    return true;
  }
};

TEST(LevenbergMarquardt, NoProgressByRejectionsOrByDamping) {
  const VectorXd start = (VectorXd(2) << -1.2, 1.0).finished();
  {
    NoTrialIsValid problem;
    VectorXd x = start;
    LevenbergMarquardtOptions options;
    options.damping_rule = DampingRule::kFixedFactor;
    options.max_consecutive_rejections = 12;
    options.max_damping = std::numeric_limits<double>::infinity();
    const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(options, problem, &x);
    EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kNoProgress) << s.BriefReport();
    EXPECT_EQ(s.unsuccessful_steps, 12);
    EXPECT_NEAR(s.final_damping, 1e-4 * 1e12, 1e-4);
    EXPECT_EQ(x, start);
    EXPECT_EQ(s.final_cost, s.initial_cost);
  }
  {
    NoTrialIsValid problem;
    VectorXd x = start;
    const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt({}, problem, &x);
    // Gain-ratio rule: after k rejections mu = 1e-4 2^(k (k + 1) / 2), above 1e16 at k = 12.
    EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kNoProgress) << s.BriefReport();
    EXPECT_EQ(s.unsuccessful_steps, 12);
    EXPECT_GT(s.final_damping, 1e16);
    EXPECT_EQ(ToEstimationStatus(s.termination_type), EstimationStatus::kNoProgress);
  }
}

class InvalidEverywhere : public LeastSquares {
 public:
  InvalidEverywhere() : LeastSquares(Rosenbrock()) {}
  bool Evaluate(const VectorXd&, double*) override { return false; }
};

TEST(LevenbergMarquardt, InvalidStartIsReportedNotThrown) {
  InvalidEverywhere problem;
  VectorXd x = VectorXd::Ones(2);
  const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt({}, problem, &x);
  EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kInvalidStart);
  EXPECT_FALSE(s.converged);
  EXPECT_EQ(problem.linearizations, 0);
  EXPECT_NE(s.BriefReport().find("invalid_start"), std::string::npos) << s.BriefReport();
}

TEST(LevenbergMarquardt, FunctionToleranceNeedsItsRepeats) {
  // Misra1a from start 1 with only the function test: two small decreases in a row.
  const NistProblem nist = Misra1a();
  LeastSquares problem = nist.Problem();
  VectorXd b = nist.start1;
  LevenbergMarquardtOptions options;
  options.gradient_tolerance = 0.0;
  options.step_tolerance = 0.0;
  options.function_tolerance = 1e-12;
  options.function_tolerance_repeats = 2;
  options.max_iterations = 1000;
  const LevenbergMarquardtSummary s = MinimizeLevenbergMarquardt(options, problem, &b);
  EXPECT_EQ(s.termination_type, LevenbergMarquardtTermination::kFunctionTolerance)
      << s.BriefReport();
  EXPECT_NE(s.message.find("2 steps in a row"), std::string::npos) << s.message;
  EXPECT_GE(Lre(s.final_cost, nist.certified_rss), 9.0) << s.BriefReport();
}

TEST(LevenbergMarquardtOptions, InvalidOptionsNameTheField) {
  const auto why = [](const std::function<void(LevenbergMarquardtOptions&)>& change) {
    LevenbergMarquardtOptions o;
    change(o);
    std::string error;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THROW(o.Validate(), std::invalid_argument);
    return error;
  };
  EXPECT_TRUE(LevenbergMarquardtOptions{}.IsValid(nullptr));
  EXPECT_NE(why([](auto& o) { o.max_iterations = -1; }).find("max_iterations"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.initial_damping = 0.0; }).find("initial_damping"),
            std::string::npos);
  EXPECT_NE(why([](auto& o) { o.damping_factor = 1.0; }).find("damping_factor"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.max_damping = 1e-5; }).find("max_damping"), std::string::npos);
  EXPECT_NE(why([](auto& o) { o.max_consecutive_rejections = 0; }).find("rejections"),
            std::string::npos);
  EXPECT_NE(why([](auto& o) { o.min_relative_diagonal = 2.0; }).find("min_relative_diagonal"),
            std::string::npos);
  EXPECT_NE(why([](auto& o) { o.gradient_tolerance = -1.0; }).find("gradient_tolerance"),
            std::string::npos);
  EXPECT_NE(why([](auto& o) { o.function_tolerance = std::nan(""); }).find("function_tolerance"),
            std::string::npos);
  EXPECT_NE(why([](auto& o) { o.function_tolerance_repeats = 0; }).find("repeats"),
            std::string::npos);
  EXPECT_NE(why([](auto& o) { o.min_cost_scale = 0.0; }).find("min_cost_scale"), std::string::npos);
  LeastSquares problem = Rosenbrock();
  VectorXd x = VectorXd::Zero(2);
  LevenbergMarquardtOptions bad;
  bad.step_tolerance = -1.0;
  EXPECT_THROW(MinimizeLevenbergMarquardt(bad, problem, &x), std::invalid_argument);
}

TEST(LevenbergMarquardtOptions, EnumsRoundTripThroughStrings) {
  for (DampingRule r : {DampingRule::kGainRatio, DampingRule::kFixedFactor}) {
    EXPECT_EQ(DampingRuleFromString(ToString(r)), r);
  }
  for (IterationUnit u : {IterationUnit::kTrialStep, IterationUnit::kLinearization}) {
    EXPECT_EQ(IterationUnitFromString(ToString(u)), u);
  }
  EXPECT_THROW(DampingRuleFromString("nielsen"), std::invalid_argument);
  EXPECT_THROW(IterationUnitFromString("step"), std::invalid_argument);
  EXPECT_EQ(ToString(LevenbergMarquardtTermination::kStepTolerance), "step_tolerance");
}

}  // namespace
}  // namespace rigloop::core
