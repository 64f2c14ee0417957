// The continuous-time part of the MSP25 rig model (docs/rig_model.md; its integration:
// docs/rig_sim.md): servo-valve spool, chambers with bypass and leakage, piston mechanics with
// friction and end stops, the damper specimen with its gas spring, and the anti-alias filters of
// the two transducers. The discrete controller and the sampling live in Msp25Rig; this class is
// the OdeSystem it integrates, driven by the held valve command u. SI units; the spool and u are
// normalised (±1 = ±100 %).
//
// States y (15):
//   0 x_v, 1 w_v = dx_v/dt      spool
//   2 p_A, 3 p_B                 chamber pressures (Pa)
//   4 x, 5 v                     piston position (m, up = +, compresses the damper), velocity
//   6 F_h                        damper force lagged by the hysteresis time constant (N)
//   7..10 a_x1..a_x4             anti-alias filter of x (two 2nd-order Butterworth sections)
//   11..14 a_f1..a_f4            anti-alias filter of the load-cell force F_h + F_gas
//   15 z, 16 ż                   crosshead (frame resonance; only with disturbances.frame on and
//                                a specimen fitted, else the state vector ends at 14)
// Equations (u_c = clip(u, -1, 1), x_e = clip(x_v, -1, 1), (z)+ = max(z, 0),
//            sq(Δp) = Δp / (Δp² + p_tr²)^(1/4)):
//   dx_v/dt = w_v
//   dw_v/dt = 2 ζ_v ω_v [ r_max tanh(ω_v (u_c - x_v) / (2 ζ_v r_max)) - w_v ]
//   Q_A = K_v [ (x_u + x_e)+ sq(P_s(t) - p_A) - (x_u - x_e)+ sq(p_A - p_T) ]
//   Q_B = K_v [ (x_u - x_e)+ sq(P_s(t) - p_B) - (x_u + x_e)+ sq(p_B - p_T) ]
//   P_s(t) = P_s + ripple(t) + drift(t)  (SupplyDisturbance; P_s alone when both are off)
//   Q_by = s_by C_d A_o sqrt(2/ρ) sq(p_A - p_B),  Q_li = C_li (p_A - p_B)
//   dp_A/dt = β(p_A) / V_A(x) (Q_A - A v - Q_by - Q_li)
//   dp_B/dt = β(p_B) / V_B(x) (Q_B + A v + Q_by + Q_li)
//   dx/dt = v
//   m dv/dt = A (p_A - p_B) - F_fr(v) - F_h - F_gas(x) - F_es(x, v) - m g
//   dF_h/dt = (F_ss(v) - F_h) / τ_h
//   AA section k (ζ_k = cos(π/8), cos(3π/8); ω_a = 2π ratio f_out), states (s1, s2 = ds1/dt/ω_a):
//     ds1/dt = ω_a s2,  ds2/dt = ω_a (in - s1) - 2 ζ_k ω_a s2
// with the friction F_fr(v), end stops F_es(x, v), damper F_ss(v), gas spring F_gas(x) and bulk
// modulus β(p) of docs/rig_model.md (each one function in servo_hydraulics.hpp, which Rhs,
// Jacobian and RestState share). Without a specimen F_h ≡ 0 and F_gas ≡ 0.
// With the frame resonance the specimen sits between the piston and the crosshead: it sees the
// stroke x - z and the rate v - ż (F_gas(x - z), F_ss(v - ż)), and
//   dz/dt = ż,  m_f dż/dt = F_h + F_gas(x - z) - k_f z - c_f ż,  c_f = 2 ζ_f sqrt(k_f m_f);
// the load cell (between specimen and crosshead) still measures F_h + F_gas.
#pragma once

#include <cassert>
#include <memory>

#include "rig_sim/cvode_solver.hpp"
#include "rig_sim/msp25_config.hpp"
#include "rig_sim/servo_hydraulics.hpp"

namespace rigloop::rig_sim {

class GasSpring;

enum Msp25State : int {
  kSpool = 0,
  kSpoolVelocity,
  kPressureA,
  kPressureB,
  kPosition,
  kVelocity,
  kDamperForce,
  kAntiAliasX,                         // first of 4; the filtered position is state kAntiAliasX + 2
  kAntiAliasF = kAntiAliasX + 4,       // first of 4; the filtered force is kAntiAliasF + 2
  kMsp25StateCount = kAntiAliasF + 4,  // without the frame
  kFramePosition = kMsp25StateCount,   // z, crosshead (only with the frame resonance)
  kFrameVelocity,
  kMsp25MaxStateCount,
};

// The supply pressure's disturbances over one replay (Msp25Config::disturbances), with the
// phases that replay drew: P_s(t) = P_s + sum_k ripple_pa[k] sin((k + 1)(ω_p t + φ)) +
// drift_pa sin(ω_d t + φ_d). All zero: P_s(t) = P_s exactly.
struct SupplyDisturbance {
  double ripple_pa[3] = {0.0, 0.0, 0.0};
  double pumping_omega = 0.0;  // ω_p, rad/s
  double shaft_angle = 0.0;    // φ, rad
  double drift_pa = 0.0;
  double drift_omega = 0.0;  // ω_d, rad/s
  double drift_phase = 0.0;  // φ_d, rad
};

class Msp25Dynamics final : public OdeSystem {
 public:
  // @pre config.Validate() is true.
  explicit Msp25Dynamics(const Msp25Config& config);

