// The limits a rig can take, shared by the plants, the one drive check (core/drive_check.hpp)
// and the services that report them. A plant validates them against its own geometry and rating
// (rig_sim::Msp25Config::Validate). SI units: m, m/s, m/s^2, N.
#pragma once

#include <string>

namespace rigloop::core {

struct RigLimits {
  double stroke_m = 0.120;          // |x| <= stroke_m about mid-stroke (inside the end stops)
  double velocity_m_s = 2.0;        // |dx/dt| <= velocity_m_s
  double acceleration_m_s2 = 0.0;   // |d2x/dt2| <= acceleration_m_s2; 0 disables the check
  double force_n = 24e3;            // actuator force rating (<= A (P_s - p_T)), informative

  // Returns true when every limit is finite and positive (acceleration may be 0 = unchecked).
  // On failure writes a message naming the offending field to *error when error != nullptr.
  bool Validate(std::string* error) const;
};

}  // namespace rigloop::core

