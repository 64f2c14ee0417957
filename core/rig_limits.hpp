// The limits a rig can take, shared by the plants (which enforce them physically), the drive
// safety checks in correction/ and the services that report them. SI units: m, m/s, m/s^2.
#pragma once

#include <string>

namespace rigloop::core {

struct RigLimits {
  double stroke_m = 0.125;          // |x| <= stroke_m about mid-stroke (half the total stroke)
  double velocity_m_s = 2.0;        // |dx/dt| <= velocity_m_s
  double acceleration_m_s2 = 0.0;   // |d2x/dt2| <= acceleration_m_s2; 0 disables the check
  double force_n = 25e3;            // actuator force rating, informative

  // Returns true when every limit is finite and positive (acceleration may be 0 = unchecked).
  // On failure writes a message naming the offending field to *error when error != nullptr.
  bool Validate(std::string* error) const;
};

}  // namespace rigloop::core

#include <Eigen/Core>

namespace rigloop::core {

// Checks a displacement signal x (m, uniformly sampled at sample_rate_hz) against `limits`:
// |x| <= stroke, |dx/dt| <= velocity and, when enabled, |d2x/dt2| <= acceleration, with the
// derivatives taken as central differences. Returns an empty string when x is within all
// limits, else a one-line message naming the first limit exceeded, the peak value and where.
// @throws std::invalid_argument if sample_rate_hz <= 0 or x holds NaN/inf.
std::string DriveLimitViolation(const Eigen::Ref<const Eigen::VectorXd>& x, double sample_rate_hz,
                                const RigLimits& limits);

}  // namespace rigloop::core
