// Tests of correction/change_branch: the pair fit recovers a branch of its own form from one
// change (and predicts it on another), the correction's error is the plain one without a branch,
// and bad options and records are refused with the field named.
#include "correction/change_branch.hpp"

#include <cmath>
#include <complex>
#include <memory>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "correction/drive_safety.hpp"
#include "correction/spectral.hpp"
#include "tests/correction/band_noise.hpp"
#include "tests/correction/fake_plant.hpp"

namespace rigloop::correction {
namespace {

constexpr double kFs = 512.0;
constexpr Eigen::Index kN = 8 * 512;

Eigen::VectorXd BandNoise(std::uint64_t seed, double high_hz, double rms_m,
                          const FrequencyDomainInverse& inv) {
  return testing::BandNoise(seed, high_hz, rms_m, inv, kFs);
}

EvaluationWindow Window() { return WindowWithoutTaper(kN, TaperSamples(0.5, kFs)); }

// A branch of the class's form: friction's sign at v_1, a rebound-only damping, a hinge at k_1
// spread over a few taps (the force-to-displacement response), and a viscous term.
Eigen::VectorXd TrueTheta(const ChangeBranchOptions& o) {
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(ChangeBranch::Parameters(o));
  const int per = o.taps_before + o.taps_after + 1;
  auto at = [&](int regressor, int m) { return regressor * per + m + o.taps_before; };
  theta[at(2, 0)] = -3e-6;                   // tanh(v / v_1)
  theta[at(4, 1)] = -2e-5;                   // max(v, 0), one sample late
  theta[at(6, 2)] = 4e-5;                    // max(v - k_1, 0), two late
  theta[at(6, 3)] = 2e-5;                    //   and three
  theta[at(1, 0)] = -1e-5;                   // v
  return theta;
}

class ChangeBranchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.taps_before = 2;
    options_.taps_after = 6;
    options_.ridge = 0.0;
  }
  // The drive change that makes the pair of its form: G (u_k - u_b) = (y_k - y_b) - (N(y_k) -
  // N(y_b)), with 1 / G on the grid (the loop plant has no zeros near the unit circle).
  Eigen::VectorXd DriveChange(const Eigen::VectorXd& theta, const Eigen::VectorXd& y_k,
                              const Eigen::VectorXd& y_b) const {
    const Eigen::VectorXd target = (y_k - y_b) - (ChangeBranch::Branch(*inverse_, options_, theta, y_k) -
                                                  ChangeBranch::Branch(*inverse_, options_, theta, y_b));
    return FilterOnGrid(target, inverse_->model_response().cwiseInverse(), inverse_->grid().fft_length);
  }
  testing::FakeTfPlant plant_ = testing::MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  std::shared_ptr<const FrequencyDomainInverse> inverse_ = testing::InverseOf(plant_, 1.0, kN, kFs);
  ChangeBranchOptions options_;
};

// One pair of the branch's form (velocities to about 0.2 m/s, through both knees) gives back a
// branch that predicts the change of another pair to 2 % of its size (the drive change through
// 1 / G on the grid is not exact at the record's ends).
TEST_F(ChangeBranchTest, FitOnOnePairPredictsTheChangeOfAnother) {
  const Eigen::VectorXd truth = TrueTheta(options_);
  const Eigen::VectorXd y_b = BandNoise(3, 40.0, 1.5e-3, *inverse_);
  const Eigen::VectorXd y_k = y_b + BandNoise(4, 40.0, 3e-4, *inverse_);
  const Eigen::VectorXd u_b = Eigen::VectorXd::Zero(kN);
  const Eigen::VectorXd u_k = DriveChange(truth, y_k, y_b);
  const Eigen::VectorXd theta = ChangeBranch::FitPair(*inverse_, options_, Window(), u_k, y_k, u_b, y_b);
  ASSERT_EQ(theta.size(), ChangeBranch::Parameters(options_));
  const Eigen::VectorXd y_c = BandNoise(5, 40.0, 1.5e-3, *inverse_);
  const Eigen::VectorXd y_d = y_c + BandNoise(6, 40.0, 3e-4, *inverse_);
  const Eigen::VectorXd want = ChangeBranch::Branch(*inverse_, options_, truth, y_d) -
                               ChangeBranch::Branch(*inverse_, options_, truth, y_c);
  const Eigen::VectorXd got = ChangeBranch::Branch(*inverse_, options_, theta, y_d) -
                              ChangeBranch::Branch(*inverse_, options_, theta, y_c);
  const EvaluationWindow w = Window();
  ASSERT_GT(want.segment(w.begin, w.size()).norm(), 0.0);
  EXPECT_LT((got - want).segment(w.begin, w.size()).norm(), 0.02 * want.segment(w.begin, w.size()).norm());
}

// Without a branch (theta 0) the error the step is computed from is r - y_b; with one it is
// r - y_b less the branch's change from y_b to r.
TEST_F(ChangeBranchTest, ErrorIsThePlainOneLessTheBranchsChange) {
  const Eigen::VectorXd r = BandNoise(7, 40.0, 1.5e-3, *inverse_);
  const Eigen::VectorXd y_b = r + BandNoise(8, 40.0, 1e-4, *inverse_);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(ChangeBranch::Parameters(options_));
  EXPECT_LT((ChangeBranch::Error(*inverse_, options_, zero, r, y_b) - (r - y_b)).norm(),
            1e-15 * r.norm());
  const Eigen::VectorXd truth = TrueTheta(options_);
  const Eigen::VectorXd expected = (r - y_b) - (ChangeBranch::Branch(*inverse_, options_, truth, r) -
                                                ChangeBranch::Branch(*inverse_, options_, truth, y_b));
  EXPECT_LT((ChangeBranch::Error(*inverse_, options_, truth, r, y_b) - expected).norm(),
            1e-12 * expected.norm());
}

TEST_F(ChangeBranchTest, RefusesBadOptionsAndRecords) {
  std::string error;
  EXPECT_TRUE(ChangeBranchOptions{}.Validate(&error)) << error;
  ChangeBranchOptions o;
  o.taps_after = 300;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_EQ(error, "change.taps_after must lie in [0, 256]");
  o = ChangeBranchOptions{};
  o.knee_2_m_s = 0.0;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_EQ(error, "change.knee_2_m_s must be finite and > 0");
  o = ChangeBranchOptions{};
  o.step_gain = 1.5;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_EQ(error, "change.step_gain must lie in (0, 1]");
  const Eigen::VectorXd y = BandNoise(9, 40.0, 1e-3, *inverse_);
  const Eigen::VectorXd shorter = y.head(kN - 1);
  EXPECT_THROW(ChangeBranch::FitPair(*inverse_, options_, Window(), y, shorter, y, y),
               std::invalid_argument);
  Eigen::VectorXd nan = y;
  nan[10] = std::nan("");
  EXPECT_THROW(ChangeBranch::FitPair(*inverse_, options_, Window(), y, nan, y, y),
               std::invalid_argument);
  EXPECT_THROW(ChangeBranch::Branch(*inverse_, options_, Eigen::VectorXd::Zero(3), y),
               std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::correction
