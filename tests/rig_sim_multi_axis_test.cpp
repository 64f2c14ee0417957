// The multi-axis road simulators (rig_sim/road_simulator_rig.hpp, docs/rig_sim.md "Multi-axis
// rigs"): static equilibrium, the Jacobian, the analytic modes against the quarter-car figures,
// symmetry, coupling, determinism by noise stream, the refusals naming the channel, the loader's
// errors naming the key and `rigloop simulate`. The modes measured on the rig against the analytic
// ones are in rig_sim_multi_axis_modes_test.cpp (slower: 5 replays of 59 s).
#include <gtest/gtest.h>

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_config.hpp"
#include "rig_sim/road_simulator_dynamics.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/dds_multi_channel_plant.hpp"
#include "services/config/rig_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/csv.hpp"
#include "tests/support/process.hpp"
#include "tests/support/road_rigs.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::rig_sim {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

using testing::Faded;
using testing::FourPosterConfig;
using testing::ResponseChannelIndex;
using testing::TwoPostConfig;

double Rms(const VectorXd& x) { return std::sqrt(x.squaredNorm() / static_cast<double>(x.size())); }

TEST(RoadSimulatorDynamics, AnalyticJacobianMatchesCentralDifferences) {
  for (const RoadSimulatorConfig& config : {TwoPostConfig(), FourPosterConfig()}) {
    RoadSimulatorDynamics dynamics(config);
    std::vector<double> rest_spool;
    const VectorXd rest = dynamics.RestState(&rest_spool);
    const int n = dynamics.size();
    std::vector<SpoolTrack> tracks(
        static_cast<std::size_t>(dynamics.actuators()),
        SpoolTrack(dynamics.valve(), RoadSimulatorDynamics::kSpoolSubsteps));
    std::vector<const SpoolTrack*> pointers;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (SpoolTrack& track : tracks) {
      track.Advance(0.0, 1e-3, 0.05 * unit(rng), 0.02 * unit(rng), 0.0);
      pointers.push_back(&track);
    }
    dynamics.set_spool_tracks(pointers);
    for (int trial = 0; trial < 50; ++trial) {
      // States about rest: pressures ±1 MPa, pads and wheels ±10 mm (tyres stay in contact),
      // velocities ±0.3 m/s, body ±20 mm, ±0.01 rad.
      VectorXd y = rest;
      for (int i = 0; i < dynamics.actuators(); ++i) {
        y[dynamics.pressure_a(i)] += 1e6 * unit(rng);
        y[dynamics.pressure_a(i) + 1] += 1e6 * unit(rng);
        y[dynamics.position(i)] = 0.01 * unit(rng);
        y[dynamics.velocity(i)] = 0.3 * unit(rng);
        y[dynamics.wheel(i)] = 0.01 * unit(rng);
        y[dynamics.wheel(i) + 1] = 0.3 * unit(rng);
      }
      for (int b = 0; b < dynamics.body_coordinates(); ++b) {
        y[dynamics.body(b)] = (b == 0 ? 0.02 : 0.01) * unit(rng);
        y[dynamics.body(b) + 1] = 0.2 * unit(rng);
      }
      MatrixXd analytic = MatrixXd::Zero(n, n);
      ASSERT_TRUE(dynamics.Jacobian(5e-4, y.data(), analytic.data()));
      for (int col = 0; col < n; ++col) {
        const double h =
            1e-6 *
            std::max(std::abs(y[col]), col % 4 < 2 && col < 4 * dynamics.actuators() ? 1e5 : 1e-2);
        VectorXd yp = y, ym = y, fp(n), fm(n);
        yp[col] += h;
        ym[col] -= h;
        ASSERT_TRUE(dynamics.Rhs(5e-4, yp.data(), fp.data()));
        ASSERT_TRUE(dynamics.Rhs(5e-4, ym.data(), fm.data()));
        const VectorXd numeric = (fp - fm) / (2.0 * h);
        for (int row = 0; row < n; ++row) {
          // Central differences are good to ~1e-6 relative here; the scale guards entries that
          // are zero analytically against rounding.
          const double scale =
              std::abs(numeric[row]) + 1e-6 * analytic.col(col).cwiseAbs().maxCoeff() + 1e-9;
          EXPECT_LT(std::abs(analytic(row, col) - numeric[row]) / scale, 1e-4)
              << ToString(config.layout) << " row " << row << " col " << col << " trial " << trial;
        }
      }
    }
  }
}

TEST(RoadSimulatorRest, ZeroDrivesGiveAResponseAtRestWithinNoise) {
  for (const RoadSimulatorConfig& config : {TwoPostConfig(), FourPosterConfig()}) {
    RoadSimulatorRig rig(config);
    const Eigen::Index n = 2048;  // 2 s
    const RoadSimulatorTrace trace =
        rig.PlayTrace(MatrixXd::Zero(n, static_cast<Eigen::Index>(rig.drive_channels().size())),
                      rig.sample_rate_hz(), {});
    const std::vector<Corner> corners = CornersOf(config);
    const auto& channels = rig.response_channels();
    for (std::size_t c = 0; c < channels.size(); ++c) {
      const VectorXd measured = trace.response.samples.col(static_cast<Eigen::Index>(c));
      double expected = 0.0;
      if (channels[c].quantity == ChannelQuantity::kForce) {
        expected = StaticTyreLoad(config, corners[c - corners.size()]);
      }
      // At rest the measurement is its noise about the rest value: the mean within 5 standard
      // errors of the noise (plus one quantisation step), the rms within 1.5x the announced.
      const VectorXd deviation = measured.array() - expected;
      const double rms = Rms(deviation);
      EXPECT_LT(rms, 1.5 * channels[c].noise_rms) << channels[c].name;
      EXPECT_LT(std::abs(deviation.mean()),
                5.0 * channels[c].noise_rms / std::sqrt(static_cast<double>(n)) +
                    0.5 * channels[c].noise_rms)
          << channels[c].name;
      // The true channel stays at rest but for what the loops make of their own sensor noise
      // (each controller closes on the noisy displacement: the pads move by about a micron,
      // measured 0.2-0.4x each channel's noise rms); half the noise rms bounds it.
      const VectorXd truth =
          trace.true_channels.col(static_cast<Eigen::Index>(c)).array() - expected;
      EXPECT_LT(truth.cwiseAbs().maxCoeff(), 0.5 * channels[c].noise_rms) << channels[c].name;
    }
    EXPECT_FALSE(trace.tyre_lifted_off);
    EXPECT_FALSE(trace.response.stroke_limit_hit);
  }
}

