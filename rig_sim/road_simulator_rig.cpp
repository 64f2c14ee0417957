#include "rig_sim/road_simulator_rig.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "rig_sim/msp25_dynamics.hpp"
#include "rig_sim/noise.hpp"
#include "rig_sim/road_simulator_dynamics.hpp"

namespace rigloop::rig_sim {
namespace {

RoadSimulatorConfig Validated(RoadSimulatorConfig config) {
  std::string error;
  if (!config.Validate(&error)) throw std::invalid_argument("rig config: " + error);
  return config;
}

double NoiseRms(double range, int bits, double sigma) {
  const double q = 2.0 * range / std::ldexp(1.0, bits);
  return std::sqrt(sigma * sigma + q * q / 12.0);
}

// The MSP25's discrete displacement controller (msp25_rig.hpp states the law): PID with a
// filtered derivative, high-pass velocity feed-forward (Tustin), conditional-integration
// anti-windup, output clipped to ±1.
class DisplacementController {
 public:
  DisplacementController(const Msp25Config::Controller& k, double period, double rest_spool)
      : k_(k),
        two_over_t_(2.0 / period),
        period_(period),
        w_hp_(2.0 * std::numbers::pi * k.feedforward_highpass_hz),
        w_d_(2.0 * std::numbers::pi * k.derivative_filter_hz),
        integral_(k.integral_per_m_s > 0 ? rest_spool / k.integral_per_m_s : 0.0) {}

  // The command for reference r and measurement x_m at this tick; *saturated when it clipped.
  double Step(double r, double x_m, bool* saturated) {
    const double e = r - x_m;
    hp_ = ((two_over_t_ - w_hp_) * hp_ + two_over_t_ * (r - r_prev_)) / (two_over_t_ + w_hp_);
    deriv_ =
        ((two_over_t_ - w_d_) * deriv_ + two_over_t_ * w_d_ * (e - e_prev_)) / (two_over_t_ + w_d_);
    r_prev_ = r;
    e_prev_ = e;
    const double fixed = k_.proportional_per_m * e + k_.derivative_s_per_m * deriv_ +
                         k_.feedforward_gain_per_m * hp_;
    const double integral_next = integral_ + period_ * e;
    double u = fixed + k_.integral_per_m_s * integral_next;
    if (std::abs(u) > 1.0 && e * u > 0.0) {
      u = fixed + k_.integral_per_m_s * integral_;  // saturated and winding up: hold I
    } else {
      integral_ = integral_next;
    }
    if (std::abs(u) >= 1.0) *saturated = true;
    return std::clamp(u, -1.0, 1.0);
  }

 private:
  Msp25Config::Controller k_;
  double two_over_t_, period_, w_hp_, w_d_;
  double integral_;
  double r_prev_ = 0.0, e_prev_ = 0.0, hp_ = 0.0, deriv_ = 0.0;
};

}  // namespace

RoadSimulatorRig::RoadSimulatorRig(RoadSimulatorConfig config)
    : config_(Validated(std::move(config))) {
  const std::vector<Corner> corners = CornersOf(config_);
  const auto& t = config_.actuator.transducers;
  const auto& acc = config_.accelerometers;
  for (const Corner& c : corners) drives_.push_back({c.name + ".drive", config_.actuator.limits});
  for (const Corner& c : corners) {
    responses_.push_back(
        {c.name + ".displacement", ChannelQuantity::kDisplacement,
         NoiseRms(t.displacement.range, t.displacement.bits, t.displacement.noise_std)});
  }
  for (const Corner& c : corners) {
    responses_.push_back({c.name + ".force", ChannelQuantity::kForce,
                          NoiseRms(t.force.range, t.force.bits, t.force.noise_std)});
  }
  for (const Corner& c : corners) {
    responses_.push_back({"wheel." + c.name + ".acceleration", ChannelQuantity::kAcceleration,
                          NoiseRms(acc.wheel.range, acc.wheel.bits, acc.wheel.noise_std)});
  }
  for (const Corner& c : corners) {
    responses_.push_back({"body." + c.name + ".acceleration", ChannelQuantity::kAcceleration,
                          NoiseRms(acc.body.range, acc.body.bits, acc.body.noise_std)});
  }
  for (const RoadSimulatorConfig::BodyPoint& p : acc.body_points) {
    responses_.push_back({"body." + p.name + ".acceleration", ChannelQuantity::kAcceleration,
                          NoiseRms(acc.body.range, acc.body.bits, acc.body.noise_std)});
  }
}

MultiChannelResponse RoadSimulatorRig::Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                            const PlayOptions& options) {
  return PlayTrace(drives, sample_rate_hz, options).response;
}