  // kMsp25StateCount, or kMsp25MaxStateCount with the frame resonance (FrameStatesActive).
  int size() const override { return n_; }
  bool frame() const { return frame_; }
  bool Rhs(double t, const double* y, double* ydot) override;
  bool Jacobian(double t, const double* y, double* jac) override;
  // The derivatives of the hydraulic and mechanical states alone (p_A, p_B, x, v, F_h and the
  // crosshead's z, ż), the same values as Rhs writes there, and the gas force F_gas of the
  // specimen's stroke; the other entries of ydot are left as they are. False where Rhs is.
  bool HydraulicRhs(double t, const double* y, double* ydot, double* gas_force) const;

  // The spool acceleration dw_v/dt for a held command u (the spool is a one-way cascade: nothing
  // downstream acts on it, so it can be integrated on its own; see SpoolTrack).
  double SpoolAcceleration(double u, double spool, double spool_velocity) const;

  // The valve command held over the current controller period (normalised).
  void set_command(double u) { command_ = u; }
  double command() const { return command_; }

  // The disturbance of the supply pressure for the next replay (default: none).
  void set_supply_disturbance(const SupplyDisturbance& d);
  // P_s(t) (Pa).
  double SupplyPressure(double t) const;

  // The rest state with the piston held at x = 0: spool at the null that balances the leakage,
  // pressures carrying m g + F_gas(0) at the supply pressure P_s(0), filters settled (and the
  // crosshead deflected by the gas force). Also returns the spool position there.
  Eigen::VectorXd RestState() const;

  // Load-cell force F_h + F_gas(x) (N), its time derivative, and the damper gas force alone.
  double LoadCellForce(const double* y) const;
  double LoadCellForceRate(const double* y) const;
  // Both at once (one gas-law evaluation).
  void LoadCellForceAndRate(const double* y, double* force, double* rate) const;
  double GasForce(double x) const;
  // The flows of the last evaluated state are not kept; these are pure helpers for tests.
  double ValveFlowA(double spool, double p_a) const;
  double ValveFlowB(double spool, double p_b) const;

  // Suggested CVODE absolute tolerances for each state (scaled to the state's natural size).
  Eigen::VectorXd AbsoluteTolerances() const;

  // solver.libm_functions as the form of the model's tanh (kLibrary when true).
  TanhForm tanh_form() const { return tanh_form_; }
  // The members above in one form, without a test of the form inside: the public ones choose
  // the form once per call, SpoolTrack once per controller period (defined and instantiated in
  // msp25_dynamics.cpp, its only callers).
  template <TanhForm form>
  double SpoolAccelerationIn(double u, double spool, double spool_velocity) const;
  // HydraulicRhs on the spool position xv, the states p_A, p_B, x, v, F_h at h (derivatives to
  // hdot) and the crosshead's z, ż at z (to zdot; read only with the frame resonance).
  template <TanhForm form>
  bool HydraulicRhsIn(double t, double xv, const double* h, const double* z, double* hdot,
                      double* zdot, double* gas_force) const;

 private:
  template <TanhForm form>
  double GasForceIn(double x) const;
  template <TanhForm form>
  bool JacobianIn(double t, const double* y, double* jac);
  template <TanhForm form>
  void LoadCellForceAndRateIn(const double* y, double* force, double* rate) const;