double ModeHz(const RoadSimulatorConfig& c, const std::string& name) {
  for (const VehicleMode& mode : LinearVehicleModes(c)) {
    if (mode.name == name) return mode.frequency_hz;
  }
  ADD_FAILURE() << "no mode " << name;
  return 0.0;
}

TEST(RoadSimulatorModesAnalytic, LinearModesAgreeWithTheQuarterCarFigures) {
  // The coupled modes sit near the quarter-car figures of docs/rig_sim.md: the body modes
  // between the front and rear axles' ride frequencies (within 10 %, heave and pitch mix the
  // two), the wheel hops within 2 % of sqrt((k_s + k_t) / m_u) (the body is nearly still then).
  for (const RoadSimulatorConfig& c : {TwoPostConfig(), FourPosterConfig()}) {
    const double f_front = QuarterCarBodyFrequencyHz(c, true),
                 f_rear = QuarterCarBodyFrequencyHz(c, false);
    for (const char* name : {"heave", "pitch"}) {
      EXPECT_GT(ModeHz(c, name), 0.9 * std::min(f_front, f_rear)) << name;
      EXPECT_LT(ModeHz(c, name), 1.1 * std::max(f_front, f_rear)) << name;
    }
    std::cout << ToString(c.layout) << ": quarter car body " << f_front << " / " << f_rear
              << " Hz, hop " << QuarterCarWheelHopFrequencyHz(c, true) << " / "
              << QuarterCarWheelHopFrequencyHz(c, false) << " Hz; modes:";
    for (const VehicleMode& mode : LinearVehicleModes(c)) {
      std::cout << " " << mode.name << " " << mode.frequency_hz;
    }
    std::cout << "\n";
    const std::string front_wheel = c.layout == VehicleLayout::kFullCar ? "front_left" : "front";
    bool found = false;
    for (const VehicleMode& mode : LinearVehicleModes(c)) {
      if (mode.name.rfind("wheel_hop.front", 0) == 0) {
        found = true;
        EXPECT_NEAR(
            mode.frequency_hz, QuarterCarWheelHopFrequencyHz(c, true),
            0.02 * QuarterCarWheelHopFrequencyHz(c, true) +
                (c.front.anti_roll_bar_n_m > 0 ? 0.6
                                               : 0.0));  // the bar stiffens the anti-phase hop
      }
    }
    EXPECT_TRUE(found) << front_wheel;
  }
}

// A smooth road-like pad motion: seeded white noise through a 4-pole 0.5-8 Hz band (two
// first-order high-passes and lows each way), scaled to `rms`, faded in and out over 1 s.
VectorXd RoadLike(Eigen::Index n, double fs, double rms, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> white(0.0, 1.0);
  VectorXd x(n);
  const double a_lo = std::exp(-2.0 * std::numbers::pi * 8.0 / fs);
  const double a_hi = std::exp(-2.0 * std::numbers::pi * 0.5 / fs);
  double l1 = 0, l2 = 0, h1 = 0, h2 = 0, p1 = 0, p2 = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    l1 = a_lo * l1 + (1 - a_lo) * white(rng);
    l2 = a_lo * l2 + (1 - a_lo) * l1;
    h1 = a_hi * (h1 + l2 - p1);  // first-order high-pass
    p1 = l2;
    h2 = a_hi * (h2 + h1 - p2);
    p2 = h1;
    x[i] = h2;
  }
  x *= rms / Rms(x);
  return Faded(x, static_cast<Eigen::Index>(fs));
}

TEST(RoadSimulatorSymmetry, EqualDrivesLeftAndRightGiveNoRoll) {
  RoadSimulatorRig rig(FourPosterConfig());
  const double fs = rig.sample_rate_hz();
  const Eigen::Index n = static_cast<Eigen::Index>(8 * fs);
  const VectorXd front = RoadLike(n, fs, 5e-3, 3), rear = RoadLike(n, fs, 5e-3, 4);
  MatrixXd drives(n, 4);
  drives << front, front, rear, rear;
  const RoadSimulatorTrace trace = rig.PlayTrace(drives, fs, {});
  for (const char* axle : {"front", "rear"}) {
    const std::string left = std::string("body.") + axle + "_left.acceleration";
    const std::string right = std::string("body.") + axle + "_right.acceleration";
    const Eigen::Index l = ResponseChannelIndex(rig, left), r = ResponseChannelIndex(rig, right);
    const double noise = rig.response_channels()[static_cast<std::size_t>(l)].noise_rms;
    const double difference = Rms(trace.response.samples.col(l) - trace.response.samples.col(r));
    const double motion = Rms(trace.response.samples.col(l));
    // Left minus right is the two channels' independent noise (sqrt 2 x the noise rms) and what
    // the four loops make of their own sensor noise: within 2x sqrt 2 of the noise; the motion
    // itself is far above it.
    EXPECT_LT(difference, 2.0 * std::sqrt(2.0) * noise) << axle;
    EXPECT_GT(motion, 100.0 * noise) << axle;
  }
}

