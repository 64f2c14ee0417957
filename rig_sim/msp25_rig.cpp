#include "rig_sim/msp25_rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "rig_sim/msp25_dynamics.hpp"
#include "rig_sim/noise.hpp"

namespace rigloop::rig_sim {
namespace {

// Independent noise streams per channel, derived from the config seed and the replay's stream.
constexpr std::uint64_t kDisplacementChannel = 1;
constexpr std::uint64_t kForceChannel = 2;
constexpr std::uint64_t kDisturbanceChannel = 3;

// Every phase is drawn, in a fixed order, whether its disturbance is on or not: switching one
// off leaves the others' realisation unchanged. The stream is the replay's, so a replay of the
// same drive with another noise_stream sees other phases (asynchronous to the drive).
ReplayDisturbances DrawDisturbances(const Msp25Config& c, std::uint64_t noise_stream) {
  std::mt19937_64 engine(MixSeed(MixSeed(c.seed, noise_stream), kDisturbanceChannel));
  const auto phase = [&engine] {
    return static_cast<double>(engine() >> 11) * (2.0 * std::numbers::pi / 9007199254740992.0);
  };
  const double shaft_angle = phase(), drift_phase = phase(), mains_phase = phase();
  const auto& d = c.disturbances;
  ReplayDisturbances r;
  if (d.supply_ripple.enabled) {
    r.supply.ripple_pa[0] = d.supply_ripple.fundamental_pa;
    r.supply.ripple_pa[1] = d.supply_ripple.second_harmonic_pa;
    r.supply.ripple_pa[2] = d.supply_ripple.third_harmonic_pa;
    r.supply.pumping_omega = 2.0 * std::numbers::pi * PumpingFrequencyHz(c);
    r.supply.shaft_angle = shaft_angle;
  }
  if (d.supply_drift.enabled) {
    r.supply.drift_pa = d.supply_drift.amplitude_pa;
    r.supply.drift_omega = 2.0 * std::numbers::pi / d.supply_drift.period_s;
    r.supply.drift_phase = drift_phase;
  }
  if (d.mains_pickup.enabled) {
    r.mains_omega = 2.0 * std::numbers::pi * d.mains_pickup.frequency_hz;
    r.mains_phase = mains_phase;
    r.pickup_x = d.mains_pickup.displacement_m;
    r.pickup_f = d.mains_pickup.force_n;
  }
  return r;
}

Msp25Config Validated(Msp25Config config) {
  std::string error;
  if (!config.Validate(&error)) throw std::invalid_argument("rig config: " + error);
  return config;
}

}  // namespace

Msp25Rig::Msp25Rig(Msp25Config config) : config_(Validated(std::move(config))) {
  rest_state_ = Msp25Dynamics(config_).RestState();
}

ReplayDisturbances Msp25Rig::Disturbances(std::uint64_t noise_stream) const {
  return DrawDisturbances(config_, noise_stream);
}

double Msp25Rig::measurement_noise_rms_m() const {
  const Msp25Config::Channel& x = config_.transducers.displacement;
  const double q = 2.0 * x.range / std::ldexp(1.0, x.bits);
  return std::sqrt(x.noise_std * x.noise_std + q * q / 12.0);
}

PlantResponse Msp25Rig::Play(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                             const PlayOptions& options) {
  return PlayTrace(drive_m, sample_rate_hz, options).response;
}

Msp25Trace Msp25Rig::PlayTrace(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                               const PlayOptions& options) {
  RequireSafeDrive(drive_m, sample_rate_hz, config_.rates.output_hz, config_.limits);

  const Msp25Config& c = config_;
  const int ratio = static_cast<int>(std::lround(c.rates.controller_hz / c.rates.output_hz));
  const double tc = 1.0 / c.rates.controller_hz;
  const Eigen::Index n_out = drive_m.size();
  const long n_ticks = static_cast<long>(n_out - 1) * ratio + 1;

  Msp25Dynamics dynamics(c);
  const ReplayDisturbances disturbance = Disturbances(options.noise_stream);
  dynamics.set_supply_disturbance(disturbance.supply);
  const bool supply_disturbed =
      c.disturbances.supply_ripple.enabled || c.disturbances.supply_drift.enabled;
  const bool pickup = c.disturbances.mains_pickup.enabled;
  // The rig rests at the supply pressure of the replay's start (the drift moves it).
  const Eigen::VectorXd rest = supply_disturbed ? dynamics.RestState() : rest_state_;
  SpoolTrack track(dynamics, c.solver.spool_substeps);
  HydraulicSubsystem hydraulics(dynamics, track);
  const bool cascade = c.solver.formulation == SolverFormulation::kCascade;
  CvodeOptions solver_options;
  solver_options.relative_tolerance = c.solver.relative_tolerance;
  solver_options.absolute_tolerance =
      cascade ? hydraulics.Gather(dynamics.AbsoluteTolerances()) : dynamics.AbsoluteTolerances();
  solver_options.max_step = c.solver.max_step_s;
  solver_options.max_order = c.solver.max_order;
  // A first step of a fraction of the tick spares CVODE's initial-step estimate (several f
  // evaluations) after every restart; its error test still shrinks it when needed.
  solver_options.initial_step = tc / 8.0;
  CvodeSolver solver(cascade ? static_cast<OdeSystem&>(hydraulics) : dynamics, solver_options);

  GaussianNoise noise_x(MixSeed(MixSeed(c.seed, options.noise_stream), kDisplacementChannel),
                        c.transducers.displacement.noise_std);
  GaussianNoise noise_f(MixSeed(MixSeed(c.seed, options.noise_stream), kForceChannel),
                        c.transducers.force.noise_std);
  const Quantiser quant_x(c.transducers.displacement.range, c.transducers.displacement.bits);
  const Quantiser quant_f(c.transducers.force.range, c.transducers.force.bits);

  Msp25Trace trace;
  PlantResponse& out = trace.response;
  out.displacement_m.resize(n_out);
  out.force_n.resize(n_out);
  trace.spool.resize(n_out);
  trace.pressure_a_pa.resize(n_out);
  trace.pressure_b_pa.resize(n_out);
  trace.velocity_m_s.resize(n_out);
  trace.position_m.resize(n_out);
  trace.command.resize(n_out);
  trace.filtered_displacement_m.resize(n_out);
  trace.filtered_force_n.resize(n_out);

  // Controller state, at rest: the integrator holds the spool at its null.
  const auto& k = c.controller;
  const double two_over_t = 2.0 / tc;
  const double w_hp = 2.0 * std::numbers::pi * k.feedforward_highpass_hz;
  const double w_d = 2.0 * std::numbers::pi * k.derivative_filter_hz;
  double integral = k.integral_per_m_s > 0 ? rest[kSpool] / k.integral_per_m_s : 0.0;
  double r_prev = 0.0, e_prev = 0.0, hp = 0.0, deriv = 0.0;
  double u_prev = std::nan("");

  // `y` is the full state vector (15 states, 17 with the frame) at the current tick in both
  // formulations.
  Eigen::VectorXd y = rest;
  if (cascade) {
    solver.Restart(0.0, hydraulics.Gather(y));
  } else {
    solver.Restart(0.0, y);
  }
  // Cascade: the anti-alias filters are advanced exactly per period from x, v and the load-cell
  // force and its rate at the period's ends.
  const double omega_aa =
      2.0 * std::numbers::pi * c.transducers.anti_alias_cutoff_ratio * c.rates.output_hz;
  // Both transducers' filters have the same cut-off and period: one precomputation (1,024 RK4
  // substeps for each of 8 responses), copied.
  AntiAliasFilter aa_x(omega_aa, tc);
  AntiAliasFilter aa_f = aa_x;
  aa_x.Reset(y[kPosition]);
  aa_f.Reset(dynamics.LoadCellForce(y.data()));
  double x_prev = y[kPosition], v_prev = y[kVelocity];
  double f_prev = dynamics.LoadCellForce(y.data()), df_prev = dynamics.LoadCellForceRate(y.data());
  const double half_stroke = 0.5 * c.actuator.stroke_m;
  bool stroke_hit = false, valve_saturated = false;
  double peak_x = 0.0, peak_v = 0.0;
  long peak_x_tick = 0, peak_v_tick = 0;

  for (long tick = 0; tick < n_ticks; ++tick) {
    const double t = static_cast<double>(tick) * tc;
    // Mains pickup adds to both measured channels (and so enters the loop through x_m).
    const double hum =
        pickup ? std::sin(disturbance.mains_omega * t + disturbance.mains_phase) : 0.0;
    const double x_m =
        pickup ? quant_x(y[kAntiAliasX + 2] + noise_x.Next() + disturbance.pickup_x * hum)
               : quant_x(y[kAntiAliasX + 2] + noise_x.Next());
    const long i = tick / ratio;
    const long phase = tick % ratio;
    if (phase == 0) {
      out.displacement_m[i] = x_m;
      out.force_n[i] =
          pickup ? quant_f(y[kAntiAliasF + 2] + noise_f.Next() + disturbance.pickup_f * hum)
                 : quant_f(y[kAntiAliasF + 2] + noise_f.Next());
      trace.spool[i] = y[kSpool];
      trace.pressure_a_pa[i] = y[kPressureA];
      trace.pressure_b_pa[i] = y[kPressureB];
      trace.velocity_m_s[i] = y[kVelocity];
      trace.position_m[i] = y[kPosition];
      trace.filtered_displacement_m[i] = y[kAntiAliasX + 2];
      trace.filtered_force_n[i] = y[kAntiAliasF + 2];
    }
    if (tick == n_ticks - 1) {
      trace.command[i] = std::isnan(u_prev) ? rest[kSpool] : u_prev;
      break;
    }

    // The reference at the tick, linear between drive samples.
    const double frac = static_cast<double>(phase) / ratio;
    const double r = drive_m[i] + frac * (drive_m[i + 1] - drive_m[i]);
    const double e = r - x_m;
    hp = ((two_over_t - w_hp) * hp + two_over_t * (r - r_prev)) / (two_over_t + w_hp);
    deriv = ((two_over_t - w_d) * deriv + two_over_t * w_d * (e - e_prev)) / (two_over_t + w_d);
    r_prev = r;
    e_prev = e;
    const double fixed =
        k.proportional_per_m * e + k.derivative_s_per_m * deriv + k.feedforward_gain_per_m * hp;
    const double integral_next = integral + tc * e;
    double u = fixed + k.integral_per_m_s * integral_next;
    if (std::abs(u) > 1.0 && e * u > 0.0) {
      u = fixed + k.integral_per_m_s * integral;  // saturated and winding up: hold I
    } else {
      integral = integral_next;
    }
    if (std::abs(u) >= 1.0) valve_saturated = true;
    u = std::clamp(u, -1.0, 1.0);
    if (phase == 0) trace.command[i] = u;

    const double t_next = static_cast<double>(tick + 1) * tc;
    if (cascade) {
      track.Advance(t, tc, u, y[kSpool], y[kSpoolVelocity]);
      hydraulics.Scatter(solver.AdvanceTo(t_next), &y);
      y[kSpool] = track.end_position();
      y[kSpoolVelocity] = track.end_velocity();
      double f = 0.0, df = 0.0;
      dynamics.LoadCellForceAndRate(y.data(), &f, &df);
      aa_x.Step(x_prev, v_prev, y[kPosition], y[kVelocity]);
      aa_f.Step(f_prev, df_prev, f, df);
      x_prev = y[kPosition];
      v_prev = y[kVelocity];
      f_prev = f;
      df_prev = df;
      std::copy(aa_x.state(), aa_x.state() + 4, y.data() + kAntiAliasX);
      std::copy(aa_f.state(), aa_f.state() + 4, y.data() + kAntiAliasF);
      if (track.max_abs_position() >= 1.0) valve_saturated = true;
    } else {
      // A jump of the held command is a discontinuity of f: restart the BDF history there.
      if (u != u_prev) {
        dynamics.set_command(u);
        if (tick > 0) solver.Restart(t, y);
      }
      y = solver.AdvanceTo(t_next);
      if (std::abs(y[kSpool]) >= 1.0) valve_saturated = true;
    }
    u_prev = u;
    if (std::abs(y[kPosition]) > half_stroke) stroke_hit = true;
    if (std::abs(y[kPosition]) > peak_x) {
      peak_x = std::abs(y[kPosition]);
      peak_x_tick = tick + 1;
    }
    if (std::abs(y[kVelocity]) > peak_v) {
      peak_v = std::abs(y[kVelocity]);
      peak_v_tick = tick + 1;
    }
  }
  out.stroke_limit_hit = stroke_hit;
  out.valve_saturated = valve_saturated;
  trace.solver = solver.stats();
  trace.peak_position_m = peak_x;
  trace.peak_velocity_m_s = peak_v;
  // The motion guard: the replay is computed before it is released, so this simulated rig
  // refuses a drive whose motion would leave the limits as if nothing had been played.
  const auto refuse = [&](const char* what, double peak, double limit, const char* unit,
                          long at_tick) {
    std::ostringstream msg;
    msg.precision(6);
    msg << "drive refused: the rig's " << what << " would reach " << peak << " " << unit
        << " against the limit " << limit << " " << unit << " at t = "
        << static_cast<double>(at_tick) * tc
        << " s (the simulated rig's motion guard; the drive itself is within its limits)";
    throw std::invalid_argument(msg.str());
  };
  if (peak_x > c.limits.stroke_m) refuse("stroke", peak_x, c.limits.stroke_m, "m", peak_x_tick);
  if (peak_v > c.limits.velocity_m_s) {
    refuse("velocity", peak_v, c.limits.velocity_m_s, "m/s", peak_v_tick);
  }
  return trace;
}

}  // namespace rigloop::rig_sim
