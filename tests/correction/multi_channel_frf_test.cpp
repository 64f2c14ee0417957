// Tests of the multi-channel identification pieces (correction/multi_channel_excitation,
// correction/frf_matrix): uncorrelated seeded excitation within every channel's limits, the H1
// matrix and multiple coherence against the analytic G of a coupled fake plant, and the
// parametric path (a MIMO ss: model's G on the inverse's grid).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/drive_check.hpp"
#include "core/state_space_subspace.hpp"
#include "correction/excitation.hpp"
#include "correction/frf_matrix.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "correction/spectral.hpp"
#include "tests/support/fake_multi_channel_plant.hpp"

namespace rigloop::correction {
namespace {

using rigloop::testing::FakeMultiChannelPlant;
using rigloop::testing::MakeFourPosterPlant;
using rigloop::testing::MakeTwoPostPlant;

constexpr double kFs = 512.0;

ExcitationOptions Noise(double duration_s, double level_m) {
  ExcitationOptions o;
  o.kind = ExcitationKind::kUniformNoise;
  o.duration_s = duration_s;
  o.sample_rate_hz = kFs;
  o.band_high_hz = 80.0;
  o.transition_hz = 10.0;
  o.level_m = level_m;
  o.seed = 7;
  return o;
}

// ||A - B||_F / ||B||_F.
double RelativeError(const Eigen::MatrixXcd& a, const Eigen::MatrixXcd& b) {
  return (a - b).norm() / b.norm();
}

TEST(MultiChannelExcitation, ChannelsAreUncorrelatedSeededAndWithinTheirLimits) {
  core::RigLimits tight;
  tight.stroke_m = 0.004;  // below the 5 mm level: channel 1 must be scaled
  tight.velocity_m_s = 2.0;
  const std::vector<DriveChannelLimits> channels = {{"left", {}}, {"right", tight}, {"third", {}}};
  DriveSafetyOptions safety;
  const MultiChannelExcitation x =
      GenerateMultiChannelExcitation(Noise(30.0, 0.005), channels, safety);
  ASSERT_EQ(x.drive_m.cols(), 3);
  ASSERT_EQ(x.drive_m.rows(), 30 * 512);
  // Within each channel's (1 - margin) limits, from rest: the check every plant makes.
  for (Eigen::Index c = 0; c < 3; ++c) {
    core::RigLimits reduced = channels[static_cast<std::size_t>(c)].limits;
    reduced.stroke_m *= 1.0 - safety.margin;
    reduced.velocity_m_s *= 1.0 - safety.margin;
    EXPECT_TRUE(core::CheckDrive(x.drive_m.col(c), kFs, kFs, reduced).accepted) << c;
  }
  EXPECT_LT(x.scale[1], 1.0);
  EXPECT_DOUBLE_EQ(x.scale[0], 1.0);
  EXPECT_NE(x.note.find("'right'"), std::string::npos) << x.note;
  EXPECT_EQ(x.note.find("'left'"), std::string::npos) << x.note;
  // Uncorrelated: the normalised zero-lag correlation of independent 15,360-sample band-limited
  // noises has a standard deviation of about 1/sqrt(N B/(fs/2)) = 0.013; 0.06 is > 4 sigma.
  for (Eigen::Index a = 0; a < 3; ++a) {
    for (Eigen::Index b = a + 1; b < 3; ++b) {
      const double rho = x.drive_m.col(a).dot(x.drive_m.col(b)) /
                         (x.drive_m.col(a).norm() * x.drive_m.col(b).norm());
      EXPECT_LT(std::abs(rho), 0.06) << a << "," << b;
    }
  }
  // Channel 0 is the single-channel identification drive of the same seed, sample for sample:
  // the excitation through the same safety pass (its taper, the scale policy; the default limits
  // hold 5 mm, so scale 1).
  DriveSafetyOptions pass = safety;
  pass.taper_s = Noise(30.0, 0.005).taper_s;
  pass.policy = SafetyPolicy::kScale;
  const SafeDrive single = MakeSafeDrive(GenerateExcitation(Noise(30.0, 0.005)), kFs, {}, pass);
  EXPECT_LE((x.drive_m.col(0) - single.drive_m).cwiseAbs().maxCoeff(), 1e-15);
  const MultiChannelExcitation again =
      GenerateMultiChannelExcitation(Noise(30.0, 0.005), channels, safety);
  EXPECT_LE((again.drive_m - x.drive_m).cwiseAbs().maxCoeff(), 0.0);
}

// Power of x between lo and hi Hz (periodogram sum).
double BandPower(const Eigen::VectorXd& x, double lo, double hi) {
  const Eigen::Index m = FastFftLength(x.size());
  const Eigen::VectorXcd spectrum = RealFft(x, m);
  double p = 0.0;
  for (Eigen::Index k = 0; k < spectrum.size(); ++k) {
    const double f = kFs * static_cast<double>(k) / static_cast<double>(m);
    if (f >= lo && f < hi) p += std::norm(spectrum[k]);
  }
  return p;
}

// Pink: the same power in every octave above the corner (PSD ~ 1/f), where flat noise has 8x
// more in 32-64 Hz than in 4-8 Hz; the level, the limits and the seeds hold as for flat noise.
TEST(MultiChannelExcitation, APinkSpectrumHasTheSamePowerPerOctave) {
  const std::vector<DriveChannelLimits> channels = {{"left", {}}, {"right", {}}};
  ExcitationShape pink;
  pink.spectrum = ExcitationSpectrum::kPink;
  pink.corner_hz = 0.5;
  DriveSafetyOptions safety;
  const MultiChannelExcitation flat_x =
      GenerateMultiChannelExcitation(Noise(60.0, 0.002), channels, safety);
  const MultiChannelExcitation pink_x =
      GenerateMultiChannelExcitation(Noise(60.0, 0.002), channels, safety, pink);
  for (Eigen::Index c = 0; c < 2; ++c) {
    // 4-8 Hz holds ~1200 bins of 60 s: the periodogram sum is within a few % of its mean.
    const double flat_ratio =
        BandPower(flat_x.drive_m.col(c), 32, 64) / BandPower(flat_x.drive_m.col(c), 4, 8);
    const double pink_ratio =
        BandPower(pink_x.drive_m.col(c), 32, 64) / BandPower(pink_x.drive_m.col(c), 4, 8);
    EXPECT_NEAR(flat_ratio, 8.0, 0.8) << c;
    EXPECT_NEAR(pink_ratio, 1.0, 0.15) << c;
    EXPECT_NEAR(pink_x.drive_m.col(c).cwiseAbs().maxCoeff(), 0.002, 1e-12) << c;
    EXPECT_TRUE(core::CheckDrive(pink_x.drive_m.col(c), kFs, kFs, {}).accepted) << c;
  }
  const double rho = pink_x.drive_m.col(0).dot(pink_x.drive_m.col(1)) /
                     (pink_x.drive_m.col(0).norm() * pink_x.drive_m.col(1).norm());
  EXPECT_LT(std::abs(rho), 0.1);  // pink noise has fewer independent samples than flat: 0.1
  EXPECT_EQ(ToString(ExcitationSpectrum::kPink), "pink");
  EXPECT_EQ(ExcitationSpectrumFromString("flat"), ExcitationSpectrum::kFlat);
  EXPECT_THROW(ExcitationSpectrumFromString("brown"), std::invalid_argument);
  ExcitationShape bad = pink;
  bad.corner_hz = 0.0;
  try {
    GenerateMultiChannelExcitation(Noise(60.0, 0.002), channels, safety, bad);
    ADD_FAILURE() << "a zero corner was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("corner_hz must be > 0"), std::string::npos) << e.what();
  }
}

TEST(MultiChannelExcitation, RefusesBadInputNamingTheChannel) {
  core::RigLimits bad;
  bad.stroke_m = -1.0;
  const DriveSafetyOptions safety;
  try {
    GenerateMultiChannelExcitation(Noise(10.0, 0.005), {{"left", {}}, {"right", bad}}, safety);
    FAIL() << "invalid limits accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'right'"), std::string::npos) << e.what();
  }
  ExcitationOptions prbs = Noise(10.0, 0.005);
  prbs.kind = ExcitationKind::kPrbs;
  EXPECT_THROW(GenerateMultiChannelExcitation(prbs, {{"a", {}}, {"b", {}}}, safety),
               std::invalid_argument);
  EXPECT_NO_THROW(GenerateMultiChannelExcitation(prbs, {{"a", {}}}, safety));
  DriveSafetyOptions refuse;
  refuse.policy = SafetyPolicy::kRefuse;
  core::RigLimits tight;
  tight.stroke_m = 0.001;
  try {
    GenerateMultiChannelExcitation(Noise(10.0, 0.005), {{"a", {}}, {"b", tight}}, refuse);
    FAIL() << "an excitation beyond channel b's stroke was not refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("channel 'b'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(GenerateMultiChannelExcitation(Noise(10.0, 0.005), {}, safety),
               std::invalid_argument);
}

struct IdentificationRun {
  Eigen::MatrixXd u;
  Eigen::MatrixXd y;
};

IdentificationRun Identify(FakeMultiChannelPlant& plant, double duration_s) {
  std::vector<DriveChannelLimits> channels = plant.drives();
  IdentificationRun run;
  run.u = GenerateMultiChannelExcitation(Noise(duration_s, 0.005), channels, {}).drive_m;
  run.y = plant.Play(run.u, 1);
  return run;
}

TEST(FrfMatrixH1, MatchesTheAnalyticMatrixOfCoupledPlants) {
  for (int n : {2, 4}) {
    FakeMultiChannelPlant plant =
        n == 2 ? MakeTwoPostPlant(kFs, 0.5, 1e-7) : MakeFourPosterPlant(kFs, 1e-7);
    const IdentificationRun run = Identify(plant, 128.0);
    WelchOptions welch;
    welch.segment_length = 8192;
    const FrfMatrixEstimate frf =
        EstimateFrfMatrixH1(run.u, run.y, kFs, plant.responses(), plant.responses(), welch);
    ASSERT_EQ(frf.drives(), n);
    ASSERT_EQ(frf.responses(), n);
    const Eigen::VectorXd omega = frf.frequency_hz * (2.0 * std::numbers::pi / kFs);
    const std::vector<Eigen::MatrixXcd> g = plant.Response(omega);
    double worst = 0.0, worst_coherence = 1.0;
    for (Eigen::Index k = 0; k < frf.frequency_hz.size(); ++k) {
      const double f = frf.frequency_hz[k];
      if (f < 1.0 || f > 70.0) continue;  // in the excitation's band, clear of its edges
      ASSERT_GT(frf.excited[k], 0.5) << f;
      worst = std::max(worst, RelativeError(frf.response[static_cast<std::size_t>(k)],
                                            g[static_cast<std::size_t>(k)]));
      worst_coherence = std::min(worst_coherence, frf.multiple_coherence.row(k).minCoeff());
    }
    // The noise is 1e-7 m on responses of ~1 mm: what is left is Welch's leakage bias, about the
    // impulse response's length over the segment's (16 s): measured 1.5 % (2 x 2) and 1.8 %
    // (4 x 4) near the 5-8 Hz body modes; the single-channel H1 of one 6 Hz, zeta 0.25 mode has
    // 0.6 % with these segments and 4.4 % with 2 s ones. 0.04 leaves twice the measured bias.
    std::cout << n << " channels: worst relative error " << worst << ", lowest multiple coherence "
              << worst_coherence << "\n";
    EXPECT_LT(worst, 0.04) << n << " channels";
    EXPECT_GT(worst_coherence, 0.99) << n << " channels";
    // Beyond the excitation's band (80 + 10 Hz) nothing was excited: G is 0 there, coherence 0.
    const Eigen::Index far = frf.frequency_hz.size() - 2;
    EXPECT_LT(frf.excited[far], 0.5);
    EXPECT_EQ(frf.multiple_coherence.row(far).maxCoeff(), 0.0);
  }
}

TEST(FrfMatrixH1, OneByOneIsTheSingleChannelH1) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.4, 2e-4);
  const IdentificationRun run = Identify(plant, 16.0);
  const FrfMatrixEstimate matrix =
      EstimateFrfMatrixH1(run.u.col(0), run.y.col(1), kFs, {"left"}, {"right"});
  const FrfEstimate single = EstimateFrfH1(run.u.col(0), run.y.col(1), kFs);
  ASSERT_EQ(static_cast<Eigen::Index>(matrix.response.size()), single.response.size());
  for (Eigen::Index k = 0; k < single.response.size(); ++k) {
    if (matrix.excited[k] < 0.5)
      continue;  // the single-channel H1 keeps rounding-level values there
    const double scale = std::abs(single.response[k]) + 1e-300;
    EXPECT_LE(std::abs(matrix.response[static_cast<std::size_t>(k)](0, 0) - single.response[k]),
              1e-12 * scale)
        << k;
    EXPECT_NEAR(matrix.multiple_coherence(k, 0), single.coherence[k], 1e-12) << k;
  }
  EXPECT_EQ(matrix.segments, single.segments);
}

