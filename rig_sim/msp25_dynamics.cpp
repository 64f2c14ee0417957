#include "rig_sim/msp25_dynamics.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "rig_sim/gas_spring.hpp"
#include "rig_sim/servo_hydraulics.hpp"

namespace rigloop::rig_sim {
namespace {

// Butterworth 4th order as two sections: 2ζ = 2 cos(π/8) and 2 cos(3π/8).
const double kTwoZetaAa1 = 2.0 * std::cos(std::numbers::pi / 8.0);
const double kTwoZetaAa2 = 2.0 * std::cos(3.0 * std::numbers::pi / 8.0);

}  // namespace

Msp25Dynamics::Msp25Dynamics(const Msp25Config& config)
    : c_(config),
      tanh_form_(config.solver.libm_functions ? TanhForm::kLibrary : TanhForm::kExp) {
  kv_ = ValveFlowCoefficient(c_);
  area_ = PistonArea(c_);
  rod_area_ = GasRodArea(c_);
  k_bypass_ = c_.bypass.open ? BypassCoefficient(c_) : 0.0;
  omega_v_ = 2.0 * std::numbers::pi * c_.valve.natural_frequency_hz;
  two_zeta_omega_v_ = 2.0 * c_.valve.damping_ratio * omega_v_;
  tanh_scale_ = omega_v_ / (2.0 * c_.valve.damping_ratio * c_.valve.rate_limit_per_s);
  omega_aa_ = 2.0 * std::numbers::pi * c_.transducers.anti_alias_cutoff_ratio * c_.rates.output_hz;
  frame_ = FrameStatesActive(c_);
  n_ = frame_ ? kMsp25MaxStateCount : kMsp25StateCount;
  const auto& f = c_.disturbances.frame;
  frame_damping_ = 2.0 * f.damping_ratio * std::sqrt(f.stiffness_n_m * f.mass_kg);
  blend_is_friction_ =
      !frame_ && c_.friction.smoothing_velocity_m_s == c_.damper.blend_velocity_m_s;
  if (c_.damper.present && !c_.solver.libm_functions) {
    // The table reaches 5 % of the half stroke past each end stop; beyond it GasSpring uses pow.
    gas_spring_ = std::make_shared<const GasSpring>(
        c_.damper.gas_pressure_pa, rod_area_, c_.damper.gas_volume_m3,
        c_.damper.gas_polytropic_index, 0.525 * c_.actuator.stroke_m);
  }
}

namespace {

// The spool's tanh: std::tanh itself in the library form (main's arithmetic before the choice).
template <TanhForm form>
inline double SpoolTanh(double z) {
  if constexpr (form == TanhForm::kExp) {
    return ExpTanh(z);
  } else {
    return std::tanh(z);
  }
}

// Calls body.template operator()<form>() for the form of `form` (the one test of the form).
template <typename Body>
inline auto WithForm(TanhForm form, Body&& body) {
  if (form == TanhForm::kExp) return body.template operator()<TanhForm::kExp>();
  return body.template operator()<TanhForm::kLibrary>();
}

}  // namespace

void Msp25Dynamics::set_supply_disturbance(const SupplyDisturbance& d) {
  supply_ = d;
  supply_disturbed_ =
      d.ripple_pa[0] != 0.0 || d.ripple_pa[1] != 0.0 || d.ripple_pa[2] != 0.0 || d.drift_pa != 0.0;
}

double Msp25Dynamics::SupplyPressure(double t) const {
  if (!supply_disturbed_) return c_.supply.supply_pressure_pa;
  const double angle = supply_.pumping_omega * t + supply_.shaft_angle;
  double ps = c_.supply.supply_pressure_pa;
  for (int k = 0; k < 3; ++k) ps += supply_.ripple_pa[k] * std::sin((k + 1) * angle);
  return ps + supply_.drift_pa * std::sin(supply_.drift_omega * t + supply_.drift_phase);
}

template <TanhForm form>
inline double Msp25Dynamics::GasForceIn(double x) const {
  if (!c_.damper.present) return 0.0;
  if constexpr (form == TanhForm::kExp) {
    return gas_spring_->Force(x);  // made with the form when a damper is present
  } else {
    const double v0 = c_.damper.gas_volume_m3;
    return c_.damper.gas_pressure_pa * rod_area_ *
           std::pow(v0 / (v0 - rod_area_ * x), c_.damper.gas_polytropic_index);
  }
}

double Msp25Dynamics::GasForce(double x) const {
  return WithForm(tanh_form_, [&]<TanhForm form>() { return GasForceIn<form>(x); });
}

double Msp25Dynamics::LoadCellForce(const double* y) const {
  const double stroke = frame_ ? y[kPosition] - y[kFramePosition] : y[kPosition];
  return y[kDamperForce] + GasForce(stroke);
}

double Msp25Dynamics::LoadCellForceRate(const double* y) const {
  double force = 0.0, rate = 0.0;
  LoadCellForceAndRate(y, &force, &rate);
  return rate;
}

void Msp25Dynamics::LoadCellForceAndRate(const double* y, double* force, double* rate) const {
  WithForm(tanh_form_, [&]<TanhForm form>() { LoadCellForceAndRateIn<form>(y, force, rate); });
}

template <TanhForm form>
void Msp25Dynamics::LoadCellForceAndRateIn(const double* y, double* force,
                                           double* rate_out) const {
  // The specimen's stroke and rate: relative to the crosshead when the frame moves.
  const double x = frame_ ? y[kPosition] - y[kFramePosition] : y[kPosition];
  const double v = frame_ ? y[kVelocity] - y[kFrameVelocity] : y[kVelocity];
  const double fh = y[kDamperForce];
  const double gas = GasForceIn<form>(x);
  *force = fh + gas;
  double rate = -fh / c_.damper.hysteresis_lag_s;
  if (c_.damper.present) {
    const auto& dm = c_.damper;
    rate += SteadyDamperForce<form>(dm, v, nullptr) / dm.hysteresis_lag_s;
    rate += GasStiffness(dm, rod_area_, x, gas) * v;
  }
  *rate_out = rate;
}

double Msp25Dynamics::ValveFlowA(double spool, double p_a) const {
  const LandOpenings o = Openings(c_.valve, spool);
  return ValveFlow(c_, kv_, o.pa_bt, o.pb_at, o.dpa_bt, o.dpb_at, p_a, SupplyPressure(0.0)).q;
}

double Msp25Dynamics::ValveFlowB(double spool, double p_b) const {
  const LandOpenings o = Openings(c_.valve, spool);
  return ValveFlow(c_, kv_, o.pb_at, o.pa_bt, o.dpb_at, o.dpa_bt, p_b, SupplyPressure(0.0)).q;
}

template <TanhForm form>
double Msp25Dynamics::SpoolAccelerationIn(double u, double spool, double spool_velocity) const {
  const double uc = std::clamp(u, -1.0, 1.0);
  const double z = tanh_scale_ * (uc - spool);
  return two_zeta_omega_v_ * (c_.valve.rate_limit_per_s * SpoolTanh<form>(z) - spool_velocity);
}

double Msp25Dynamics::SpoolAcceleration(double u, double spool, double spool_velocity) const {
  return WithForm(tanh_form_, [&]<TanhForm form>() {
    return SpoolAccelerationIn<form>(u, spool, spool_velocity);
  });
}

bool Msp25Dynamics::Rhs(double t, const double* y, double* ydot) {
  double f_gas = 0.0;
  const bool ok = WithForm(tanh_form_, [&]<TanhForm form>() {
    // Spool.
    ydot[kSpool] = y[kSpoolVelocity];
    ydot[kSpoolVelocity] = SpoolAccelerationIn<form>(command_, y[kSpool], y[kSpoolVelocity]);
    return HydraulicRhsIn<form>(t, y[kSpool], y + kPressureA, y + kFramePosition,
                                ydot + kPressureA, ydot + kFramePosition, &f_gas);
  });
  if (!ok) return false;

  // Anti-alias filters.
  const double x = y[kPosition], fh = y[kDamperForce];
  const double w = omega_aa_;
  const double* ax = y + kAntiAliasX;
  double* dax = ydot + kAntiAliasX;
  dax[0] = w * ax[1];
  dax[1] = w * (x - ax[0]) - kTwoZetaAa1 * w * ax[1];
  dax[2] = w * ax[3];
  dax[3] = w * (ax[0] - ax[2]) - kTwoZetaAa2 * w * ax[3];
  const double* af = y + kAntiAliasF;
  double* daf = ydot + kAntiAliasF;
  daf[0] = w * af[1];
  daf[1] = w * (fh + f_gas - af[0]) - kTwoZetaAa1 * w * af[1];
  daf[2] = w * af[3];
  daf[3] = w * (af[0] - af[2]) - kTwoZetaAa2 * w * af[3];
  return true;
}

bool Msp25Dynamics::HydraulicRhs(double t, const double* y, double* ydot, double* gas_force) const {
  return WithForm(tanh_form_, [&]<TanhForm form>() {
    return HydraulicRhsIn<form>(t, y[kSpool], y + kPressureA, y + kFramePosition,
                                ydot + kPressureA, ydot + kFramePosition, gas_force);
  });
}

template <TanhForm form>
bool Msp25Dynamics::HydraulicRhsIn(double t, double xv, const double* h, const double* z,
                                   double* hdot, double* zdot, double* gas_force) const {
  // h and hdot: p_A, p_B, x, v, F_h (the full states kPressureA..kDamperForce); z and zdot: the
  // crosshead's z, ż.
  constexpr int kPa = kPressureA - kPressureA, kPb = kPressureB - kPressureA;
  constexpr int kX = kPosition - kPressureA, kV = kVelocity - kPressureA;
  constexpr int kFh = kDamperForce - kPressureA;
  const double pa = h[kPa], pb = h[kPb];
  const double x = h[kX], v = h[kV], fh = h[kFh];
  // The specimen's stroke and rate (relative to the crosshead with the frame resonance).
  const double xs = frame_ ? x - z[0] : x;
  const double vs = frame_ ? v - z[1] : v;
  const double ps = SupplyPressure(t);

  // Valve lands.
  const LandOpenings o = Openings(c_.valve, xv);
  const double qa = ValveFlow(c_, kv_, o.pa_bt, o.pb_at, o.dpa_bt, o.dpb_at, pa, ps).q;
  const double qb = ValveFlow(c_, kv_, o.pb_at, o.pa_bt, o.dpb_at, o.dpa_bt, pb, ps).q;
  const double q_cross = CrossFlow(c_, k_bypass_, pa - pb, nullptr);

  // Chambers (ChamberVolume's V_0 + A (S/2 ± x), with A computed once).
  const double half = 0.5 * c_.actuator.stroke_m;
  const double va = c_.actuator.dead_volume_m3 + area_ * (half + x);
  const double vb = c_.actuator.dead_volume_m3 + area_ * (half - x);
  if (!(va > 0.0) || !(vb > 0.0)) return false;  // far beyond an end stop: retry smaller
  hdot[kPa] = BulkModulus(c_.oil, pa).value / va * (qa - area_ * v - q_cross);
  hdot[kPb] = BulkModulus(c_.oil, pb).value / vb * (qb + area_ * v + q_cross);

  // Mechanics.
  // tanh(v / v_ε), also the damper's blend tanh(v_s / v_b) where that is the same number.
  const double t_fr = Tanh<form>(v / c_.friction.smoothing_velocity_m_s);
  const double f_fr = FrictionForceOfTanh(c_.friction, v, t_fr, nullptr);
  const double f_es = EndStopForce(c_, x, v, nullptr, nullptr);
  const double f_gas = GasForceIn<form>(xs);
  const double m = c_.actuator.moving_mass_kg;
  hdot[kX] = v;
  hdot[kV] = (area_ * (pa - pb) - f_fr - fh - f_gas - f_es) / m - c_.gravity_m_s2;

  // Damper.
  if (c_.damper.present) {
    const double tb = blend_is_friction_ ? t_fr : Tanh<form>(vs / c_.damper.blend_velocity_m_s);
    const double fss = SteadyDamperForceOfBlend<form>(c_.damper, vs, tb, nullptr);
    hdot[kFh] = (fss - fh) / c_.damper.hysteresis_lag_s;
  } else {
    hdot[kFh] = -fh / c_.damper.hysteresis_lag_s;  // stays at its zero rest value
  }

  // Crosshead.
  if (frame_) {
    const auto& f = c_.disturbances.frame;
    zdot[0] = z[1];
    zdot[1] = (fh + f_gas - f.stiffness_n_m * z[0] - frame_damping_ * z[1]) / f.mass_kg;
  }
  *gas_force = f_gas;
  return true;
}

bool Msp25Dynamics::Jacobian(double t, const double* y, double* jac) {
  return WithForm(tanh_form_, [&]<TanhForm form>() { return JacobianIn<form>(t, y, jac); });
}

template <TanhForm form>
bool Msp25Dynamics::JacobianIn(double t, const double* y, double* jac) {
  const int n = n_;
  auto J = [jac, n](int row, int col) -> double& { return jac[row + col * n]; };
  const double xv = y[kSpool];
  const double pa = y[kPressureA], pb = y[kPressureB];
  const double x = y[kPosition], v = y[kVelocity];
  const double xs = frame_ ? x - y[kFramePosition] : x;
  const double vs = frame_ ? v - y[kFrameVelocity] : v;
  const double ps = SupplyPressure(t);

  // Spool.
  const double uc = std::clamp(command_, -1.0, 1.0);
  J(kSpool, kSpoolVelocity) = 1.0;
  const double t_spool = SpoolTanh<form>(tanh_scale_ * (uc - xv));
  J(kSpoolVelocity, kSpool) = -omega_v_ * omega_v_ * (1.0 - t_spool * t_spool);
  J(kSpoolVelocity, kSpoolVelocity) = -two_zeta_omega_v_;

  // Valve lands: Q_A(x_v, p_A), Q_B(x_v, p_B).
  const LandOpenings o = Openings(c_.valve, xv);
  const PortFlow flow_a = ValveFlow(c_, kv_, o.pa_bt, o.pb_at, o.dpa_bt, o.dpb_at, pa, ps);
  const PortFlow flow_b = ValveFlow(c_, kv_, o.pb_at, o.pa_bt, o.dpb_at, o.dpa_bt, pb, ps);
  const double qa = flow_a.q, dqa_dxv = flow_a.dq_dxv, dqa_dpa = flow_a.dq_dp;
  const double qb = flow_b.q, dqb_dxv = flow_b.dq_dxv, dqb_dpb = flow_b.dq_dp;
  double dq_cross = 0.0;  // d/dp_A; d/dp_B is its negative
  const double q_cross = CrossFlow(c_, k_bypass_, pa - pb, &dq_cross);

  // Chambers.
  const double va = ChamberVolume(c_, x, true), vb = ChamberVolume(c_, x, false);
  if (!(va > 0.0) || !(vb > 0.0)) return false;
  const Beta ba = BulkModulus(c_.oil, pa), bb = BulkModulus(c_.oil, pb);
  const double ra = qa - area_ * v - q_cross;
  const double rb = qb + area_ * v + q_cross;
  J(kPressureA, kSpool) = ba.value / va * dqa_dxv;
  J(kPressureA, kPressureA) = ba.value / va * (dqa_dpa - dq_cross) + ba.slope / va * ra;
  J(kPressureA, kPressureB) = ba.value / va * dq_cross;
  J(kPressureA, kPosition) = -ba.value * ra * area_ / (va * va);
  J(kPressureA, kVelocity) = -ba.value / va * area_;
  J(kPressureB, kSpool) = bb.value / vb * dqb_dxv;
  J(kPressureB, kPressureA) = bb.value / vb * dq_cross;
  J(kPressureB, kPressureB) = bb.value / vb * (dqb_dpb - dq_cross) + bb.slope / vb * rb;
  J(kPressureB, kPosition) = bb.value * rb * area_ / (vb * vb);
  J(kPressureB, kVelocity) = bb.value / vb * area_;

  // Mechanics.
  const double m = c_.actuator.moving_mass_kg;
  double dfr_dv = 0.0, des_dx = 0.0, des_dv = 0.0;
  FrictionForce<form>(c_.friction, v, &dfr_dv);
  EndStopForce(c_, x, v, &des_dx, &des_dv);
  double dgas_dx = 0.0;
  double gas = 0.0;
  if (c_.damper.present) {
    gas = GasForceIn<form>(xs);
    dgas_dx = GasStiffness(c_.damper, rod_area_, xs, gas);
  }
  J(kPosition, kVelocity) = 1.0;
  J(kVelocity, kPressureA) = area_ / m;
  J(kVelocity, kPressureB) = -area_ / m;
  J(kVelocity, kPosition) = -(dgas_dx + des_dx) / m;
  J(kVelocity, kVelocity) = -(dfr_dv + des_dv) / m;
  J(kVelocity, kDamperForce) = -1.0 / m;

  // Damper.
  const double tau = c_.damper.hysteresis_lag_s;
  if (c_.damper.present) {
    double dfss_dv = 0.0;
    SteadyDamperForce<form>(c_.damper, vs, &dfss_dv);
    J(kDamperForce, kVelocity) = dfss_dv / tau;
    if (frame_) J(kDamperForce, kFrameVelocity) = -dfss_dv / tau;
  }
  J(kDamperForce, kDamperForce) = -1.0 / tau;

  // Anti-alias filters.
  const double w = omega_aa_;
  const int ax = kAntiAliasX, af = kAntiAliasF;
  J(ax + 0, ax + 1) = w;
  J(ax + 1, kPosition) = w;
  J(ax + 1, ax + 0) = -w;
  J(ax + 1, ax + 1) = -kTwoZetaAa1 * w;
  J(ax + 2, ax + 3) = w;
  J(ax + 3, ax + 0) = w;
  J(ax + 3, ax + 2) = -w;
  J(ax + 3, ax + 3) = -kTwoZetaAa2 * w;
  J(af + 0, af + 1) = w;
  J(af + 1, kDamperForce) = w;
  J(af + 1, kPosition) = w * dgas_dx;
  J(af + 1, af + 0) = -w;
  J(af + 1, af + 1) = -kTwoZetaAa1 * w;
  J(af + 2, af + 3) = w;
  J(af + 3, af + 0) = w;
  J(af + 3, af + 2) = -w;
  J(af + 3, af + 3) = -kTwoZetaAa2 * w;

  // Crosshead: the gas force depends on x - z.
  if (frame_) {
    const auto& f = c_.disturbances.frame;
    J(kVelocity, kFramePosition) = dgas_dx / m;
    J(af + 1, kFramePosition) = -w * dgas_dx;
    J(kFramePosition, kFrameVelocity) = 1.0;
    J(kFrameVelocity, kPosition) = dgas_dx / f.mass_kg;
    J(kFrameVelocity, kFramePosition) = (-dgas_dx - f.stiffness_n_m) / f.mass_kg;
    J(kFrameVelocity, kFrameVelocity) = -frame_damping_ / f.mass_kg;
    J(kFrameVelocity, kDamperForce) = 1.0 / f.mass_kg;
  }
  return true;
}

Eigen::VectorXd Msp25Dynamics::RestState() const {
  // Solve R_A = 0, R_B = 0 (no flow into either chamber at v = 0) and A (p_A - p_B) = m g +
  // F_gas(0) for (x_v, p_A, p_B) by Newton's method with a finite-difference Jacobian.
  // With the frame resonance the crosshead rests deflected by the gas force, z0 = F_gas(-z0)/k_f
  // (a fixed point: k_f is four orders above the gas stiffness).
  double z_rest = 0.0;
  if (frame_) {
    for (int k = 0; k < 20; ++k) z_rest = GasForce(-z_rest) / c_.disturbances.frame.stiffness_n_m;
  }
  const double gas_rest = GasForce(-z_rest);
  const double load = c_.actuator.moving_mass_kg * c_.gravity_m_s2 + gas_rest;
  auto residual = [&](const double z[3], double r[3]) {
    const double q_cross = CrossFlow(c_, k_bypass_, z[1] - z[2], nullptr);
    r[0] = (ValveFlowA(z[0], z[1]) - q_cross) / kv_;
    r[1] = (ValveFlowB(z[0], z[2]) + q_cross) / kv_;
    r[2] = (area_ * (z[1] - z[2]) - load) / area_ / SupplyPressure(0.0);
  };
  const double mid = 0.5 * (SupplyPressure(0.0) + c_.supply.return_pressure_pa);
  double z[3] = {0.0, mid + 0.5 * load / area_, mid - 0.5 * load / area_};
  const double step[3] = {1e-9, 10.0, 10.0};  // finite-difference steps: spool, Pa, Pa
  for (int iteration = 0; iteration < 50; ++iteration) {
    double r[3];
    residual(z, r);
    if (std::abs(r[0]) + std::abs(r[1]) + std::abs(r[2]) < 1e-12) break;
    double jm[3][3];
    for (int k = 0; k < 3; ++k) {
      double zp[3] = {z[0], z[1], z[2]};
      const double h = step[k];
      zp[k] += h;
      double rp[3];
      residual(zp, rp);
      for (int i = 0; i < 3; ++i) jm[i][k] = (rp[i] - r[i]) / h;
    }
    // Cramer's rule on the 3x3 system jm dz = -r.
    auto det3 = [](const double a[3][3]) {
      return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
             a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
             a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    };
    const double det = det3(jm);
    if (!(std::abs(det) > 0.0)) break;
    double dz[3];
    for (int k = 0; k < 3; ++k) {
      double mk[3][3];
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) mk[i][j] = (j == k) ? -r[i] : jm[i][j];
      }
      dz[k] = det3(mk) / det;
    }
    for (int k = 0; k < 3; ++k) z[k] += dz[k];
  }
  Eigen::VectorXd y = Eigen::VectorXd::Zero(n_);
  y[kSpool] = z[0];
  y[kPressureA] = z[1];
  y[kPressureB] = z[2];
  y[kAntiAliasF + 0] = gas_rest;
  y[kAntiAliasF + 2] = gas_rest;
  if (frame_) y[kFramePosition] = z_rest;
  return y;
}