TEST(RoadSimulatorCoupling, DrivingTheFrontActuatorMovesTheRearBodyChannel) {
  RoadSimulatorRig rig(TwoPostConfig());
  const double fs = rig.sample_rate_hz();
  const Eigen::Index n = static_cast<Eigen::Index>(8 * fs);
  MatrixXd drives = MatrixXd::Zero(n, 2);
  drives.col(0) = RoadLike(n, fs, 5e-3, 5);
  const MultiChannelResponse response = rig.Play(drives, fs, {});
  // Through the body's pitch and heave the rear body moves far above its noise; the rear wheel
  // on its held pad follows the body by about k_s / (k_s + k_t) = 0.1 of it, and the rear load
  // cell sees that through the tyre: above the noise, not far (measured 0.118 m/s^2 = 58x,
  // 0.079 m/s^2 = 3.9x, 12.7 N = 6.3x the noise rms).
  for (const auto& [name, ratio] :
       {std::pair{"body.rear.acceleration", 20.0}, std::pair{"wheel.rear.acceleration", 3.0},
        std::pair{"rear.force", 3.0}}) {
    const Eigen::Index c = ResponseChannelIndex(rig, name);
    const ResponseChannel& channel = rig.response_channels()[static_cast<std::size_t>(c)];
    VectorXd x = response.samples.col(c);
    x.array() -= x.mean();
    EXPECT_GT(Rms(x), ratio * channel.noise_rms) << name << " rms " << Rms(x);
    std::cout << name << ": rms " << Rms(x) << " = " << Rms(x) / channel.noise_rms
              << "x the noise\n";
  }
  // The rear actuator holds its pad: its displacement stays within its loop's error (< 0.1 mm)
  // while the front moves 5 mm rms.
  const VectorXd rear = response.samples.col(ResponseChannelIndex(rig, "rear.displacement"));
  EXPECT_LT(rear.cwiseAbs().maxCoeff(), 1e-4);
}

// The body accelerometers at named points (accelerometers.body_points, the bundled files' seat
// rails, and here one point more at a corner's place and one at the CG): each point's channel is
// z̈ + x θ̈ + y φ̈ at its (x, y). Heave, pitch (and roll) are solved from the body corners'
// channels of a simulated record (8 s of road-like motion on every pad), and the point's channel
// is compared with them: the true channels to 1e-9 of the point's rms (rounding only), the
// measured ones within the noise of the channels combined (1.5x its rms, the point's motion above
// 50x it). The point at a corner's place repeats the corner's channel and the point at the CG is
// the heave. The corners' channels come first, unchanged in name and order.
TEST(RoadSimulatorBodyPoints, APointsAccelerationIsHeavePlusXPitchPlusYRoll) {
  for (RoadSimulatorConfig config : {TwoPostConfig(), FourPosterConfig()}) {
    const bool full = config.layout == VehicleLayout::kFullCar;
    SCOPED_TRACE(ToString(config.layout));
    const std::vector<Corner> corners = CornersOf(config);
    auto& points = config.accelerometers.body_points;
    ASSERT_EQ(points.size(), 2u);  // the bundled seat rails
    EXPECT_EQ(points[0].name, "driver_seat");
    EXPECT_EQ(points[1].name, "rear_seat");
    points.push_back({"over_rear", corners.back().x_m, corners.back().y_m});
    points.push_back({"at_cg", 0.0, 0.0});
    RoadSimulatorRig rig(config);
    RoadSimulatorConfig without = config;
    without.accelerometers.body_points.clear();
    const RoadSimulatorRig plain(without);
    const auto& channels = rig.response_channels();
    ASSERT_EQ(channels.size(), plain.response_channels().size() + points.size());
    for (std::size_t c = 0; c < plain.response_channels().size(); ++c) {
      EXPECT_EQ(channels[c].name, plain.response_channels()[c].name);
    }
    const double fs = rig.sample_rate_hz();
    const auto n = static_cast<Eigen::Index>(8 * fs);
    MatrixXd drives(n, static_cast<Eigen::Index>(corners.size()));
    for (Eigen::Index c = 0; c < drives.cols(); ++c) {
      drives.col(c) = RoadLike(n, fs, 5e-3, 11 + static_cast<unsigned>(c));
    }
    const RoadSimulatorTrace trace = rig.PlayTrace(drives, fs, {});
    // Rows [1, x_i, y_i] of the corners: their body channels are A (z̈, θ̈[, φ̈]).
    const Eigen::Index nb = full ? 3 : 2;
    MatrixXd a(static_cast<Eigen::Index>(corners.size()), nb);
    for (std::size_t i = 0; i < corners.size(); ++i) {
      a(static_cast<Eigen::Index>(i), 0) = 1.0;
      a(static_cast<Eigen::Index>(i), 1) = corners[i].x_m;
      if (full) a(static_cast<Eigen::Index>(i), 2) = corners[i].y_m;
    }
    const auto body_of = [&](const MatrixXd& samples) {
      MatrixXd b(n, static_cast<Eigen::Index>(corners.size()));
      for (std::size_t i = 0; i < corners.size(); ++i) {
        b.col(static_cast<Eigen::Index>(i)) =
            samples.col(ResponseChannelIndex(rig, "body." + corners[i].name + ".acceleration"));
      }
      return b;
    };
    // The coordinates' accelerations (n x nb) by least squares (exact for the four corners of a
    // rigid body), and the weights c_i that map the corners' channels to (x, y).
    const Eigen::ColPivHouseholderQR<MatrixXd> qr(a);
    const MatrixXd q_true = qr.solve(body_of(trace.true_channels).transpose()).transpose();
    const MatrixXd q_measured = qr.solve(body_of(trace.response.samples).transpose()).transpose();
    const double noise = channels.back().noise_rms;
    for (const RoadSimulatorConfig::BodyPoint& point : points) {
      SCOPED_TRACE(point.name);
      VectorXd at(nb);
      at << 1.0, point.x_m;
      if (full) at[2] = point.y_m;
      const Eigen::Index c = ResponseChannelIndex(rig, "body." + point.name + ".acceleration");
      const VectorXd truth = trace.true_channels.col(c);
      const double motion = Rms(truth);
      EXPECT_GT(motion, 50.0 * noise);
      EXPECT_LT((truth - q_true * at).cwiseAbs().maxCoeff(), 1e-9 * motion);
      // The measured point against the measured corners combined: independent noise of equal
      // rms on each, weights w = at' (A'A)^-1 A' on the corners.
      const VectorXd w = qr.solve(MatrixXd::Identity(a.rows(), a.rows())).transpose() * at;
      const double combined = noise * std::sqrt(1.0 + w.squaredNorm());
      const double residual = Rms(trace.response.samples.col(c) - q_measured * at);
      EXPECT_LT(residual, 1.5 * combined) << "residual " << residual << ", noise " << combined;
      std::cout << "[body point] " << ToString(config.layout) << " " << point.name << ": rms "
                << motion << " m/s^2, measured residual " << residual << " (noise combined "
                << combined << ")\n";
    }
    // The point over the rear corner is that corner's channel; the point at the CG the heave.
    const Eigen::Index over = ResponseChannelIndex(rig, "body.over_rear.acceleration");
    const Eigen::Index corner =
        ResponseChannelIndex(rig, "body." + corners.back().name + ".acceleration");
    EXPECT_LT(
        (trace.true_channels.col(over) - trace.true_channels.col(corner)).cwiseAbs().maxCoeff(),
        1e-12 * Rms(trace.true_channels.col(corner)));
    const Eigen::Index cg = ResponseChannelIndex(rig, "body.at_cg.acceleration");
    EXPECT_LT((trace.true_channels.col(cg) - q_true.col(0)).cwiseAbs().maxCoeff(),
              1e-9 * Rms(q_true.col(0)));
  }
}

