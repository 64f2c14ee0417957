// The bundled road simulators' configurations and small signal helpers shared by the rig_sim
// tests of the multi-axis rigs (rig_sim_multi_axis_test, rig_sim_multi_axis_modes_test).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <numbers>
#include <string>

#include "rig_sim/road_simulator_config.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::testing {

inline rig_sim::RoadSimulatorConfig TwoPostConfig() {
  return services::LoadRoadRigConfig(SourcePath("config/rigs/two_post_halfcar.yaml"));
}
inline rig_sim::RoadSimulatorConfig FourPosterConfig() {
  return services::LoadRoadRigConfig(SourcePath("config/rigs/four_poster.yaml"));
}

// The column of the response channel `name` (a missing name fails the test and gives 0).
inline Eigen::Index ResponseChannelIndex(const rig_sim::MultiChannelPlant& rig,
                                         const std::string& name) {
  const auto& channels = rig.response_channels();
  for (std::size_t i = 0; i < channels.size(); ++i) {
    if (channels[i].name == name) return static_cast<Eigen::Index>(i);
  }
  ADD_FAILURE() << "no response channel " << name;
  return 0;
}

// x with a raised-cosine fade over `fade` samples at both ends, so that a drive starts and ends
// at rest.
inline Eigen::VectorXd Faded(Eigen::VectorXd x, Eigen::Index fade) {
  for (Eigen::Index i = 0; i < fade && i < x.size(); ++i) {
    const double w = 0.5 - 0.5 * std::cos(std::numbers::pi * static_cast<double>(i) / fade);
    x[i] *= w;
    x[x.size() - 1 - i] *= w;
  }
  return x;
}

}  // namespace rigloop::testing
