// The multi-axis road simulators' linear modes measured on the simulated rig (heave, pitch, roll,
// wheel hop; docs/rig_sim.md "Multi-axis rigs") against LinearVehicleModes computed from the YAML
// parameters. Five replays of 59 s, about 15 s of CPU: not labelled unit (the fast checks are
// in rig_sim_multi_axis_test.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <iostream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_config.hpp"
#include "rig_sim/road_simulator_dynamics.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/config/road_rig_config.hpp"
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

// A periodic multisine with lines k / period_s on [f_lo, f_hi] (seeded random phases, equal
// amplitudes, rms `rms`), played for lead_s + period_s + 2 s with 2 s raised-cosine fades, so that
// the window [lead_s, lead_s + period_s) holds exactly one period after the transients.
struct Multisine {
  double period_s = 32.0, lead_s = 25.0;
  VectorXd signal;
};
Multisine MakeMultisine(double fs, double f_lo, double f_hi, double rms, unsigned seed) {
  Multisine m;
  const Eigen::Index n = static_cast<Eigen::Index>(std::lround((m.lead_s + m.period_s + 2.0) * fs));
  m.signal = VectorXd::Zero(n);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  const int k_lo = static_cast<int>(std::ceil(f_lo * m.period_s));
  const int k_hi = static_cast<int>(std::floor(f_hi * m.period_s));
  const double amplitude = rms * std::sqrt(2.0 / (k_hi - k_lo + 1));
  for (int k = k_lo; k <= k_hi; ++k) {
    const double w = 2.0 * std::numbers::pi * k / m.period_s, p = phase(rng);
    for (Eigen::Index i = 0; i < n; ++i) m.signal[i] += amplitude * std::sin(w * i / fs + p);
  }
  m.signal = Faded(m.signal, static_cast<Eigen::Index>(2.0 * fs));
  return m;
}

// The DFT of x over the analysis window at line k (frequency k / period_s).
std::complex<double> Line(const Multisine& m, const VectorXd& x, double fs, int k) {
  const Eigen::Index i0 = static_cast<Eigen::Index>(std::lround(m.lead_s * fs));
  const Eigen::Index n = static_cast<Eigen::Index>(std::lround(m.period_s * fs));
  std::complex<double> sum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    sum += x[i0 + i] * std::polar(1.0, -2.0 * std::numbers::pi * k * static_cast<double>(i) / n);
  }
  return sum;
}

// The frequency of the largest |out/in| on the multisine's lines in [f_lo, f_hi], refined by a
// parabola through the peak line and its neighbours (in log magnitude).
double PeakFrequencyHz(const Multisine& m, const VectorXd& in, const VectorXd& out, double fs,
                       double f_lo, double f_hi) {
  const int k_lo = static_cast<int>(std::ceil(f_lo * m.period_s));
  const int k_hi = static_cast<int>(std::floor(f_hi * m.period_s));
  std::vector<double> mag;
  for (int k = k_lo - 1; k <= k_hi + 1; ++k) {
    mag.push_back(std::log(std::abs(Line(m, out, fs, k) / Line(m, in, fs, k))));
  }
  std::size_t best = 1;
  for (std::size_t j = 1; j + 1 < mag.size(); ++j) {
    if (mag[j] > mag[best]) best = j;
  }
  const double a = mag[best - 1], b = mag[best], c = mag[best + 1];
  const double offset = 0.5 * (a - c) / (a - 2.0 * b + c);
  return (k_lo - 1 + static_cast<double>(best) + offset) / m.period_s;
}

double ModeHz(const RoadSimulatorConfig& c, const std::string& name) {
  for (const VehicleMode& mode : LinearVehicleModes(c)) {
    if (mode.name == name) return mode.frequency_hz;
  }
  ADD_FAILURE() << "no mode " << name;
  return 0.0;
}

// The dampers at a tenth of their coefficients, so that the resonances are sharp peaks (body ζ
// about 0.035): the undamped modes of LinearVehicleModes do not depend on the damping, but the
// peaks of the measured transmissibilities move up with it (the damper transmits a force that
// grows with frequency): at a quarter of the coefficients (ζ about 0.09) they sat 2.5-4.3 % above
// the undamped modes, at a tenth within 0.5 %.
RoadSimulatorConfig LightlyDamped(RoadSimulatorConfig c) {
  for (RoadSimulatorConfig::Axle* axle : {&c.front, &c.rear}) {
    axle->damper.rebound_low_n_s_m *= 0.1;
    axle->damper.rebound_high_n_s_m *= 0.1;
    axle->damper.compression_low_n_s_m *= 0.1;
    axle->damper.compression_high_n_s_m *= 0.1;
  }
  return c;
}

// The modes measured on the rig: the multisine (0.4-25 Hz, 1 mm rms) on the pads in a pattern
// (+1 / -1 per corner), the FRF from the measured pad displacement to the body's coordinate
// acceleration (from the body channels) or a wheel's acceleration, its peak against the
// analytic mode. Tolerance 2 %: the peak is found to about 1 % (line spacing 1/32 Hz, parabolic
// refinement), the residual damping moves it by under 0.5 % (measured). The 25 s lead lets the
// start's transient decay (body time constant 1/(ζ ω) about 4 s) before the analysed period.
class RoadSimulatorModes : public ::testing::Test {
 protected:
  static constexpr double kTolerance = 0.02;
  struct Replay {
    Multisine m;
    MatrixXd samples;
  };
  Replay Play(RoadSimulatorRig& rig, const std::vector<double>& pattern) {
    Replay r;
    r.m = MakeMultisine(rig.sample_rate_hz(), 0.4, 25.0, 1e-3, 11);
    MatrixXd drives(r.m.signal.size(), static_cast<Eigen::Index>(pattern.size()));
    for (std::size_t c = 0; c < pattern.size(); ++c) {
      drives.col(static_cast<Eigen::Index>(c)) = pattern[c] * r.m.signal;
    }
    r.samples = rig.Play(drives, rig.sample_rate_hz(), {}).samples;
    return r;
  }
};

