// The continuous-time part of the multi-axis road simulators (docs/rig_sim.md, "Multi-axis rigs"):
// per corner a servo-hydraulic actuator (the MSP25's laws, rig_sim/servo_hydraulics.hpp) whose
// piston carries the wheel pad, a tyre with lift-off, an unsprung mass and a suspension (coil
// spring, the MSP25 specimen's damper law, an optional anti-roll bar) to a rigid body with heave
// and pitch (half car) or heave, pitch and roll (full car). The OdeSystem CVODE integrates; the
// spools are one-way cascades integrated per controller period outside it (SpoolTrack, one per
// actuator), as in the MSP25's cascade formulation. SI units; the spool is normalised.
//
// States y (n_a actuators = corners, n_b = 2 or 3 body coordinates):
//   4i + 0 p_A, 4i + 1 p_B, 4i + 2 x, 4i + 3 v      actuator i (piston + pad, up = +)
//   4 n_a + 2i + 0 z_u, + 1 ż_u                      wheel i, from its rest position
//   4 n_a + 2 n_a + 2k + 0 q_k, + 1 q̇_k              body: q = (z, θ[, φ]) from rest
// Equations (corner i at (x_i, y_i) from the CG; θ nose up, φ left side up; small angles):
//   actuator: dp_A/dt, dp_B/dt as Msp25Dynamics (valve lands at the spool of track i, chambers,
//     bypass, leakage, bulk modulus), dx/dt = v,
//     m_p dv/dt = A (p_A - p_B) - F_fr(v) - F_es(x, v) - F_t,i - m_p g
//   tyre: δ_i = δ_0,i + x_i - z_u,i,  F_t,i = max(0, k_t δ_i + c_t (v_i - ż_u,i)) for δ_i > 0,
//     else 0 (lift-off; δ_0,i k_t = F_t0,i the static contact force)
//   suspension deflection d_i = z_u,i - (z + x_i θ + y_i φ) (compression +),
//     ΔF_s,i = k_s d_i + k_arb (d_i - d_partner) + F_ss(ḋ_i)      (F_ss: the damper law)
//   wheel: m_u z̈_u,i = (F_t,i - F_t0,i) - ΔF_s,i
//   body: m_s z̈ = Σ ΔF_s,i,  I_y θ̈ = Σ x_i ΔF_s,i,  I_x φ̈ = Σ y_i ΔF_s,i
// The static preloads (spring F_s0,i, tyre F_t0,i = F_s0,i + m_u g) balance gravity at rest, so
// body and wheels rest at zero; the pressures carry m_p g + F_t0,i.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rig_sim/cvode_solver.hpp"
#include "rig_sim/msp25_dynamics.hpp"
#include "rig_sim/road_simulator_config.hpp"

namespace rigloop::rig_sim {

class RoadSimulatorDynamics final : public OdeSystem {
 public:
  // @pre config.Validate() is true.
  explicit RoadSimulatorDynamics(const RoadSimulatorConfig& config);
  RoadSimulatorDynamics(const RoadSimulatorDynamics&) = delete;
  RoadSimulatorDynamics& operator=(const RoadSimulatorDynamics&) = delete;

  int size() const override { return n_; }
  bool Rhs(double t, const double* y, double* ydot) override;
  bool Jacobian(double t, const double* y, double* jac) override;

  int actuators() const { return na_; }
  int body_coordinates() const { return nb_; }
  const std::vector<Corner>& corners() const { return corners_; }
  // The spool trajectories the hydraulics read (one per actuator, owned by the caller).
  void set_spool_tracks(std::vector<const SpoolTrack*> tracks) { tracks_ = std::move(tracks); }
  // The spool model (the MSP25's valve law) the tracks integrate.
  const Msp25Dynamics& valve() const { return valve_; }
  // The tracks' RK4 substeps per controller period (the MSP25's solver.spool_substeps is not a
  // key here: the road simulators keep the 2 their figures were measured with).
  static constexpr int kSpoolSubsteps = 2;

  // The rest state (pads, wheels and body at rest, pressures carrying each corner) and each
  // actuator's rest spool position.
  Eigen::VectorXd RestState(std::vector<double>* rest_spool) const;
  Eigen::VectorXd AbsoluteTolerances() const;

  // The true (noise-free, unfiltered) value of every response channel at (t, y), in the order
  // displacements x_i, tyre contact forces F_t,i, wheel accelerations z̈_u,i, body accelerations
  // z̈ + x_i θ̈ + y_i φ̈ at each corner, then at each body point (accelerometers.body_points, at
  // its (x, y)) (m, N, m/s², m/s²). Writes channels() values.
  void Channels(double t, const double* y, double* out);
  int channels() const { return 4 * na_ + static_cast<int>(c_.accelerometers.body_points.size()); }
  // Tyre contact force of corner i at y.
  double TyreForce(int i, const double* y) const;

  int pressure_a(int i) const { return 4 * i; }
  int position(int i) const { return 4 * i + 2; }
  int velocity(int i) const { return 4 * i + 3; }
  int wheel(int i) const { return 4 * na_ + 2 * i; }
  int body(int k) const { return 6 * na_ + 2 * k; }

 private:
  double SpoolAt(int i, double t) const;
  // ΔF_s,i and the damper slope dF_ss/dḋ at corner i.
  double SuspensionForce(int i, const double* y, double* damper_slope) const;
  double Deflection(int i, const double* y, bool rate) const;

  RoadSimulatorConfig c_;
  const Msp25Config& a_;  // c_.actuator
  Msp25Dynamics valve_;
  std::vector<Corner> corners_;
  std::vector<const SpoolTrack*> tracks_;
  int na_ = 0, nb_ = 0, n_ = 0;
  double kv_ = 0.0, area_ = 0.0, k_bypass_ = 0.0, ps_ = 0.0;
  std::vector<double> tyre_preload_, tyre_k_, tyre_c_, spring_k_, arb_k_, m_u_;
  std::vector<const Msp25Config::Damper*> damper_;
  double body_mass_[3] = {0.0, 0.0, 0.0};
  std::vector<double> scratch_;  // Rhs buffer for Channels
};

}  // namespace rigloop::rig_sim
