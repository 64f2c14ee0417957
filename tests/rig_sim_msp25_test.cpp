// The MSP25 rig simulator against the analytic figures of docs/rig_sim.md: Jacobian,
// rest state, valve statics and velocity saturation, oil-column frequency, bypass damping,
// harmonic distortion, determinism of the noise, limit handling, and the agreement of the fast
// (cascade) and the reference (monolithic, CVodeReInit every tick) formulations.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <numbers>
#include <vector>

#include "rig_sim/cvode_solver.hpp"
#include "rig_sim/msp25_dynamics.hpp"
#include "rig_sim/msp25_rig.hpp"

namespace rigloop::rig_sim {
namespace {

constexpr double kPi = std::numbers::pi;

Msp25Config NoSpecimen() {
  Msp25Config c;
  c.damper.present = false;
  return c;
}

// Amplitude of the component at f_hz of y sampled at fs (single-bin DFT; y spans whole periods).
double LineAmplitude(const Eigen::VectorXd& y, double f_hz, double fs) {
  std::complex<double> acc = 0.0;
  for (Eigen::Index k = 0; k < y.size(); ++k) {
    acc += y[k] * std::polar(1.0, -2.0 * kPi * f_hz * static_cast<double>(k) / fs);
  }
  return 2.0 * std::abs(acc) / static_cast<double>(y.size());
}

// A sine of amplitude a at f_hz, faded in over fade_s with a raised cosine, total duration_s.
Eigen::VectorXd FadedSine(double a, double f_hz, double fs, double fade_s, double duration_s) {
  const Eigen::Index n = static_cast<Eigen::Index>(std::lround(duration_s * fs));
  Eigen::VectorXd d(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / fs;
    // Faded in and out: a drive starts and ends at rest (core::CheckDrive).
    const double edge = std::min(t, static_cast<double>(n - 1 - k) / fs);
    const double w = edge < fade_s ? 0.5 * (1.0 - std::cos(kPi * edge / fade_s)) : 1.0;
    d[k] = a * w * std::sin(2.0 * kPi * f_hz * t);
  }
  return d;
}

// ---------------------------------------------------------------------------------------------
// The model equations.

TEST(Msp25Dynamics, AnalyticJacobianMatchesCentralDifferences) {
  for (bool bypass : {false, true}) {
    Msp25Config c;
    c.bypass.open = bypass;
    c.oil.air_fraction = bypass ? 0.01 : 0.0;  // exercise β(p) too
    Msp25Dynamics d(c);
    d.set_command(0.3);
    const Eigen::VectorXd rest = d.RestState();
    std::vector<Eigen::VectorXd> points;
    Eigen::VectorXd p = rest;
    p[kSpool] = 0.2;
    p[kSpoolVelocity] = 30.0;
    p[kPressureA] = 17e6;
    p[kPressureB] = 9e6;
    p[kPosition] = 0.03;
    p[kVelocity] = 0.4;
    p[kDamperForce] = 500.0;
    points.push_back(p);
    p[kVelocity] = -0.02;  // near the friction and damper-blend regularisations
    p[kSpool] = -0.002;    // inside the underlap
    points.push_back(p);
    p[kPosition] = 0.1262;  // in the upper end stop
    p[kVelocity] = 0.3;
    points.push_back(p);
    const Eigen::VectorXd scale = d.AbsoluteTolerances() / c.solver.relative_tolerance;
    for (const Eigen::VectorXd& y : points) {
      const int n = d.size();
      Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(n, n);
      ASSERT_TRUE(d.Jacobian(0.0, y.data(), jac.data()));
      for (int j = 0; j < n; ++j) {
        const double h = 1e-6 * std::max(std::abs(y[j]), scale[j]);
        Eigen::VectorXd yp = y, ym = y, fp(n), fm(n);
        yp[j] += h;
        ym[j] -= h;
        ASSERT_TRUE(d.Rhs(0.0, yp.data(), fp.data()));
        ASSERT_TRUE(d.Rhs(0.0, ym.data(), fm.data()));
        const Eigen::VectorXd fd = (fp - fm) / (2.0 * h);
        for (int i = 0; i < n; ++i) {
          const double tol = 1e-5 * std::abs(fd[i]) + 1e-7 * jac.row(i).cwiseAbs().maxCoeff();
          EXPECT_NEAR(jac(i, j), fd[i], tol) << "d f_" << i << " / d y_" << j << " bypass "
                                             << bypass;
        }
      }
    }
  }
}

TEST(Msp25Dynamics, RestStateIsAStaticEquilibrium) {
  for (bool specimen : {true, false}) {
    Msp25Config c;
    c.damper.present = specimen;
    Msp25Dynamics d(c);
    const Eigen::VectorXd y = d.RestState();
    d.set_command(y[kSpool]);
    Eigen::VectorXd f(d.size());
    ASSERT_TRUE(d.Rhs(0.0, y.data(), f.data()));
    // Static force balance A (p_A - p_B) = m g + F_gas(0) (the mechanics of msp25_dynamics.hpp).
    const double load = c.actuator.moving_mass_kg * c.gravity_m_s2 + d.GasForce(0.0);
    EXPECT_NEAR(PistonArea(c) * (y[kPressureA] - y[kPressureB]), load, 1e-6 * load);
    // Nothing moves: pressure rates below 1 Pa/s, acceleration below 1e-6 m/s^2.
    EXPECT_LT(std::abs(f[kPressureA]), 1.0);
    EXPECT_LT(std::abs(f[kPressureB]), 1.0);
    EXPECT_LT(std::abs(f[kVelocity]), 1e-6);
    EXPECT_LT(std::abs(f[kSpoolVelocity]), 1e-9);
  }
}

// Valve statics: the force and velocity checks of docs/rig_sim.md ("Checked against analytic
// figures").
TEST(Msp25Statics, ForceAndValveFlowFiguresMatchRigModel) {
  const Msp25Config c;
  const double area = PistonArea(c);
  const double kv = ValveFlowCoefficient(c);
  constexpr double kLPerMin = 1e3 * 60.0;
  EXPECT_NEAR(kv, 8.02e-7, 0.005 * 8.02e-7);
  EXPECT_NEAR(area, 8.88e-4, 0.002 * 8.88e-4);
  EXPECT_NEAR(area * c.supply.supply_pressure_pa, 24.9e3, 0.005 * 24.9e3);  // A P_s
  EXPECT_NEAR(area * 2.0 * kLPerMin, 106.6, 0.2);                          // 2 m/s needs
  const double ps = c.supply.supply_pressure_pa, pt = c.supply.return_pressure_pa;
  // Symmetric lands at load pressure p_L: each land drops (P_s - p_T - p_L) / 2.
  auto full_open_flow = [&](double p_load) {
    Msp25Dynamics d(c);
    const double pa = 0.5 * (ps + pt + p_load);
    return d.ValveFlowA(1.0, pa) / (1.0 + c.valve.underlap);  // the figures ignore x_u
  };
  EXPECT_NEAR(full_open_flow(0.0) * kLPerMin, 178.0, 0.01 * 178.0);
  EXPECT_NEAR(full_open_flow(0.0) / area, 3.35, 0.01 * 3.35);
  EXPECT_NEAR(full_open_flow(2.0 / 3.0 * ps) * kLPerMin, 101.0, 0.01 * 101.0);
  EXPECT_NEAR(full_open_flow(2.0 / 3.0 * ps) / area, 1.90, 0.01 * 1.90);
  // The load pressure at which the open valve still delivers exactly 2 m/s.
  double lo = 0.0, hi = ps - pt;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (full_open_flow(mid) / area > 2.0 ? lo : hi) = mid;
  }
  EXPECT_NEAR(lo, 17.7e6, 0.01 * 17.7e6);
  EXPECT_NEAR(lo * area, 15.7e3, 0.01 * 15.7e3);
}

// Open loop with the valve fully open: the piston runs at the velocity where the valve flow
// through both lands equals A v under the load of friction and gravity.
TEST(Msp25Statics, VelocitySaturationAtFullValveOpening) {
  Msp25Config c = NoSpecimen();
  Msp25Dynamics d(c);
  Eigen::VectorXd y = d.RestState();
  y[kPosition] = -0.12;
  d.set_command(1.0);
  CvodeOptions o;
  o.relative_tolerance = 1e-7;
  o.absolute_tolerance = d.AbsoluteTolerances() * (1e-7 / c.solver.relative_tolerance);
  CvodeSolver solver(d, o);
  solver.Restart(0.0, y);
  std::vector<double> v;
  for (int k = 1; k <= 600; ++k) {  // 60 ms at 10 kHz: 0.2 m of travel
    v.push_back(solver.AdvanceTo(k * 1e-4)[kVelocity]);
  }
  double mean = 0.0;
  for (int k = 400; k < 600; ++k) mean += v[k] / 200.0;  // the last 20 ms

  // Analytic: K_v (1 + x_u) sq(Δp_land) = A v with Δp_land = (P_s - p_T - p_L(v)) / 2,
  // p_L(v) = (F_fr(v) + m g) / A; solved by bisection on v.
  const double area = PistonArea(c);
  const double ps = c.supply.supply_pressure_pa, pt = c.supply.return_pressure_pa;
  auto excess_flow = [&](double vel) {
    const auto& f = c.friction;
    const double f_fr = (f.coulomb_n + (f.static_n - f.coulomb_n) *
                                           std::exp(-std::pow(vel / f.stribeck_velocity_m_s, 2))) *
                            std::tanh(vel / f.smoothing_velocity_m_s) +
                        f.viscous_n_s_m * vel;
    const double p_load = (f_fr + c.actuator.moving_mass_kg * c.gravity_m_s2) / area;
    return d.ValveFlowA(1.0, 0.5 * (ps + pt + p_load)) - area * vel;
  };
  double lo = 0.0, hi = 5.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (excess_flow(mid) > 0 ? lo : hi) = mid;
  }
  EXPECT_NEAR(mean, lo, 0.01 * lo) << "analytic " << lo << " m/s";
  // Below the no-load 3.35 m/s of docs/rig_sim.md by the friction and gravity load, above 3 m/s.
  EXPECT_LT(mean, 3.35 * (1.0 + c.valve.underlap));
  EXPECT_GT(mean, 3.0);
}