TEST_F(RoadSimulatorModes, TwoPostHeavePitchAndWheelHopAreTheAnalyticModes) {
  const RoadSimulatorConfig config = LightlyDamped(TwoPostConfig());
  RoadSimulatorRig rig(config);
  const double fs = rig.sample_rate_hz(), a = config.body.cg_to_front_axle_m,
               b = config.body.cg_to_rear_axle_m;
  const Eigen::Index front = ResponseChannelIndex(rig, "front.displacement");
  const Eigen::Index body_front = ResponseChannelIndex(rig, "body.front.acceleration");
  const Eigen::Index body_rear = ResponseChannelIndex(rig, "body.rear.acceleration");

  const Replay heave = Play(rig, {1.0, 1.0});
  // The CG's vertical acceleration from the two body points.
  const VectorXd z_cg =
      (b * heave.samples.col(body_front) + a * heave.samples.col(body_rear)) / (a + b);
  const double f_heave = PeakFrequencyHz(heave.m, heave.samples.col(front), z_cg, fs, 0.6, 3.0);
  EXPECT_NEAR(f_heave, ModeHz(config, "heave"), kTolerance * ModeHz(config, "heave"));
  const double f_hop = PeakFrequencyHz(
      heave.m, heave.samples.col(front),
      heave.samples.col(ResponseChannelIndex(rig, "wheel.front.acceleration")), fs, 6.0, 25.0);
  EXPECT_NEAR(f_hop, ModeHz(config, "wheel_hop.front"),
              kTolerance * ModeHz(config, "wheel_hop.front"));

  const Replay pitch = Play(rig, {1.0, -1.0});
  const VectorXd theta = (pitch.samples.col(body_front) - pitch.samples.col(body_rear)) / (a + b);
  const double f_pitch = PeakFrequencyHz(pitch.m, pitch.samples.col(front), theta, fs, 0.6, 3.0);
  EXPECT_NEAR(f_pitch, ModeHz(config, "pitch"), kTolerance * ModeHz(config, "pitch"));
  std::cout << "two-post: heave " << f_heave << " Hz (analytic " << ModeHz(config, "heave")
            << "), pitch " << f_pitch << " (" << ModeHz(config, "pitch") << "), front hop " << f_hop
            << " (" << ModeHz(config, "wheel_hop.front") << ")\n";
}

TEST_F(RoadSimulatorModes, FourPosterHeavePitchAndRollAreTheAnalyticModes) {
  const RoadSimulatorConfig config = LightlyDamped(FourPosterConfig());
  RoadSimulatorRig rig(config);
  const double fs = rig.sample_rate_hz(), a = config.body.cg_to_front_axle_m,
               b = config.body.cg_to_rear_axle_m;
  const Eigen::Index fl = ResponseChannelIndex(rig, "front_left.displacement");
  const auto body = [&](const MatrixXd& s, const char* corner) -> VectorXd {
    return s.col(ResponseChannelIndex(rig, std::string("body.") + corner + ".acceleration"));
  };
  const auto front_mean = [&](const MatrixXd& s) -> VectorXd {
    return 0.5 * (body(s, "front_left") + body(s, "front_right"));
  };
  const auto rear_mean = [&](const MatrixXd& s) -> VectorXd {
    return 0.5 * (body(s, "rear_left") + body(s, "rear_right"));
  };
  // Corners in drive order: front_left, front_right, rear_left, rear_right.
  const Replay heave = Play(rig, {1.0, 1.0, 1.0, 1.0});
  const VectorXd z_cg = (b * front_mean(heave.samples) + a * rear_mean(heave.samples)) / (a + b);
  const double f_heave = PeakFrequencyHz(heave.m, heave.samples.col(fl), z_cg, fs, 0.6, 3.0);
  EXPECT_NEAR(f_heave, ModeHz(config, "heave"), kTolerance * ModeHz(config, "heave"));

  const Replay pitch = Play(rig, {1.0, 1.0, -1.0, -1.0});
  const VectorXd theta = (front_mean(pitch.samples) - rear_mean(pitch.samples)) / (a + b);
  const double f_pitch = PeakFrequencyHz(pitch.m, pitch.samples.col(fl), theta, fs, 0.6, 3.0);
  EXPECT_NEAR(f_pitch, ModeHz(config, "pitch"), kTolerance * ModeHz(config, "pitch"));

  const Replay roll = Play(rig, {1.0, -1.0, 1.0, -1.0});
  const VectorXd phi =
      (body(roll.samples, "front_left") - body(roll.samples, "front_right")) / config.front.track_m;
  const double f_roll = PeakFrequencyHz(roll.m, roll.samples.col(fl), phi, fs, 0.6, 4.0);
  EXPECT_NEAR(f_roll, ModeHz(config, "roll"), kTolerance * ModeHz(config, "roll"));
  std::cout << "four-poster: heave " << f_heave << " Hz (analytic " << ModeHz(config, "heave")
            << "), pitch " << f_pitch << " (" << ModeHz(config, "pitch") << "), roll " << f_roll
            << " (" << ModeHz(config, "roll") << ")\n";
}

}  // namespace
}  // namespace rigloop::rig_sim
