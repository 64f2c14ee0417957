// The seed paper's numerical plant against docs/rig_sim.md's figures, and the generic
// transfer-function test plant against direct recursions.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <memory>
#include <numbers>

#include "rig_sim/multi_channel_plant.hpp"
#include "rig_sim/paper_plant.hpp"
#include "rig_sim/transfer_function_plant.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::rig_sim {
namespace {

constexpr double kPi = std::numbers::pi;

double LineAmplitude(const Eigen::VectorXd& y, double f_hz, double fs) {
  std::complex<double> acc = 0.0;
  for (Eigen::Index k = 0; k < y.size(); ++k) {
    acc += y[k] * std::polar(1.0, -2.0 * kPi * f_hz * static_cast<double>(k) / fs);
  }
  return 2.0 * std::abs(acc) / static_cast<double>(y.size());
}

Eigen::VectorXd PaperInput(double duration_s, double fs) {
  const Eigen::Index n = static_cast<Eigen::Index>(std::lround(duration_s * fs));
  Eigen::VectorXd u(n);
  for (Eigen::Index k = 0; k < n; ++k) u[k] = std::sin(2.0 * kPi * 60.0 * k / fs);
  return u;
}

TEST(PaperPlant, FrequencyResponseAtSixtyHertz) {
  const std::complex<double> h = PaperPlant::LinearResponse(60.0);
  EXPECT_NEAR(std::abs(h), 5.09e-7, 0.005 * 5.09e-7);
  EXPECT_NEAR(std::arg(h) * 180.0 / kPi, -129.5, 0.5);
}

TEST(PaperPlant, SteadyStateLinesAndStartTransient) {
  PaperPlant plant;
  const double fs = plant.sample_rate_hz();
  ASSERT_DOUBLE_EQ(fs, 500.0);
  const Eigen::VectorXd u = PaperInput(16.0, fs);
  const PlantResponse r = plant.Play(u, fs, {});
  ASSERT_EQ(r.displacement_m.size(), u.size());
  EXPECT_EQ(r.force_n.size(), 0);
  // The start is dominated by the 30 and 80 Hz modes: max|y| about 1.35e-5.
  const double start_peak = r.displacement_m.head(1000).cwiseAbs().maxCoeff();
  EXPECT_NEAR(start_peak, 1.35e-5, 0.1 * 1.35e-5);
  // Steady state (the 80 Hz mode decays as e^-t): the last 5 s, 300 periods of 60 Hz.
  const Eigen::VectorXd tail = r.displacement_m.tail(2500);
  const double a60 = LineAmplitude(tail, 60.0, fs);
  const double a180 = LineAmplitude(tail, 180.0, fs);
  std::printf("paper plant: 60 Hz line %.4g, 180 Hz line %.4g, start peak %.3g\n", a60, a180,
              start_peak);
  // y = 1e9 |H|^3 sin^3 = 1e9 |H|^3 (3/4 sin - 1/4 sin 3): 9.91e-11 and 3.30e-11.
  EXPECT_NEAR(a60, 9.91e-11, 0.01 * 9.91e-11);
  EXPECT_NEAR(a180, 3.30e-11, 0.01 * 3.30e-11);
}

TEST(PaperPlant, ZeroOrderHoldShowsTheDiscretisationLoss) {
  // ZOH of the input lowers the 60 Hz gain to 0.952 |H| (docs/rig_sim.md): the cubed line drops to
  // about 0.952³ = 0.863 of 9.91e-11. A test that the hold is really a hold.
  PaperPlantConfig c;
  c.input = InputReconstruction::kZeroOrderHold;
  PaperPlant plant(c);
  const Eigen::VectorXd u = PaperInput(16.0, 500.0);
  const Eigen::VectorXd tail = plant.Play(u, 500.0, {}).displacement_m.tail(2500);
  const double ratio = LineAmplitude(tail, 60.0, 500.0) / 9.91e-11;
  EXPECT_NEAR(std::cbrt(ratio), 0.952, 0.01);
}

TEST(PaperPlant, RejectsDrivesBeyondItsLimitsOrRate) {
  PaperPlant plant;
  Eigen::VectorXd u = PaperInput(0.1, 500.0);
  EXPECT_THROW(plant.Play(u, 1024.0, {}), std::invalid_argument);
  u[3] = 11.0;
  EXPECT_THROW(plant.Play(u, 500.0, {}), std::invalid_argument);
}

TEST(TransferFunctionPlant, MatchesTheDifferenceEquationWithNonlinearityAndDelay) {
  TransferFunctionPlantConfig c;
  c.b = Eigen::Vector2d(0.5, 0.25);
  c.a = Eigen::Vector3d(1.0, -1.2, 0.5);
  c.delay = 2;
  c.sample_rate_hz = 1.0;  // unit-free samples: keeps the velocity limit out of the way
  c.output_nonlinearity = [](double v) { return v + 0.1 * v * v * v; };
  TransferFunctionPlant plant(c);
  const int n = 200;
  Eigen::VectorXd u(n);
  for (int t = 0; t < n; ++t) u[t] = 0.05 * std::sin(0.07 * t) + 0.02 * std::cos(0.31 * t);
  const Eigen::VectorXd y = plant.Play(u, c.sample_rate_hz, {}).displacement_m;
  // y_lin(t) = 1.2 y_lin(t-1) - 0.5 y_lin(t-2) + 0.5 u(t-2) + 0.25 u(t-3)
  Eigen::VectorXd lin = Eigen::VectorXd::Zero(n), expected(n);
  for (int t = 0; t < n; ++t) {
    double v = 0.0;
    if (t >= 1) v += 1.2 * lin[t - 1];
    if (t >= 2) v += -0.5 * lin[t - 2] + 0.5 * u[t - 2];
    if (t >= 3) v += 0.25 * u[t - 3];
    lin[t] = v;
    expected[t] = v + 0.1 * v * v * v;
  }
  EXPECT_TRUE(testing::AllNearAbs(y, expected, 1e-15));
}

TEST(TransferFunctionPlant, NoiseIsColouredSeededAndStreamSelected) {
  TransferFunctionPlantConfig c;
  c.noise_std = 0.01;
  c.noise_d = Eigen::Vector2d(1.0, -0.9);  // e / (1 - 0.9 q^-1): variance σ² / (1 - 0.81)
  TransferFunctionPlant plant(c);
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(20000);
  const Eigen::VectorXd a = plant.Play(u, c.sample_rate_hz, {1}).displacement_m;
  const Eigen::VectorXd b = plant.Play(u, c.sample_rate_hz, {1}).displacement_m;
  const Eigen::VectorXd other = plant.Play(u, c.sample_rate_hz, {2}).displacement_m;
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0);
  EXPECT_GT((a - other).cwiseAbs().maxCoeff(), 1e-3);
  const double var = a.tail(19000).squaredNorm() / 19000.0;
  const double expected = 1e-4 / (1.0 - 0.81);
  EXPECT_NEAR(var, expected, 0.1 * expected);  // 10 %: about 5 standard errors at this N
  // Lag-1 autocorrelation of the AR(1) noise is 0.9.
  const double r1 = a.tail(18999).dot(a.segment(1000, 18999)) / 18999.0 / var;
  EXPECT_NEAR(r1, 0.9, 0.03);
}