TEST(Msp25Statics, ClosedLoopHoldBalancesGravityAndGasSpring) {
  Msp25Rig rig{Msp25Config{}};
  const double fs = rig.sample_rate_hz();
  const int n = static_cast<int>(3.0 * fs);
  const int hold_end = static_cast<int>(2.0 * fs);
  Eigen::VectorXd drive(n);
  for (int k = 0; k < n; ++k) {  // raised-cosine move to 50 mm in 1 s, hold 1 s, back in 1 s
    const double t = k / fs;
    drive[k] = t < 1.0 ? 0.025 * (1.0 - std::cos(kPi * t))
                       : (k < hold_end ? 0.05 : 0.025 * (1.0 + std::cos(kPi * (t - 2.0))));
  }
  const Msp25Trace tr = rig.PlayTrace(drive, fs, {});
  const Msp25Dynamics d(rig.config());
  const Msp25Config& c = rig.config();
  double dp = 0.0, force = 0.0, x = 0.0;
  const int m = 512;  // average the hold's last 0.5 s: the noise in the loop dithers the friction
  for (int k = hold_end - m; k < hold_end; ++k) {
    dp += (tr.pressure_a_pa[k] - tr.pressure_b_pa[k]) / m;
    force += tr.response.force_n[k] / m;
    x += tr.position_m[k] / m;
  }
  // The integrator removes the static error with the time constant K_p / K_i = 0.32 s.
  EXPECT_NEAR(x, 0.05, 100e-6);
  const double gas = d.GasForce(x);
  const double load = c.actuator.moving_mass_kg * c.gravity_m_s2 + gas;
  EXPECT_NEAR(PistonArea(c) * dp, load, 0.02 * load);
  EXPECT_NEAR(force, gas, 1.0);  // load cell: F_h -> 0 at rest, F_gas(x) remains
  EXPECT_FALSE(tr.response.stroke_limit_hit);
  EXPECT_FALSE(tr.response.valve_saturated);
}

