// The laws of the servo-hydraulic actuator of docs/rig_model.md, each written once with the slope
// the analytic Jacobian needs beside it: the regularised orifice root, the bulk modulus, the valve
// lands and their flow, the cross-piston flow, friction, end stops, the damper's steady force and
// the gas spring's stiffness. Msp25Dynamics (the MSP25) and the multi-axis road simulators share
// them. SI units; the spool is normalised (±1 = ±100 %).
#pragma once

#include <algorithm>
#include <cmath>

#include "rig_sim/exp_tanh.hpp"
#include "rig_sim/msp25_config.hpp"

namespace rigloop::rig_sim {

// Regularised signed square root sq(dp) = dp / (dp² + p_tr²)^(1/4) and its slope.
inline void SignedRoot(double dp, double ptr2, double* value, double* slope) {
  const double s = dp * dp + ptr2;
  const double inv_quarter = 1.0 / std::sqrt(std::sqrt(s));
  *value = dp * inv_quarter;
  *slope = inv_quarter * (1.0 - 0.5 * dp * dp / s);
}

inline double Positive(double z) { return z > 0.0 ? z : 0.0; }

struct Beta {
  double value;
  double slope;  // dβ/dp
};

// β(p) = β_oil (1 + ε p_a / p) / (1 + ε p_a β_oil / p²); the pressure is floored at 1 kPa so that
// the law stays finite through transient cavitation.
[[gnu::always_inline]] inline Beta BulkModulus(const Msp25Config::Oil& oil, double p) {
  if (oil.air_fraction <= 0.0) return {oil.bulk_modulus_pa, 0.0};
  constexpr double kFloor = 1e3;
  const bool floored = p < kFloor;
  const double pp = floored ? kFloor : p;
  const double e = oil.air_fraction * oil.atmospheric_pressure_pa;
  const double num = 1.0 + e / pp;
  const double den = 1.0 + e * oil.bulk_modulus_pa / (pp * pp);
  const double dnum = -e / (pp * pp);
  const double dden = -2.0 * e * oil.bulk_modulus_pa / (pp * pp * pp);
  const double value = oil.bulk_modulus_pa * num / den;
  const double slope =
      floored ? 0.0 : oil.bulk_modulus_pa * (dnum * den - num * dden) / (den * den);
  return {value, slope};
}

// tanh(z) bit for bit, without the library call where it is ±1: for |z| >= 20,
// 1 - tanh|z| < 2 e^-40 = 8.5e-18, under half an ulp of 1 (1.1e-16), so std::tanh returns exactly
// ±1 there (glibc computes it through expm1 up to |z| = 22). The friction's and the damper
// blend's tanh(v / 1 mm/s) are there whenever |v| >= 20 mm/s, most of a road drive.
inline double Tanh(double z) {
  if (z >= 20.0) return 1.0;
  if (z <= -20.0) return -1.0;
  return std::tanh(z);
}

// The tanh of the laws below in the form chosen (solver.libm_functions: kLibrary when true); a
// template argument, so that each form's law compiles to its own straight code.
template <TanhForm form>
inline double Tanh(double z) {
  if constexpr (form == TanhForm::kExp) {
    return ExpTanh(z);
  } else {
    return Tanh(z);
  }
}

// Each law of the model once; the right-hand sides, Jacobians, rest states and public helpers all
// call these. Where a slope is optional (an out-pointer), it costs transcendental functions that
// a right-hand side does not need.

// The land openings for spool x_v (x_e = clip(x_v, -1, 1)): (x_u + x_e)+ opens P->A and B->T,
// (x_u - x_e)+ opens P->B and A->T; their slopes d/dx_v are 0 where x_v saturates.
struct LandOpenings {
  double pa_bt, pb_at;    // (x_u + x_e)+, (x_u - x_e)+
  double dpa_bt, dpb_at;  // d/dx_v
};
inline LandOpenings Openings(const Msp25Config::Valve& valve, double xv) {
  const bool inside = xv > -1.0 && xv < 1.0;
  const double xe = std::clamp(xv, -1.0, 1.0), xu = valve.underlap;
  return {Positive(xu + xe), Positive(xu - xe), (inside && xu + xe > 0.0) ? 1.0 : 0.0,
          (inside && xu - xe > 0.0) ? -1.0 : 0.0};
}

// The valve flow into a chamber at pressure p through the land pair that connects it to supply
// (opening o_s, supply pressure ps = P_s(t)) and to return (o_r):
// Q = K_v [o_s sq(P_s - p) - o_r sq(p - p_T)] (Q_A with
// o_s = (x_u + x_e)+, o_r = (x_u - x_e)+; Q_B the other way round), dQ/dx_v from the openings'
// slopes, and dQ/dp.
struct PortFlow {
  double q, dq_dxv, dq_dp;
};
// Forced inline, as BulkModulus: with both tanh forms of Msp25Dynamics compiled, GCC made them
// calls (docs/performance.md, "Issue 17, ninth pass").
[[gnu::always_inline]] inline PortFlow ValveFlow(const Msp25Config& c, double kv,
                                                 double open_supply, double open_return,
                                                 double dopen_supply, double dopen_return,
                                                 double p, double ps) {
  const double ptr2 = c.valve.transition_pressure_pa * c.valve.transition_pressure_pa;
  double s_sup, d_sup, s_ret, d_ret;
  SignedRoot(ps - p, ptr2, &s_sup, &d_sup);
  SignedRoot(p - c.supply.return_pressure_pa, ptr2, &s_ret, &d_ret);
  return {kv * (open_supply * s_sup - open_return * s_ret),
          kv * (dopen_supply * s_sup - dopen_return * s_ret),
          kv * (-open_supply * d_sup - open_return * d_ret)};
}

// The flow from chamber A to B past the piston, Q_by + Q_li = k_by sq(Δp) + C_li Δp with
// Δp = p_A - p_B (k_by = s_by C_d A_o sqrt(2/ρ), 0 with the bypass closed), and dQ/dΔp.
inline double CrossFlow(const Msp25Config& c, double k_bypass, double dp, double* slope) {
  const double ptr2 = c.valve.transition_pressure_pa * c.valve.transition_pressure_pa;
  const double cli = c.leakage.cross_piston_m3_s_pa;
  double s, d;
  SignedRoot(dp, ptr2, &s, &d);
  if (slope != nullptr) *slope = k_bypass * d + cli;
  return k_bypass * s + cli * dp;
}

// Friction F_fr(v) = (F_C + (F_S - F_C) exp(-(v/v_S)²)) tanh(v/v_ε) + b v, and dF_fr/dv, given
// t = tanh(v/v_ε) (FrictionForce below computes it; Msp25Dynamics shares it with the damper's
// blend where the two velocities are equal).
// exp(-(v/v_S)²) is exactly 0 beyond (v/v_S)² = 745.13 (the smallest subnormal is e^-744.4), so
// the call is skipped there.
inline double FrictionForceOfTanh(const Msp25Config::Friction& fr, double v, double t,
                                  double* slope) {
  const double vs = fr.stribeck_velocity_m_s, ve = fr.smoothing_velocity_m_s;
  const double r2 = (v / vs) * (v / vs);
  const double stribeck = r2 > 746.0 ? 0.0 : std::exp(-r2);
  const double level = fr.coulomb_n + (fr.static_n - fr.coulomb_n) * stribeck;
  if (slope != nullptr) {
    const double dlevel = (fr.static_n - fr.coulomb_n) * stribeck * (-2.0 * v / (vs * vs));
    *slope = dlevel * t + level * (1.0 - t * t) / ve + fr.viscous_n_s_m;
  }
  return level * t + fr.viscous_n_s_m * v;
}

template <TanhForm form = TanhForm::kLibrary>
inline double FrictionForce(const Msp25Config::Friction& fr, double v, double* slope) {
  return FrictionForceOfTanh(fr, v, Tanh<form>(v / fr.smoothing_velocity_m_s), slope);
}

// End stops beyond ±S/2: F_es = k_es (x ∓ S/2) + c_es v there, 0 inside; dF_es/dx, dF_es/dv.
inline double EndStopForce(const Msp25Config& c, double x, double v, double* dx, double* dv) {
  const double half = 0.5 * c.actuator.stroke_m;
  const bool in_stop = x > half || x < -half;
  if (dx != nullptr) *dx = in_stop ? c.end_stops.stiffness_n_m : 0.0;
  if (dv != nullptr) *dv = in_stop ? c.end_stops.damping_n_s_m : 0.0;
  double f_es = 0.0;
  if (x > half) f_es = c.end_stops.stiffness_n_m * (x - half) + c.end_stops.damping_n_s_m * v;
  if (x < -half) f_es = c.end_stops.stiffness_n_m * (x + half) + c.end_stops.damping_n_s_m * v;
  return f_es;
}

// The damper's steady force F_ss(v) (compression for v > 0) and dF_ss/dv:
//   F_c(v) = c_c2 v + (c_c1 - c_c2) v_kc tanh(v / v_kc),
//   F_r(v) = c_r2 v + (c_r1 - c_r2) v_kr tanh(v / v_kr),
//   σ(v) = (1 + tanh(v / v_b)) / 2,  F_ss = σ F_c + (1 - σ) F_r.
// Equal knees (the bundled specimens) share one tanh, the same value. Given tb = tanh(v / v_b)
// (SteadyDamperForce below computes it).
template <TanhForm form = TanhForm::kLibrary>
inline double SteadyDamperForceOfBlend(const Msp25Config::Damper& dm, double v, double tb,
                                       double* slope) {
  const double kc = dm.compression_knee_m_s, kr = dm.rebound_knee_m_s;
  // std::tanh itself, not Tanh: the knees' arguments are rarely beyond 20.
  const auto tanh = [](double z) {
    if constexpr (form == TanhForm::kExp) {
      return ExpTanh(z);
    } else {
      return std::tanh(z);
    }
  };
  const double tc = tanh(v / kc);
  const double tr = kr == kc ? tc : tanh(v / kr);
  const double fc = dm.compression_high_n_s_m * v +
                    (dm.compression_low_n_s_m - dm.compression_high_n_s_m) * kc * tc;
  const double frb =
      dm.rebound_high_n_s_m * v + (dm.rebound_low_n_s_m - dm.rebound_high_n_s_m) * kr * tr;
  const double vb = dm.blend_velocity_m_s;
  const double sigma = 0.5 * (1.0 + tb);
  if (slope != nullptr) {
    const double dfc = dm.compression_high_n_s_m +
                       (dm.compression_low_n_s_m - dm.compression_high_n_s_m) * (1.0 - tc * tc);
    const double dfrb =
        dm.rebound_high_n_s_m + (dm.rebound_low_n_s_m - dm.rebound_high_n_s_m) * (1.0 - tr * tr);
    const double dsigma = 0.5 * (1.0 - tb * tb) / vb;
    *slope = dsigma * (fc - frb) + sigma * dfc + (1.0 - sigma) * dfrb;
  }
  return sigma * fc + (1.0 - sigma) * frb;
}

template <TanhForm form = TanhForm::kLibrary>
inline double SteadyDamperForce(const Msp25Config::Damper& dm, double v, double* slope) {
  return SteadyDamperForceOfBlend<form>(dm, v, Tanh<form>(v / dm.blend_velocity_m_s), slope);
}

// The gas spring's stiffness dF_gas/dx = F_gas n A_r / (V_g0 - A_r x), given F_gas(x).
inline double GasStiffness(const Msp25Config::Damper& dm, double rod_area, double x, double gas) {
  return gas * dm.gas_polytropic_index * rod_area / (dm.gas_volume_m3 - rod_area * x);
}

}  // namespace rigloop::rig_sim