TEST(FrfMatrixH1, MultipleCoherenceFollowsTheSignalToNoiseRatio) {
  // Noise comparable to the response above the modes: gamma_r^2 = P_r / (P_r + sigma^2 sum w^2)
  // with P_r = sum_d |G_rd|^2 S_uu,dd (the drives uncorrelated) in the same Welch normalisation.
  const double sigma = 1e-3;
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.4, sigma);
  const IdentificationRun run = Identify(plant, 64.0);
  WelchOptions welch;
  welch.segment_length = 1024;
  const FrfMatrixEstimate frf =
      EstimateFrfMatrixH1(run.u, run.y, kFs, plant.responses(), plant.responses(), welch);
  const Eigen::VectorXd omega = frf.frequency_hz * (2.0 * std::numbers::pi / kFs);
  const std::vector<Eigen::MatrixXcd> g = plant.Response(omega);
  // S_uu,dd per bin in the estimator's normalisation (mean |U_i|^2).
  const Eigen::VectorXd w = welch.Window();
  const double noise_power = sigma * sigma * w.squaredNorm();
  Eigen::MatrixXd suu = Eigen::MatrixXd::Zero(frf.frequency_hz.size(), 2);
  Eigen::Index segments = 0;
  for (Eigen::Index start = 0; start + 1024 <= run.u.rows(); start += welch.Hop()) {
    for (Eigen::Index d = 0; d < 2; ++d) {
      suu.col(d) += RealFft(run.u.col(d).segment(start, 1024).cwiseProduct(w), 1024).cwiseAbs2();
    }
    ++segments;
  }
  suu /= static_cast<double>(segments);
  double sum_error = 0.0, min_expected = 1.0;
  int bins = 0;
  for (Eigen::Index k = 0; k < frf.frequency_hz.size(); ++k) {
    const double f = frf.frequency_hz[k];
    if (f < 1.0 || f > 70.0) continue;
    for (Eigen::Index r = 0; r < 2; ++r) {
      double p = 0.0;
      for (Eigen::Index d = 0; d < 2; ++d)
        p += std::norm(g[static_cast<std::size_t>(k)](r, d)) * suu(k, d);
      const double expected = p / (p + noise_power);
      min_expected = std::min(min_expected, expected);
      sum_error += std::abs(frf.multiple_coherence(k, r) - expected);
      ++bins;
    }
  }
  std::cout << "lowest expected coherence " << min_expected << ", mean |estimate - expected| "
            << sum_error / bins << "\n";
  // The test only means something if the noise matters somewhere in the band.
  EXPECT_LT(min_expected, 0.7);
  // 127 segments: the estimate's scatter and its upward bias (about n_d / segments = 0.016) are a
  // few hundredths; the mean absolute deviation over the band must stay within 0.03.
  EXPECT_LT(sum_error / bins, 0.03);
}

