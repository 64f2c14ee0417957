// Tests of correction/multi_channel_inverse: the 1 x 1 case is FrequencyDomainInverse to
// rounding; L G = I in the band for the exact model of coupled plants; the convergence check
// (largest singular value of Q (I - gamma L G)) against a wrong model and against the diagonal
// inverse on a strongly coupled plant; bad input refused naming what is wrong.
#include <cmath>
#include <complex>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "correction/drive_safety.hpp"
#include "correction/inverse.hpp"
#include "correction/multi_channel_inverse.hpp"
#include "tests/correction/fake_plant.hpp"
#include "tests/support/fake_multi_channel_plant.hpp"

namespace rigloop::correction {
namespace {

using rigloop::testing::FakeMultiChannelPlant;
using rigloop::testing::MakeFourPosterPlant;
using rigloop::testing::MakeTwoPostPlant;

constexpr double kFs = 512.0;
constexpr Eigen::Index kN = 8192;

InverseOptions Band() {
  InverseOptions o;
  o.band_high_hz = 40.0;
  o.transition_hz = 20.0;
  return o;
}

// The bins inside the band proper (B W = 1): the raised-cosine transition, where L G = B W < 1
// by design, gives |1 - B W| up to 0.5 for any model, one channel or several.
Eigen::VectorXd Interior(const MultiChannelInverse& inv) {
  return (inv.active_band().array() >= 1.0 - 1e-12).cast<double>();
}

MatrixResponseFn ResponseOf(const FakeMultiChannelPlant& plant, Eigen::MatrixXd factor = {}) {
  return [&plant, factor](const Eigen::VectorXd& w) { return plant.Response(w, factor); };
}

TEST(MultiChannelInverse, OneByOneIsTheSingleChannelInverse) {
  // A non-minimum-phase loop (zero at z = 1.6), with a coherence-like weight, for the inverse
  // and the update; the check with a model a third too small.
  const testing::FakeTfPlant loop = testing::MakeLoopPlant(kFs, 18.0, 0.4, 0.0, 1.6);
  const FrequencyResponseFn g = [&](const Eigen::VectorXd& w) { return loop.Response(w); };
  const WeightFn weight = [](const Eigen::VectorXd& w) {
    return Eigen::VectorXd((w.array() < 0.3).cast<double>());
  };
  const FrequencyDomainInverse single = FrequencyDomainInverse::Build(g, kN, kFs, Band(), weight);
  const MultiChannelInverse multi = MultiChannelInverse::Build(
      [&](const Eigen::VectorXd& w) {
        const Eigen::VectorXcd v = g(w);
        std::vector<Eigen::MatrixXcd> out;
        for (Eigen::Index k = 0; k < v.size(); ++k)
          out.push_back(Eigen::MatrixXcd::Constant(1, 1, v[k]));
        return out;
      },
      kN, kFs, Band(), CouplingMode::kFull, weight);
  ASSERT_EQ(multi.grid().bins(), single.grid().bins());
  ASSERT_EQ(multi.grid().fft_length, single.grid().fft_length);
  EXPECT_NEAR(multi.lambda()[0], single.lambda(), 1e-14 * single.lambda());
  const double l_max = single.inverse_response().cwiseAbs().maxCoeff();
  for (Eigen::Index k = 0; k < single.grid().bins(); ++k) {
    // Rounding: the 1 x 1 Cholesky solve divides by sqrt(|G|^2 + lambda) twice.
    EXPECT_LE(std::abs(multi.InverseAt(k)(0, 0) - single.inverse_response()[k]), 1e-13 * l_max)
        << k;
    EXPECT_NEAR(multi.robustness_filter()[k], single.robustness_filter()[k], 1e-15) << k;
    EXPECT_NEAR(multi.active_band()[k], single.active_band()[k], 1e-15) << k;
  }
  std::mt19937 rng(5);
  std::normal_distribution<double> normal(0.0, 1e-3);
  Eigen::VectorXd u(kN), e(kN);
  for (Eigen::Index i = 0; i < kN; ++i) {
    u[i] = normal(rng);
    e[i] = 0.1 * normal(rng);
  }
  const Eigen::VectorXd next_single = single.Update(u, e, 0.7);
  const Eigen::MatrixXd next_multi = multi.Update(u, e, 0.7);
  EXPECT_LE((next_multi.col(0) - next_single).cwiseAbs().maxCoeff(),
            1e-12 * next_single.cwiseAbs().maxCoeff());
  // The convergence check: |Q(1 - gamma L G)| is the 1 x 1 largest singular value.
  const Eigen::VectorXcd wrong = single.model_response() * (2.0 / 3.0);
  std::vector<Eigen::MatrixXcd> wrong_matrix;
  for (Eigen::Index k = 0; k < wrong.size(); ++k)
    wrong_matrix.push_back(Eigen::MatrixXcd::Constant(1, 1, wrong[k]));
  const ConvergenceReport a = single.CheckConvergence(wrong, 1.0);
  const MatrixConvergenceReport b = multi.CheckConvergence(wrong_matrix, 1.0);
  EXPECT_NEAR(b.max_factor, a.max_factor, 1e-12);
  EXPECT_EQ(b.checked_bins, a.checked_bins);
  EXPECT_DOUBLE_EQ(b.worst_frequency_hz, a.worst_frequency_hz);
}

TEST(MultiChannelInverse, TheExactModelInvertsCoupledPlantsInTheBand) {
  for (int n : {2, 4}) {
    const FakeMultiChannelPlant plant =
        n == 2 ? MakeTwoPostPlant(kFs, 0.6, 0.0) : MakeFourPosterPlant(kFs, 0.0);
    const MultiChannelInverse inv = MultiChannelInverse::Build(ResponseOf(plant), kN, kFs, Band());
    ASSERT_EQ(inv.drives(), n);
    ASSERT_EQ(inv.responses(), n);
    double worst = 0.0;
    for (Eigen::Index k = 0; k < inv.grid().bins(); ++k) {
      if (inv.active_band()[k] < 1.0) continue;
      const Eigen::MatrixXcd lg = inv.InverseAt(k) * inv.ModelAt(k);
      worst = std::max(worst, (lg - Eigen::MatrixXcd::Identity(n, n)).norm());
    }
    // L G = (G^H G + lambda)^-1 G^H G: off by about lambda / sigma_min^2 with lambda = 1e-4
    // sigma_max^2, largest where G is worst conditioned (the band's top, 40 Hz): measured 0.064
    // (two-post, coupling 0.6) and 0.02 (four-poster).
    EXPECT_LT(worst, 0.1) << n;
    const MatrixConvergenceReport exact =
        inv.CheckConvergence(inv.ModelResponse(), 1.0, Interior(inv));
    EXPECT_TRUE(exact.ok) << exact.message;
    EXPECT_TRUE(exact.drive_space);
    EXPECT_LT(exact.max_factor, 0.1) << exact.message;
    // Over the whole active band the transition bins (B = 0.5 at 50 Hz) give 0.5.
    const MatrixConvergenceReport all = inv.CheckConvergence(inv.ModelResponse(), 1.0);
    EXPECT_NEAR(all.max_factor, 0.5, 0.06) << all.message;
    EXPECT_GT(all.worst_frequency_hz, 40.0) << all.message;
  }
}

TEST(MultiChannelInverse, ApplyInverseUndoesTheModelForABandLimitedDrive) {
  const FakeMultiChannelPlant plant = MakeFourPosterPlant(kFs, 0.0);
  const MultiChannelInverse inv = MultiChannelInverse::Build(ResponseOf(plant), kN, kFs, Band());
  // A drive with content below 20 Hz, well inside the band, zero at both ends.
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd raw(kN, 4);
  for (Eigen::Index i = 0; i < raw.size(); ++i) raw.data()[i] = normal(rng);
  const FrequencyGrid grid = FrequencyGrid::ForRecord(kN, 4096);
  const Eigen::VectorXcd low =
      CosineBandMask(grid.FrequenciesHz(kFs), 0.0, 15.0, 5.0).cast<std::complex<double>>();
  Eigen::MatrixXd u(kN, 4);
  for (Eigen::Index c = 0; c < 4; ++c) {
    u.col(c) = FilterOnGrid(raw.col(c), low, grid.fft_length);
    ApplyCosineTaper(u.col(c), 512);
  }
  const Eigen::MatrixXd y = plant.Simulate(u);
  const Eigen::MatrixXd back = inv.ApplyInverse(y);
  // lambda's bias (<= 4e-2 at the band's worst bin, far less below 20 Hz) and the causal
  // simulation against the circular model: 1 % of the drive's peak.
  EXPECT_LT((back - u).cwiseAbs().maxCoeff(), 0.01 * u.cwiseAbs().maxCoeff());
  // And the model applies as the plant does (circular over the padded length, drive at rest).
  EXPECT_LT((inv.ApplyModel(u) - y).cwiseAbs().maxCoeff(), 1e-6 * y.cwiseAbs().maxCoeff());
}

// The update with one gain per bin (learning.step_gain_low): a constant gain is the scalar
// update bit for bit; a gain that differs below a frequency changes the drive there only.
TEST(MultiChannelInverse, AGainPerBinChangesTheStepWhereItDiffersOnly) {
  const FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, 0.0);
  const MultiChannelInverse inv = MultiChannelInverse::Build(ResponseOf(plant), kN, kFs, Band());
  std::mt19937 rng(5);
  std::normal_distribution<double> normal(0.0, 1e-3);
  Eigen::MatrixXd u(kN, 2);
  Eigen::MatrixXd e(kN, 2);
  for (Eigen::Index i = 0; i < u.size(); ++i) u.data()[i] = normal(rng);
  for (Eigen::Index i = 0; i < e.size(); ++i) e.data()[i] = normal(rng);
  const Eigen::Index bins = inv.grid().bins();
  const Eigen::MatrixXd scalar = inv.Update(u, e, 0.7);
  EXPECT_EQ((inv.Update(u, e, Eigen::VectorXd::Constant(bins, 0.7)) - scalar).cwiseAbs().maxCoeff(),
            0.0);
  // gamma 1 below 5 Hz, 0.7 above: the difference is 0.3 L e below 5 Hz and nothing above.
  const Eigen::VectorXd f = inv.grid().FrequenciesHz(kFs);
  const Eigen::VectorXd gamma = (f.array() < 5.0).select(1.0, Eigen::VectorXd::Constant(bins, 0.7));
  const Eigen::MatrixXd difference = inv.Update(u, e, gamma) - scalar;
  const Eigen::MatrixXd expected =
      inv.Update(Eigen::MatrixXd::Zero(kN, 2), e, ((f.array() < 5.0).cast<double>() * 0.3).matrix());
  EXPECT_LT((difference - expected).cwiseAbs().maxCoeff(), 1e-12 * expected.cwiseAbs().maxCoeff());
  const Eigen::VectorXcd above =
      CosineBandMask(f, 7.0, 0.5 * kFs, 0.0).cast<std::complex<double>>();
  for (Eigen::Index c = 0; c < 2; ++c) {
    EXPECT_GT(difference.col(c).norm(), 0.0);
    EXPECT_LT(FilterOnGrid(difference.col(c), above, inv.grid().fft_length).norm(),
              0.05 * difference.col(c).norm());
  }
  EXPECT_THROW(inv.Update(u, e, Eigen::VectorXd::Constant(bins - 1, 0.7)), std::invalid_argument);
}

TEST(MultiChannelInverse, CheckSeesAWrongModelAndTheCouplingTheDiagonalInverseIgnores) {
  const FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.7, 0.0);
  const std::vector<Eigen::MatrixXcd> truth =
      MultiChannelInverse::Build(ResponseOf(plant), kN, kFs, Band()).ModelResponse();
  // 20 % wrong in every entry, alternately too large and too small.
  Eigen::MatrixXd factor(2, 2);
  factor << 1.2, 0.8, 0.8, 1.2;
  const MultiChannelInverse wrong =
      MultiChannelInverse::Build(ResponseOf(plant, factor), kN, kFs, Band());
  const MatrixConvergenceReport w = wrong.CheckConvergence(truth, 1.0, Interior(wrong));
  EXPECT_TRUE(w.ok) << w.message;
  EXPECT_GT(w.max_factor, 0.1) << w.message;
  // The diagonal inverse: each drive from its own channel. I - L_d G has the coupling
  // G_12 / G_11 off the diagonal, which reaches 1 near the heave mode on this plant.
  const MultiChannelInverse diagonal =
      MultiChannelInverse::Build(ResponseOf(plant), kN, kFs, Band(), CouplingMode::kDiagonal);
  ASSERT_EQ(diagonal.mode(), CouplingMode::kDiagonal);
  for (Eigen::Index k = 0; k < diagonal.grid().bins(); k += 101) {
    EXPECT_EQ(diagonal.InverseAt(k)(0, 1), std::complex<double>(0.0, 0.0));
    EXPECT_EQ(diagonal.InverseAt(k)(1, 0), std::complex<double>(0.0, 0.0));
  }
  const MatrixConvergenceReport d = diagonal.CheckConvergence(truth, 1.0, Interior(diagonal));
  const MultiChannelInverse exact = MultiChannelInverse::Build(ResponseOf(plant), kN, kFs, Band());
  const MatrixConvergenceReport full = exact.CheckConvergence(truth, 1.0, Interior(exact));
  std::cout << "20 % wrong: " << w.message << "\ndiagonal: " << d.message
            << "\nfull: " << full.message << "\n";
  EXPECT_GT(d.max_factor, 0.5) << d.message;
  EXPECT_GT(d.max_factor, 5.0 * full.max_factor) << d.message << " / " << full.message;
  EXPECT_NE(d.message.find("sigma_max(Q(I - gamma L G))"), std::string::npos) << d.message;
}

