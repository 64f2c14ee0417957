// A vehicle model made wrong on purpose, for the tests and the study of the correction on a
// nonlinear model (services/campaign/vehicle_model.hpp): every vehicle and actuator parameter a
// lab would have to know (not the controller, the actuator's bore and stroke, the transducers or
// the limits) times its own seeded factor.
#pragma once

#include <cstdint>
#include <random>

#include "rig_sim/road_simulator_config.hpp"

namespace rigloop::testing {

// Every such parameter times its own factor, uniform in [1 - p, 1 + p], drawn in a fixed order
// from `seed`. The friction's static force keeps its ratio to the Coulomb force (one factor), as
// Validate requires F_S >= F_C.
inline void PerturbRandomly(rig_sim::RoadSimulatorConfig& c, double p, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(1.0 - p, 1.0 + p);
  const auto f = [&](double& x) { x *= u(rng); };
  f(c.body.sprung_mass_kg);
  f(c.body.pitch_inertia_kg_m2);
  f(c.body.roll_inertia_kg_m2);
  for (auto* a : {&c.front, &c.rear}) {
    f(a->unsprung_mass_kg);
    f(a->spring_n_m);
    f(a->tyre_stiffness_n_m);
    f(a->tyre_damping_n_s_m);
    f(a->anti_roll_bar_n_m);
    f(a->damper.rebound_low_n_s_m);
    f(a->damper.rebound_high_n_s_m);
    f(a->damper.rebound_knee_m_s);
    f(a->damper.compression_low_n_s_m);
    f(a->damper.compression_high_n_s_m);
    f(a->damper.compression_knee_m_s);
    f(a->damper.blend_velocity_m_s);
  }
  auto& a = c.actuator;
  f(a.actuator.moving_mass_kg);
  f(a.actuator.dead_volume_m3);
  f(a.oil.bulk_modulus_pa);
  f(a.valve.rated_flow_m3_s);
  f(a.valve.natural_frequency_hz);
  f(a.valve.damping_ratio);
  f(a.valve.underlap);
  f(a.leakage.cross_piston_m3_s_pa);
  const double friction = u(rng);
  a.friction.coulomb_n *= friction;
  a.friction.static_n *= friction;
  f(a.friction.viscous_n_s_m);
}

}  // namespace rigloop::testing
