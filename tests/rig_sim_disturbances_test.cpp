// The MSP25 simulator's disturbances (docs/rig_sim.md, "Disturbances"): each one switched off
// leaves the replay bit for bit as it was; switched on it shows where its physics puts it (the
// pump ripple in the chamber pressures through the valve's flow law, the mains pickup on the
// measured channels, the drift in the rest pressures, the frame as a mode of the linearised
// model) with the amplitude that physics predicts; and its phase follows the replay's noise
// stream, not the drive.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <numbers>
#include <vector>

#include "rig_sim/msp25_dynamics.hpp"
#include "rig_sim/msp25_rig.hpp"

namespace rigloop::rig_sim {
namespace {

// The complex amplitude of the component at f_hz in y[from, from + n) sampled at fs, phase
// referred to t = 0 of the record (single-bin DFT; the window spans whole periods).
std::complex<double> Line(const Eigen::VectorXd& y, Eigen::Index from, Eigen::Index n, double f_hz,
                          double fs) {
  std::complex<double> acc = 0.0;
  const double mean = y.segment(from, n).mean();
  for (Eigen::Index k = from; k < from + n; ++k) {
    acc += (y[k] - mean) *
           std::polar(1.0, -2.0 * std::numbers::pi * f_hz * static_cast<double>(k) / fs);
  }
  return 2.0 * acc / static_cast<double>(n);
}

// The phase difference a - b wrapped into (-π, π].
double PhaseDifference(double a, double b) { return std::remainder(a - b, 2.0 * std::numbers::pi); }

Msp25Config WithRipple() {
  Msp25Config c;
  c.disturbances.supply_ripple.enabled = true;
  return c;
}

Msp25Config WithAll(bool specimen = true) {
  Msp25Config c;
  c.damper.present = specimen;
  c.disturbances.supply_ripple.enabled = true;
  c.disturbances.supply_drift.enabled = true;
  c.disturbances.mains_pickup.enabled = true;
  c.disturbances.frame.enabled = true;
  return c;
}

// A 5 Hz ±10 mm sine, faded in and out over 0.5 s (a drive starts and ends at rest).
Eigen::VectorXd MovingDrive(double fs, double duration_s = 3.0) {
  const Eigen::Index n = static_cast<Eigen::Index>(duration_s * fs);
  Eigen::VectorXd d(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / fs;
    const double edge = std::min(t, static_cast<double>(n - 1 - k) / fs);
    const double w = edge < 0.5 ? 0.5 * (1.0 - std::cos(std::numbers::pi * edge / 0.5)) : 1.0;
    d[k] = 0.01 * w * std::sin(2.0 * std::numbers::pi * 5.0 * t);
  }
  return d;
}

bool BitIdentical(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

TEST(Msp25Disturbances, SwitchedOffTheyLeaveEveryReplayBitForBit) {
  const Msp25Config nominal;
  Msp25Config off = WithAll();
  off.disturbances.supply_ripple.enabled = false;
  off.disturbances.supply_drift.enabled = false;
  off.disturbances.mains_pickup.enabled = false;
  off.disturbances.frame.enabled = false;
  off.disturbances.supply_ripple.fundamental_pa = 4e5;  // parameters of a switched-off block
  off.disturbances.mains_pickup.displacement_m = 1e-5;  // do not matter
  for (SolverFormulation formulation :
       {SolverFormulation::kCascade, SolverFormulation::kMonolithic}) {
    Msp25Config a = nominal, b = off;
    a.solver.formulation = b.solver.formulation = formulation;
    Msp25Rig rig_a(a), rig_b(b);
    const double fs = rig_a.sample_rate_hz();
    const Eigen::VectorXd drive =
        MovingDrive(fs, formulation == SolverFormulation::kCascade ? 3.0 : 1.0);
    const Msp25Trace ta = rig_a.PlayTrace(drive, fs, {11});
    const Msp25Trace tb = rig_b.PlayTrace(drive, fs, {11});
    EXPECT_TRUE(BitIdentical(ta.response.displacement_m, tb.response.displacement_m));
    EXPECT_TRUE(BitIdentical(ta.response.force_n, tb.response.force_n));
    EXPECT_TRUE(BitIdentical(ta.pressure_a_pa, tb.pressure_a_pa));
    EXPECT_EQ(rig_b.rest_state().size(), kMsp25StateCount);
  }
  // Each disturbance on its own changes the replay.
  const double fs = nominal.rates.output_hz;
  const Eigen::VectorXd drive = MovingDrive(fs);
  const Msp25Trace base = Msp25Rig(nominal).PlayTrace(drive, fs, {11});
  for (int which = 0; which < 4; ++which) {
    Msp25Config c;
    c.disturbances.supply_ripple.enabled = which == 0;
    c.disturbances.supply_drift.enabled = which == 1;
    c.disturbances.mains_pickup.enabled = which == 2;
    c.disturbances.frame.enabled = which == 3;
    const Msp25Trace t = Msp25Rig(c).PlayTrace(drive, fs, {11});
    const double dp = (t.pressure_a_pa - base.pressure_a_pa).cwiseAbs().maxCoeff();
    const double df = (t.response.force_n - base.response.force_n).cwiseAbs().maxCoeff();
    const double dx =
        (t.response.displacement_m - base.response.displacement_m).cwiseAbs().maxCoeff();
    EXPECT_TRUE(dp > 1.0 || df > 0.5 || dx > 1e-6) << "disturbance " << which << " changed nothing";
  }
}

// At rest the spool sits in its underlap: each chamber is a capacitance V/β fed from the supply
// through the land conductance G_s = K_v (x_u ± x_v) / (2 sqrt(P_s - p)) and drained to return
// through G_r = K_v (x_u ∓ x_v) / (2 sqrt(p - p_T)) (the slopes of the square-root law). A supply
// ripple a_1 at ω_p reaches chamber A as a_1 |G_s / (G_s + G_r + j ω_p V_A / β)|.
TEST(Msp25Disturbances, SupplyRippleReachesTheChambersThroughTheValveFlowLaw) {
  const Msp25Config c = WithRipple();
  Msp25Rig rig(c);
  const double fs = rig.sample_rate_hz();
  const double fp = PumpingFrequencyHz(c);
  EXPECT_NEAR(fp, 217.5, 1e-12);                                   // 9 pistons at 1450 rpm
  const Eigen::VectorXd rest_drive = Eigen::VectorXd::Zero(4096);  // 4 s at rest
  const Msp25Trace t = rig.PlayTrace(rest_drive, fs, {3});
  // The chamber's time constant C / (G_s + G_r) is about 0.13 s: score the last 2 s
  // (435 whole periods of f_p).
  const std::complex<double> line = Line(t.pressure_a_pa, 2048, 2048, fp, fs);

  const Eigen::VectorXd& rest = rig.rest_state();
  const double kv = ValveFlowCoefficient(c), xu = c.valve.underlap, xv = rest[kSpool];
  const double pa = rest[kPressureA];
  const double gs = kv * (xu + xv) / (2.0 * std::sqrt(c.supply.supply_pressure_pa - pa));
  const double gr = kv * (xu - xv) / (2.0 * std::sqrt(pa - c.supply.return_pressure_pa));
  const double cap = ChamberVolume(c, 0.0, true) / c.oil.bulk_modulus_pa;
  const double expected =
      c.disturbances.supply_ripple.fundamental_pa *
      std::abs(gs / std::complex<double>(gs + gr, 2.0 * std::numbers::pi * fp * cap));
  // The linearisation neglects the piston's motion and the cross-piston leakage: 10 %.
  EXPECT_NEAR(std::abs(line), expected, 0.10 * expected) << "expected " << expected << " Pa";
  // The second harmonic (0.6 bar at 435 Hz) is there too, smaller by the capacitance.
  EXPECT_GT(std::abs(Line(t.pressure_a_pa, 2048, 2048, 2.0 * fp, fs)), 0.2 * expected * 0.6 / 1.5);

  // Without the ripple the line is gone: what is left at 217.5 Hz (about 9 Pa) is the chamber's
  // response to the spool's own small motion, the controller reacting to the transducer noise.
  const Msp25Trace quiet = Msp25Rig(Msp25Config{}).PlayTrace(rest_drive, fs, {3});
  EXPECT_LT(std::abs(Line(quiet.pressure_a_pa, 2048, 2048, fp, fs)), 0.05 * expected);
  // The common-mode ripple of a double-rod actuator at mid-stroke makes no force: at rest the
  // piston moves by well under a nanometre at f_p (0.23 nm), the ripple does not reach the
  // displacement (docs/rig_sim.md). Same stream, so the transducer noise's motion cancels.
  const Eigen::VectorXd moved = t.position_m - quiet.position_m;
  EXPECT_LT(std::abs(Line(moved, 2048, 2048, fp, fs)), 1e-9);
}

TEST(Msp25Disturbances, RipplePhaseFollowsTheReplayStreamNotTheDrive) {
  Msp25Rig rig(WithRipple());
  const double fs = rig.sample_rate_hz();
  const double fp = PumpingFrequencyHz(rig.config());
  const Eigen::VectorXd rest_drive = Eigen::VectorXd::Zero(4096);
  const Msp25Trace a = rig.PlayTrace(rest_drive, fs, {1});
  const Msp25Trace again = rig.PlayTrace(rest_drive, fs, {1});
  const Msp25Trace b = rig.PlayTrace(rest_drive, fs, {2});
  EXPECT_TRUE(BitIdentical(a.pressure_a_pa, again.pressure_a_pa));  // the same replay, re-sent
  const double phase_a = std::arg(Line(a.pressure_a_pa, 2048, 2048, fp, fs));
  const double phase_b = std::arg(Line(b.pressure_a_pa, 2048, 2048, fp, fs));
  // The line's phase moves by the shaft angle the stream drew. Not exactly: the spool's
  // noise-driven motion in its underlap modulates the land conductance, which moved the line's
  // phase by up to ±0.1 rad (and its amplitude by ±4 %) over streams 1-5: 0.25 rad.
  const double drawn =
      rig.Disturbances(1).supply.shaft_angle - rig.Disturbances(2).supply.shaft_angle;
  EXPECT_GT(std::abs(PhaseDifference(phase_a, phase_b)), 0.5);
  EXPECT_NEAR(PhaseDifference(PhaseDifference(phase_a, phase_b), drawn), 0.0, 0.25);
}

// The pickup enters the measured displacement, which the controller closes its loop on: what is
// recorded is the pickup times the loop's sensitivity S(j 2π 50) = 1 / (1 + L). The integrating
// loop alone (crossover 9.5 Hz) would give |S| = 0.98; the valve, the oil column and the
// anti-alias filter add phase lag and raise it (1.2 measured at rest, 1.56 for a 50 µm reference
// at 50 Hz with the feed-forward off, where the friction of the moving piston differs): the
// recorded line lies within 0.8-1.6 times the pickup. Without a specimen the force channel carries
// the pickup alone.
TEST(Msp25Disturbances, MainsPickupIsAFiftyHertzLineOnBothChannels) {
  Msp25Config c;
  c.disturbances.mains_pickup.enabled = true;
  Msp25Rig rig(c);
  const double fs = rig.sample_rate_hz();
  const Eigen::VectorXd rest_drive = Eigen::VectorXd::Zero(4096);
  const PlantResponse a = rig.Play(rest_drive, fs, {5});
  const PlantResponse b = rig.Play(rest_drive, fs, {6});
  const double pickup = c.disturbances.mains_pickup.displacement_m;
  const std::complex<double> line_a = Line(a.displacement_m, 1024, 3072, 50.0, fs);
  // The noise (2.3 µm rms) spreads a line estimate over 3072 samples by 0.06 µm (1 std).
  EXPECT_GT(std::abs(line_a), 0.8 * pickup);
  EXPECT_LT(std::abs(line_a), 1.6 * pickup);
  const std::complex<double> line_b = Line(b.displacement_m, 1024, 3072, 50.0, fs);
  const double drawn = rig.Disturbances(5).mains_phase - rig.Disturbances(6).mains_phase;
  EXPECT_NEAR(PhaseDifference(PhaseDifference(std::arg(line_a), std::arg(line_b)), drawn), 0.0,
              0.2);
  // Off: no line (within 4 std of the estimate).
  const PlantResponse quiet = Msp25Rig(Msp25Config{}).Play(rest_drive, fs, {5});
  EXPECT_LT(std::abs(Line(quiet.displacement_m, 1024, 3072, 50.0, fs)), 0.25e-6);

  Msp25Config empty = c;
  empty.damper.present = false;
  const Eigen::VectorXd long_rest = Eigen::VectorXd::Zero(8192);
  const PlantResponse f = Msp25Rig(empty).Play(long_rest, fs, {5});
  // σ_F = 2 N and q = 0.76 N: the line estimate over 7168 samples has a 0.034 N std; 5 std.
  EXPECT_NEAR(std::abs(Line(f.force_n, 1024, 7168, 50.0, fs)), c.disturbances.mains_pickup.force_n,
              0.17);
}

// At rest the chambers sit near the middle of supply and return, so they follow half of the
// supply's drift: p_A(t) - p_A,nominal ≈ a_d sin(ω_d t + φ_d) G_s / (G_s + G_r) ≈ a_d / 2 sin(...).
TEST(Msp25Disturbances, SupplyDriftMovesTheRestPressuresByHalfOfIt) {
  Msp25Config c;
  c.disturbances.supply_drift.enabled = true;
  Msp25Rig rig(c);
  const double fs = rig.sample_rate_hz();
  const Eigen::VectorXd rest_drive = Eigen::VectorXd::Zero(2048);
  const Msp25Trace quiet = Msp25Rig(Msp25Config{}).PlayTrace(rest_drive, fs, {9});
  for (std::uint64_t stream : {9u, 10u}) {
    const Msp25Trace t = rig.PlayTrace(rest_drive, fs, {stream});
    const SupplyDisturbance d = rig.Disturbances(stream).supply;
    const double drift_mid = d.drift_pa * std::sin(d.drift_omega * 1.0 + d.drift_phase);
    const double shift = t.pressure_a_pa.mean() - quiet.pressure_a_pa.mean();
    EXPECT_NEAR(shift, 0.5 * drift_mid, 0.05 * c.disturbances.supply_drift.amplitude_pa)
        << "stream " << stream;
  }
  EXPECT_NE(rig.Disturbances(9).supply.drift_phase, rig.Disturbances(10).supply.drift_phase);
}

// The crosshead on the frame stiffness is a mode of the linearised rig at rest near
// sqrt(k_f / m_f) / 2π (the damper couples it to the piston, which moves it a little and damps
// it), absent without the frame; the rest state stays a static equilibrium with the crosshead
// deflected by the gas force; and the Jacobian with the crosshead states is exact.
TEST(Msp25Disturbances, FrameResonanceIsAModeNearItsNaturalFrequency) {
  const auto modes_near = [](const Msp25Config& c, double f_hz) {
    Msp25Dynamics d(c);
    const Eigen::VectorXd y = d.RestState();
    d.set_command(y[kSpool]);
    Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(d.size(), d.size());
    EXPECT_TRUE(d.Jacobian(0.0, y.data(), jac.data()));
    // The mechanical and hydraulic states only: the anti-alias filters (256 Hz, fed forward
    // only) would count as modes near 252 Hz.
    std::vector<int> keep;
    for (int i = 0; i < d.size(); ++i) {
      if (i < kAntiAliasX || i >= kFramePosition) keep.push_back(i);
    }
    const int m = static_cast<int>(keep.size());
    Eigen::MatrixXd sub(m, m);
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) sub(i, j) = jac(keep[i], keep[j]);
    }
    const Eigen::VectorXcd eig = Eigen::EigenSolver<Eigen::MatrixXd>(sub).eigenvalues();
    int count = 0;
    for (Eigen::Index i = 0; i < eig.size(); ++i) {
      const double f = std::abs(eig[i]) / (2.0 * std::numbers::pi);
      if (eig[i].imag() > 0 && std::abs(f - f_hz) < 0.1 * f_hz) ++count;
    }
    return count;
  };
  Msp25Config c;
  c.disturbances.frame.enabled = true;
  const double ff = FrameFrequencyHz(c);
  EXPECT_NEAR(ff, 251.6, 0.1);
  EXPECT_EQ(modes_near(c, ff), 1);
  EXPECT_EQ(modes_near(Msp25Config{}, ff), 0);