// ---------------------------------------------------------------------------------------------
// Oil column: the open-loop velocity ringing after the spool is set to a small constant opening
// (valve pre-positioned, piston at rest): the velocity settles to a steady 0.17 m/s through
// oscillations at the oil-column frequency. The piston moves down through x0 + 5 mm .. x0 - 5 mm
// and never reverses, so the Coulomb friction stays constant and does not distort the ringing.

struct Ringing {
  double frequency_hz;
  double second_to_first_peak;  // ratio of successive peaks of v - mean(v); 0: no second peak
};

Ringing RingOilColumn(const Msp25Config& c, double x0) {
  Msp25Dynamics d(c);
  Eigen::VectorXd y = d.RestState();
  const double opening = y[kSpool] - 0.05;
  y[kSpool] = opening;
  y[kPosition] = x0 + 0.005;
  d.set_command(opening);
  CvodeOptions o;
  o.relative_tolerance = 1e-8;
  o.absolute_tolerance = d.AbsoluteTolerances() * (1e-8 / c.solver.relative_tolerance);
  CvodeSolver solver(d, o);
  solver.Restart(0.0, y);
  const double dt = 1.0 / 40000.0;
  std::vector<double> v;
  for (int k = 1; k <= 2400; ++k) v.push_back(solver.AdvanceTo(k * dt)[kVelocity]);  // 60 ms
  const std::size_t skip = 200;  // the first 5 ms: the start of the motion
  double mean = 0.0;
  for (std::size_t k = v.size() / 2; k < v.size(); ++k) mean += v[k] / (v.size() - v.size() / 2);
  std::vector<double> crossings, peaks;
  for (std::size_t k = skip; k + 1 < v.size(); ++k) {
    const double a = v[k - 1] - mean, b = v[k] - mean, next = v[k + 1] - mean;
    if (a < 0 && b >= 0) crossings.push_back((k - 1 + a / (a - b)) * dt);
    if (b > a && b >= next && b > 0) peaks.push_back(b);
  }
  Ringing r{0.0, 0.0};
  if (crossings.size() >= 3) {
    const std::size_t last = std::min<std::size_t>(crossings.size() - 1, 6);
    r.frequency_hz = static_cast<double>(last) / (crossings[last] - crossings[0]);
  }
  if (peaks.size() >= 2) r.second_to_first_peak = peaks[1] / peaks[0];
  return r;
}

