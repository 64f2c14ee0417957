// rig_sim/gas_spring: the tabulated gas spring against its definition by std::pow over the table
// and past it, for the bundled damper and the ends of the parameters' ranges, and the MSP25
// right-hand side with rig_sim's functions against libm's (solver.libm_functions) on seeded
// states: the change's own error, far below the integrator's tolerance.
#include "rig_sim/gas_spring.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "rig_sim/msp25_config.hpp"
#include "rig_sim/msp25_dynamics.hpp"

namespace rigloop::rig_sim {
namespace {

struct Damper {
  double pressure_pa, rod_area, volume_m3, index, reach;
};

// The law in long double (x87: 64-bit mantissa), the truth both double forms are scored against:
// near V_g0 - A_r x -> 0 the double pow form loses digits itself in the difference (at u = 0.945
// about 17 ulp in V_g0 - A_r x, 29 in the force at n = 1.67).
double LongDoubleForce(const Damper& d, double x) {
  const long double v0 = d.volume_m3, a = d.rod_area;
  return static_cast<double>(static_cast<long double>(d.pressure_pa) * a *
                             std::pow(v0 / (v0 - a * x), static_cast<long double>(d.index)));
}

// The largest relative error of Force and of PowForce on n seeded x in [-reach, reach].
struct Worst {
  double table = 0.0, pow = 0.0;
};
Worst WorstRelative(const Damper& d, int n, std::uint64_t seed) {
  const GasSpring gas(d.pressure_pa, d.rod_area, d.volume_m3, d.index, d.reach);
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> uniform(-d.reach, d.reach);
  Worst w;
  for (int i = 0; i < n; ++i) {
    const double x = uniform(g);
    const double truth = LongDoubleForce(d, x);
    w.table = std::max(w.table, std::abs(gas.Force(x) / truth - 1.0));
    w.pow = std::max(w.pow, std::abs(gas.PowForce(x) / truth - 1.0));
  }
  return w;
}

TEST(GasSpring, WithinAFewUlpOfPowOverTheTable) {
  const Msp25Config c;  // the bundled damper: 0.5 MPa, 20 mm rod, 120 cm³, n = 1.2
  const double rod = GasRodArea(c);
  const double reach = 0.525 * c.actuator.stroke_m;
  const Worst bundled = WorstRelative({c.damper.gas_pressure_pa, rod, c.damper.gas_volume_m3,
                                        c.damper.gas_polytropic_index, reach},
                                       1'000'000, 1);
  EXPECT_LE(bundled.table, 1e-15);
  EXPECT_LE(bundled.table, 2.0 * bundled.pow + 2.3e-16);  // no worse than pow's own error
  // The ends of Validate's range: n = 1 and 1.67, and a gas volume the rod sweeps 0.9 of over
  // the half stroke (the table then reaches 0.945 of V_g0).
  const double tight_volume = rod * 0.5 * c.actuator.stroke_m / 0.9;
  for (const Damper& d : {Damper{0.5e6, rod, 120e-6, 1.0, reach},
                          Damper{0.5e6, rod, 120e-6, 1.67, reach},
                          Damper{2e6, rod, tight_volume, 1.67, reach}}) {
    // Where V_g0 - A_r x loses digits (the tight volume: pow's own error 2.4e-15), the table's
    // nodes carry pow's error: no more than pow's own plus the series' few ulp.
    const Worst w = WorstRelative(d, 200'000, 2);
    EXPECT_LE(w.table, std::max(1e-15, w.pow + 1e-15))
        << d.index << " " << d.volume_m3 << " (pow's: " << w.pow << ")";
  }
}

TEST(GasSpring, BeyondTheTableItIsPow) {
  const GasSpring gas(0.5e6, 3.14e-4, 120e-6, 1.2, 0.13);
  for (double x : {0.14, 0.2, -0.14, -0.3}) EXPECT_EQ(gas.Force(x), gas.PowForce(x)) << x;
  EXPECT_TRUE(std::isnan(gas.Force(std::numeric_limits<double>::quiet_NaN())));
}

// The MSP25's hydraulic right-hand side with rig_sim's tanh and gas spring and with libm's, at
// seeded states over the stroke, velocities and pressures of a road drive: the same to 1e-12 of
// each derivative's scale.
TEST(GasSpring, TheRightHandSidesOfBothFormsAgree) {
  Msp25Config own, libm;
  own.solver.libm_functions = false;
  libm.solver.libm_functions = true;
  Msp25Dynamics a(own), b(libm);
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const Eigen::VectorXd rest = a.RestState();
  for (int i = 0; i < 20'000; ++i) {
    Eigen::VectorXd y = rest;
    y[kSpool] = 0.3 * unit(g);
    y[kPressureA] += 5e6 * unit(g);
    y[kPressureB] += 5e6 * unit(g);
    y[kPosition] = 0.12 * unit(g);
    y[kVelocity] = 0.8 * std::pow(unit(g), 3);  // many small velocities: the tanh's knees
    y[kDamperForce] = 2e3 * unit(g);
    const double u = unit(g);
    a.set_command(u);
    b.set_command(u);
    Eigen::VectorXd da = Eigen::VectorXd::Zero(a.size()), db = da;
    ASSERT_TRUE(a.Rhs(0.0, y.data(), da.data()));
    ASSERT_TRUE(b.Rhs(0.0, y.data(), db.data()));
    // Scales: spool acceleration 2 ζ ω r_max, pressure rates β / V Q_N, the piston's force / m.
    EXPECT_NEAR(da[kSpoolVelocity], db[kSpoolVelocity], 1e-12 * 1e6);
    EXPECT_NEAR(da[kPressureA], db[kPressureA], 1e-12 * std::abs(db[kPressureA]) + 1e-3);
    EXPECT_NEAR(da[kPressureB], db[kPressureB], 1e-12 * std::abs(db[kPressureB]) + 1e-3);
    EXPECT_NEAR(da[kVelocity], db[kVelocity], 1e-9);
    EXPECT_NEAR(da[kDamperForce], db[kDamperForce], 1e-8);
    EXPECT_NEAR(a.GasForce(y[kPosition]), b.GasForce(y[kPosition]),
                1e-15 * b.GasForce(y[kPosition]));
  }
}

}  // namespace
}  // namespace rigloop::rig_sim
