// Tests of correction/frf (H1 and coherence), correction/excitation and
// correction/reference_synthesis.
#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>

#include <gtest/gtest.h>

#include "core/drive_check.hpp"
#include "correction/excitation.hpp"
#include "correction/frf.hpp"
#include "correction/reference_synthesis.hpp"
#include "correction/spectral.hpp"
#include "tests/correction/fake_plant.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::correction {
namespace {

// Fraction of the signal's energy at frequencies above f_hz.
double EnergyAbove(const Eigen::VectorXd& x, double fs, double f_hz) {
  const Eigen::Index m = FastFftLength(x.size());
  const Eigen::VectorXcd spectrum = RealFft(x, m);
  double above = 0.0, total = 0.0;
  for (Eigen::Index k = 0; k < spectrum.size(); ++k) {
    const double e = std::norm(spectrum[k]);
    total += e;
    if (static_cast<double>(k) * fs / static_cast<double>(m) > f_hz) above += e;
  }
  return above / total;
}

class Excitation : public ::testing::TestWithParam<ExcitationKind> {};

TEST_P(Excitation, HasTheLevelTheBandAndTheSeed) {
  ExcitationOptions o;
  o.kind = GetParam();
  o.duration_s = 8.0;
  o.sample_rate_hz = 1024.0;
  o.band_high_hz = 60.0;
  o.transition_hz = 10.0;
  o.level_m = 0.004;
  o.seed = 7;
  const Eigen::VectorXd x = GenerateExcitation(o);
  ASSERT_EQ(x.size(), 8192);
  EXPECT_NEAR(x.cwiseAbs().maxCoeff(), 0.004, 1e-12);
  EXPECT_LT(std::abs(x[0]), 1e-4);
  EXPECT_LT(std::abs(x[x.size() - 1]), 1e-4);
  // The taper spreads a little energy past the band edge; 1e-4 leaves room for it only.
  EXPECT_LT(EnergyAbove(x, 1024.0, 75.0), 1e-4) << ToString(o.kind);
  EXPECT_GT(EnergyAbove(x, 1024.0, 20.0), 0.3) << "the band must be filled, " << ToString(o.kind);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(GenerateExcitation(o), x, 0.0));
  o.seed = 8;
  EXPECT_GT((GenerateExcitation(o) - x).norm(), 0.1 * x.norm());
  o.level_kind = LevelKind::kRms;
  const Eigen::VectorXd rms = GenerateExcitation(o);
  EXPECT_NEAR(rms.norm() / std::sqrt(static_cast<double>(rms.size())), 0.004, 1e-12);
  EXPECT_EQ(ExcitationKindFromString(ToString(o.kind)), o.kind);
}

INSTANTIATE_TEST_SUITE_P(AllKinds, Excitation,
                         ::testing::Values(ExcitationKind::kUniformNoise, ExcitationKind::kPrbs,
                                           ExcitationKind::kMultisine));

// A maximum-length sequence has period 2^n - 1, one more +1 than -1, and circular
// autocorrelation -1 at every non-zero lag.
TEST(MaximumLengthSequence, HasTheTwoLevelAutocorrelation) {
  for (int order = 2; order <= 12; ++order) {
    const std::vector<int> s = MaximumLengthSequence(order);
    const int p = static_cast<int>(s.size());
    ASSERT_EQ(p, (1 << order) - 1);
    int sum = 0;
    for (int v : s) sum += v;
    EXPECT_EQ(sum, 1) << order;
    for (int lag = 1; lag < p; ++lag) {
      int c = 0;
      for (int i = 0; i < p; ++i) c += s[i] * s[(i + lag) % p];
      ASSERT_EQ(c, -1) << "order " << order << " lag " << lag;
    }
  }
  for (int order = 13; order <= 20; ++order) {
    int sum = 0;
    for (int v : MaximumLengthSequence(order)) sum += v;
    EXPECT_EQ(sum, 1) << order;  // balance of an m-sequence
  }
  EXPECT_THROW(MaximumLengthSequence(21), std::invalid_argument);
}

