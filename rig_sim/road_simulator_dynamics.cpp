#include "rig_sim/road_simulator_dynamics.hpp"

#include <algorithm>
#include <cmath>

#include "rig_sim/servo_hydraulics.hpp"

namespace rigloop::rig_sim {
namespace {

// The actuator's parameters as the MSP25 model sees them: no specimen, no disturbances, libm's
// tanh for the spool (the road simulators' figures were measured so; docs/rig_sim.md).
Msp25Config ValveModelConfig(const RoadSimulatorConfig& c) {
  Msp25Config a = c.actuator;
  a.damper.present = false;
  a.disturbances = Msp25Config::Disturbances{};
  a.solver.libm_functions = true;
  return a;
}

}  // namespace

RoadSimulatorDynamics::RoadSimulatorDynamics(const RoadSimulatorConfig& config)
    : c_(config), a_(c_.actuator), valve_(ValveModelConfig(config)), corners_(CornersOf(config)) {
  na_ = static_cast<int>(corners_.size());
  nb_ = c_.layout == VehicleLayout::kFullCar ? 3 : 2;
  n_ = 6 * na_ + 2 * nb_;
  kv_ = ValveFlowCoefficient(a_);
  area_ = PistonArea(a_);
  k_bypass_ = a_.bypass.open ? BypassCoefficient(a_) : 0.0;
  ps_ = a_.supply.supply_pressure_pa;
  for (const Corner& corner : corners_) {
    const RoadSimulatorConfig::Axle& axle = corner.front ? c_.front : c_.rear;
    tyre_preload_.push_back(StaticTyreLoad(c_, corner));
    tyre_k_.push_back(axle.tyre_stiffness_n_m);
    tyre_c_.push_back(axle.tyre_damping_n_s_m);
    spring_k_.push_back(axle.spring_n_m);
    arb_k_.push_back(corner.partner >= 0 ? axle.anti_roll_bar_n_m : 0.0);
    m_u_.push_back(axle.unsprung_mass_kg);
    damper_.push_back(&axle.damper);
  }
  body_mass_[0] = c_.body.sprung_mass_kg;
  body_mass_[1] = c_.body.pitch_inertia_kg_m2;
  body_mass_[2] = c_.body.roll_inertia_kg_m2;
  scratch_.assign(static_cast<std::size_t>(n_), 0.0);
}

double RoadSimulatorDynamics::SpoolAt(int i, double t) const {
  return tracks_.empty() ? 0.0 : tracks_[static_cast<std::size_t>(i)]->Position(t);
}

double RoadSimulatorDynamics::TyreForce(int i, const double* y) const {
  const std::size_t k = static_cast<std::size_t>(i);
  const double compression = y[position(i)] - y[wheel(i)];             // δ - δ_0
  if (tyre_preload_[k] + tyre_k_[k] * compression <= 0.0) return 0.0;  // δ <= 0: lifted off
  const double f =
      tyre_preload_[k] + tyre_k_[k] * compression + tyre_c_[k] * (y[velocity(i)] - y[wheel(i) + 1]);
  return f > 0.0 ? f : 0.0;
}

double RoadSimulatorDynamics::Deflection(int i, const double* y, bool rate) const {
  const Corner& corner = corners_[static_cast<std::size_t>(i)];
  const int d = rate ? 1 : 0;
  double z_body = y[body(0) + d] + corner.x_m * y[body(1) + d];
  if (nb_ == 3) z_body += corner.y_m * y[body(2) + d];
  return y[wheel(i) + d] - z_body;
}

double RoadSimulatorDynamics::SuspensionForce(int i, const double* y, double* damper_slope) const {
  const std::size_t k = static_cast<std::size_t>(i);
  const Corner& corner = corners_[k];
  const double d = Deflection(i, y, false);
  double f = spring_k_[k] * d;
  if (corner.partner >= 0) f += arb_k_[k] * (d - Deflection(corner.partner, y, false));
  return f + SteadyDamperForce(*damper_[k], Deflection(i, y, true), damper_slope);
}

bool RoadSimulatorDynamics::Rhs(double t, const double* y, double* ydot) {
  const double m_p = a_.actuator.moving_mass_kg, g = a_.gravity_m_s2;
  double body_force[3] = {0.0, 0.0, 0.0};
  for (int i = 0; i < na_; ++i) {
    const double pa = y[pressure_a(i)], pb = y[pressure_a(i) + 1];
    const double x = y[position(i)], v = y[velocity(i)];
    const LandOpenings o = Openings(a_.valve, SpoolAt(i, t));
    const double qa = ValveFlow(a_, kv_, o.pa_bt, o.pb_at, o.dpa_bt, o.dpb_at, pa, ps_).q;
    const double qb = ValveFlow(a_, kv_, o.pb_at, o.pa_bt, o.dpb_at, o.dpa_bt, pb, ps_).q;
    const double q_cross = CrossFlow(a_, k_bypass_, pa - pb, nullptr);
    const double va = ChamberVolume(a_, x, true), vb = ChamberVolume(a_, x, false);
    if (!(va > 0.0) || !(vb > 0.0)) return false;  // far beyond an end stop: retry smaller
    ydot[pressure_a(i)] = BulkModulus(a_.oil, pa).value / va * (qa - area_ * v - q_cross);
    ydot[pressure_a(i) + 1] = BulkModulus(a_.oil, pb).value / vb * (qb + area_ * v + q_cross);
    const double f_t = TyreForce(i, y);
    const double f_fr = FrictionForce(a_.friction, v, nullptr);
    const double f_es = EndStopForce(a_, x, v, nullptr, nullptr);
    ydot[position(i)] = v;
    ydot[velocity(i)] = (area_ * (pa - pb) - f_fr - f_es - f_t) / m_p - g;

    const std::size_t k = static_cast<std::size_t>(i);
    const double f_s = SuspensionForce(i, y, nullptr);
    ydot[wheel(i)] = y[wheel(i) + 1];
    ydot[wheel(i) + 1] = (f_t - tyre_preload_[k] - f_s) / m_u_[k];
    const Corner& corner = corners_[k];
    body_force[0] += f_s;
    body_force[1] += corner.x_m * f_s;
    body_force[2] += corner.y_m * f_s;
  }
  for (int b = 0; b < nb_; ++b) {
    ydot[body(b)] = y[body(b) + 1];
    ydot[body(b) + 1] = body_force[b] / body_mass_[b];
  }
  return true;
}

bool RoadSimulatorDynamics::Jacobian(double t, const double* y, double* jac) {
  const int n = n_;
  auto J = [jac, n](int row, int col) -> double& { return jac[row + col * n]; };
  const double m_p = a_.actuator.moving_mass_kg;
  // d(ΔF_s,i)/dy, one row per corner, to build the wheel and body rows from.
  Eigen::MatrixXd dfs = Eigen::MatrixXd::Zero(na_, n_);
  for (int i = 0; i < na_; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const double pa = y[pressure_a(i)], pb = y[pressure_a(i) + 1];
    const double x = y[position(i)], v = y[velocity(i)];
    const int ia = pressure_a(i), ib = ia + 1, ix = position(i), iv = velocity(i);
    const int iz = wheel(i), iw = iz + 1;

    // Chambers (as Msp25Dynamics::Jacobian).
    const LandOpenings o = Openings(a_.valve, SpoolAt(i, t));
    const PortFlow flow_a = ValveFlow(a_, kv_, o.pa_bt, o.pb_at, o.dpa_bt, o.dpb_at, pa, ps_);
    const PortFlow flow_b = ValveFlow(a_, kv_, o.pb_at, o.pa_bt, o.dpb_at, o.dpa_bt, pb, ps_);
    double dq_cross = 0.0;
    const double q_cross = CrossFlow(a_, k_bypass_, pa - pb, &dq_cross);
    const double va = ChamberVolume(a_, x, true), vb = ChamberVolume(a_, x, false);
    if (!(va > 0.0) || !(vb > 0.0)) return false;
    const Beta ba = BulkModulus(a_.oil, pa), bb = BulkModulus(a_.oil, pb);
    const double ra = flow_a.q - area_ * v - q_cross;
    const double rb = flow_b.q + area_ * v + q_cross;
    J(ia, ia) = ba.value / va * (flow_a.dq_dp - dq_cross) + ba.slope / va * ra;
    J(ia, ib) = ba.value / va * dq_cross;
    J(ia, ix) = -ba.value * ra * area_ / (va * va);
    J(ia, iv) = -ba.value / va * area_;
    J(ib, ia) = bb.value / vb * dq_cross;
    J(ib, ib) = bb.value / vb * (flow_b.dq_dp - dq_cross) + bb.slope / vb * rb;
    J(ib, ix) = bb.value * rb * area_ / (vb * vb);
    J(ib, iv) = bb.value / vb * area_;

    // Tyre: dF_t/d(x, v, z_u, ż_u) while in contact.
    double dt_dx = 0.0, dt_dv = 0.0;
    if (TyreForce(i, y) > 0.0) {
      dt_dx = tyre_k_[k];
      dt_dv = tyre_c_[k];
    }
    // Piston and pad.
    double dfr_dv = 0.0, des_dx = 0.0, des_dv = 0.0;
    FrictionForce(a_.friction, v, &dfr_dv);
    EndStopForce(a_, x, v, &des_dx, &des_dv);
    J(ix, iv) = 1.0;
    J(iv, ia) = area_ / m_p;
    J(iv, ib) = -area_ / m_p;
    J(iv, ix) = -(des_dx + dt_dx) / m_p;
    J(iv, iv) = -(dfr_dv + des_dv + dt_dv) / m_p;
    J(iv, iz) = dt_dx / m_p;
    J(iv, iw) = dt_dv / m_p;

    // Suspension force: springs on the deflections, the damper on the deflection rate.
    const Corner& corner = corners_[k];
    const double geometry[3] = {1.0, corner.x_m, corner.y_m};
    double slope = 0.0;
    SuspensionForce(i, y, &slope);
    const double k_own = spring_k_[k] + arb_k_[k];
    dfs(i, iz) += k_own;
    dfs(i, iw) += slope;
    for (int b = 0; b < nb_; ++b) {
      dfs(i, body(b)) -= k_own * geometry[b];
      dfs(i, body(b) + 1) -= slope * geometry[b];
    }
    if (corner.partner >= 0) {
      const Corner& other = corners_[static_cast<std::size_t>(corner.partner)];
      const double other_geometry[3] = {1.0, other.x_m, other.y_m};
      dfs(i, wheel(corner.partner)) -= arb_k_[k];
      for (int b = 0; b < nb_; ++b) dfs(i, body(b)) += arb_k_[k] * other_geometry[b];
    }

    // Wheel: m_u z̈_u = F_t - F_t0 - ΔF_s.
    J(iz, iw) = 1.0;
    for (int col = 0; col < n_; ++col) J(iw, col) = -dfs(i, col) / m_u_[k];
    J(iw, ix) += dt_dx / m_u_[k];
    J(iw, iv) += dt_dv / m_u_[k];
    J(iw, iz) -= dt_dx / m_u_[k];
    J(iw, iw) -= dt_dv / m_u_[k];
  }
  // Body: M q̈ = Σ g_i ΔF_s,i.
  for (int b = 0; b < nb_; ++b) {
    J(body(b), body(b) + 1) = 1.0;
    for (int i = 0; i < na_; ++i) {
      const Corner& corner = corners_[static_cast<std::size_t>(i)];
      const double g = b == 0 ? 1.0 : (b == 1 ? corner.x_m : corner.y_m);
      for (int col = 0; col < n_; ++col) J(body(b) + 1, col) += g * dfs(i, col) / body_mass_[b];
    }
  }
  return true;
}

Eigen::VectorXd RoadSimulatorDynamics::RestState(std::vector<double>* rest_spool) const {
  // Each actuator rests at x = 0 carrying its pad and its corner: the MSP25's rest state (spool
  // at the null that balances the leakage, pressures carrying the load) for a moving mass whose
  // weight is that load.
  Eigen::VectorXd y = Eigen::VectorXd::Zero(n_);
  if (rest_spool != nullptr) rest_spool->assign(static_cast<std::size_t>(na_), 0.0);
  for (int i = 0; i < na_; ++i) {
    Msp25Config loaded = ValveModelConfig(c_);
    loaded.actuator.moving_mass_kg +=
        tyre_preload_[static_cast<std::size_t>(i)] / loaded.gravity_m_s2;
    const Eigen::VectorXd rest = Msp25Dynamics(loaded).RestState();
    y[pressure_a(i)] = rest[kPressureA];
    y[pressure_a(i) + 1] = rest[kPressureB];
    if (rest_spool != nullptr) (*rest_spool)[static_cast<std::size_t>(i)] = rest[kSpool];
  }
  return y;
}

Eigen::VectorXd RoadSimulatorDynamics::AbsoluteTolerances() const {
  // atol = rtol * scale, the scales of the MSP25 for the actuator; wheel and body move
  // millimetres to centimetres (1e-3 m -> 0.1 µm at rtol 1e-4).
  Eigen::VectorXd scale(n_);
  for (int i = 0; i < na_; ++i) scale.segment(4 * i, 4) << 1e3, 1e3, 1e-3, 1e-2;
  for (int i = 0; i < na_; ++i) scale.segment(wheel(i), 2) << 1e-3, 1e-2;
  for (int b = 0; b < nb_; ++b) scale.segment(body(b), 2) << 1e-3, 1e-2;
  return a_.solver.relative_tolerance * scale;
}

void RoadSimulatorDynamics::Channels(double t, const double* y, double* out) {
  Rhs(t, y, scratch_.data());
  const double* ydot = scratch_.data();
  for (int i = 0; i < na_; ++i) {
    const Corner& corner = corners_[static_cast<std::size_t>(i)];
    out[i] = y[position(i)];
    out[na_ + i] = TyreForce(i, y);
    out[2 * na_ + i] = ydot[wheel(i) + 1];
    double a_body = ydot[body(0) + 1] + corner.x_m * ydot[body(1) + 1];
    if (nb_ == 3) a_body += corner.y_m * ydot[body(2) + 1];
    out[3 * na_ + i] = a_body;
  }
  const auto& points = c_.accelerometers.body_points;
  for (std::size_t p = 0; p < points.size(); ++p) {
    double a_point = ydot[body(0) + 1] + points[p].x_m * ydot[body(1) + 1];
    if (nb_ == 3) a_point += points[p].y_m * ydot[body(2) + 1];
    out[4 * na_ + static_cast<int>(p)] = a_point;
  }
}

}  // namespace rigloop::rig_sim