Eigen::VectorXd Msp25Dynamics::AbsoluteTolerances() const {
  // atol_i = rtol * scale_i: the size below which a state's error no longer matters.
  Eigen::VectorXd scale(n_);
  scale.head(kMsp25StateCount) << 1e-3,  // spool
      1.0,                               // spool velocity, 1/s
      1e3, 1e3,                          // pressures, Pa
      1e-3,                    // position, m (1 mm -> 10 nm at rtol 1e-5, 1/400 of the 3.8 µm LSB)
      1e-2,                    // velocity, m/s
      1e2,                     // damper force, N (-> 1 mN at rtol 1e-5, the force LSB is 0.76 N)
      1e-3, 1e-3, 1e-3, 1e-3,  // anti-alias x, m
      1e3, 1e3, 1e3, 1e3;      // anti-alias force, N (-> 0.1 N at rtol 1e-4)
  // The crosshead moves microns: 1e-5 m -> 1 nm at rtol 1e-4; its velocity 1e-3 m/s.
  if (frame_) scale.tail(2) << 1e-5, 1e-3;
  return c_.solver.relative_tolerance * scale;
}

void SpoolTrack::Advance(double t0, double period, double u, double spool,
                         double spool_velocity) {
  t0_ = t0;
  h_ = period / substeps_;
  x_[0] = spool;
  w_[0] = spool_velocity;
  WithForm(dynamics_->tanh_form(), [&]<TanhForm form>() { AdvanceIn<form>(u); });
}