  Msp25Config c_;
  // solver.libm_functions: libm's tanh and pow, or ExpTanh and the gas spring's table.
  TanhForm tanh_form_;
  std::shared_ptr<const GasSpring> gas_spring_;  // null: pow (or no specimen)
  double kv_, area_, rod_area_, k_bypass_;
  double omega_v_, two_zeta_omega_v_, tanh_scale_;
  double omega_aa_;
  double command_ = 0.0;
  bool frame_ = false;
  int n_ = kMsp25StateCount;
  double frame_damping_ = 0.0;  // c_f
  // The damper's blend tanh(v_s / v_b) is the friction's tanh(v / v_ε), the same number: no
  // frame (v_s = v) and v_b = v_ε (the bundled rigs; half of the tanh below 20 mm/s).
  bool blend_is_friction_ = false;
  bool supply_disturbed_ = false;
  SupplyDisturbance supply_;
};

// The spool's trajectory over one controller period for a held command, integrated by classic
// RK4 on `substeps` equal substeps (local error ~ (ω_v h)^5 / 120 ≈ 2e-7 at the nominal 4096 Hz
// on 2 substeps, 6e-6 on 1; the spool is damped at ζ_v = 0.7, so errors do not accumulate;
// docs/rig_sim.md measures what either means at the transducers) and interpolated by cubic
// Hermite polynomials, so that the hydraulics integrated by CVODE see x_v(t) as a C1 function of
// time inside the period.
class SpoolTrack {
 public:
  static constexpr int kMaxSubsteps = 16;
  // @pre 1 <= substeps <= kMaxSubsteps (Msp25Config::Validate checks solver.spool_substeps).
  SpoolTrack(const Msp25Dynamics& dynamics, int substeps)
      : dynamics_(&dynamics), substeps_(substeps) {
    assert(substeps >= 1 && substeps <= kMaxSubsteps);
  }
  // Integrates from (x_v, w_v) at t0 over [t0, t0 + period] with the command u held.
  void Advance(double t0, double period, double u, double spool, double spool_velocity);
  double Position(double t) const;  // x_v(t), t clamped into the period
  double end_position() const { return x_[substeps_]; }
  double end_velocity() const { return w_[substeps_]; }
  double max_abs_position() const;

 private:
  template <TanhForm form>
  void AdvanceIn(double u);

  const Msp25Dynamics* dynamics_;
  int substeps_;
  double t0_ = 0.0, h_ = 1.0;
  double x_[kMaxSubsteps + 1] = {}, w_[kMaxSubsteps + 1] = {};
};

// The hydraulic and mechanical states p_A, p_B, x, v, F_h (and the crosshead z, ż with the frame
// resonance) (Msp25Dynamics without the spool and the anti-alias filters, which nothing in the
// model feeds back from) as an OdeSystem driven by a SpoolTrack. Its f is continuous across
// controller ticks (x_v(t) is C1, P_s(t) is smooth), so CVODE keeps its history there and needs
// no restart.
class HydraulicSubsystem final : public OdeSystem {
 public:
  static constexpr int kOffset = kPressureA;  // full index = reduced index + kOffset (first 5)
  static constexpr int kCount = kAntiAliasX - kPressureA;  // without the frame
  HydraulicSubsystem(Msp25Dynamics& dynamics, const SpoolTrack& track)
      : dynamics_(&dynamics), track_(&track), count_(kCount + (dynamics.frame() ? 2 : 0)) {}
  int size() const override { return count_; }
  bool Rhs(double t, const double* y, double* ydot) override;
  bool Jacobian(double t, const double* y, double* jac) override;
  // The full state index of reduced index i.
  int FullIndex(int i) const { return i < kCount ? i + kOffset : i - kCount + kFramePosition; }
  // The reduced states out of a full vector, and back into one.
  Eigen::VectorXd Gather(const Eigen::VectorXd& full) const;
  void Scatter(const Eigen::Ref<const Eigen::VectorXd>& reduced, Eigen::VectorXd* full) const;

 private:
  Msp25Dynamics* dynamics_;
  const SpoolTrack* track_;
  int count_;
  double full_[kMsp25MaxStateCount] = {};  // the Jacobian's full state
  double full_jac_[kMsp25MaxStateCount * kMsp25MaxStateCount] = {};
};

// The 4th-order Butterworth anti-alias filter of one transducer (the state equations of
// Msp25Dynamics, kAntiAliasX..), advanced exactly over one controller period for an input that
// is the cubic Hermite interpolant of its values and slopes at the period's ends. The input
// (x(t) or the load-cell force) is smooth within a period, so the interpolation error is below
// h⁴/384 |in''''| (~1e-10 m for road drives): far under the transducer's resolution.
class AntiAliasFilter {
 public:
  // Cut-off omega (rad/s), period h (s). Precomputes the transition matrix and the responses to
  // the four Hermite basis inputs by RK4 on 1024 substeps.
  AntiAliasFilter(double omega, double period);
  // The settled state for a constant input.
  void Reset(double value);
  void Step(double in0, double slope0, double in1, double slope1);
  const double* state() const { return s_; }
  double output() const { return s_[2]; }

 private:
  double phi_[4][4] = {};
  double g_[4][4] = {};  // g_[basis][state]: response to h00, h·h10, h01, h·h11 inputs
  double h_;
  double s_[4] = {};
};

}  // namespace rigloop::rig_sim
