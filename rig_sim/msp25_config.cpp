#include "rig_sim/msp25_config.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace rigloop::rig_sim {
namespace {

// Collects the first failure as "<key> = <value>: <reason>".
class Checker {
 public:
  explicit Checker(std::string* error) : error_(error) {}
  bool ok() const { return ok_; }

  // lo < value <= hi (open below) when open_low, else lo <= value <= hi.
  void Range(const char* key, double value, double lo, double hi, bool open_low = true) {
    if (!ok_) return;
    const bool in = std::isfinite(value) && (open_low ? value > lo : value >= lo) && value <= hi;
    if (!in) {
      std::ostringstream reason;
      reason << "must be in " << (open_low ? "(" : "[") << lo << ", " << hi << "]";
      Fail(key, value, reason.str());
    }
  }
  void Require(bool condition, const char* key, double value, const char* reason) {
    if (ok_ && !condition) Fail(key, value, reason);
  }
  // value <= bound, where the bound is `what` (named with its value in the message).
  void AtMost(const char* key, double value, double bound, const char* what) {
    if (ok_ && !(value <= bound)) {
      std::ostringstream reason;
      reason << "must not exceed " << what << " = " << bound;
      Fail(key, value, reason.str());
    }
  }

 private:
  void Fail(const char* key, double value, const std::string& reason) {
    ok_ = false;
    if (error_ != nullptr) {
      std::ostringstream out;
      out << key << " = " << value << ": " << reason;
      *error_ = out.str();
    }
  }
  std::string* error_;
  bool ok_ = true;
};

}  // namespace

const char* ToString(SolverFormulation formulation) {
  return formulation == SolverFormulation::kMonolithic ? "monolithic" : "cascade";
}

SolverFormulation SolverFormulationFromString(const std::string& text) {
  if (text == "cascade") return SolverFormulation::kCascade;
  if (text == "monolithic") return SolverFormulation::kMonolithic;
  throw std::invalid_argument("unknown solver formulation '" + text +
                              "' (expected cascade or monolithic)");
}