TEST(FrfMatrixH1, WeightMasksLowCoherenceAndUnexcitedBins) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.4, 2e-4);
  const IdentificationRun run = Identify(plant, 32.0);
  const FrfMatrixEstimate frf =
      EstimateFrfMatrixH1(run.u, run.y, kFs, plant.responses(), plant.responses());
  const WeightFn weight = MultipleCoherenceWeight(frf, 0.8);
  const Eigen::VectorXd omega = frf.frequency_hz * (2.0 * std::numbers::pi / kFs);
  const Eigen::VectorXd w = weight(omega);
  int trusted = 0, masked_in_band = 0, unexcited = 0;
  for (Eigen::Index k = 0; k < w.size(); ++k) {
    const bool excited = frf.excited[k] > 0.5;
    const bool good = excited && frf.multiple_coherence.row(k).minCoeff() >= 0.8;
    EXPECT_NEAR(w[k], good ? 1.0 : 0.0, 1e-12) << frf.frequency_hz[k];
    trusted += good ? 1 : 0;
    masked_in_band += excited && !good ? 1 : 0;
    unexcited += excited ? 0 : 1;
  }
  // Both reasons to mask occur: low coherence where the noise wins (above ~50 Hz), no excitation
  // beyond the band.
  EXPECT_GT(trusted, 100);
  EXPECT_GT(masked_in_band, 10);
  EXPECT_GT(unexcited, 100);
  // The tabulated response interpolates the table: on the table's own bins it is the table.
  const std::vector<Eigen::MatrixXcd> table = TabulatedMatrixResponse(frf)(omega);
  for (std::size_t k = 0; k < table.size(); k += 97) {
    EXPECT_LE((table[k] - frf.response[k]).norm(), 1e-12 * (1.0 + frf.response[k].norm())) << k;
  }
}