TEST(MultiChannelInverse, ANonSquareModelUsesTheSmallerSpaceForTheCheck) {
  // Two drives, three controlled channels (the two displacements and their sum, "the body"):
  // I - gamma G L has singular value 1 on the errors no drive reaches, so the check is in drive
  // space; with the channels swapped (three drives, two channels) it is in error space.
  const FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, 0.0);
  Eigen::MatrixXd mix(3, 2);
  mix << 1, 0, 0, 1, 0.5, 0.5;
  const MatrixResponseFn tall = [&](const Eigen::VectorXd& w) {
    std::vector<Eigen::MatrixXcd> g = plant.Response(w);
    for (Eigen::MatrixXcd& gk : g) gk = mix.cast<std::complex<double>>() * gk;
    return g;
  };
  const MultiChannelInverse t = MultiChannelInverse::Build(tall, kN, kFs, Band());
  EXPECT_EQ(t.drives(), 2);
  EXPECT_EQ(t.responses(), 3);
  const MatrixConvergenceReport rt = t.CheckConvergence(t.ModelResponse(), 1.0, Interior(t));
  EXPECT_TRUE(rt.drive_space);
  EXPECT_LT(rt.max_factor, 0.05) << rt.message;
  const MatrixResponseFn wide = [&](const Eigen::VectorXd& w) {
    std::vector<Eigen::MatrixXcd> g = tall(w);
    for (Eigen::MatrixXcd& gk : g) gk = Eigen::MatrixXcd(gk.transpose());
    return g;
  };
  const MultiChannelInverse v = MultiChannelInverse::Build(wide, kN, kFs, Band());
  const MatrixConvergenceReport rv = v.CheckConvergence(v.ModelResponse(), 1.0, Interior(v));
  EXPECT_FALSE(rv.drive_space);
  EXPECT_LT(rv.max_factor, 0.05) << rv.message;
  EXPECT_THROW(MultiChannelInverse::Build(tall, kN, kFs, Band(), CouplingMode::kDiagonal),
               std::invalid_argument);
}