RoadSimulatorTrace RoadSimulatorRig::PlayTrace(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                               const PlayOptions& options) {
  const Msp25Config& a = config_.actuator;
  RequireSafeDrives(drives, sample_rate_hz, a.rates.output_hz, drives_);

  const int ratio = static_cast<int>(std::lround(a.rates.controller_hz / a.rates.output_hz));
  const double tc = 1.0 / a.rates.controller_hz;
  const Eigen::Index n_out = drives.rows();
  const long n_ticks = static_cast<long>(n_out - 1) * ratio + 1;

  RoadSimulatorDynamics dynamics(config_);
  const int na = dynamics.actuators();
  const int nr = dynamics.channels();
  std::vector<double> rest_spool;
  Eigen::VectorXd y = dynamics.RestState(&rest_spool);
  std::vector<SpoolTrack> tracks(
      static_cast<std::size_t>(na),
      SpoolTrack(dynamics.valve(), RoadSimulatorDynamics::kSpoolSubsteps));
  std::vector<const SpoolTrack*> track_pointers;
  for (const SpoolTrack& track : tracks) track_pointers.push_back(&track);
  for (int i = 0; i < na; ++i) {  // at rest the spool holds its null over the first period
    tracks[static_cast<std::size_t>(i)].Advance(0.0, tc, rest_spool[static_cast<std::size_t>(i)],
                                                rest_spool[static_cast<std::size_t>(i)], 0.0);
  }
  dynamics.set_spool_tracks(track_pointers);

  CvodeOptions solver_options;
  solver_options.relative_tolerance = a.solver.relative_tolerance;
  solver_options.absolute_tolerance = dynamics.AbsoluteTolerances();
  solver_options.max_step = a.solver.max_step_s;
  solver_options.initial_step = tc / 8.0;
  CvodeSolver solver(dynamics, solver_options);
  solver.Restart(0.0, y);

  // Transducers, one per response channel in response_channels() order.
  const auto& t = a.transducers;
  const auto& acc = config_.accelerometers;
  std::vector<GaussianNoise> noise;
  std::vector<Quantiser> quant;
  for (int ch = 0; ch < nr; ++ch) {
    const int kind = std::min(ch / na, 3);  // 0 displacement, 1 force, 2 wheel, 3 body (points)
    const double sigma = kind == 0   ? t.displacement.noise_std
                         : kind == 1 ? t.force.noise_std
                         : kind == 2 ? acc.wheel.noise_std
                                     : acc.body.noise_std;
    noise.emplace_back(
        MixSeed(MixSeed(a.seed, options.noise_stream), static_cast<std::uint64_t>(ch) + 1), sigma);
    if (kind == 0) quant.emplace_back(t.displacement.range, t.displacement.bits);
    if (kind == 1) quant.emplace_back(t.force.range, t.force.bits);
    if (kind == 2) quant.emplace_back(acc.wheel.range, acc.wheel.bits);
    if (kind == 3) quant.emplace_back(acc.body.range, acc.body.bits);
  }
  const double omega_aa = 2.0 * std::numbers::pi * t.anti_alias_cutoff_ratio * a.rates.output_hz;
  std::vector<AntiAliasFilter> filters(static_cast<std::size_t>(nr), AntiAliasFilter(omega_aa, tc));
  std::vector<double> now(static_cast<std::size_t>(nr)), before(static_cast<std::size_t>(nr));
  dynamics.Channels(0.0, y.data(), now.data());
  for (int ch = 0; ch < nr; ++ch) filters[static_cast<std::size_t>(ch)].Reset(now[ch]);

  std::vector<DisplacementController> controllers;
  for (int i = 0; i < na; ++i) {
    controllers.emplace_back(a.controller, tc, rest_spool[static_cast<std::size_t>(i)]);
  }
  std::vector<double> spool = rest_spool, spool_velocity(static_cast<std::size_t>(na), 0.0);
  std::vector<double> x_m(static_cast<std::size_t>(na));

  RoadSimulatorTrace trace;
  MultiChannelResponse& out = trace.response;
  out.samples.resize(n_out, nr);
  trace.true_channels.resize(n_out, nr);
  trace.peak_position_m.assign(static_cast<std::size_t>(na), 0.0);
  trace.peak_velocity_m_s.assign(static_cast<std::size_t>(na), 0.0);
  std::vector<long> peak_x_tick(static_cast<std::size_t>(na), 0);
  std::vector<long> peak_v_tick(static_cast<std::size_t>(na), 0);
  const double half_stroke = 0.5 * a.actuator.stroke_m;

  for (long tick = 0; tick < n_ticks; ++tick) {
    const double time = static_cast<double>(tick) * tc;
    for (int i = 0; i < na; ++i) {
      x_m[static_cast<std::size_t>(i)] =
          quant[static_cast<std::size_t>(i)](filters[static_cast<std::size_t>(i)].output() +
                                             noise[static_cast<std::size_t>(i)].Next());
    }
    const long s = tick / ratio;
    const long phase = tick % ratio;
    if (phase == 0) {
      for (int ch = 0; ch < nr; ++ch) {
        const std::size_t k = static_cast<std::size_t>(ch);
        out.samples(s, ch) = ch < na ? x_m[k] : quant[k](filters[k].output() + noise[k].Next());
        trace.true_channels(s, ch) = now[k];
      }
    }
    if (tick == n_ticks - 1) break;

    const double frac = static_cast<double>(phase) / ratio;
    for (int i = 0; i < na; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      const double r = drives(s, i) + frac * (drives(s + 1, i) - drives(s, i));
      const double u = controllers[k].Step(r, x_m[k], &out.valve_saturated);
      tracks[k].Advance(time, tc, u, spool[k], spool_velocity[k]);
    }
    const double t_next = static_cast<double>(tick + 1) * tc;
    const Eigen::VectorXd y_prev = y;
    y = solver.AdvanceTo(t_next);
    for (int i = 0; i < na; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      spool[k] = tracks[k].end_position();
      spool_velocity[k] = tracks[k].end_velocity();
      if (tracks[k].max_abs_position() >= 1.0) out.valve_saturated = true;
    }
    before = now;
    dynamics.Channels(t_next, y.data(), now.data());
    for (int ch = 0; ch < nr; ++ch) {
      const std::size_t k = static_cast<std::size_t>(ch);
      if (ch < na) {  // the displacement with its exact rate, the piston velocity
        filters[k].Step(before[k], y_prev[dynamics.velocity(ch)], now[k], y[dynamics.velocity(ch)]);
      } else {  // the others linear across the period
        const double slope = (now[k] - before[k]) / tc;
        filters[k].Step(before[k], slope, now[k], slope);
      }
    }
    for (int i = 0; i < na; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      const double x = std::abs(y[dynamics.position(i)]);
      const double v = std::abs(y[dynamics.velocity(i)]);
      if (x > half_stroke) out.stroke_limit_hit = true;
      if (x > trace.peak_position_m[k]) {
        trace.peak_position_m[k] = x;
        peak_x_tick[k] = tick + 1;
      }
      if (v > trace.peak_velocity_m_s[k]) {
        trace.peak_velocity_m_s[k] = v;
        peak_v_tick[k] = tick + 1;
      }
      if (now[static_cast<std::size_t>(na + i)] <= 0.0) trace.tyre_lifted_off = true;
    }
  }
  trace.solver = solver.stats();

  // The motion guard: the replay is computed before it is released.
  const auto refuse = [&](const std::string& channel, const char* what, double peak, double limit,
                          const char* unit, long at_tick) {
    std::ostringstream msg;
    msg.precision(6);
    msg << "drive refused: " << channel << ": the actuator's " << what << " would reach " << peak
        << " " << unit << " against the limit " << limit << " " << unit
        << " at t = " << static_cast<double>(at_tick) * tc
        << " s (the simulated rig's motion guard; the drive itself is within its limits)";
    throw std::invalid_argument(msg.str());
  };
  for (int i = 0; i < na; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const DriveChannel& channel = drives_[k];
    if (trace.peak_position_m[k] > channel.limits.stroke_m) {
      refuse(channel.name, "stroke", trace.peak_position_m[k], channel.limits.stroke_m, "m",
             peak_x_tick[k]);
    }
    if (trace.peak_velocity_m_s[k] > channel.limits.velocity_m_s) {
      refuse(channel.name, "velocity", trace.peak_velocity_m_s[k], channel.limits.velocity_m_s,
             "m/s", peak_v_tick[k]);
    }
  }
  return trace;
}

}  // namespace rigloop::rig_sim
