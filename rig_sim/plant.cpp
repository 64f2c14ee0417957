#include "rig_sim/plant.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace rigloop::rig_sim {

void CheckDrive(const Eigen::VectorXd& drive_m, double sample_rate_hz, double expected_rate_hz,
                const core::RigLimits& limits) {
  if (drive_m.size() == 0) throw std::invalid_argument("drive is empty");
  if (!drive_m.allFinite()) throw std::invalid_argument("drive holds NaN or inf");
  if (!(std::abs(sample_rate_hz - expected_rate_hz) <= 1e-9 * expected_rate_hz)) {
    std::ostringstream out;
    out << "drive sample rate " << sample_rate_hz << " Hz differs from the plant's "
        << expected_rate_hz << " Hz";
    throw std::invalid_argument(out.str());
  }
  const std::string violation = core::DriveLimitViolation(drive_m, sample_rate_hz, limits);
  if (!violation.empty()) throw std::invalid_argument("drive rejected: " + violation);
}

}  // namespace rigloop::rig_sim