struct OilColumnCase {
  double mass_kg;
  double x0_m;
  double rig_model_hz;  // the figure quoted in docs/rig_sim.md
};

class OilColumn : public ::testing::TestWithParam<OilColumnCase> {};

TEST_P(OilColumn, ResonanceWithinFivePercentOfAnalytic) {
  const OilColumnCase p = GetParam();
  Msp25Config c = NoSpecimen();
  c.actuator.moving_mass_kg = p.mass_kg;
  const double analytic = OilColumnFrequencyHz(c, p.x0_m);
  EXPECT_NEAR(analytic, p.rig_model_hz, 0.01 * p.rig_model_hz);  // the formula vs the table
  const Ringing r = RingOilColumn(c, p.x0_m);
  EXPECT_NEAR(r.frequency_hz, analytic, 0.05 * analytic);
  RecordProperty("simulated_hz", std::to_string(r.frequency_hz));
  std::printf("oil column m = %g kg, x = %g m: simulated %.1f Hz, analytic %.1f Hz\n", p.mass_kg,
              p.x0_m, r.frequency_hz, analytic);
}

INSTANTIATE_TEST_SUITE_P(RigModelFigures, OilColumn,
                         ::testing::Values(OilColumnCase{12.0, 0.0, 153.0},
                                           OilColumnCase{20.0, 0.0, 118.0},
                                           OilColumnCase{40.0, 0.0, 84.0},
                                           OilColumnCase{12.0, 0.12, 196.0}));

TEST(OilColumnDamping, OpeningTheBypassDampsTheRinging) {
  Msp25Config closed = NoSpecimen();
  Msp25Config open = NoSpecimen();
  open.bypass.open = true;
  const Ringing rc = RingOilColumn(closed, 0.0);
  const Ringing ro = RingOilColumn(open, 0.0);
  std::printf("peak ratio: bypass closed %.3f, open %.3f\n", rc.second_to_first_peak,
              ro.second_to_first_peak);
  // Closed: ζ ≈ 0.05 at this velocity (the bypass orifice linearised) leaves exp(-2π 0.05) ≈ 0.73 from peak to
  // peak; open, the throttle adds ζ of 0.1-0.2 and leaves well under half of that.
  EXPECT_GT(rc.second_to_first_peak, 0.5);
  EXPECT_LT(ro.second_to_first_peak, 0.5 * rc.second_to_first_peak);
}

// ---------------------------------------------------------------------------------------------
// Closed-loop replays through the Plant interface.

struct Harmonics {
  double h2, h3, h5;
};