template <TanhForm form>
void SpoolTrack::AdvanceIn(double u) {
  const Msp25Dynamics& d = *dynamics_;
  for (int k = 0; k < substeps_; ++k) {
    const double x = x_[k], w = w_[k], h = h_;
    const double k1x = w, k1w = d.SpoolAccelerationIn<form>(u, x, w);
    const double k2x = w + 0.5 * h * k1w;
    const double k2w = d.SpoolAccelerationIn<form>(u, x + 0.5 * h * k1x, k2x);
    const double k3x = w + 0.5 * h * k2w;
    const double k3w = d.SpoolAccelerationIn<form>(u, x + 0.5 * h * k2x, k3x);
    const double k4x = w + h * k3w, k4w = d.SpoolAccelerationIn<form>(u, x + h * k3x, k4x);
    x_[k + 1] = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
    w_[k + 1] = w + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
  }
}

double SpoolTrack::Position(double t) const {
  double s = (t - t0_) / h_;
  int k = 0;
  double a = 0.0;
  if (substeps_ == 1) {  // the default: no substep to find, one clamp (the same a as below)
    a = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
  } else {
    if (s < 0.0) s = 0.0;
    if (s > substeps_) s = substeps_;
    k = static_cast<int>(s);
    if (k == substeps_) k = substeps_ - 1;
    a = s - k;
  }
  // Cubic Hermite on [k, k+1] with end values x and slopes h w.
  const double a2 = a * a, a3 = a2 * a;
  const double h00 = 2.0 * a3 - 3.0 * a2 + 1.0, h10 = a3 - 2.0 * a2 + a;
  const double h01 = -2.0 * a3 + 3.0 * a2, h11 = a3 - a2;
  return h00 * x_[k] + h10 * h_ * w_[k] + h01 * x_[k + 1] + h11 * h_ * w_[k + 1];
}

