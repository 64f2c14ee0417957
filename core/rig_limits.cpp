#include "core/rig_limits.hpp"

#include <cmath>

namespace rigloop::core {

bool RigLimits::Validate(std::string* error) const {
  auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(std::isfinite(stroke_m) && stroke_m > 0)) return fail("stroke_m must be finite and > 0");
  if (!(std::isfinite(velocity_m_s) && velocity_m_s > 0))
    return fail("velocity_m_s must be finite and > 0");
  if (!(std::isfinite(acceleration_m_s2) && acceleration_m_s2 >= 0))
    return fail("acceleration_m_s2 must be finite and >= 0 (0 disables the check)");
  if (!(std::isfinite(force_n) && force_n > 0)) return fail("force_n must be finite and > 0");
  return true;
}

}  // namespace rigloop::core