TEST(FrfMatrixH1, RefusesBadInputNamingTheChannel) {
  const std::vector<std::string> drives = {"left", "right"};
  const std::vector<std::string> responses = {"body", "wheel"};
  Eigen::MatrixXd u = Eigen::MatrixXd::Random(4096, 2);
  Eigen::MatrixXd y = Eigen::MatrixXd::Random(4096, 2);
  auto message = [&](const Eigen::MatrixXd& uu, const Eigen::MatrixXd& yy, double fs) {
    try {
      EstimateFrfMatrixH1(uu, yy, fs, drives, responses);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  Eigen::MatrixXd nan_y = y;
  nan_y(100, 1) = std::nan("");
  EXPECT_NE(message(u, nan_y, kFs).find("channel 'wheel' holds NaN or inf at sample 100"),
            std::string::npos)
      << message(u, nan_y, kFs);
  EXPECT_NE(message(u.leftCols(1), y, kFs).find("1 columns, expected 2 (left, right)"),
            std::string::npos)
      << message(u.leftCols(1), y, kFs);
  EXPECT_NE(message(u, y.topRows(4000), kFs).find("differ in length"), std::string::npos);
  EXPECT_NE(message(u, y, 0.0).find("sample rate"), std::string::npos);
  EXPECT_NE(message(u.topRows(1000), y.topRows(1000), kFs).find("fewer than one segment"),
            std::string::npos);
}

// The measured table where trusted, the model elsewhere, the weighted mean between.
// The model's distance from the H1 per bin and row (the learning's measured prior): the exact
// G is within the H1's own error of it, a G with every entry 20 % off (rows scaled by 1.2 and
// 0.8) is about 0.2 from it, and the bins the coherence weight does not trust are not measured.
TEST(FrfMatrixH1, ModelDistanceMeasuresAWrongModelOnTheTrustedBins) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.4, 2e-4);
  const IdentificationRun run = Identify(plant, 32.0);
  const FrfMatrixEstimate frf =
      EstimateFrfMatrixH1(run.u, run.y, kFs, plant.responses(), plant.responses());
  Eigen::VectorXd omega(400);
  for (Eigen::Index k = 0; k < omega.size(); ++k)
    omega[k] = std::numbers::pi * static_cast<double>(k) / static_cast<double>(omega.size());
  const Eigen::VectorXd trusted = MultipleCoherenceWeight(frf, 0.8)(omega);
  Eigen::MatrixXd rows(2, 2);
  rows << 1.2, 1.2, 0.8, 0.8;
  const std::vector<Eigen::MatrixXcd> exact = plant.Response(omega);
  const std::vector<Eigen::MatrixXcd> wrong = plant.Response(omega, rows);
  const Eigen::MatrixXd d_exact = ModelDistanceFromH1(frf, exact, omega, 0.8);
  const Eigen::MatrixXd d_wrong = ModelDistanceFromH1(frf, wrong, omega, 0.8);
  ASSERT_EQ(d_exact.rows(), omega.size());
  ASSERT_EQ(d_exact.cols(), 2);
  std::vector<double> exact_values, row0, row1;
  int unmeasured = 0;
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    if (trusted[k] < 0.5) {
      EXPECT_EQ(d_exact(k, 0), -1.0) << k;
      EXPECT_EQ(d_wrong(k, 1), -1.0) << k;
      ++unmeasured;
      continue;
    }
    exact_values.push_back(std::max(d_exact(k, 0), d_exact(k, 1)));
    // G_m,r = s H_r: ||G_m,r - H1_r|| / ||G_m,r|| is |s - 1| / s off the H1's own error:
    // 0.2 / 1.2 = 0.167 for the row scaled by 1.2, 0.2 / 0.8 = 0.25 for the one by 0.8.
    row0.push_back(d_wrong(k, 0));
    row1.push_back(d_wrong(k, 1));
  }
  ASSERT_GT(exact_values.size(), 50u);
  EXPECT_GT(unmeasured, 50);
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::cout << "model distance medians: exact " << median(exact_values) << ", rows x1.2 "
            << median(row0) << ", x0.8 " << median(row1) << "\n";
  EXPECT_LT(median(exact_values), 0.08);  // measured 0.049: the H1's own error
  EXPECT_NEAR(median(row0), 0.2 / 1.2, 0.04);
  EXPECT_NEAR(median(row1), 0.2 / 0.8, 0.05);
  EXPECT_THROW(ModelDistanceFromH1(frf, exact, omega.head(10), 0.8), std::invalid_argument);
  EXPECT_THROW(ModelDistanceFromH1(frf, exact, omega, 1.0), std::invalid_argument);
}