Harmonics SineHarmonics(const Msp25Config& c) {
  Msp25Rig rig(c);
  const double fs = rig.sample_rate_hz();
  const Eigen::VectorXd drive = FadedSine(0.020, 10.0, fs, 0.5, 2.0);
  const PlantResponse r = rig.Play(drive, fs, {});
  const Eigen::VectorXd y = r.displacement_m.tail(1024);  // the last second: 10 periods
  const double h1 = LineAmplitude(y, 10.0, fs);
  EXPECT_NEAR(h1, 0.020, 0.2 * 0.020);  // the loop tracks the fundamental
  return {LineAmplitude(y, 20.0, fs) / h1, LineAmplitude(y, 30.0, fs) / h1,
          LineAmplitude(y, 50.0, fs) / h1};
}

TEST(Msp25Harmonics, TenHertzSineShowsSmallSecondAndThirdHarmonics) {
  const Harmonics closed = SineHarmonics(Msp25Config{});
  Msp25Config open_config;
  open_config.bypass.open = true;
  const Harmonics open = SineHarmonics(open_config);
  std::printf("10 Hz +/-20 mm, %% of fundamental: bypass closed H2 %.3f H3 %.3f H5 %.3f; "
              "open H2 %.3f H3 %.3f H5 %.3f\n",
              100 * closed.h2, 100 * closed.h3, 100 * closed.h5, 100 * open.h2, 100 * open.h3,
              100 * open.h5);
  // Not zero (the noise floor of one DFT bin is ~1e-3 %), and not above 2 %.
  for (const Harmonics& h : {closed, open}) {
    EXPECT_GT(h.h2, 2e-4);
    EXPECT_GT(h.h3, 2e-4);
    EXPECT_LT(h.h2, 0.02);
    EXPECT_LT(h.h3, 0.02);
  }
}

Eigen::VectorXd Multisine(double fs, double duration_s) {
  const Eigen::Index n = static_cast<Eigen::Index>(duration_s * fs);
  Eigen::VectorXd d(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / fs;
    const double fade = std::min({1.0, t / 0.1, static_cast<double>(n - 1 - k) / fs / 0.1});
    d[k] = fade * (0.004 * std::sin(2 * kPi * 3.0 * t) + 0.002 * std::sin(2 * kPi * 17.0 * t + 1.0) +
                   0.0005 * std::sin(2 * kPi * 41.0 * t + 2.0));
  }
  return d;
}

TEST(Msp25Determinism, SameStreamIsBitIdenticalAndAnotherStreamGivesFreshNoise) {
  Msp25Rig rig{Msp25Config{}};
  const double fs = rig.sample_rate_hz();
  const Eigen::VectorXd drive = Multisine(fs, 0.5);
  const PlantResponse a = rig.Play(drive, fs, {7});
  const PlantResponse b = rig.Play(drive, fs, {7});
  const PlantResponse other = rig.Play(drive, fs, {8});
  const auto bytes = sizeof(double) * static_cast<std::size_t>(drive.size());
  // Bit-identical is the requirement here (idempotent re-sends), hence memcmp, not a tolerance.
  EXPECT_EQ(std::memcmp(a.displacement_m.data(), b.displacement_m.data(), bytes), 0);
  EXPECT_EQ(std::memcmp(a.force_n.data(), b.force_n.data(), bytes), 0);
  const double rms_x = std::sqrt((a.displacement_m - other.displacement_m).squaredNorm() /
                                 static_cast<double>(drive.size()));
  const double rms_f = std::sqrt((a.force_n - other.force_n).squaredNorm() /
                                 static_cast<double>(drive.size()));
  // Two independent realisations of σ = 2 µm plus a 3.8 µm LSB differ by about
  // sqrt(2 (σ² + q²/12)) ≈ 3.3 µm rms; the force (σ = 2 N, q = 0.76 N) by about 2.9 N.
  EXPECT_GT(rms_x, 1.5e-6);
  EXPECT_LT(rms_x, 8e-6);
  EXPECT_GT(rms_f, 1.5);
  EXPECT_LT(rms_f, 6.0);
  // Another config seed is another realisation too.
  Msp25Config reseeded;
  reseeded.seed = 2;
  Msp25Rig rig2(reseeded);
  const PlantResponse c = rig2.Play(drive, fs, {7});
  EXPECT_GT((a.displacement_m - c.displacement_m).cwiseAbs().maxCoeff(), 1e-6);
}

