// The parameters of the MSP25-class servo-hydraulic shock-absorber rig (docs/rig_model.md):
// a plain aggregate with the nominal defaults, Validate(), and the analytic figures derived from
// it (valve coefficient, piston area, oil-column frequency) that the tests check the simulation
// against. All units SI. The field paths are the keys of config/rigs/*.yaml (services/config
// parses them; rig_sim knows no YAML), and Validate() names a bad field by that key.
#pragma once

#include <cstdint>
#include <string>

#include "core/rig_limits.hpp"

namespace rigloop::rig_sim {

// How Msp25Rig integrates the model. kCascade (default, fast): the spool, which nothing
// downstream acts on, is integrated per controller period on its own (RK4 + Hermite
// interpolation) and CVODE integrates the other 13 states across ticks without restarts, since
// their f stays continuous at a command jump. kMonolithic (reference): all 15 states in CVODE,
// CVodeReInit at every jump of the held command, as docs/rig_sim.md describes; about 20x slower.
enum class SolverFormulation { kCascade, kMonolithic };
const char* ToString(SolverFormulation formulation);
// @throws std::invalid_argument for anything but "cascade" or "monolithic".
SolverFormulation SolverFormulationFromString(const std::string& text);

struct Msp25Config {
  std::string rig_id = "msp25-sim";
  core::RigLimits limits;  // stroke 0.120 m, 2 m/s, 24 kN; validated against the geometry

  struct Rates {
    double controller_hz = 4096.0;  // f_c; an integer multiple of output_hz
    double output_hz = 1024.0;      // drive and response sample rate
  } rates;

  struct Supply {
    double supply_pressure_pa = 28e6;  // P_s
    double return_pressure_pa = 0.5e6;  // p_T
  } supply;

  struct Valve {
    double rated_flow_m3_s = 1.5e-3;        // Q_N = 90 l/min
    double rated_pressure_drop_pa = 7e6;    // Δp_N, total over both lands
    double natural_frequency_hz = 150.0;    // ω_v / 2π
    double damping_ratio = 0.7;             // ζ_v
    double rate_limit_per_s = 600.0;        // r_max, spool travel (normalised) per second
    double underlap = 0.005;                // x_u, normalised spool travel
    double transition_pressure_pa = 1e5;    // p_tr of the regularised square root
  } valve;

  struct Actuator {
    double bore_m = 0.050;
    double rod_m = 0.037;          // double rod: both sides have this rod
    double stroke_m = 0.25;        // S, total; end stops at ±S/2
    double dead_volume_m3 = 60e-6;  // V_d per side
    double moving_mass_kg = 12.0;
  } actuator;

  struct Oil {
    double bulk_modulus_pa = 1.2e9;     // β_oil (effective, hoses included)
    double density_kg_m3 = 860.0;       // ρ
    double air_fraction = 0.0;          // ε of the entrained-air law; 0 disables it
    double atmospheric_pressure_pa = 1.01325e5;  // p_a
  } oil;

  struct Leakage {
    double cross_piston_m3_s_pa = 1e-13;  // C_li
  } leakage;

  struct Bypass {
    bool open = false;                     // s_by
    double orifice_diameter_m = 1.6e-3;    // d_o
    double discharge_coefficient = 0.65;   // C_d
  } bypass;

  struct Friction {
    double coulomb_n = 40.0;             // F_C
    double static_n = 60.0;              // F_S
    double stribeck_velocity_m_s = 0.01;  // v_S
    double viscous_n_s_m = 200.0;        // b
    double smoothing_velocity_m_s = 1e-3;  // v_ε
  } friction;

  struct Damper {
    bool present = true;  // false: no specimen (no damper force, no gas spring)
    double rebound_low_n_s_m = 8000.0;       // c_r1
    double rebound_high_n_s_m = 1500.0;      // c_r2
    double rebound_knee_m_s = 0.1;           // v_kr
    double compression_low_n_s_m = 3000.0;   // c_c1
    double compression_high_n_s_m = 1000.0;  // c_c2
    double compression_knee_m_s = 0.1;       // v_kc
    double blend_velocity_m_s = 1e-3;        // velocity scale of the rebound/compression blend
    double hysteresis_lag_s = 1e-3;          // τ_h
    double gas_pressure_pa = 0.5e6;          // p_g0
    double gas_rod_m = 0.020;                // damper rod diameter
    double gas_volume_m3 = 120e-6;           // V_g0
    double gas_polytropic_index = 1.2;       // n
  } damper;

  struct EndStops {
    double stiffness_n_m = 2e7;       // k_es
    double damping_n_s_m = 2e4;       // c_es
    // Kept free between the stroke limit and each end stop: limits.stroke_m may not exceed
    // S/2 - margin_m. 5 mm covers the overshoot of a drive at the limits (docs/rig_sim.md).
    double margin_m = 0.005;
  } end_stops;

  double gravity_m_s2 = 9.81;

  struct Controller {
    double proportional_per_m = 17.9;   // K_p
    double integral_per_m_s = 56.0;     // K_i
    double derivative_s_per_m = 0.0;    // K_d
    double derivative_filter_hz = 500.0;  // cut-off of D_f
    double feedforward_gain_per_m = 375.0;  // G_ff
    double feedforward_highpass_hz = 200.0;  // f_hp = ω_hp / 2π
  } controller;

  struct Channel {
    double range = 0.125;      // full scale ± (m or N)
    int bits = 16;             // q = 2 range / 2^bits
    double noise_std = 2e-6;   // σ of the white noise before quantisation (m or N)
  };
  struct Transducers {
    Channel displacement{0.125, 16, 2e-6};
    Channel force{25e3, 16, 2.0};
    double anti_alias_cutoff_ratio = 0.25;  // 4th-order Butterworth cut-off / output_hz
  } transducers;