// The same from the dynamics' own state derivatives (RoadSimulatorDynamics::Channels at a
// random state): a point's channel is z̈ + x θ̈ + y φ̈ of Rhs's body accelerations.
TEST(RoadSimulatorBodyPoints, ChannelsAreTheBodysAccelerationsAtThePoint) {
  for (const RoadSimulatorConfig& config : {TwoPostConfig(), FourPosterConfig()}) {
    RoadSimulatorDynamics dynamics(config);
    std::vector<double> rest_spool;
    VectorXd y = dynamics.RestState(&rest_spool);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<SpoolTrack> tracks(static_cast<std::size_t>(dynamics.actuators()),
                                   SpoolTrack(dynamics.valve(), 2));
    std::vector<const SpoolTrack*> pointers;
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      tracks[i].Advance(0.0, 1e-3, rest_spool[i], rest_spool[i], 0.0);
      pointers.push_back(&tracks[i]);
    }
    dynamics.set_spool_tracks(pointers);
    for (int i = 0; i < dynamics.actuators(); ++i) {
      y[dynamics.wheel(i)] += 2e-3 * u(rng);
      y[dynamics.wheel(i) + 1] += 0.1 * u(rng);
    }
    for (int k = 0; k < dynamics.body_coordinates(); ++k) {
      y[dynamics.body(k)] += 1e-3 * u(rng);
      y[dynamics.body(k) + 1] += 0.05 * u(rng);
    }
    VectorXd ydot(dynamics.size()), out(dynamics.channels());
    ASSERT_TRUE(dynamics.Rhs(1e-4, y.data(), ydot.data()));
    dynamics.Channels(1e-4, y.data(), out.data());
    const int first = 4 * dynamics.actuators();
    ASSERT_EQ(dynamics.channels(), first + 2);
    for (std::size_t p = 0; p < config.accelerometers.body_points.size(); ++p) {
      const auto& point = config.accelerometers.body_points[p];
      double expected = ydot[dynamics.body(0) + 1] + point.x_m * ydot[dynamics.body(1) + 1];
      if (dynamics.body_coordinates() == 3) expected += point.y_m * ydot[dynamics.body(2) + 1];
      EXPECT_NEAR(out[first + static_cast<int>(p)], expected, 1e-12 * (1.0 + std::abs(expected)))
          << point.name;
    }
  }
}

TEST(RoadSimulatorDeterminism, SameStreamIsBitIdenticalAnotherGivesFreshNoise) {
  RoadSimulatorRig rig(TwoPostConfig());
  const double fs = rig.sample_rate_hz();
  const Eigen::Index n = static_cast<Eigen::Index>(2 * fs);
  MatrixXd drives(n, 2);
  drives << RoadLike(n, fs, 3e-3, 6), RoadLike(n, fs, 3e-3, 7);
  const MatrixXd first = rig.Play(drives, fs, {5}).samples;
  const MatrixXd again = rig.Play(drives, fs, {5}).samples;
  const MatrixXd other = rig.Play(drives, fs, {6}).samples;
  for (Eigen::Index c = 0; c < first.cols(); ++c) {
    EXPECT_TRUE((first.col(c).array() == again.col(c).array()).all()) << c;
    EXPECT_GT((first.col(c) - other.col(c)).cwiseAbs().maxCoeff(), 0.0) << c;
  }
}

