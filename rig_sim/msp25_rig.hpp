// The simulated MSP25-class rig as a Plant: the continuous model of Msp25Dynamics integrated by
// CVODE from controller tick to controller tick, closed by the rig's discrete PID + high-pass
// feed-forward controller with a zero-order hold into the valve, sampled through the seeded,
// quantised transducers. See docs/rig_sim.md.
//
// Controller (period T_c = 1 / rates.controller_hz; r is the drive, linearly interpolated from
// the output rate to the controller rate; x_m the measured displacement at the tick):
//   e_k = r_k - x_m,k
//   HP_k = [(2/T_c - ω_hp) HP_{k-1} + (2/T_c) (r_k - r_{k-1})] / (2/T_c + ω_hp)      (Tustin)
//   D_k  = [(2/T_c - ω_d) D_{k-1} + (2/T_c) ω_d (e_k - e_{k-1})] / (2/T_c + ω_d)
//   u_k  = clip(K_p e_k + K_i I_k + K_d D_k + G_ff HP_k, -1, 1),
//   I_k  = I_{k-1} + T_c e_k unless that would push an already saturated u further (anti-windup).
// u_k is held over [t_k, t_k+1). Integration (Msp25Config::solver.formulation): cascade (default)
// integrates the spool per period outside CVODE and lets CVODE carry the hydraulics across ticks
// without restarts; monolithic integrates all 15 states in CVODE with a CVodeReInit at every tick
// where u changes. Both stop exactly at every tick (CVodeSetStopTime).
// Transducers: x_m = q round((AA(x) + n) / q), n ~ N(0, σ²) drawn per controller tick (the
// controller and the recorded response see the same measurement); the force likewise per output
// sample. Every Play starts from the rest state (x = 0, in static equilibrium, at the supply
// pressure of the replay's start).
// Disturbances (Msp25Config::disturbances, each off by its switch; docs/rig_sim.md): the supply
// ripple and drift enter the valve's flow law through P_s(t), the frame adds the crosshead's two
// states, the mains pickup adds to both measured channels before quantisation; every phase is
// drawn from the replay's noise stream (Disturbances()), so it is asynchronous to the drive.
// Safety: a drive is first checked by core::CheckDrive (rig_sim::RequireSafeDrive); then the
// replay is computed and released only if the piston stayed within limits.stroke_m and
// limits.velocity_m_s at every controller tick (the motion guard): a drive within its own limits
// can still make the closed loop overshoot them (a velocity step asks for infinite
// acceleration). A refused replay throws and returns nothing, as if never played.
#pragma once

#include <Eigen/Core>

#include "rig_sim/cvode_solver.hpp"
#include "rig_sim/msp25_config.hpp"
#include "rig_sim/msp25_dynamics.hpp"
#include "rig_sim/plant.hpp"

namespace rigloop::rig_sim {

// A replay with the internal states sampled at the output rate (for `rigloop simulate
// --all-states` and the tests).
struct Msp25Trace {
  PlantResponse response;
  Eigen::VectorXd spool;          // x_v, normalised
  Eigen::VectorXd pressure_a_pa;  // p_A
  Eigen::VectorXd pressure_b_pa;  // p_B
  Eigen::VectorXd velocity_m_s;   // v
  Eigen::VectorXd position_m;     // x, true (unfiltered, noise-free)
  Eigen::VectorXd command;        // u held after the sample instant, normalised
  // The transducers' signals after the anti-alias filters, before the noise, the mains pickup
  // and the quantisation (what the integrator's accuracy is measured on, bench/rig_sim_accuracy).
  Eigen::VectorXd filtered_displacement_m;
  Eigen::VectorXd filtered_force_n;
  double peak_position_m = 0.0;   // max |x| over every controller tick
  double peak_velocity_m_s = 0.0; // max |v| over every controller tick
  CvodeStats solver;              // integrator counters of this replay
};

// The disturbances one replay sees (Msp25Config::disturbances) with the phases it drew from its
// noise stream: the supply pressure's ripple and drift, and the mains pickup added to both
// measured channels, x_m += pickup_x sin(mains_omega t + mains_phase) (force likewise).
struct ReplayDisturbances {
  SupplyDisturbance supply;
  double mains_omega = 0.0, mains_phase = 0.0;  // rad/s, rad
  double pickup_x = 0.0, pickup_f = 0.0;        // peak, m and N; 0 when off
};

class Msp25Rig final : public Plant {
 public:
  // @throws std::invalid_argument naming the field if !config.Validate().
  explicit Msp25Rig(Msp25Config config);

  const std::string& rig_id() const override { return config_.rig_id; }
  double sample_rate_hz() const override { return config_.rates.output_hz; }
  core::RigLimits limits() const override { return config_.limits; }
  // sqrt(sigma^2 + q^2 / 12) of the displacement channel, q = 2 range / 2^bits: the white noise
  // added after the anti-alias filter, then the quantiser (2.28 um for the bundled rigs).
  double measurement_noise_rms_m() const override;

  PlantResponse Play(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                     const PlayOptions& options) override;
  // As Play, with the internal states. Same preconditions and throws.
  Msp25Trace PlayTrace(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                       const PlayOptions& options);

  const Msp25Config& config() const { return config_; }
  // The disturbances a Play with this noise stream sees (asynchronous to the drive: every phase
  // comes from the stream, mixed with the config's seed).
  ReplayDisturbances Disturbances(std::uint64_t noise_stream) const;
  // The rest state Play starts from (Msp25Dynamics::RestState()).
  const Eigen::VectorXd& rest_state() const { return rest_state_; }

 private:
  Msp25Config config_;
  Eigen::VectorXd rest_state_;
};

}  // namespace rigloop::rig_sim
