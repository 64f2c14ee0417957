#include "services/io/units.hpp"

#include <array>
#include <stdexcept>

namespace rigloop::services::io {
namespace {

struct Entry {
  std::string_view name;
  PhysicalQuantity quantity;
  double si_per_unit;
};

constexpr double kInch = 0.0254;
constexpr double kFoot = 0.3048;
constexpr double kStandardGravity = 9.80665;     // m/s^2, by definition (CGPM 1901)
constexpr double kPoundForce = 4.4482216152605;  // N: 1 lb (0.45359237 kg) x standard gravity
constexpr double kPsi = kPoundForce / (kInch * kInch);

using Q = PhysicalQuantity;
// The first name of each quantity is its SI unit.
constexpr std::array kUnits{
    Entry{"m", Q::kLength, 1.0},
    Entry{"mm", Q::kLength, 1e-3},
    Entry{"cm", Q::kLength, 1e-2},
    Entry{"um", Q::kLength, 1e-6},
    Entry{"\xC2\xB5m", Q::kLength, 1e-6},
    Entry{"micron", Q::kLength, 1e-6},
    Entry{"in", Q::kLength, kInch},
    Entry{"inch", Q::kLength, kInch},
    Entry{"ft", Q::kLength, kFoot},
    Entry{"m/s", Q::kVelocity, 1.0},
    Entry{"mm/s", Q::kVelocity, 1e-3},
    Entry{"in/s", Q::kVelocity, kInch},
    Entry{"m/s^2", Q::kAcceleration, 1.0},
    Entry{"m/s2", Q::kAcceleration, 1.0},
    Entry{"m/s\xC2\xB2", Q::kAcceleration, 1.0},
    Entry{"mm/s^2", Q::kAcceleration, 1e-3},
    Entry{"g", Q::kAcceleration, kStandardGravity},
    Entry{"ft/s^2", Q::kAcceleration, kFoot},
    Entry{"N", Q::kForce, 1.0},
    Entry{"kN", Q::kForce, 1e3},
    Entry{"lbf", Q::kForce, kPoundForce},
    Entry{"Pa", Q::kPressure, 1.0},
    Entry{"kPa", Q::kPressure, 1e3},
    Entry{"MPa", Q::kPressure, 1e6},
    Entry{"bar", Q::kPressure, 1e5},
    Entry{"psi", Q::kPressure, kPsi},
};

std::string Described(std::string_view unit) {
  const std::optional<PhysicalUnit> known = FindPhysicalUnit(unit);
  // Appended piece by piece: GCC 12 warns falsely (-Wstringop-overflow) on "'" + std::string.
  std::string text(1, '\'');
  text.append(unit).push_back('\'');
  if (known) text.append(" (").append(ToString(known->quantity)).push_back(')');
  return text;
}

}  // namespace

std::string_view ToString(PhysicalQuantity quantity) {
  switch (quantity) {
    case Q::kLength: return "length";
    case Q::kVelocity: return "velocity";
    case Q::kAcceleration: return "acceleration";
    case Q::kForce: return "force";
    case Q::kPressure: return "pressure";
  }
  return "?";
}

std::string_view SiUnitOf(PhysicalQuantity quantity) {
  for (const Entry& e : kUnits) {
    if (e.quantity == quantity) return e.name;  // the first of each quantity
  }
  return "";
}

std::optional<PhysicalUnit> FindPhysicalUnit(std::string_view name) {
  for (const Entry& e : kUnits) {
    if (e.name == name) return PhysicalUnit{e.quantity, e.si_per_unit};
  }
  return std::nullopt;
}

std::string KnownPhysicalUnits() {
  std::string text;
  for (std::size_t i = 0; i < kUnits.size(); ++i) {
    const bool first = i == 0 || kUnits[i - 1].quantity != kUnits[i].quantity;
    if (first) {
      if (i > 0) text += "; ";
      text += std::string(ToString(kUnits[i].quantity)) + " ";
    } else {
      text += ", ";
    }
    text += kUnits[i].name;
  }
  return text;
}

double UnitConversionFactor(std::string_view from, std::string_view to, std::string_view channel) {
  if (from == to) return 1.0;
  const std::optional<PhysicalUnit> target = FindPhysicalUnit(to);
  if (from.empty()) return target ? 1.0 / target->si_per_unit : 1.0;  // SI to `to`
  const std::optional<PhysicalUnit> source = FindPhysicalUnit(from);
  const std::string prefix = "channel '" + std::string(channel) + "' is in " + Described(from) +
                             ": cannot convert it to " + Described(to);
  if (source && target) {
    if (source->quantity != target->quantity) throw std::invalid_argument(prefix);
    return source->si_per_unit / target->si_per_unit;
  }
  throw std::invalid_argument(prefix + " (" + (source ? std::string("'") + std::string(to) + "'"
                                                      : std::string("'") + std::string(from) + "'") +
                              " is not a unit rigloop knows: " + KnownPhysicalUnits() + ")");
}

}  // namespace rigloop::services::io