TEST(TransferFunctionPlant, InvalidConfigNamesTheField) {
  TransferFunctionPlantConfig c;
  c.a = Eigen::Vector2d(2.0, 0.5);
  try {
    TransferFunctionPlant plant(c);
    FAIL() << "a non-monic A was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a must be monic"), std::string::npos) << e.what();
  }
}

TEST(SingleChannelAdapter, PlaysTheColumnAndRefusesBadDrivesByChannel) {
  TransferFunctionPlantConfig c;
  c.b = Eigen::Vector2d(0.5, 0.25);
  c.a = Eigen::Vector2d(1.0, -0.5);
  c.sample_rate_hz = 1.0;  // unit-free samples: keeps the velocity limit out of the way
  auto plant = std::make_shared<TransferFunctionPlant>(c);
  SingleChannelAdapter adapter(plant);
  ASSERT_EQ(adapter.drive_channels().size(), 1u);
  ASSERT_EQ(adapter.response_channels().size(), 1u);
  EXPECT_EQ(adapter.response_channels()[0].quantity, ChannelQuantity::kDisplacement);
  EXPECT_EQ(UnitOf(adapter.response_channels()[0].quantity), "m");

  Eigen::MatrixXd drives(100, 1);
  for (int t = 0; t < 100; ++t) drives(t, 0) = 0.01 * std::sin(0.1 * t);
  const MultiChannelResponse out = adapter.Play(drives, c.sample_rate_hz, {});
  const Eigen::VectorXd direct = plant->Play(drives.col(0), c.sample_rate_hz, {}).displacement_m;
  ASSERT_EQ(out.samples.rows(), 100);
  ASSERT_EQ(out.samples.cols(), 1);
  EXPECT_TRUE(testing::AllNearAbs(out.samples.col(0), direct, 0.0));

  const auto refusal = [&](const Eigen::MatrixXd& d) {
    try {
      adapter.Play(d, c.sample_rate_hz, {});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refusal(Eigen::MatrixXd::Zero(100, 2)).find("2 drive channels given, the rig has 1"),
            std::string::npos);
  Eigen::MatrixXd beyond = drives;
  beyond(50, 0) = 10.0 * c.limits.stroke_m;
  EXPECT_EQ(refusal(beyond).rfind("drive refused: drive: ", 0), 0u) << refusal(beyond);
}

}  // namespace
}  // namespace rigloop::rig_sim