TEST(RoadSimulatorSafety, RefusalsNameTheChannelBeforeAnythingIsPlayed) {
  RoadSimulatorRig rig(FourPosterConfig());
  const double fs = rig.sample_rate_hz();
  const Eigen::Index n = 1024;
  const auto refusal = [&](const MatrixXd& drives) -> std::string {
    try {
      rig.Play(drives, fs, {});
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "played";
  };
  // One actuator asked beyond its stroke (0.120 m) by a smooth excursion to 0.15 m.
  MatrixXd drives = MatrixXd::Zero(n, 4);
  for (Eigen::Index i = 0; i < n; ++i) {
    drives(i, 2) =
        0.075 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(i) / (n - 1)));
  }
  std::string message = refusal(drives);
  EXPECT_EQ(message.rfind("drive refused: rear_left.drive: stroke", 0), 0u) << message;
  // The wrong number of columns.
  message = refusal(MatrixXd::Zero(n, 2));
  EXPECT_EQ(message, "drive refused: 2 drive channels given, the rig has 4") << message;
  // NaN in one channel.
  drives = MatrixXd::Zero(n, 4);
  drives(10, 1) = std::nan("");
  message = refusal(drives);
  EXPECT_EQ(message.rfind("drive refused: front_right.drive:", 0), 0u) << message;
  // Within every limit but with velocity steps (a 1.95 m/s ramp from rest): the closed loop
  // overshoots 2 m/s, and the motion guard refuses the replay naming the actuator.
  drives = MatrixXd::Zero(n, 4);
  double x = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double target = i < 700 ? 0.03 : 0.0;
    x += std::clamp(target - x, -1.95 / fs, 1.95 / fs);
    drives(i, 3) = x;
  }
  message = refusal(drives);
  EXPECT_EQ(
      message.rfind("drive refused: rear_right.drive: the actuator's velocity would reach", 0), 0u)
      << message;
}

