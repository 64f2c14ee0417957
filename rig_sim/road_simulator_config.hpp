// The parameters of the multi-axis road simulators (docs/rig_sim.md, "Multi-axis rigs"): a two-post
// rig under a half vehicle (front and rear wheel of one side, body heave and pitch) and a
// four-poster under a full vehicle (four corners, body heave, pitch and roll). A plain aggregate
// with defaults (the two-post rig of config/rigs/two_post_halfcar.yaml without its seat points),
// Validate(), and the figures derived from it (static loads, quarter-car frequencies, the linear
// modes) that the tests check the simulation against. SI units. The field paths are the keys of the
// YAML (services/config parses them; rig_sim knows no YAML), and Validate() names a bad field by
// that key.
//
// Every wheel pad sits on one servo-hydraulic actuator, the MSP25's model (docs/rig_model.md)
// without the shock-absorber specimen: `actuator` carries its sections (limits, rates, supply,
// valve, actuator, oil, leakage, bypass, friction, end_stops, controller, the displacement and
// force transducers, gravity, seed, solver tolerance) under the same top-level keys as an MSP25
// rig YAML (actuator.moving_mass_kg is piston, rod and wheel pad). Its `damper` and
// `disturbances` are not used: the vehicle's dampers are the axles' (front.damper.*).
#pragma once

#include <string>
#include <vector>

#include "rig_sim/msp25_config.hpp"

namespace rigloop::rig_sim {

enum class VehicleLayout {
  kHalfCar,  // two_post_halfcar: corners front, rear
  kFullCar,  // four_poster: corners front_left, front_right, rear_left, rear_right
};
// "two_post_halfcar" / "four_poster", the YAML's `model:`.
const char* ToString(VehicleLayout layout);
// @throws std::invalid_argument for any other text.
VehicleLayout VehicleLayoutFromString(const std::string& text);

struct RoadSimulatorConfig {
  VehicleLayout layout = VehicleLayout::kHalfCar;
  std::string rig_id = "two-post-sim";
  Msp25Config actuator;  // every actuator's parameters (damper, disturbances unused)

  struct Body {
    // Half car: half the vehicle's sprung mass and pitch inertia (one side). Positions are
    // longitudinal from the centre of gravity, tracks lateral, wheel to wheel.
    double sprung_mass_kg = 700.0;
    double pitch_inertia_kg_m2 = 1050.0;
    double roll_inertia_kg_m2 = 500.0;  // full car only
    double cg_to_front_axle_m = 1.15;   // a
    double cg_to_rear_axle_m = 1.55;    // b
  } body;

  struct Axle {
    double unsprung_mass_kg = 40.0;     // per wheel
    double spring_n_m = 26e3;           // k_s, wheel rate per corner
    double tyre_stiffness_n_m = 230e3;  // k_t
    double tyre_damping_n_s_m = 100.0;  // c_t
    double anti_roll_bar_n_m = 0.0;     // k_arb (full car): F = k_arb (d_left - d_right)
    double track_m = 1.55;              // full car only
    // The damper law of the MSP25's specimen (rebound/compression, digressive, blended):
    // rebound_*, compression_*, blend_velocity_m_s are used; the lag and gas spring are not.
    Msp25Config::Damper damper;
  } front, rear;

  struct Accelerometer {
    double range = 50.0;      // full scale ± (m/s²)
    int bits = 16;            // q = 2 range / 2^bits
    double noise_std = 2e-3;  // σ before quantisation (m/s²)
  };
  // A body accelerometer at a named point besides the corners (a comfort test's seat rails): its
  // channel "body.<name>.acceleration" is z̈ + x θ̈ + y φ̈ at (x, y) from the CG, through
  // accelerometers.body's transducer. Positions as Corner's: x forward, y left (full car only).
  struct BodyPoint {
    std::string name;  // [a-z0-9_], not a corner's name
    double x_m = 0.0;
    double y_m = 0.0;  // 0 on the half car (it has no roll)
  };
  struct Accelerometers {
    Accelerometer body{50.0, 16, 2e-3};
    Accelerometer wheel{500.0, 16, 2e-2};
    // None by default: a rig file without accelerometers.body_points, and every rig.yaml recorded
    // before the key, is the rig without them (the bundled files name two seat rails each).
    std::vector<BodyPoint> body_points;
  } accelerometers;

  RoadSimulatorConfig();

  // Returns true when every field is in range. On failure writes "<key> = <value>: <reason>" to
  // *error (key as in the YAML, e.g. "front.spring_n_m", "actuator.valve.damping_ratio").
  bool Validate(std::string* error) const;
};

// The nominal two-post (half car) and four-poster (full car) rigs of config/rigs/, but for the
// files' body points (accelerometers.body_points: none here, the layout's default).
RoadSimulatorConfig TwoPostHalfCarConfig();
RoadSimulatorConfig FourPosterConfig();

// One wheel: where it sits and what carries it.
struct Corner {
  std::string name;   // "front", "rear" or "front_left", ...
  bool front = true;  // which axle's parameters
  double x_m = 0.0;   // longitudinal from the CG, forward positive (a or -b)
  double y_m = 0.0;   // lateral, left positive (± track/2; 0 on the half car)
  int partner = -1;   // the other wheel of the axle (anti-roll bar), -1 on the half car
};
std::vector<Corner> CornersOf(const RoadSimulatorConfig& c);

// Static loads at rest: the body's weight on each corner's spring (the lever rule, left and
// right equal), and the tyre's contact force, spring load + m_u g (N).
double StaticSpringLoad(const RoadSimulatorConfig& c, const Corner& corner);
double StaticTyreLoad(const RoadSimulatorConfig& c, const Corner& corner);

// Quarter-car figures of one axle (a corner's sprung mass on k_s in series with k_t; the wheel
// between k_s + k_t): f_body = sqrt(k_s k_t / (k_s + k_t) / m_c) / 2π, f_hop = sqrt((k_s + k_t) /
// m_u) / 2π (Hz).
double QuarterCarBodyFrequencyHz(const RoadSimulatorConfig& c, bool front);
double QuarterCarWheelHopFrequencyHz(const RoadSimulatorConfig& c, bool front);

// The undamped modes of the linear vehicle on pads held still: M q̈ + K q = 0 with q = (z, θ[, φ],
// z_u per corner), springs, anti-roll bars and tyres linear about rest. Each mode is named by the
// coordinate group with the largest share of its kinetic energy: "heave", "pitch", "roll", or
// "wheel_hop.<corner>" (the largest wheel). Sorted by frequency.
struct VehicleMode {
  std::string name;
  double frequency_hz = 0.0;
};
std::vector<VehicleMode> LinearVehicleModes(const RoadSimulatorConfig& c);

}  // namespace rigloop::rig_sim