  Msp25Dynamics d(c);
  ASSERT_EQ(d.size(), kMsp25MaxStateCount);
  const Eigen::VectorXd y = d.RestState();
  d.set_command(y[kSpool]);
  Eigen::VectorXd f(d.size());
  ASSERT_TRUE(d.Rhs(0.0, y.data(), f.data()));
  EXPECT_NEAR(y[kFramePosition] * c.disturbances.frame.stiffness_n_m,
              d.GasForce(-y[kFramePosition]), 1e-9);
  EXPECT_LT(std::abs(f[kVelocity]), 1e-6);
  EXPECT_LT(std::abs(f[kFrameVelocity]), 1e-6);
  EXPECT_LT(std::abs(f[kPressureA]), 1.0);

  // Jacobian against central differences at a moving point, with the ripple on (t > 0).
  Msp25Config all = WithAll();
  Msp25Dynamics da(all);
  SupplyDisturbance s;
  s.ripple_pa[0] = 1.5e5;
  s.pumping_omega = 2.0 * std::numbers::pi * 217.5;
  s.drift_pa = 1e5;
  s.drift_omega = 0.01;
  da.set_supply_disturbance(s);
  da.set_command(0.2);
  Eigen::VectorXd p = da.RestState();
  p[kSpool] = 0.2;
  p[kPressureA] = 17e6;
  p[kPressureB] = 9e6;
  p[kPosition] = 0.03;
  p[kVelocity] = 0.4;
  p[kDamperForce] = 500.0;
  p[kFramePosition] = 2e-6;
  p[kFrameVelocity] = 1e-3;
  const int n = da.size();
  const double t = 0.0123;
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(n, n);
  ASSERT_TRUE(da.Jacobian(t, p.data(), jac.data()));
  const Eigen::VectorXd scale = da.AbsoluteTolerances() / all.solver.relative_tolerance;
  for (int j = 0; j < n; ++j) {
    // A crosshead step of 1e-11 m would drown in the rounding of the 600 m/s² force terms.
    const double floor = j == kFramePosition ? 1e-3 : 0.0;
    const double h = 1e-6 * std::max({std::abs(p[j]), scale[j], floor});
    Eigen::VectorXd yp = p, ym = p, fp(n), fm(n);
    yp[j] += h;
    ym[j] -= h;
    ASSERT_TRUE(da.Rhs(t, yp.data(), fp.data()));
    ASSERT_TRUE(da.Rhs(t, ym.data(), fm.data()));
    const Eigen::VectorXd fd = (fp - fm) / (2.0 * h);
    for (int i = 0; i < n; ++i) {
      const double tol = 1e-5 * std::abs(fd[i]) + 1e-7 * jac.row(i).cwiseAbs().maxCoeff();
      EXPECT_NEAR(jac(i, j), fd[i], tol) << "d f_" << i << " / d y_" << j;
    }
  }
}

// The frame is a state CVODE integrates in both formulations, and they agree with it on; the
// lab rig (everything on) plays a drive deterministically per stream.
TEST(Msp25Disturbances, AllOnPlaysInBothFormulationsAndAgrees) {
  Msp25Config cascade = WithAll(), monolithic = WithAll();
  cascade.solver.relative_tolerance = 1e-5;
  monolithic.solver.formulation = SolverFormulation::kMonolithic;
  monolithic.solver.relative_tolerance = 1e-6;
  const double fs = cascade.rates.output_hz;
  const Eigen::VectorXd drive = MovingDrive(fs, 1.0);
  const Msp25Trace a = Msp25Rig(cascade).PlayTrace(drive, fs, {4});
  const Msp25Trace b = Msp25Rig(monolithic).PlayTrace(drive, fs, {4});
  // As Msp25Formulations.CascadeAgreesWithTheMonolithicReInitReference: well under the 2 µm noise.
  EXPECT_LT((a.position_m - b.position_m).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((a.pressure_a_pa - b.pressure_a_pa).cwiseAbs().maxCoeff(), 2e4);
  const Msp25Trace again = Msp25Rig(cascade).PlayTrace(drive, fs, {4});
  EXPECT_TRUE(BitIdentical(a.response.displacement_m, again.response.displacement_m));
  EXPECT_TRUE(BitIdentical(a.response.force_n, again.response.force_n));
}

TEST(Msp25Disturbances, OutOfRangeParametersAreNamed) {
  std::string error;
  Msp25Config c;
  c.disturbances.supply_ripple.pistons = 0;
  EXPECT_FALSE(c.Validate(&error));
  EXPECT_NE(error.find("disturbances.supply_ripple.pistons"), std::string::npos) << error;
  c = Msp25Config{};
  c.disturbances.frame.damping_ratio = -0.1;
  EXPECT_FALSE(c.Validate(&error));
  EXPECT_NE(error.find("disturbances.frame.damping_ratio"), std::string::npos) << error;
  c = Msp25Config{};
  c.disturbances.supply_ripple.enabled = true;
  c.disturbances.supply_ripple.fundamental_pa = 27e6;  // would pull the supply below return
  EXPECT_FALSE(c.Validate(&error));
  EXPECT_NE(error.find("disturbances.supply_ripple.fundamental_pa"), std::string::npos) << error;
}

}  // namespace
}  // namespace rigloop::rig_sim
