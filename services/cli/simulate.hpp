// The path of `rigloop simulate` from a drive file's samples to the replay, as a function the
// command and the drive-safety property test share: resample when asked, the one drive check
// (core::CheckDrive), the replay on the simulated rig.
#pragma once

#include <string>

#include <Eigen/Core>

#include "rig_sim/msp25_config.hpp"
#include "rig_sim/msp25_rig.hpp"

namespace rigloop::services::cli {

struct SimulatedDrive {
  Eigen::VectorXd drive_m;       // what was played (resampled when asked)
  double sample_rate_hz = 0.0;   // the rig's
  bool resampled = false;
  rig_sim::Msp25Trace trace;
};

// @throws std::invalid_argument "drive refused: ..." (one line naming the sample, the quantity
//         and the limit) if the drive fails the check: nothing is played then.
SimulatedDrive SimulateDrive(const rig_sim::Msp25Config& config, Eigen::VectorXd drive_m,
                             double sample_rate_hz, bool resample);

}  // namespace rigloop::services::cli