bool Msp25Config::Validate(std::string* error) const {
  if (rig_id.empty()) {
    if (error != nullptr) *error = "rig_id must not be empty";
    return false;
  }
  std::string limits_error;
  if (!limits.Validate(&limits_error)) {
    if (error != nullptr) *error = "limits." + limits_error;
    return false;
  }
  Checker c(error);
  c.Range("rates.output_hz", rates.output_hz, 0.0, 1e6);
  c.Range("rates.controller_hz", rates.controller_hz, 0.0, 1e7);
  if (c.ok()) {
    const double ratio = rates.controller_hz / rates.output_hz;
    c.Require(ratio >= 1.0 && std::abs(ratio - std::round(ratio)) < 1e-9, "rates.controller_hz",
              rates.controller_hz, "must be an integer multiple of rates.output_hz");
  }
  c.Range("supply.return_pressure_pa", supply.return_pressure_pa, 0.0, 1e8, false);
  c.Range("supply.supply_pressure_pa", supply.supply_pressure_pa, supply.return_pressure_pa, 1e8);
  c.Range("valve.rated_flow_m3_s", valve.rated_flow_m3_s, 0.0, 1.0);
  c.Range("valve.rated_pressure_drop_pa", valve.rated_pressure_drop_pa, 0.0, 1e8);
  c.Range("valve.natural_frequency_hz", valve.natural_frequency_hz, 0.0, 1e4);
  c.Range("valve.damping_ratio", valve.damping_ratio, 0.0, 10.0);
  c.Range("valve.rate_limit_per_s", valve.rate_limit_per_s, 0.0, 1e6);
  c.Range("valve.underlap", valve.underlap, 0.0, 0.5, false);
  c.Range("valve.transition_pressure_pa", valve.transition_pressure_pa, 0.0, 1e7);
  c.Range("actuator.bore_m", actuator.bore_m, 0.0, 1.0);
  c.Range("actuator.rod_m", actuator.rod_m, 0.0, actuator.bore_m, false);
  c.Require(actuator.rod_m < actuator.bore_m, "actuator.rod_m", actuator.rod_m,
            "must be smaller than actuator.bore_m");
  c.Range("actuator.stroke_m", actuator.stroke_m, 0.0, 10.0);
  c.Range("actuator.dead_volume_m3", actuator.dead_volume_m3, 0.0, 1.0);
  c.Range("actuator.moving_mass_kg", actuator.moving_mass_kg, 0.0, 1e5);
  c.Range("oil.bulk_modulus_pa", oil.bulk_modulus_pa, 0.0, 1e11);
  c.Range("oil.density_kg_m3", oil.density_kg_m3, 0.0, 1e5);
  c.Range("oil.air_fraction", oil.air_fraction, 0.0, 0.5, false);
  c.Range("oil.atmospheric_pressure_pa", oil.atmospheric_pressure_pa, 0.0, 1e6);
  c.Range("leakage.cross_piston_m3_s_pa", leakage.cross_piston_m3_s_pa, 0.0, 1e-8, false);
  c.Range("bypass.orifice_diameter_m", bypass.orifice_diameter_m, 0.0, 0.1);
  c.Range("bypass.discharge_coefficient", bypass.discharge_coefficient, 0.0, 1.0);
  c.Range("friction.coulomb_n", friction.coulomb_n, 0.0, 1e5, false);
  c.Range("friction.static_n", friction.static_n, 0.0, 1e5, false);
  c.Range("friction.stribeck_velocity_m_s", friction.stribeck_velocity_m_s, 0.0, 10.0);
  c.Range("friction.viscous_n_s_m", friction.viscous_n_s_m, 0.0, 1e6, false);
  c.Range("friction.smoothing_velocity_m_s", friction.smoothing_velocity_m_s, 0.0, 1.0);
  c.Range("damper.rebound_low_n_s_m", damper.rebound_low_n_s_m, 0.0, 1e6, false);
  c.Range("damper.rebound_high_n_s_m", damper.rebound_high_n_s_m, 0.0, 1e6, false);
  c.Range("damper.rebound_knee_m_s", damper.rebound_knee_m_s, 0.0, 10.0);
  c.Range("damper.compression_low_n_s_m", damper.compression_low_n_s_m, 0.0, 1e6, false);
  c.Range("damper.compression_high_n_s_m", damper.compression_high_n_s_m, 0.0, 1e6, false);
  c.Range("damper.compression_knee_m_s", damper.compression_knee_m_s, 0.0, 10.0);
  c.Range("damper.blend_velocity_m_s", damper.blend_velocity_m_s, 0.0, 1.0);
  c.Range("damper.hysteresis_lag_s", damper.hysteresis_lag_s, 0.0, 1.0);
  c.Range("damper.gas_pressure_pa", damper.gas_pressure_pa, 0.0, 1e8, false);
  c.Range("damper.gas_rod_m", damper.gas_rod_m, 0.0, 1.0);
  c.Range("damper.gas_volume_m3", damper.gas_volume_m3, 0.0, 1.0);
  c.Range("damper.gas_polytropic_index", damper.gas_polytropic_index, 1.0, 1.67, false);
  if (c.ok() && damper.present) {
    // The gas volume must stay positive over the whole stroke.
    const double swept = GasRodArea(*this) * 0.5 * actuator.stroke_m;
    c.Require(swept < 0.9 * damper.gas_volume_m3, "damper.gas_volume_m3", damper.gas_volume_m3,
              "must exceed the volume the damper rod sweeps over half the stroke by 10 %");
  }
  c.Range("end_stops.stiffness_n_m", end_stops.stiffness_n_m, 0.0, 1e10);
  c.Range("end_stops.damping_n_s_m", end_stops.damping_n_s_m, 0.0, 1e8, false);
  c.Range("end_stops.margin_m", end_stops.margin_m, 0.0, 0.25 * actuator.stroke_m, false);
  c.Range("gravity_m_s2", gravity_m_s2, 0.0, 100.0, false);
  c.Range("controller.proportional_per_m", controller.proportional_per_m, 0.0, 1e5, false);
  c.Range("controller.integral_per_m_s", controller.integral_per_m_s, 0.0, 1e7, false);
  c.Range("controller.derivative_s_per_m", controller.derivative_s_per_m, 0.0, 1e3, false);
  c.Range("controller.derivative_filter_hz", controller.derivative_filter_hz, 0.0,
          rates.controller_hz / 2);
  c.Range("controller.feedforward_gain_per_m", controller.feedforward_gain_per_m, 0.0, 1e5, false);
  c.Range("controller.feedforward_highpass_hz", controller.feedforward_highpass_hz, 0.0,
          rates.controller_hz / 2);
  c.Range("transducers.displacement.range", transducers.displacement.range, 0.0, 10.0);
  c.Range("transducers.displacement.bits", transducers.displacement.bits, 1.0, 32.0, false);
  c.Range("transducers.displacement.noise_std", transducers.displacement.noise_std, 0.0, 1.0,
          false);
  c.Range("transducers.force.range", transducers.force.range, 0.0, 1e7);
  c.Range("transducers.force.bits", transducers.force.bits, 1.0, 32.0, false);
  c.Range("transducers.force.noise_std", transducers.force.noise_std, 0.0, 1e5, false);
  c.Range("transducers.anti_alias_cutoff_ratio", transducers.anti_alias_cutoff_ratio, 0.0, 0.5);
  const auto& ripple = disturbances.supply_ripple;
  c.Range("disturbances.supply_ripple.pistons", ripple.pistons, 1.0, 64.0, false);
  c.Range("disturbances.supply_ripple.shaft_speed_rpm", ripple.shaft_speed_rpm, 0.0, 1e5);
  c.Range("disturbances.supply_ripple.fundamental_pa", ripple.fundamental_pa, 0.0, 1e7, false);
  c.Range("disturbances.supply_ripple.second_harmonic_pa", ripple.second_harmonic_pa, 0.0, 1e7,
          false);
  c.Range("disturbances.supply_ripple.third_harmonic_pa", ripple.third_harmonic_pa, 0.0, 1e7,
          false);
  const auto& drift = disturbances.supply_drift;
  c.Range("disturbances.supply_drift.amplitude_pa", drift.amplitude_pa, 0.0, 1e7, false);
  c.Range("disturbances.supply_drift.period_s", drift.period_s, 0.0, 1e7);
  if (c.ok()) {
    // The supply must stay above the return line with every disturbance at its worst.
    double swing = 0.0;
    if (ripple.enabled) {
      swing += ripple.fundamental_pa + ripple.second_harmonic_pa + ripple.third_harmonic_pa;
    }
    if (drift.enabled) swing += drift.amplitude_pa;
    c.Require(supply.supply_pressure_pa - swing > supply.return_pressure_pa + 1e6,
              "disturbances.supply_ripple.fundamental_pa", ripple.fundamental_pa,
              "ripple and drift together must keep the supply 1 MPa above the return pressure");
  }
  const auto& pickup = disturbances.mains_pickup;
  c.Range("disturbances.mains_pickup.frequency_hz", pickup.frequency_hz, 0.0, 1e4);
  c.Range("disturbances.mains_pickup.displacement_m", pickup.displacement_m, 0.0,
          0.01 * transducers.displacement.range, false);
  c.Range("disturbances.mains_pickup.force_n", pickup.force_n, 0.0, 0.01 * transducers.force.range,
          false);
  const auto& frame = disturbances.frame;
  c.Range("disturbances.frame.mass_kg", frame.mass_kg, 0.0, 1e5);
  c.Range("disturbances.frame.stiffness_n_m", frame.stiffness_n_m, 0.0, 1e11);
  c.Range("disturbances.frame.damping_ratio", frame.damping_ratio, 0.0, 1.0, false);
  c.Range("solver.relative_tolerance", solver.relative_tolerance, 1e-12, 1e-2);
  c.Range("solver.max_step_s", solver.max_step_s, 0.0, 1.0, false);
  c.Range("solver.max_order", solver.max_order, 1.0, 5.0, false);
  c.Range("solver.spool_substeps", solver.spool_substeps, 1.0, 16.0, false);
  if (c.ok()) {
    // Limits that cannot lie: each within what this actuator, valve and supply can do.
    const double area = PistonArea(*this);
    const double force = area * (supply.supply_pressure_pa - supply.return_pressure_pa);
    c.AtMost("limits.stroke_m", limits.stroke_m, 0.5 * actuator.stroke_m - end_stops.margin_m,
             "half of actuator.stroke_m minus end_stops.margin_m");
    c.AtMost("limits.force_n", limits.force_n, force,
             "the piston area times (supply - return pressure), A (P_s - p_T)");
    c.AtMost("limits.velocity_m_s", limits.velocity_m_s, NoLoadVelocity(*this),
             "the no-load velocity of the fully open valve, K_v sqrt((P_s - p_T) / 2) / A");
    if (limits.acceleration_m_s2 > 0) {
      c.AtMost("limits.acceleration_m_s2", limits.acceleration_m_s2,
               limits.force_n / actuator.moving_mass_kg,
               "limits.force_n over actuator.moving_mass_kg");
    }
    c.AtMost("limits.stroke_m", limits.stroke_m, transducers.displacement.range,
             "transducers.displacement.range (the LVDT must see the whole admissible stroke)");
  }
  return c.ok();
}

