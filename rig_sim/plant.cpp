#include "rig_sim/plant.hpp"

#include <stdexcept>

#include "core/drive_check.hpp"

namespace rigloop::rig_sim {

void RequireSafeDrive(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                      double expected_rate_hz, const core::RigLimits& limits) {
  const core::DriveVerdict verdict =
      core::CheckDrive(drive_m, sample_rate_hz, expected_rate_hz, limits);
  if (!verdict.accepted) throw std::invalid_argument("drive refused: " + verdict.message);
}

}  // namespace rigloop::rig_sim