TEST(EstimateFrfH1, MatchesTheTrueResponseWhereCoherent) {
  const double fs = 512.0;
  testing::FakeTfPlant plant = testing::MakeLoopPlant(fs, 20.0, 0.3, 2e-5);
  ExcitationOptions o;
  o.duration_s = 64.0;
  o.sample_rate_hz = fs;
  o.band_high_hz = 80.0;
  o.level_m = 0.005;
  o.taper_s = 0.5;
  const Eigen::VectorXd u = GenerateExcitation(o);
  const Eigen::VectorXd y = plant.Play(u, 1);
  WelchOptions w;
  w.segment_length = 1024;
  const FrfEstimate frf = EstimateFrfH1(u, y, fs, w);
  EXPECT_GE(frf.segments, 60);
  const Eigen::VectorXcd g = plant.Response(frf.frequency_hz * (2.0 * std::numbers::pi / fs));
  for (Eigen::Index k = 0; k < frf.frequency_hz.size(); ++k) {
    const double f = frf.frequency_hz[k];
    if (f >= 1.0 && f <= 70.0) {
      EXPECT_GT(frf.coherence[k], 0.95) << f;
      EXPECT_LT(std::abs(frf.response[k] - g[k]) / std::abs(g[k]), 0.05) << f;
    }
    if (f >= 120.0) {
      EXPECT_LT(frf.coherence[k], 0.5) << f;  // no excitation there
    }
  }
  // The tabulated response and the coherence weight interpolate the table.
  const auto table = TabulatedResponse(frf);
  const auto weight = CoherenceWeight(frf, 0.9);
  Eigen::VectorXd omega(2);
  omega << 2.0 * std::numbers::pi * 30.0 / fs, 2.0 * std::numbers::pi * 200.0 / fs;
  const Eigen::VectorXcd gt = table(omega);
  EXPECT_LT(std::abs(gt[0] - plant.Response(omega)[0]) / std::abs(plant.Response(omega)[0]), 0.05);
  const Eigen::VectorXd wt = weight(omega);
  EXPECT_NEAR(wt[0], 1.0, 1e-12);
  EXPECT_NEAR(wt[1], 0.0, 1e-12);
  EXPECT_THROW(EstimateFrfH1(u.head(100), y.head(100), fs, w), std::invalid_argument);
  EXPECT_THROW(EstimateFrfH1(u, y.head(100), fs, w), std::invalid_argument);
}

TEST(SynthesizeRoadReference, IsWithinTheTargetsBandLimitedAndSeeded) {
  RoadReferenceOptions o;
  o.duration_s = 20.0;
  o.sample_rate_hz = 1024.0;
  o.seed = 3;
  const Eigen::VectorXd r = SynthesizeRoadReference(o);
  ASSERT_EQ(r.size(), 20480);
  const Eigen::Index n = r.size();
  const double peak_x = r.cwiseAbs().maxCoeff();
  const double peak_v =
      ((r.segment(2, n - 2) - r.segment(0, n - 2)) * (0.5 * o.sample_rate_hz)).cwiseAbs().maxCoeff();
  EXPECT_LE(peak_x, o.peak_displacement_m * (1 + 1e-12));
  EXPECT_LE(peak_v, o.peak_velocity_m_s * (1 + 1e-12));
  EXPECT_TRUE(std::abs(peak_x - o.peak_displacement_m) < 1e-12 ||
              std::abs(peak_v - o.peak_velocity_m_s) < 1e-12);
  EXPECT_LT(std::abs(r[0]), 1e-3 * peak_x);
  EXPECT_LT(std::abs(r[n - 1]), 1e-3 * peak_x);
  core::DriveCheckOptions within;
  within.from_rest = false;
  EXPECT_EQ(core::CheckDrive(r, o.sample_rate_hz, o.sample_rate_hz, core::RigLimits{}, within).message, "");
  EXPECT_LT(EnergyAbove(r, o.sample_rate_hz, o.band_high_hz + o.transition_hz + 5.0), 1e-6);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(SynthesizeRoadReference(o), r, 0.0));
  o.seed = 4;
  EXPECT_GT((SynthesizeRoadReference(o) - r).norm(), 0.1 * r.norm());
  o.band_high_hz = 600.0;
  EXPECT_THROW(SynthesizeRoadReference(o), std::invalid_argument);
}

