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

#include <sstream>
#include <stdexcept>

namespace rigloop::core {
namespace {

std::string Exceeded(const char* what, double peak, double limit, const char* unit, Eigen::Index at,
                     double sample_rate_hz) {
  std::ostringstream out;
  out << what << " limit exceeded: peak " << peak << " " << unit << " > " << limit << " " << unit
      << " at t = " << static_cast<double>(at) / sample_rate_hz << " s (sample " << at << ")";
  return out.str();
}

}  // namespace

std::string DriveLimitViolation(const Eigen::Ref<const Eigen::VectorXd>& x, double sample_rate_hz,
                                const RigLimits& limits) {
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    throw std::invalid_argument("sample rate must be finite and > 0");
  }
  if (!x.allFinite()) throw std::invalid_argument("signal holds NaN or inf");
  const Eigen::Index n = x.size();
  Eigen::Index at = 0;
  if (n > 0 && x.cwiseAbs().maxCoeff(&at) > limits.stroke_m) {
    return Exceeded("stroke", std::abs(x[at]), limits.stroke_m, "m", at, sample_rate_hz);
  }
  if (n >= 3) {
    const Eigen::VectorXd v =
        (x.segment(2, n - 2) - x.segment(0, n - 2)) * (0.5 * sample_rate_hz);
    if (v.cwiseAbs().maxCoeff(&at) > limits.velocity_m_s) {
      return Exceeded("velocity", std::abs(v[at]), limits.velocity_m_s, "m/s", at + 1,
                      sample_rate_hz);
    }
    if (limits.acceleration_m_s2 > 0) {
      const Eigen::VectorXd a =
          (x.segment(2, n - 2) - 2.0 * x.segment(1, n - 2) + x.segment(0, n - 2)) *
          (sample_rate_hz * sample_rate_hz);
      if (a.cwiseAbs().maxCoeff(&at) > limits.acceleration_m_s2) {
        return Exceeded("acceleration", std::abs(a[at]), limits.acceleration_m_s2, "m/s^2", at + 1,
                        sample_rate_hz);
      }
    }
  }
  return {};
}

}  // namespace rigloop::core