TEST(BlendedMatrixResponse, TakesTheTableWhereTrustedAndTheModelElsewhere) {
  const MatrixResponseFn measured = [](const Eigen::VectorXd& w) {
    return std::vector<Eigen::MatrixXcd>(static_cast<std::size_t>(w.size()),
                                         Eigen::MatrixXcd::Constant(2, 2, {1.0, 1.0}));
  };
  const MatrixResponseFn model = [](const Eigen::VectorXd& w) {
    return std::vector<Eigen::MatrixXcd>(static_cast<std::size_t>(w.size()),
                                         Eigen::MatrixXcd::Constant(2, 2, {3.0, -1.0}));
  };
  const WeightFn trusted = [](const Eigen::VectorXd& w) {
    return Eigen::VectorXd((w.array() < 1.0).cast<double>() * 1.0 +
                           (w.array() >= 1.0 && w.array() < 2.0).cast<double>() * 0.5);
  };
  const Eigen::VectorXd omega = (Eigen::VectorXd(3) << 0.5, 1.5, 2.5).finished();
  const std::vector<Eigen::MatrixXcd> g = BlendedMatrixResponse(measured, trusted, model)(omega);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_LT((g[0] - Eigen::MatrixXcd::Constant(2, 2, {1.0, 1.0})).norm(), 1e-15);
  EXPECT_LT((g[1] - Eigen::MatrixXcd::Constant(2, 2, {2.0, 0.0})).norm(), 1e-15);
  EXPECT_LT((g[2] - Eigen::MatrixXcd::Constant(2, 2, {3.0, -1.0})).norm(), 1e-15);
  const MatrixResponseFn other = [](const Eigen::VectorXd& w) {
    return std::vector<Eigen::MatrixXcd>(static_cast<std::size_t>(w.size()),
                                         Eigen::MatrixXcd::Zero(2, 1));
  };
  try {
    BlendedMatrixResponse(measured, trusted, other)(omega);
    ADD_FAILURE() << "shapes 2 x 2 and 2 x 1 were blended";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("is 2 x 2, the model 2 x 1"), std::string::npos)
        << e.what();
  }
}