// The content drift that makes `identification.trajectory: auto` choose: the same content along
// the record gives 1, a 1-100 Hz logarithmic sweep cut in 4 parts of 9.5 s (40 s less the 1 s taper
// at each end) gives the ratio of the parts' middle frequencies 100^(3 x 9.5 / 40) = 26.6, road
// profiles stay below the default limit.
TEST(ContentDrift, IsOneForSteadyContentAndTheFrequencyRatioOfASweepsParts) {
  const double fs = 1024.0;
  Eigen::VectorXd sine(40 * 1024);
  for (Eigen::Index i = 0; i < sine.size(); ++i) {
    sine[i] = 0.002 * std::sin(2.0 * std::numbers::pi * 20.0 * static_cast<double>(i) / fs);
  }
  // 190 cycles in each 9.5 s part: the same spectrum in every part but for the phase, whose
  // effect (the leakage between the +-20 Hz images through the Hann window) is far below 1e-4.
  EXPECT_NEAR(ContentDrift(sine, fs), 1.0, 1e-4);

  SweepReferenceOptions sweep;
  sweep.sample_rate_hz = fs;
  // Within 2 %: the Hann window centres each part's weight on its middle, where the geometric mean
  // of a logarithmic sweep's frequencies lies; leakage moves it by less than that.
  EXPECT_NEAR(ContentDrift(SynthesizeSweepReference(sweep), fs) / std::pow(100.0, 3 * 9.5 / 40.0),
              1.0, 0.02);

  for (const std::uint64_t seed : {5u, 7u, 9u}) {
    RoadReferenceOptions road;
    road.duration_s = 40.0;
    road.sample_rate_hz = fs;
    road.seed = seed;
    road.peak_displacement_m = 0.025;
    const double drift = ContentDrift(SynthesizeRoadReference(road), fs);
    EXPECT_GE(drift, 1.0) << "seed " << seed;
    EXPECT_LT(drift, 2.5) << "seed " << seed;  // measured 1.22, 1.74, 1.37; the default limit is 4
  }

  // Parts without power are left out: a record silent in its first half is one sine's.
  Eigen::VectorXd half = sine;
  half.head(half.size() / 2).setZero();
  EXPECT_NEAR(ContentDrift(half, fs), 1.0, 1e-4);
}

TEST(ContentDrift, RefusesBadInput) {
  const Eigen::VectorXd r = Eigen::VectorXd::Ones(4096);
  ContentDriftOptions o;
  o.segments = 1;
  EXPECT_THROW(ContentDrift(r, 1024.0, o), std::invalid_argument);
  EXPECT_THROW(ContentDrift(Eigen::VectorXd::Ones(2048 + 200), 1024.0), std::invalid_argument);
  Eigen::VectorXd nan = r;
  nan[100] = std::nan("");
  EXPECT_THROW(ContentDrift(nan, 1024.0), std::invalid_argument);
  EXPECT_THROW(ContentDrift(r, 0.0), std::invalid_argument);
}

// The one drift rule of the session and the campaign: too short to measure (4 x 64 + 2 x 1024 - 1
// samples at 1024 Hz: parts of 63 samples after the 1 s at each end) is steady whatever the
// limit; one sample more and the drift is measured; the sweep's is judged against the limit.
TEST(ContentDrift, TooShortToMeasureCountsAsSteadyElseTheLimitJudges) {
  const double fs = 1024.0;
  SweepReferenceOptions sweep;
  sweep.sample_rate_hz = fs;
  const Eigen::VectorXd r = SynthesizeSweepReference(sweep);
  const DriftVerdict short_one = JudgeContentDrift(r.head(4 * 64 + 2048 - 1), fs, 1.0);
  EXPECT_FALSE(short_one.measured);
  EXPECT_FALSE(short_one.drifting);
  EXPECT_EQ(short_one.drift, 1.0);
  EXPECT_TRUE(JudgeContentDrift(r.head(4 * 64 + 2048), fs, 1.0).measured);
  const DriftVerdict whole = JudgeContentDrift(r, fs, 4.0);
  EXPECT_TRUE(whole.measured);
  EXPECT_EQ(whole.drift, ContentDrift(r, fs));
  EXPECT_TRUE(whole.drifting);                                   // 26.6 > 4
  EXPECT_FALSE(JudgeContentDrift(r, fs, whole.drift).drifting);  // not above the limit itself
}

}  // namespace
}  // namespace rigloop::correction