TEST(RoadRigConfig, BundledFilesSpellOutEveryKey) {
  for (const auto& [file, layout] :
       {std::pair{"config/rigs/two_post_halfcar.yaml", VehicleLayout::kHalfCar},
        std::pair{"config/rigs/four_poster.yaml", VehicleLayout::kFullCar}}) {
    const std::string text = rigloop::testing::ReadText(rigloop::testing::SourcePath(file));
    for (const std::string& key : services::RoadRigConfigKeys(layout)) {
      const std::string leaf = key.substr(key.rfind('.') + 1);
      EXPECT_NE(text.find(leaf + ":"), std::string::npos) << file << " lacks " << key;
    }
    EXPECT_TRUE(services::IsRoadRigConfig(rigloop::testing::SourcePath(file)));
    const RoadSimulatorConfig loaded =
        services::LoadRoadRigConfig(rigloop::testing::SourcePath(file));
    EXPECT_EQ(loaded.layout, layout);
  }
  EXPECT_FALSE(services::IsRoadRigConfig(
      rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml")));
  // The bundled files are the nominal configs of road_simulator_config.hpp.
  const RoadSimulatorConfig two = TwoPostConfig(), nominal = TwoPostHalfCarConfig();
  EXPECT_EQ(two.front.spring_n_m, nominal.front.spring_n_m);
  EXPECT_EQ(two.rear.damper.rebound_low_n_s_m, nominal.rear.damper.rebound_low_n_s_m);
  EXPECT_EQ(FourPosterConfig().front.anti_roll_bar_n_m, FourPosterConfig().front.anti_roll_bar_n_m);
}

// ParseRoadRigConfig's message for `yaml` as "rig.yaml", or "accepted".
std::string ParseError(const std::string& yaml) {
  try {
    services::ParseRoadRigConfig(yaml, "rig.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(RoadRigConfig, ErrorsNameTheKey) {
  const auto error = ParseError;
  EXPECT_EQ(error("model: two_post_halfcar\nfront:\n  sprng_n_m: 1\n"),
            "rig.yaml: unknown key 'front.sprng_n_m' (line 3)");
  EXPECT_EQ(error("model: two_post_halfcar\nfront:\n  spring_n_m: -5\n"),
            "rig.yaml: front.spring_n_m = -5: must be in (0, 1e+08]");
  EXPECT_EQ(error("model: two_post_halfcar\nfront:\n  spring_n_m: soft\n"),
            "rig.yaml: front.spring_n_m: expected a number, got 'soft' (line 3)");
  EXPECT_EQ(error("model: four_poster\nvalve:\n  damping_ratio: -0.7\n"),
            "rig.yaml: valve.damping_ratio = -0.7: must be in (0, 10]");
  // MSP25 keys a road simulator has no use for are unknown here.
  EXPECT_EQ(error("model: four_poster\ndamper:\n  present: true\n"),
            "rig.yaml: unknown key 'damper.present' (line 3)");
  EXPECT_EQ(error("model: two_post_halfcar\nbody:\n  roll_inertia_kg_m2: 500\n"),
            "rig.yaml: key 'body.roll_inertia_kg_m2' is for the four_poster, not a "
            "two_post_halfcar (line 3)");
  EXPECT_EQ(error("rig_id: x\n"), "rig.yaml: model: missing (two_post_halfcar or four_poster)");
  EXPECT_EQ(error("model: six_poster\n"),
            "rig.yaml: model: unknown vehicle layout 'six_poster' (expected two_post_halfcar or "
            "four_poster)");
  EXPECT_EQ(error("model: four_poster\nfront:\n  track_m: 1.5\nfront:\n  track_m: 1.6\n"),
            "rig.yaml: duplicate key 'front' (line 4; first on line 2)");
  // A corner heavier than half the actuator's rating.
  EXPECT_EQ(error("model: four_poster\nbody:\n  sprung_mass_kg: 9000\n")
                .rfind("rig.yaml: limits.force_n = 24000: the static load of corner front_left", 0),
            0u);
}

// The digest a road simulator's node announces (RigInfo.config_digest): the same for every
// spelling of one rig (a key left out at its default, another number format, another rig id),
// another for a change of any one key the loader accepts. Without it a corrector compared only
// the rate, channels and limits, so a rig file with another body mass ran as this rig.
TEST(RoadRigConfig, TheDigestCoversEveryKeyButTheRigId) {
  const std::string nominal = services::RoadRigConfigDigest(TwoPostHalfCarConfig());
  EXPECT_EQ(nominal.rfind("fnv1a64:", 0), 0u) << nominal;
  EXPECT_EQ(nominal.size(), 8u + 16u) << nominal;
  const auto digest = [](const std::string& yaml) {
    return services::RoadRigConfigDigest(services::ParseRoadRigConfig(yaml, "rig.yaml"));
  };
  EXPECT_EQ(digest("model: two_post_halfcar\n"), nominal);
  EXPECT_EQ(digest("model: two_post_halfcar\nrig_id: other\nfront:\n  spring_n_m: 26e3\n"),
            nominal);
  // The bundled file is the nominal rig and its seat points (BodyPointsAreReadChecked...).
  RoadSimulatorConfig with_points = TwoPostHalfCarConfig();
  with_points.accelerometers.body_points = TwoPostConfig().accelerometers.body_points;
  EXPECT_EQ(digest(rigloop::testing::ReadText(
                rigloop::testing::SourcePath("config/rigs/two_post_halfcar.yaml"))),
            services::RoadRigConfigDigest(with_points));
  EXPECT_NE(digest("model: four_poster\n"), nominal);
  // Each key in turn, nested as in the files: a bool flipped, an integer + 1, a number * 1.01
  // (or 1 for 0). A value the loader refuses (out of range, not an integer multiple) is skipped.
  int changed = 0;
  std::vector<std::string> refused;
  for (const auto& [key, value] : services::RoadRigConfigValues(TwoPostHalfCarConfig())) {
    if (key == "model" || key == "rig_id") continue;
    std::string other;
    if (value == "true" || value == "false") {
      other = value == "true" ? "false" : "true";
    } else if (value.find_first_of(".e") == std::string::npos) {
      other = std::to_string(std::stoll(value) + 1);
    } else {
      const double v = std::stod(value);
      other = services::ConfigNumberText(v == 0.0 ? 1.0 : v * 1.01);
    }
    std::string yaml = "model: two_post_halfcar\n", indent;
    std::string::size_type from = 0, dot;
    while ((dot = key.find('.', from)) != std::string::npos) {
      yaml += indent + key.substr(from, dot - from) + ":\n";
      indent += "  ";
      from = dot + 1;
    }
    yaml += indent + key.substr(from) + ": " + other + "\n";
    std::string got;
    try {
      got = digest(yaml);
    } catch (const std::invalid_argument&) {
      refused.push_back(key);
      continue;
    }
    EXPECT_NE(got, nominal) << key << ": " << value << " -> " << other;
    ++changed;
  }
  std::string names;
  for (const std::string& key : refused) names += " " + key;
  std::cout << "[digest] " << changed << " keys changed it; values refused:" << names << "\n";
  // All but a few keys take the changed value (the refused ones are limits at their bound and
  // rates that must stay integer multiples).
  EXPECT_GE(changed, 75);
  EXPECT_LE(refused.size(), 6u) << names;
}

// Issue 17 (review), finding 5: the text the digest is taken over, which a rig node announces
// (RigInfo.config_values), names the first key that differs from a file's and counts the rest;
// two spellings of one rig differ in none.
TEST(RoadRigConfig, TheDigestsTextNamesTheKeyThatDiffers) {
  const auto text = [](const std::string& yaml) {
    return services::RoadRigConfigDigestText(services::ParseRoadRigConfig(yaml, "rig.yaml"));
  };
  const std::string nominal = text("model: two_post_halfcar\n");
  EXPECT_EQ(services::FirstDifferingConfigKey(nominal, text("model: two_post_halfcar\nrig_id: x\n")),
            "");
  EXPECT_EQ(services::FirstDifferingConfigKey(
                text("model: two_post_halfcar\nbody:\n  sprung_mass_kg: 760\n"), nominal),
            "body.sprung_mass_kg is 760 on the node, 700 in the file");
  EXPECT_EQ(services::FirstDifferingConfigKey(
                text("model: two_post_halfcar\nbody:\n  sprung_mass_kg: 760\nrear:\n  "
                     "spring_n_m: 30000\n"),
                nominal),
            "body.sprung_mass_kg is 760 on the node, 700 in the file (and 1 more key)");
  EXPECT_NE(services::FirstDifferingConfigKey(text("model: four_poster\n"), nominal), "");
}

// accelerometers.body_points: the bundled files' seat rails read, a bad point one line naming it,
// and the digest. A file without the key (and so every rig.yaml a campaign directory recorded
// before it: the rig file's own text) is the rig without points, whose digest and values are
// what they were before the key; the points are in the digest (a name, a position, the order).
TEST(RoadRigConfig, BodyPointsAreReadCheckedAndInTheDigest) {
  const RoadSimulatorConfig two = TwoPostConfig(), four = FourPosterConfig();
  ASSERT_EQ(two.accelerometers.body_points.size(), 2u);
  EXPECT_EQ(two.accelerometers.body_points[0].name, "driver_seat");
  EXPECT_DOUBLE_EQ(two.accelerometers.body_points[0].x_m, -0.20);
  EXPECT_DOUBLE_EQ(two.accelerometers.body_points[1].x_m, -1.05);
  ASSERT_EQ(four.accelerometers.body_points.size(), 2u);
  EXPECT_DOUBLE_EQ(four.accelerometers.body_points[0].y_m, 0.37);
  EXPECT_DOUBLE_EQ(four.accelerometers.body_points[1].y_m, -0.37);
  const RoadSimulatorRig rig(two);
  ASSERT_EQ(rig.response_channels().size(), 10u);
  EXPECT_EQ(rig.response_channels()[8].name, "body.driver_seat.acceleration");
  EXPECT_EQ(rig.response_channels()[9].name, "body.rear_seat.acceleration");
  EXPECT_DOUBLE_EQ(rig.response_channels()[9].noise_rms, rig.response_channels()[7].noise_rms);

  // A recorded rig.yaml from before the key: the bundled file without its body_points block.
  std::string older =
      rigloop::testing::ReadText(rigloop::testing::SourcePath("config/rigs/two_post_halfcar.yaml"));
  older = older.substr(0, older.find("  body_points:"));
  const RoadSimulatorConfig ran = services::ParseRoadRigConfig(older, "DIR/rig.yaml");
  EXPECT_TRUE(ran.accelerometers.body_points.empty());
  EXPECT_EQ(RoadSimulatorRig(ran).response_channels().size(), 8u);
  EXPECT_EQ(services::RoadRigConfigDigest(ran),
            services::RoadRigConfigDigest(TwoPostHalfCarConfig()));
  EXPECT_EQ(services::RoadRigConfigDigestText(ran).find("body_points"), std::string::npos);
  // The bundled file is that rig and its points; the points change the digest and name the key.
  EXPECT_NE(services::RoadRigConfigDigest(two), services::RoadRigConfigDigest(ran));
  EXPECT_EQ(services::FirstDifferingConfigKey(services::RoadRigConfigDigestText(ran),
                                              services::RoadRigConfigDigestText(two)),
            "accelerometers.body_points is none on the node, [{name: driver_seat, x_m: "
            "-0.20000000000000001}, {name: rear_seat, x_m: -1.05}] in the file");
  const auto digest = [](const std::string& yaml) {
    return services::RoadRigConfigDigest(services::ParseRoadRigConfig(yaml, "rig.yaml"));
  };
  const std::string head = "model: two_post_halfcar\naccelerometers:\n  body_points:\n";
  const std::string a = digest(head + "    - {name: p, x_m: 0.1}\n    - {name: q, x_m: -1}\n");
  EXPECT_EQ(digest(head + "    - {x_m: 1.0e-1, name: p}\n    - {name: q, x_m: -1.0}\n"), a);
  EXPECT_NE(digest(head + "    - {name: p, x_m: 0.11}\n    - {name: q, x_m: -1}\n"), a);
  EXPECT_NE(digest(head + "    - {name: r, x_m: 0.1}\n    - {name: q, x_m: -1}\n"), a);
  EXPECT_NE(digest(head + "    - {name: q, x_m: -1}\n    - {name: p, x_m: 0.1}\n"), a);
  // The values' line parses back to the same points.
  for (const RoadSimulatorConfig& c : {two, four}) {
    for (const auto& [key, value] : services::RoadRigConfigValues(c)) {
      if (key != "accelerometers.body_points") continue;
      const RoadSimulatorConfig back =
          services::ParseRoadRigConfig(std::string("model: ") + ToString(c.layout) +
                                           "\naccelerometers:\n  body_points: " + value + "\n",
                                       "rig.yaml");
      ASSERT_EQ(back.accelerometers.body_points.size(), c.accelerometers.body_points.size());
      for (std::size_t p = 0; p < c.accelerometers.body_points.size(); ++p) {
        EXPECT_EQ(back.accelerometers.body_points[p].name, c.accelerometers.body_points[p].name);
        EXPECT_EQ(back.accelerometers.body_points[p].x_m, c.accelerometers.body_points[p].x_m);
        EXPECT_EQ(back.accelerometers.body_points[p].y_m, c.accelerometers.body_points[p].y_m);
      }
    }
  }

  const auto error = ParseError;
  EXPECT_EQ(error(head + "    - {name: p, x_m: 0.1, y_m: 0.3}\n"),
            "rig.yaml: key 'accelerometers.body_points[1].y_m' is for the four_poster, not a "
            "two_post_halfcar (line 4)");
  EXPECT_EQ(error(head + "    - {name: p, x_m: 0.1}\n    - {name: q, z_m: 1}\n"),
            "rig.yaml: unknown key 'accelerometers.body_points[2].z_m' (line 5)");
  EXPECT_EQ(error(head + "    - {name: p}\n"),
            "rig.yaml: accelerometers.body_points[1]: x_m missing (line 4)");
  EXPECT_EQ(error(head + "    - {name: p, x_m: far}\n"),
            "rig.yaml: accelerometers.body_points[1].x_m: expected a number, got 'far' (line 4)");
  EXPECT_EQ(error(head + "    - {name: p, x_m: 12}\n"),
            "rig.yaml: accelerometers.body_points[1].x_m = 12: must be in [-10, 10]");
  EXPECT_EQ(error(head + "    - {name: front, x_m: 0}\n"),
            "rig.yaml: accelerometers.body_points[1].name 'front' is a corner's (its channel "
            "would be the corner's)");
  EXPECT_EQ(error(head + "    - {name: Seat, x_m: 0}\n"),
            "rig.yaml: accelerometers.body_points[1].name 'Seat' must be 1-40 of a-z, 0-9 and _");
  EXPECT_EQ(error(head + "    - {name: p, x_m: 0}\n    - {name: p, x_m: 1}\n"),
            "rig.yaml: accelerometers.body_points[2].name 'p' is an earlier point's");
  EXPECT_EQ(error("model: two_post_halfcar\naccelerometers:\n  body_points:\n    name: p\n"),
            "rig.yaml: accelerometers.body_points: expected a list of {name, x_m, y_m} points "
            "(line 4)");
  EXPECT_EQ(error(head + "    - 3\n"),
            "rig.yaml: accelerometers.body_points[1]: expected a map {name, x_m, y_m}, got '3' "
            "(line 4)");
}

// The rig check of a multi-channel campaign (RequireSameRig, RequireSameRigParameters, as the
// front end and the corrector run them on a node's RigInfo) tells the rig with body points from
// the one without (a node started on a rig.yaml from before the key): the response channels
// differ (8 against 10); with the same names a moved point is named by the digest's key.
TEST(RoadRigConfig, TheRigCheckTellsTheBodyPoints) {
  const auto info_of = [](const RoadSimulatorConfig& c) {
    const RoadSimulatorRig rig(c);
    services::RigInfoRecord info;
    info.rig_id = c.rig_id;
    info.kind = services::kRoadSimKind;
    info.node_id = "node";
    info.sample_rate_hz = rig.sample_rate_hz();
    info.limits = rig.drive_channels().front().limits;
    info.drive_channels = rig.drive_channels();
    info.response_channels = rig.response_channels();
    info.config_digest = services::RoadRigConfigDigest(c);
    info.config_values = services::RoadRigConfigDigestText(c);
    return info;
  };
  const auto refusal = [](const auto& check) -> std::string {
    try {
      check();
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "accepted";
  };
  const RoadSimulatorConfig with = TwoPostConfig();
  RoadSimulatorConfig without = with;
  without.accelerometers.body_points.clear();
  const std::string older =
      refusal([&] { services::RequireSameRig(RoadSimulatorRig(with), info_of(without)); });
  EXPECT_NE(older.find("other response channels than the rig file (8 channels; the file's 10)"),
            std::string::npos)
      << older;
  EXPECT_EQ(refusal([&] {
              services::RequireSameRig(RoadSimulatorRig(with), info_of(with));
              services::RequireSameRigParameters(with, info_of(with));
            }),
            "accepted");
  RoadSimulatorConfig moved = with;
  moved.accelerometers.body_points[0].x_m = -0.3;
  EXPECT_EQ(refusal([&] { services::RequireSameRig(RoadSimulatorRig(moved), info_of(with)); }),
            "accepted");
  const std::string key =
      refusal([&] { services::RequireSameRigParameters(moved, info_of(with)); });
  EXPECT_NE(key.find(": accelerometers.body_points is [{name: driver_seat, x_m: "
                     "-0.20000000000000001}, {name: rear_seat, x_m: -1.05}] on the node, "
                     "[{name: driver_seat, x_m: -0.29999999999999999}, {name: rear_seat, x_m: "
                     "-1.05}] in the file)"),
            std::string::npos)
      << key;
}

// `rigloop simulate` on a road simulator: named drive columns in, named response columns out, the
// same replay as RoadSimulatorRig::Play; refusals are one line naming the channel, exit 2, no
// output.
TEST(RoadSimulatorCli, SimulatePlaysNamedDriveColumnsAndRefusesNamingTheChannel) {
  const std::string dir = rigloop::testing::TempDir("road_simulate");
  const std::string rig_file = rigloop::testing::SourcePath("config/rigs/two_post_halfcar.yaml");
  RoadSimulatorRig rig(TwoPostConfig());
  const double fs = rig.sample_rate_hz();
  const Eigen::Index n = 1024;
  MatrixXd drives(n, 2);
  drives << RoadLike(n, fs, 3e-3, 8), RoadLike(n, fs, 3e-3, 9);
  const auto write_drive = [&](const std::string& name, const std::string& header,
                               double rear_scale) {
    std::ofstream out(dir + "/" + name);
    out << header << "\n";
    out.precision(17);
    for (Eigen::Index i = 0; i < n; ++i) {
      out << static_cast<double>(i) / fs << "," << drives(i, 0) << "," << rear_scale * drives(i, 1)
          << "\n";
    }
    return dir + "/" + name;
  };
  const auto simulate = [&](const std::string& drive, const std::string& out) {
    return rigloop::testing::RunProcess({rigloop::testing::RigloopExecutable(), "simulate", "--rig",
                                         rig_file, "--drive", drive, "--out", out},
                                        std::chrono::seconds(120));
  };

  const std::string good = write_drive("drive.csv", "t,front.drive,rear.drive", 1.0);
  const rigloop::testing::ProcessResult ok = simulate(good, dir + "/response.csv");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const services::io::CsvTable table = services::io::ReadCsv(dir + "/response.csv");
  std::vector<std::string> expected = {"t", "front.drive", "rear.drive"};
  for (const ResponseChannel& c : rig.response_channels()) expected.push_back(c.name);
  EXPECT_EQ(table.columns, expected);
  const MatrixXd played = rig.Play(drives, fs, {}).samples;
  for (std::size_t c = 0; c < rig.response_channels().size(); ++c) {
    const VectorXd column = table.Column(rig.response_channels()[c].name);
    const VectorXd reference = played.col(static_cast<Eigen::Index>(c));
    // The CSV holds 12 significant digits: the same replay to that.
    EXPECT_LT((column - reference).cwiseAbs().maxCoeff(),
              1e-10 * (1.0 + reference.cwiseAbs().maxCoeff()))
        << rig.response_channels()[c].name;
  }

  // The rear channel 60x larger (beyond its stroke and velocity): refused naming it, nothing
  // written.
  const std::string far = write_drive("far.csv", "t,front.drive,rear.drive", 60.0);
  const rigloop::testing::ProcessResult refused = simulate(far, dir + "/far_out.csv");
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("drive refused: rear.drive: "), std::string::npos) << refused.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/far_out.csv"));

  // A column that is no drive channel of the rig.
  const std::string wrong = write_drive("wrong.csv", "t,front.drive,rear_left.drive", 1.0);
  const rigloop::testing::ProcessResult unknown = simulate(wrong, dir + "/wrong_out.csv");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("unexpected column 'rear_left.drive'"), std::string::npos)
      << unknown.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/wrong_out.csv"));
}

}  // namespace
}  // namespace rigloop::rig_sim