double SpoolTrack::max_abs_position() const {
  double m = 0.0;
  for (int k = 0; k <= substeps_; ++k) m = std::max(m, std::abs(x_[k]));
  return m;
}

Eigen::VectorXd HydraulicSubsystem::Gather(const Eigen::VectorXd& full) const {
  Eigen::VectorXd reduced(count_);
  for (int i = 0; i < count_; ++i) reduced[i] = full[FullIndex(i)];
  return reduced;
}

void HydraulicSubsystem::Scatter(const Eigen::Ref<const Eigen::VectorXd>& reduced,
                                 Eigen::VectorXd* full) const {
  // As Rhs: the first kCount contiguous, then the crosshead's two.
  assert(reduced.size() == count_);
  const double* r = reduced.data();
  double* f = full->data();
  for (int i = 0; i < kCount; ++i) f[kOffset + i] = r[i];
  if (count_ > kCount) {
    f[kFramePosition] = r[kCount];
    f[kFrameVelocity] = r[kCount + 1];
  }
}

bool HydraulicSubsystem::Rhs(double t, const double* y, double* ydot) {
  // The reduced states are the hydraulics' kPressureA..kDamperForce, then the crosshead's z, ż
  // (FullIndex): HydraulicRhsIn reads and writes them in place.
  const double xv = track_->Position(t);
  double f_gas = 0.0;
  return WithForm(dynamics_->tanh_form(), [&]<TanhForm form>() {
    return dynamics_->HydraulicRhsIn<form>(t, xv, y, y + kCount, ydot, ydot + kCount, &f_gas);
  });
}