  std::uint64_t seed = 1;  // mixed with PlayOptions::noise_stream

  // The disturbances of a real rig (docs/rig_sim.md, "Disturbances"), each off by its switch
  // (all off in the nominal config). None is synchronous with the drive: every phase is drawn
  // from the replay's own stream (seed and PlayOptions::noise_stream, as the transducer noise),
  // so two replays of the same drive see different disturbance phases.
  struct SupplyRipple {
    // P_s(t) += sum_k a_k sin(k (2π f_p t + φ)), f_p = pistons · shaft_speed_rpm / 60 (the
    // pumping frequency; k = 1, 2, 3), φ the shaft angle at the start of the replay. Enters
    // through the supply pressure into the valve's flow law.
    bool enabled = false;
    int pistons = 9;
    double shaft_speed_rpm = 1450.0;
    double fundamental_pa = 1.5e5;      // a_1
    double second_harmonic_pa = 0.6e5;  // a_2
    double third_harmonic_pa = 0.3e5;   // a_3
  };
  struct SupplyDrift {
    // P_s(t) += a_d sin(2π t / T_d + φ_d): over one replay a random level and slope.
    bool enabled = false;
    double amplitude_pa = 1e5;  // a_d
    double period_s = 600.0;    // T_d
  };
  struct MainsPickup {
    // Added to each measured channel before quantisation: a sin(2π f_m t + φ_m), one mains
    // phase φ_m for both channels. The controller sees it too (it closes the loop on x_m).
    bool enabled = false;
    double frequency_hz = 50.0;      // f_m
    double displacement_m = 2.5e-6;  // peak on the displacement channel
    double force_n = 0.5;            // peak on the force channel
  };
  struct FrameResonance {
    // The crosshead that carries the load cell and the specimen's upper end, a mass m_f on the
    // frame's stiffness k_f with damping ratio ζ_f (two more states z, ż): the specimen sees the
    // stroke x - z, the load cell measures the specimen force. Needs the specimen (damper).
    bool enabled = false;
    double mass_kg = 40.0;         // m_f
    double stiffness_n_m = 1.0e8;  // k_f
    double damping_ratio = 0.02;   // ζ_f
  };
  struct Disturbances {
    SupplyRipple supply_ripple;
    SupplyDrift supply_drift;
    MainsPickup mains_pickup;
    FrameResonance frame;
  } disturbances;

  struct Solver {
    double relative_tolerance = 1e-4;
    double max_step_s = 0.0;  // 0: the controller period bounds every step anyway
    // CVODE's highest BDF order (1..5) and the cascade's RK4 substeps of the spool per controller
    // period (1..16): 4 and 1 are as accurate at the transducers as 5 and 2 and 6 % cheaper
    // (docs/rig_sim.md, "Solver settings").
    int max_order = 4;
    int spool_substeps = 1;
    // true: libm's tanh and pow (the gas spring) in the model's laws; false: tanh from one exp
    // and the gas spring from a table and a series, each within a few ulp (absolute, for tanh)
    // of libm's, 6.7 % fewer instructions for a replay. Not a different model: a different
    // rounding of the same one; false is the default because on means of 40 runs per figure it
    // is no worse than libm's (docs/rig_sim.md, "Solver settings"). A rig.yaml written before
    // the key ran on libm and is read so (LoadRecordedRigConfig).
    bool libm_functions = false;
    SolverFormulation formulation = SolverFormulation::kCascade;
  } solver;

  // Returns true when every field is in range. On failure writes "<key> = <value>: <reason>" to
  // *error (key as in the YAML, e.g. "valve.damping_ratio") when error != nullptr.
  bool Validate(std::string* error) const;
};

// Figures derived from the parameters (checked in docs/rig_sim.md, "Checked against analytic figures").
double ValveFlowCoefficient(const Msp25Config& c);   // K_v = Q_N / sqrt(Δp_N / 2), m³/(s·Pa^½)
double PistonArea(const Msp25Config& c);             // A = π/4 (bore² - rod²), m²
// The velocity of the unloaded piston with the valve fully open, both lands sharing
// P_s - p_T: K_v sqrt((P_s - p_T) / 2) / A, m/s.
double NoLoadVelocity(const Msp25Config& c);
double GasRodArea(const Msp25Config& c);             // A_rod, m²
double BypassCoefficient(const Msp25Config& c);      // C_d A_o sqrt(2/ρ), m³/(s·Pa^½)
double ChamberVolume(const Msp25Config& c, double x, bool side_a);  // V_A or V_B at x, m³
// Hydraulic stiffness k_h = β A² (1/V_A + 1/V_B) at piston position x (N/m); at mid-stroke this is
// 4 β A² / V_t with V_t = V_A + V_B.
double HydraulicStiffness(const Msp25Config& c, double x);
// Oil-column frequency f_h = sqrt(k_h / m) / 2π (Hz).
double OilColumnFrequencyHz(const Msp25Config& c, double x);
// The pump's pumping frequency f_p = pistons · shaft_speed_rpm / 60 (Hz).
double PumpingFrequencyHz(const Msp25Config& c);
// The frame's undamped natural frequency sqrt(k_f / m_f) / 2π (Hz).
double FrameFrequencyHz(const Msp25Config& c);
// True when the frame resonance adds its two states (enabled and a specimen fitted).
bool FrameStatesActive(const Msp25Config& c);

}  // namespace rigloop::rig_sim
