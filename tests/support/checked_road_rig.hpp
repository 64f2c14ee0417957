// A road simulator seen through its Play for the vehicle-model campaign tests: every drive
// played is checked against its channel's limits (core::CheckDrive, no margin) and counted, and
// the largest drive velocity kept. Units: m/s.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <string>
#include <vector>

#include "core/drive_check.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "tests/support/forwarding_plant.hpp"

namespace rigloop::testing {

class CheckedRig final : public ForwardingPlant {
 public:
  explicit CheckedRig(rig_sim::RoadSimulatorRig& rig) : ForwardingPlant(rig), rig_(rig) {}
  int plays = 0;
  double peak_velocity = 0.0;
  std::vector<std::string> beyond_limits;  // "play k, <channel>: <why>"

 private:
  void OnPlay(const Eigen::MatrixXd& drives, double rate) override {
    ++plays;
    for (Eigen::Index c = 0; c < drives.cols(); ++c) {
      const rig_sim::DriveChannel& channel = rig_.drive_channels()[static_cast<std::size_t>(c)];
      const core::DriveVerdict v =
          core::CheckDrive(drives.col(c), rate, rig_.sample_rate_hz(), channel.limits);
      if (!v.accepted) {
        beyond_limits.push_back("play " + std::to_string(plays) + ", " + channel.name + ": " +
                                v.message);
      }
      const Eigen::Index n = drives.rows();
      peak_velocity = std::max(
          peak_velocity,
          ((drives.col(c).tail(n - 1) - drives.col(c).head(n - 1)) * rate).cwiseAbs().maxCoeff());
    }
  }
  rig_sim::RoadSimulatorRig& rig_;
};

}  // namespace rigloop::testing