std::string BuildError(const MatrixResponseFn& g, double fs = kFs) {
  try {
    MultiChannelInverse::Build(g, kN, fs, Band());
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(MultiChannelInverse, RefusesBadInput) {
  const FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, 0.0);
  const MatrixResponseFn good = ResponseOf(plant);
  EXPECT_NE(BuildError([&](const Eigen::VectorXd& w) {
              std::vector<Eigen::MatrixXcd> g = good(w);
              g[40] = Eigen::MatrixXcd::Zero(2, 3);
              return g;
            }).find("G at bin 40 is 2 x 3, expected 2 x 2"),
            std::string::npos);
  EXPECT_NE(BuildError([&](const Eigen::VectorXd& w) {
              std::vector<Eigen::MatrixXcd> g = good(w);
              g[7](1, 0) = std::complex<double>(std::nan(""), 0.0);
              return g;
            }).find("not finite at bin 7"),
            std::string::npos);
  EXPECT_NE(BuildError([&](const Eigen::VectorXd& w) {
              std::vector<Eigen::MatrixXcd> g = good(w);
              g.pop_back();
              return g;
            }).find("matrices for"),
            std::string::npos);
  EXPECT_NE(BuildError([](const Eigen::VectorXd& w) {
              return std::vector<Eigen::MatrixXcd>(static_cast<std::size_t>(w.size()),
                                                   Eigen::MatrixXcd::Zero(2, 2));
            }).find("vanishes"),
            std::string::npos);
  EXPECT_NE(BuildError(good, 60.0).find("band_high_hz"), std::string::npos);
  const MultiChannelInverse inv = MultiChannelInverse::Build(good, kN, kFs, Band());
  try {
    inv.Update(Eigen::MatrixXd::Zero(kN, 2), Eigen::MatrixXd::Zero(kN, 3), 1.0);
    FAIL() << "a 3-column error accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the error is 8192 x 3, expected 8192 x 2"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(inv.ApplyInverse(Eigen::MatrixXd::Zero(kN - 1, 2)), std::invalid_argument);
  EXPECT_THROW(inv.CheckConvergence(std::vector<Eigen::MatrixXcd>(3), 1.0), std::invalid_argument);
  EXPECT_THROW(CouplingModeFromString("both"), std::invalid_argument);
  EXPECT_EQ(CouplingModeFromString(ToString(CouplingMode::kDiagonal)), CouplingMode::kDiagonal);
}

}  // namespace
}  // namespace rigloop::correction