double ValveFlowCoefficient(const Msp25Config& c) {
  return c.valve.rated_flow_m3_s / std::sqrt(0.5 * c.valve.rated_pressure_drop_pa);
}

double PistonArea(const Msp25Config& c) {
  const double d = c.actuator.bore_m, r = c.actuator.rod_m;
  return std::numbers::pi / 4.0 * (d * d - r * r);
}

double NoLoadVelocity(const Msp25Config& c) {
  const double dp = c.supply.supply_pressure_pa - c.supply.return_pressure_pa;
  return ValveFlowCoefficient(c) * std::sqrt(0.5 * dp) / PistonArea(c);
}

double GasRodArea(const Msp25Config& c) {
  return std::numbers::pi / 4.0 * c.damper.gas_rod_m * c.damper.gas_rod_m;
}

double BypassCoefficient(const Msp25Config& c) {
  const double d = c.bypass.orifice_diameter_m;
  return c.bypass.discharge_coefficient * std::numbers::pi / 4.0 * d * d *
         std::sqrt(2.0 / c.oil.density_kg_m3);
}

double ChamberVolume(const Msp25Config& c, double x, bool side_a) {
  const double half = 0.5 * c.actuator.stroke_m;
  return c.actuator.dead_volume_m3 + PistonArea(c) * (side_a ? half + x : half - x);
}

double HydraulicStiffness(const Msp25Config& c, double x) {
  const double a = PistonArea(c);
  return c.oil.bulk_modulus_pa * a * a *
         (1.0 / ChamberVolume(c, x, true) + 1.0 / ChamberVolume(c, x, false));
}

double OilColumnFrequencyHz(const Msp25Config& c, double x) {
  return std::sqrt(HydraulicStiffness(c, x) / c.actuator.moving_mass_kg) /
         (2.0 * std::numbers::pi);
}

double PumpingFrequencyHz(const Msp25Config& c) {
  return c.disturbances.supply_ripple.pistons * c.disturbances.supply_ripple.shaft_speed_rpm / 60.0;
}

double FrameFrequencyHz(const Msp25Config& c) {
  const auto& f = c.disturbances.frame;
  return std::sqrt(f.stiffness_n_m / f.mass_kg) / (2.0 * std::numbers::pi);
}

bool FrameStatesActive(const Msp25Config& c) {
  return c.disturbances.frame.enabled && c.damper.present;
}

}  // namespace rigloop::rig_sim