bool HydraulicSubsystem::Jacobian(double t, const double* y, double* jac) {
  full_[kSpool] = track_->Position(t);
  full_[kSpoolVelocity] = 0.0;
  for (int i = 0; i < count_; ++i) full_[FullIndex(i)] = y[i];
  std::fill(std::begin(full_jac_), std::end(full_jac_), 0.0);
  if (!dynamics_->Jacobian(t, full_, full_jac_)) return false;
  const int n_full = dynamics_->size();
  for (int col = 0; col < count_; ++col) {
    const double* src = full_jac_ + FullIndex(col) * n_full;
    for (int row = 0; row < count_; ++row) jac[row + col * count_] = src[FullIndex(row)];
  }
  return true;
}

AntiAliasFilter::AntiAliasFilter(double omega, double period) : h_(period) {
  const double z1 = kTwoZetaAa1, z2 = kTwoZetaAa2, w = omega;
  auto deriv = [&](const double* s, double in, double* ds) {
    ds[0] = w * s[1];
    ds[1] = w * (in - s[0]) - z1 * w * s[1];
    ds[2] = w * s[3];
    ds[3] = w * (s[0] - s[2]) - z2 * w * s[3];
  };
  // Hermite basis on a = τ / h: h00, h10, h01, h11 (the slopes scaled by h).
  auto basis = [](int k, double a) {
    const double a2 = a * a, a3 = a2 * a;
    switch (k) {
      case 0: return 2 * a3 - 3 * a2 + 1;
      case 1: return a3 - 2 * a2 + a;
      case 2: return -2 * a3 + 3 * a2;
      default: return a3 - a2;
    }
  };
  constexpr int kSub = 1024;
  const double dt = period / kSub;
  // Columns 0..3: unit initial states, no input; 4..7: zero state, basis input k.
  for (int col = 0; col < 8; ++col) {
    double s[4] = {0, 0, 0, 0};
    if (col < 4) s[col] = 1.0;
    auto input = [&](double a) { return col < 4 ? 0.0 : basis(col - 4, a); };
    for (int k = 0; k < kSub; ++k) {
      const double a0 = static_cast<double>(k) / kSub, a1 = static_cast<double>(k + 1) / kSub;
      double k1[4], k2[4], k3[4], k4[4], tmp[4];
      deriv(s, input(a0), k1);
      for (int i = 0; i < 4; ++i) tmp[i] = s[i] + 0.5 * dt * k1[i];
      deriv(tmp, input(0.5 * (a0 + a1)), k2);
      for (int i = 0; i < 4; ++i) tmp[i] = s[i] + 0.5 * dt * k2[i];
      deriv(tmp, input(0.5 * (a0 + a1)), k3);
      for (int i = 0; i < 4; ++i) tmp[i] = s[i] + dt * k3[i];
      deriv(tmp, input(a1), k4);
      for (int i = 0; i < 4; ++i) s[i] += dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    for (int i = 0; i < 4; ++i) {
      if (col < 4) {
        phi_[i][col] = s[i];
      } else {
        g_[col - 4][i] = s[i];
      }
    }
  }
}

void AntiAliasFilter::Reset(double value) {
  s_[0] = value;
  s_[1] = 0.0;
  s_[2] = value;
  s_[3] = 0.0;
}

void AntiAliasFilter::Step(double in0, double slope0, double in1, double slope1) {
  const double u[4] = {in0, h_ * slope0, in1, h_ * slope1};
  double next[4];
  for (int i = 0; i < 4; ++i) {
    double acc = 0.0;
    for (int j = 0; j < 4; ++j) acc += phi_[i][j] * s_[j] + g_[j][i] * u[j];
    next[i] = acc;
  }
  for (int i = 0; i < 4; ++i) s_[i] = next[i];
}

}  // namespace rigloop::rig_sim
