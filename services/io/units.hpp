// The physical units test-lab files name (RPC III UNITS, a convert command's --units), each with
// its quantity and its factor to SI, so that a record changes unit by scaling its values, never
// by relabelling them: a channel in mm written as m must be divided by 1000.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace rigloop::services::io {

enum class PhysicalQuantity { kLength, kVelocity, kAcceleration, kForce, kPressure };
// "length", "velocity", ...: for messages.
std::string_view ToString(PhysicalQuantity quantity);
// The quantity's SI unit as this table names it: "m", "m/s", "m/s^2", "N", "Pa".
std::string_view SiUnitOf(PhysicalQuantity quantity);

struct PhysicalUnit {
  PhysicalQuantity quantity;
  double si_per_unit;  // value in SI = value in this unit x si_per_unit
};

// The unit a file names, or nullopt for one this table does not know (e.g. "V", "deg").
// Case-sensitive where SI is ("mm" yes, "MM" no; "kN" yes). Known: length m, mm, cm, um (µm,
// micron), in (inch), ft; velocity m/s, mm/s, in/s; acceleration m/s^2 (m/s2, m/s²), mm/s^2,
// g (9.80665 m/s^2, standard gravity), ft/s^2; force N, kN, lbf; pressure Pa, kPa, MPa, bar, psi.
std::optional<PhysicalUnit> FindPhysicalUnit(std::string_view name);

// Every known unit's name, grouped by quantity: "length m, mm, ...; force N, kN, lbf; ...".
std::string KnownPhysicalUnits();

// The factor that turns a value in `from` into one in `to` (value_to = value_from x factor):
// 1 when the two names are equal; the ratio of their SI factors when both are known units of
// one quantity. An empty `from` means SI, as a CSV's channels are: the SI unit of `to`'s
// quantity when `to` is known, else `to` itself (factor 1). `channel` names the channel in
// messages. @throws std::invalid_argument "channel 'z' is in 'mm' (length): cannot convert it
// to 'N' (force)" for units of two quantities, or naming the unknown unit otherwise.
double UnitConversionFactor(std::string_view from, std::string_view to, std::string_view channel);

}  // namespace rigloop::services::io
