// Physical units (services/io/units): each known unit's factor to SI, conversions within a
// quantity, and the refusals that keep a value from being relabelled into another unit.
#include "services/io/units.hpp"

#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace rigloop::services::io {
namespace {

TEST(Units, FactorsToSiAreTheDefinitions) {
  EXPECT_DOUBLE_EQ(FindPhysicalUnit("mm")->si_per_unit, 1e-3);
  EXPECT_DOUBLE_EQ(FindPhysicalUnit("in")->si_per_unit, 0.0254);
  EXPECT_DOUBLE_EQ(FindPhysicalUnit("g")->si_per_unit, 9.80665);
  EXPECT_NEAR(FindPhysicalUnit("lbf")->si_per_unit, 4.448221615, 1e-9);
  EXPECT_NEAR(FindPhysicalUnit("psi")->si_per_unit, 6894.757293, 1e-6);
  EXPECT_DOUBLE_EQ(FindPhysicalUnit("bar")->si_per_unit, 1e5);
  EXPECT_EQ(FindPhysicalUnit("kN")->quantity, PhysicalQuantity::kForce);
  EXPECT_FALSE(FindPhysicalUnit("MM"));  // case matters where SI's does
  EXPECT_FALSE(FindPhysicalUnit("V"));
  EXPECT_FALSE(FindPhysicalUnit(""));
  for (PhysicalQuantity q : {PhysicalQuantity::kLength, PhysicalQuantity::kVelocity,
                             PhysicalQuantity::kAcceleration, PhysicalQuantity::kForce,
                             PhysicalQuantity::kPressure}) {
    const auto si = FindPhysicalUnit(SiUnitOf(q));
    ASSERT_TRUE(si) << ToString(q);
    EXPECT_EQ(si->quantity, q);
    EXPECT_EQ(si->si_per_unit, 1.0);
  }
}

TEST(Units, ConvertsWithinAQuantityAndFromSi) {
  EXPECT_DOUBLE_EQ(UnitConversionFactor("mm", "m", "z"), 1e-3);
  EXPECT_DOUBLE_EQ(UnitConversionFactor("m", "mm", "z"), 1e3);
  EXPECT_NEAR(UnitConversionFactor("in", "mm", "z"), 25.4, 1e-12);
  EXPECT_NEAR(UnitConversionFactor("g", "m/s^2", "a"), 9.80665, 1e-12);
  EXPECT_DOUBLE_EQ(UnitConversionFactor("kN", "N", "F"), 1e3);
  EXPECT_DOUBLE_EQ(UnitConversionFactor("", "mm", "z"), 1e3);  // a CSV's SI values
  EXPECT_DOUBLE_EQ(UnitConversionFactor("", "V", "u"), 1.0);   // labelled: not a known unit
  EXPECT_DOUBLE_EQ(UnitConversionFactor("V", "V", "u"), 1.0);
}

TEST(Units, RefusesAnotherQuantityAndUnknownUnits) {
  const auto message = [](const char* from, const char* to) {
    try {
      UnitConversionFactor(from, to, "z");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("mm", "N"), "channel 'z' is in 'mm' (length): cannot convert it to 'N' (force)");
  EXPECT_NE(message("mm", "furlong").find("'furlong' is not a unit rigloop knows: length m, mm"),
            std::string::npos)
      << message("mm", "furlong");
  EXPECT_NE(message("V", "mV").find("'V' is not a unit rigloop knows"), std::string::npos);
  EXPECT_NE(KnownPhysicalUnits().find("; force N, kN, lbf; pressure Pa"), std::string::npos)
      << KnownPhysicalUnits();
}

}  // namespace
}  // namespace rigloop::services::io