// The noise floor's numerator (docs/correction.md, "Noise floor"): what the rig announces,
// sqrt(sigma^2 + q^2 / 12) = 2.28 um for the nominal LVDT, is what its measurement adds: two
// realisations of one replay differ by sqrt(2) times it (seeded; 10 % covers the estimate's
// spread and the quantiser's correlation with the signal).
TEST(Msp25Noise, TheAnnouncedMeasurementNoiseIsTheMeasuredOne) {
  Msp25Rig rig{Msp25Config{}};
  const double q = 2.0 * 0.125 / 65536.0;
  EXPECT_NEAR(rig.measurement_noise_rms_m(), std::sqrt(2e-6 * 2e-6 + q * q / 12.0), 1e-15);
  EXPECT_NEAR(rig.measurement_noise_rms_m(), 2.28e-6, 0.01e-6);
  const double fs = rig.sample_rate_hz();
  const Eigen::VectorXd drive = Multisine(fs, 0.5);
  const PlantResponse a = rig.Play(drive, fs, {11});
  const PlantResponse b = rig.Play(drive, fs, {12});
  const double rms = std::sqrt((a.displacement_m - b.displacement_m).squaredNorm() /
                               (2.0 * static_cast<double>(drive.size())));
  EXPECT_NEAR(rms, rig.measurement_noise_rms_m(), 0.1 * rig.measurement_noise_rms_m());
}