TEST(StateSpaceMatrixResponse, AMimoSubspaceModelGivesTheAnalyticMatrix) {
  // The parametric path: ss:8,weighting=moesp on the two-post identification run (order 8: four
  // second-order modes), evaluated on an inverse's grid. (The default N4SID weighting fits this
  // oversampled plant badly, 120 % worst-bin error at horizon 15, 37 % at 40; MOESP and CVA give
  // 0.02 %: docs/correction.md, "Several channels".)
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.5, 1e-6);
  const IdentificationRun run = Identify(plant, 32.0);
  core::SubspaceOptions options;
  options.order = 8;
  options.weighting = core::SubspaceWeighting::kMoesp;
  const core::SubspaceResult fit = core::EstimateSubspace(run.u, run.y, options, 1.0 / kFs);
  ASSERT_EQ(fit.model.nu(), 2);
  ASSERT_EQ(fit.model.ny(), 2);
  const FrequencyGrid grid = FrequencyGrid::ForRecord(8192, 4096);
  const std::vector<Eigen::MatrixXcd> model = StateSpaceMatrixResponse(fit.model)(grid.omega);
  const std::vector<Eigen::MatrixXcd> truth = plant.Response(grid.omega);
  ASSERT_EQ(model.size(), truth.size());
  const Eigen::VectorXd f = grid.FrequenciesHz(kFs);
  double worst = 0.0;
  for (Eigen::Index k = 0; k < grid.bins(); ++k) {
    if (f[k] > 70.0) break;
    worst = std::max(worst, RelativeError(model[static_cast<std::size_t>(k)],
                                          truth[static_cast<std::size_t>(k)]));
  }
  // The plant is exactly of order 8 and the noise 1e-6 m on ~1 mm: the fit is the plant to well
  // under a percent over the excited band, DC included (no leakage: a model, not a table;
  // measured 0.018 %).
  EXPECT_LT(worst, 0.005);
}

}  // namespace
}  // namespace rigloop::correction
