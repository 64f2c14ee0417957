// Tests of correction/spectral and correction/inverse: FFT round trips, band masks, the
// regularised inverse on minimum- and non-minimum-phase plants, and the convergence check.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "correction/drive_safety.hpp"
#include "correction/excitation.hpp"
#include "correction/inverse.hpp"
#include "correction/spectral.hpp"
#include "tests/correction/fake_plant.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::correction {
namespace {

using rigloop::testing::AllNearAbs;

Eigen::VectorXd RandomVector(Eigen::Index n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = normal(rng);
  return x;
}

TEST(FastFftLength, IsAMultipleOfFourWithSmallFactorsAndMinimal) {
  for (Eigen::Index n : {1, 5, 17, 1000, 61440, 76801}) {
    const Eigen::Index m = FastFftLength(n);
    EXPECT_GE(m, n);
    EXPECT_EQ(m % 4, 0);
    Eigen::Index r = m;
    for (Eigen::Index p : {2, 3, 5}) {
      while (r % p == 0) r /= p;
    }
    EXPECT_EQ(r, 1) << m;
    for (Eigen::Index c = std::max<Eigen::Index>(n, 4); c < m; ++c) {
      Eigen::Index s = c;
      for (Eigen::Index p : {2, 3, 5}) {
        while (s % p == 0) s /= p;
      }
      EXPECT_FALSE(c % 4 == 0 && s == 1) << "smaller fast length " << c << " for " << n;
    }
  }
  EXPECT_THROW(FastFftLength(0), std::invalid_argument);
}

TEST(RealFft, RoundTripRecoversTheSignal) {
  const Eigen::VectorXd x = RandomVector(1000, 1);
  const Eigen::Index m = FastFftLength(1300);
  const Eigen::VectorXcd spectrum = RealFft(x, m);
  ASSERT_EQ(spectrum.size(), m / 2 + 1);
  EXPECT_TRUE(AllNearAbs(InverseRealFft(spectrum, m, 1000), x, 1e-12));
  // Parseval on the zero-padded record: sum x^2 = (1/M) sum_k |X_k|^2 (full spectrum).
  double energy = std::norm(spectrum[0]) + std::norm(spectrum[m / 2]);
  for (Eigen::Index k = 1; k < m / 2; ++k) energy += 2.0 * std::norm(spectrum[k]);
  EXPECT_NEAR(energy / static_cast<double>(m), x.squaredNorm(), 1e-9 * x.squaredNorm());
  EXPECT_THROW(RealFft(x, 998), std::invalid_argument);
  EXPECT_THROW(RealFft(x, 1002), std::invalid_argument);  // not a multiple of 4
}

TEST(FilterOnGrid, APureDelayShiftsTheSignal) {
  const Eigen::Index n = 500, d = 7;
  Eigen::VectorXd x = RandomVector(n, 2);
  x.tail(d).setZero();  // nothing may wrap
  const FrequencyGrid grid = FrequencyGrid::ForRecord(n, 64);
  Eigen::VectorXcd delay(grid.bins());
  for (Eigen::Index k = 0; k < grid.bins(); ++k) delay[k] = std::polar(1.0, -grid.omega[k] * d);
  const Eigen::VectorXd y = FilterOnGrid(x, delay, grid.fft_length);
  EXPECT_TRUE(AllNearAbs(y.segment(d, n - d), x.head(n - d), 1e-12));
  EXPECT_TRUE(AllNearAbs(y.head(d), Eigen::VectorXd::Zero(d), 1e-12));
}

TEST(CosineBandMask, IsOneInsideZeroOutsideAndHalfMidTransition) {
  Eigen::VectorXd f(7);
  f << 0.0, 5.0, 10.0, 50.0, 55.0, 60.0, 70.0;
  const Eigen::VectorXd m = CosineBandMask(f, 10.0, 50.0, 10.0);
  Eigen::VectorXd expected(7);
  expected << 0.0, 0.5, 1.0, 1.0, 0.5, 0.0, 0.0;
  EXPECT_TRUE(AllNearAbs(m, expected, 1e-12));
  const Eigen::VectorXd lowpass = CosineBandMask(f, 0.0, 50.0, 10.0);
  EXPECT_NEAR(lowpass[0], 1.0, 1e-15);
  EXPECT_THROW(CosineBandMask(f, 60.0, 50.0, 1.0), std::invalid_argument);
}

// A band-limited, tapered random signal inside [0, f_hi] Hz.
Eigen::VectorXd BandLimitedSignal(Eigen::Index n, double fs, double f_hi, unsigned seed) {
  ExcitationOptions o;
  o.duration_s = static_cast<double>(n) / fs;
  o.sample_rate_hz = fs;
  o.band_high_hz = f_hi;
  o.transition_hz = 5.0;
  o.level_m = 0.01;
  o.taper_s = 0.5;
  o.seed = seed;
  return GenerateExcitation(o);
}

class InverseOnPlant : public ::testing::TestWithParam<double> {};

// L (G x) = x for x inside the band, whether or not G is minimum phase. The residual (about 2e-4
// relative) is the spectral leakage of the signal's taper past the band edge, not the zeros; an
// inverse that mishandled the zero at z = 1.6 or 3 would be off by O(1).
TEST_P(InverseOnPlant, RecoversABandLimitedInput) {
  const double fs = 512.0;
  const auto plant = testing::MakeLoopPlant(fs, 20.0, 0.4, 0.0, GetParam());
  const Eigen::Index n = 4096;
  const Eigen::VectorXd x = BandLimitedSignal(n, fs, 40.0, 3);
  const Eigen::VectorXd y = plant.Simulate(x);
  InverseOptions o;
  o.band_high_hz = 50.0;
  o.transition_hz = 20.0;
  o.regularisation = 1e-8;
  const auto inverse = FrequencyDomainInverse::Build(
      [&](const Eigen::VectorXd& w) { return plant.Response(w); }, n, fs, o);
  const Eigen::VectorXd x_hat = inverse.ApplyInverse(y);
  EXPECT_LT((x_hat - x).norm() / x.norm(), 1e-3);
}

INSTANTIATE_TEST_SUITE_P(MinimumAndNonMinimumPhase, InverseOnPlant,
                         ::testing::Values(0.0, 1.6, 3.0));

TEST(FrequencyDomainInverse, LTimesGIsRealNonNegativeAndBandLimited) {
  const double fs = 512.0;
  const auto plant = testing::MakeLoopPlant(fs, 20.0, 0.4, 0.0, 1.6);
  InverseOptions o;
  o.band_high_hz = 40.0;
  o.transition_hz = 10.0;
  const auto inverse = FrequencyDomainInverse::Build(
      [&](const Eigen::VectorXd& w) { return plant.Response(w); }, 2048, fs, o);
  const Eigen::VectorXcd lg = inverse.inverse_response().cwiseProduct(inverse.model_response());
  const Eigen::VectorXd f = inverse.grid().FrequenciesHz(fs);
  for (Eigen::Index k = 0; k < lg.size(); ++k) {
    EXPECT_NEAR(lg[k].imag(), 0.0, 1e-12);
    EXPECT_GE(lg[k].real(), -1e-15);
    EXPECT_LE(lg[k].real(), 1.0 + 1e-12);
    if (f[k] > 50.0) {
      EXPECT_EQ(std::abs(inverse.inverse_response()[k]), 0.0) << f[k];
    }
    if (f[k] <= 40.0) {
      const double g2 = std::norm(inverse.model_response()[k]);
      EXPECT_NEAR(lg[k].real(), g2 / (g2 + inverse.lambda()), 1e-12) << f[k];
      EXPECT_GT(lg[k].real(), 0.99) << f[k];
    }
  }
}

TEST(FrequencyDomainInverse, ConvergenceCheckFlagsAModelThreeTimesTooSmall) {
  const double fs = 512.0;
  const auto plant = testing::MakeLoopPlant(fs, 20.0, 0.4, 0.0);
  InverseOptions o;
  o.band_high_hz = 40.0;
  // Inverse of a model whose gain is a third of the plant's.
  const auto inverse = FrequencyDomainInverse::Build(
      [&](const Eigen::VectorXd& w) { return plant.Response(w, 1.0 / 3.0); }, 2048, fs, o);
  const Eigen::VectorXcd g_true = plant.Response(inverse.grid().omega);
  const ConvergenceReport good = inverse.CheckConvergence(inverse.model_response(), 1.0);
  EXPECT_TRUE(good.ok) << good.message;
  // Against its own model the factor is 1 - B |G|^2 / (|G|^2 + lambda): 0.5 where the band mask
  // B falls to 0.5 at the edge of the checked band, ~0 inside.
  EXPECT_LT(good.max_factor, 0.5 + 1e-2);
  const ConvergenceReport bad = inverse.CheckConvergence(g_true, 1.0);
  EXPECT_FALSE(bad.ok);
  EXPECT_NEAR(bad.max_factor, 2.0, 1e-2) << bad.message;  // |1 - 3| = 2
  const ConvergenceReport halved = inverse.CheckConvergence(g_true, 0.5);
  EXPECT_TRUE(halved.ok);
  EXPECT_NEAR(halved.max_factor, 0.5, 1e-2);  // |1 - 1.5|
}

TEST(FrequencyDomainInverse, RejectsBadInput) {
  const auto g = [](const Eigen::VectorXd& w) { return Eigen::VectorXcd::Ones(w.size()).eval(); };
  InverseOptions o;
  o.band_high_hz = 600.0;  // above Nyquist at 1024 Hz
  EXPECT_THROW(FrequencyDomainInverse::Build(g, 1024, 1024.0, o), std::invalid_argument);
  o = {};
  o.regularisation = 0.0;
  EXPECT_THROW(FrequencyDomainInverse::Build(g, 1024, 1024.0, o), std::invalid_argument);
  o = {};
  const auto wrong_size = [](const Eigen::VectorXd&) { return Eigen::VectorXcd::Ones(3).eval(); };
  EXPECT_THROW(FrequencyDomainInverse::Build(wrong_size, 1024, 1024.0, o), std::invalid_argument);
  const auto zero = [](const Eigen::VectorXd& w) { return Eigen::VectorXcd::Zero(w.size()).eval(); };
  EXPECT_THROW(FrequencyDomainInverse::Build(zero, 1024, 1024.0, o), std::invalid_argument);
  const auto inverse = FrequencyDomainInverse::Build(g, 1024, 1024.0, o);
  EXPECT_THROW(inverse.ApplyInverse(Eigen::VectorXd::Zero(1000)), std::invalid_argument);
}

// WithBand (the band that follows the error): the same L and lambda inside the old band, L and
// Q reaching the new edge, nothing beyond the new stop; a weighted inverse is refused.
TEST(FrequencyDomainInverse, WithBandWidensLAndQAndKeepsLambda) {
  const double fs = 1024.0;
  const auto plant = testing::MakeLoopPlant(fs, 60.0, 0.4, 0.0);
  const auto g = [&](const Eigen::VectorXd& w) { return plant.Response(w); };
  InverseOptions o;
  o.band_high_hz = 160.0;
  o.transition_hz = 30.0;
  o.q_transition_hz = 30.0;
  const auto narrow = FrequencyDomainInverse::Build(g, 4096, fs, o);
  const auto wide = narrow.WithBand(300.0);
  EXPECT_EQ(wide.lambda(), narrow.lambda());
  EXPECT_EQ(wide.options().band_high_hz, 300.0);
  EXPECT_NEAR(wide.StopFrequencyHz(), 360.0, 1e-12);
  o.band_high_hz = 300.0;
  const auto built = FrequencyDomainInverse::Build(g, 4096, fs, o);
  const Eigen::VectorXd f = wide.grid().FrequenciesHz(fs);
  for (Eigen::Index k = 0; k < f.size(); ++k) {
    if (f[k] <= 160.0) {
      EXPECT_NEAR(std::abs(wide.inverse_response()[k] - narrow.inverse_response()[k]), 0.0,
                  1e-12 * std::abs(narrow.inverse_response()[k]))
          << f[k];
    }
    EXPECT_NEAR(wide.robustness_filter()[k], built.robustness_filter()[k], 1e-15) << f[k];
    EXPECT_NEAR(wide.active_band()[k], built.active_band()[k], 1e-15) << f[k];
    if (f[k] > 250.0 && f[k] <= 300.0) {
      EXPECT_GT(std::abs(wide.inverse_response()[k]), 0.0) << f[k];
    }
    if (f[k] > 250.0) {
      EXPECT_EQ(std::abs(narrow.inverse_response()[k]), 0.0) << f[k];
    }
    if (f[k] >= 360.0) {
      EXPECT_EQ(wide.robustness_filter()[k], 0.0) << f[k];
    }
  }
  EXPECT_THROW(narrow.WithBand(600.0), std::invalid_argument);
  const auto weighted = FrequencyDomainInverse::Build(
      g, 4096, fs, o, [](const Eigen::VectorXd& w) { return Eigen::VectorXd::Ones(w.size()).eval(); });
  EXPECT_THROW(weighted.WithBand(350.0), std::logic_error);
}

// FindHarmonicBand: white noise of the stated rms finds no band; a tone at 251 Hz 5x the noise's
// share of its 10 Hz band makes the band reach that band's upper edge (260 Hz), and nothing
// beyond it (ratio 2; seeded noise, 40 s at 1024 Hz).
TEST(FindHarmonicBand, FollowsAToneAboveTheNoiseAndNotTheNoise) {
  const double fs = 1024.0;
  const Eigen::Index n = 40 * 1024;
  const double sigma = 2e-6;
  const Eigen::VectorXd noise = sigma * RandomVector(n, 7);
  const HarmonicBand none = FindHarmonicBand(noise, fs, sigma, 160.0);
  EXPECT_EQ(none.band_high_hz, 0.0) << none.message;
  EXPECT_LT(none.largest_ratio, 1.5) << none.message;
  EXPECT_GT(none.largest_ratio, 0.5) << none.message;
  const double share = sigma * std::sqrt(10.0 / 512.0);
  Eigen::VectorXd tone = noise;
  for (Eigen::Index i = 0; i < n; ++i) {
    tone[i] += 5.0 * share * std::sqrt(2.0) * std::sin(2.0 * std::numbers::pi * 251.0 * i / fs);
  }
  const HarmonicBand found = FindHarmonicBand(tone, fs, sigma, 160.0);
  EXPECT_EQ(found.band_high_hz, 260.0) << found.message;
  EXPECT_NEAR(found.largest_ratio, 5.1, 0.3) << found.message;
  EXPECT_EQ(found.largest_ratio_hz, 255.0);
  EXPECT_EQ(found.message.rfind("the error exceeds 2 x the noise up to 260 Hz", 0), 0u) << found.message;
  // max_hz below the tone: not reached.
  HarmonicBandOptions below;
  below.max_hz = 240.0;
  EXPECT_EQ(FindHarmonicBand(tone, fs, sigma, 160.0, below).band_high_hz, 0.0);
  // Bad input: named, thrown.
  EXPECT_THROW(FindHarmonicBand(tone, fs, 0.0, 160.0), std::invalid_argument);
  EXPECT_THROW(FindHarmonicBand(tone, fs, sigma, 512.0), std::invalid_argument);
  EXPECT_THROW(FindHarmonicBand(Eigen::VectorXd::Zero(1), fs, sigma, 160.0), std::invalid_argument);
  HarmonicBandOptions bad;
  bad.ratio = 0.0;
  std::string error;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "ratio must be finite and > 0");
  EXPECT_THROW(FindHarmonicBand(tone, fs, sigma, 160.0, bad), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::correction