TEST(Msp25Limits, DrivesBeyondLimitsOrMalformedAreRejectedBeforePlaying) {
  Msp25Rig rig{Msp25Config{}};
  const double fs = rig.sample_rate_hz();
  Eigen::VectorXd ok = Eigen::VectorXd::Zero(64);
  Eigen::VectorXd beyond_stroke = Eigen::VectorXd::LinSpaced(2048, 0.0, 0.13);
  Eigen::VectorXd too_fast = FadedSine(0.05, 10.0, fs, 0.0, 0.2);  // 3.1 m/s peak
  Eigen::VectorXd with_nan = ok;
  with_nan[10] = std::nan("");
  EXPECT_THROW(rig.Play(beyond_stroke, fs, {}), std::invalid_argument);
  EXPECT_THROW(rig.Play(too_fast, fs, {}), std::invalid_argument);
  EXPECT_THROW(rig.Play(with_nan, fs, {}), std::invalid_argument);
  EXPECT_THROW(rig.Play(Eigen::VectorXd(), fs, {}), std::invalid_argument);
  EXPECT_THROW(rig.Play(ok, 500.0, {}), std::invalid_argument);
  try {
    rig.Play(beyond_stroke, fs, {});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stroke"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(rig.Play(ok, fs, {}));
}

TEST(Msp25Limits, EndStopPushesThePistonBack) {
  // 1 mm into the stop the stop adds k_es * 1 mm = 20 kN against the motion; the gas spring
  // over the 2 mm between the two positions changes by well under 1 % of that.
  const Msp25Config c;
  Msp25Dynamics d(c);
  Eigen::VectorXd y = d.RestState(), ydot(y.size());
  const double half = 0.5 * c.actuator.stroke_m;
  y[kPosition] = half - 1e-3;
  ASSERT_TRUE(d.Rhs(0.0, y.data(), ydot.data()));
  const double a_free = ydot[kVelocity];
  y[kPosition] = half + 1e-3;
  ASSERT_TRUE(d.Rhs(0.0, y.data(), ydot.data()));
  const double expected = -c.end_stops.stiffness_n_m * 1e-3 / c.actuator.moving_mass_kg;
  EXPECT_NEAR(ydot[kVelocity] - a_free, expected, 0.01 * std::abs(expected));
}

TEST(Msp25Limits, LimitsBeyondTheGeometryAreInvalid) {
  Msp25Config short_stroke;
  short_stroke.actuator.stroke_m = 0.2;  // end stops at +/-100 mm, the limit still 120 mm
  std::string error;
  EXPECT_FALSE(short_stroke.Validate(&error));
  EXPECT_NE(error.find("limits.stroke_m = 0.12: must not exceed half of actuator.stroke_m minus "
                       "end_stops.margin_m = 0.095"),
            std::string::npos)
      << error;
  Msp25Config weak;
  weak.limits.force_n = 25e3;  // A (P_s - p_T) = 24.4 kN
  EXPECT_FALSE(weak.Validate(&error));
  EXPECT_EQ(error.rfind("limits.force_n = 25000", 0), 0u) << error;
  Msp25Config fast;
  fast.limits.velocity_m_s = 3.5;  // the open valve moves the free piston at 3.35 m/s
  EXPECT_FALSE(fast.Validate(&error));
  EXPECT_EQ(error.rfind("limits.velocity_m_s = 3.5", 0), 0u) << error;
}

TEST(Msp25Limits, MotionGuardRefusesADriveThatWouldOvershootTheLimits) {
  // A ramp at 1.95 m/s from rest, held at 30 mm and back: the drive is within every limit, but
  // its velocity steps ask for infinite acceleration and the closed loop overshoots 2 m/s.
  Msp25Rig rig{Msp25Config{}};
  const double fs = rig.sample_rate_hz();
  Eigen::VectorXd drive(1024);
  double x = 0.0;
  for (Eigen::Index k = 0; k < drive.size(); ++k) {
    const double target = k < 700 ? 0.03 : 0.0;
    x += std::clamp(target - x, -1.95 / fs, 1.95 / fs);
    drive[k] = x;
  }
  try {
    rig.PlayTrace(drive, fs, {});
    FAIL() << "the overshooting drive was released";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the rig's velocity would reach"), std::string::npos)
        << e.what();
  }
  // The same excursion with smooth velocity stays within the limits and is played.
  for (Eigen::Index k = 0; k < drive.size(); ++k) {
    drive[k] = 0.015 * (1.0 - std::cos(2.0 * kPi * static_cast<double>(k) / 1023.0));
  }
  const Msp25Trace played = rig.PlayTrace(drive, fs, {});
  EXPECT_LE(played.peak_velocity_m_s, 2.0);
  EXPECT_FALSE(played.response.stroke_limit_hit);
}

TEST(Msp25Limits, ValveSaturationIsReported) {
  const double fs = Msp25Config{}.rates.output_hz;
  // A valve of a third of the rating moves the free piston at 1.12 m/s at most, and less against
  // the damper: it cannot deliver the 1.07 m/s of a 10 Hz ±17 mm sine. Its feed-forward is
  // retuned for it (G_ff = ω_hp / K_qv, K_qv a third), so the command saturates. The velocity
  // limit must come down with the valve (Msp25Config::Validate).
  Msp25Config small_valve;
  small_valve.valve.rated_flow_m3_s = 0.5e-3;
  small_valve.controller.feedforward_gain_per_m *= 3.0;
  small_valve.limits.velocity_m_s = 1.1;
  Msp25Rig rig2(small_valve);
  const Eigen::VectorXd sine = FadedSine(0.017, 10.0, fs, 0.2, 0.6);
  EXPECT_TRUE(rig2.Play(sine, fs, {}).valve_saturated);
  const PlantResponse nominal = Msp25Rig{Msp25Config{}}.Play(sine, fs, {});
  EXPECT_FALSE(nominal.valve_saturated);
  EXPECT_FALSE(nominal.stroke_limit_hit);
}

TEST(Msp25Formulations, CascadeAgreesWithTheMonolithicReInitReference) {
  Msp25Config fast;
  Msp25Config reference;
  reference.solver.formulation = SolverFormulation::kMonolithic;
  reference.solver.relative_tolerance = 1e-6;
  const double fs = fast.rates.output_hz;
  const Eigen::VectorXd drive = FadedSine(0.01, 10.0, fs, 0.1, 0.4);
  const Msp25Trace a = Msp25Rig(fast).PlayTrace(drive, fs, {3});
  const Msp25Trace b = Msp25Rig(reference).PlayTrace(drive, fs, {3});
  const double max_dx = (a.position_m - b.position_m).cwiseAbs().maxCoeff();
  const double max_dp = (a.pressure_a_pa - b.pressure_a_pa).cwiseAbs().maxCoeff();
  std::printf("cascade (rtol %g) vs monolithic (rtol %g): max |dx| %.3g m, max |dp_A| %.3g Pa; "
              "steps %ld vs %ld, restarts %ld vs %ld\n",
              fast.solver.relative_tolerance, reference.solver.relative_tolerance, max_dx, max_dp,
              a.solver.steps, b.solver.steps, a.solver.restarts, b.solver.restarts);
  // Integration differences stay below half the 2 µm transducer noise (1e-4 of the amplitude)
  // and 0.1 % of the pressure.
  EXPECT_LT(max_dx, 1e-6);
  EXPECT_LT(max_dp, 2e4);
  EXPECT_LT(a.solver.restarts, 2);  // the cascade never restarts CVODE
}

}  // namespace
}  // namespace rigloop::rig_sim
