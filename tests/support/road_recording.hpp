// References for the multi-channel tests on the road simulators, for which an exact drive
// exists: every response channel of the rig played with road-like drives, one seeded road per
// actuator, at rest at each end, on a noise stream no campaign replay uses.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "correction/reference_synthesis.hpp"
#include "rig_sim/road_simulator_rig.hpp"

namespace rigloop::testing {

struct RoadRecordingOptions {
  double duration_s = 8.0;
  double rest_s = 1.5;  // at rest at each end
  std::uint64_t first_seed = 5;  // actuator c's road from seed first_seed + 17 c
  double peak_displacement_m = 0.02;
  double peak_velocity_m_s = 0.3;
  std::uint64_t noise_stream = 999;
};

// What the rig's response channels recorded, by name.
struct RoadRecording {
  std::vector<std::string> names;
  Eigen::MatrixXd drives;
  Eigen::MatrixXd samples;
  double sample_rate_hz = 0.0;

  // The columns named `wanted`, in that order (a missing name fails the test).
  Eigen::MatrixXd Columns(const std::vector<std::string>& wanted) const {
    Eigen::MatrixXd out(samples.rows(), static_cast<Eigen::Index>(wanted.size()));
    for (std::size_t i = 0; i < wanted.size(); ++i) {
      const auto it = std::find(names.begin(), names.end(), wanted[i]);
      EXPECT_NE(it, names.end()) << wanted[i];
      if (it == names.end()) continue;
      out.col(static_cast<Eigen::Index>(i)) = samples.col(it - names.begin());
    }
    return out;
  }
};

inline RoadRecording RecordRoads(rig_sim::RoadSimulatorRig& rig,
                                 const RoadRecordingOptions& options = {}) {
  const double fs = rig.sample_rate_hz();
  const auto n = static_cast<Eigen::Index>(options.duration_s * fs);
  const auto rest = static_cast<Eigen::Index>(options.rest_s * fs);
  const auto channels = static_cast<Eigen::Index>(rig.drive_channels().size());
  RoadRecording r;
  r.sample_rate_hz = fs;
  r.drives = Eigen::MatrixXd::Zero(n, channels);
  for (Eigen::Index c = 0; c < channels; ++c) {
    correction::RoadReferenceOptions o;
    o.duration_s = options.duration_s - 2.0 * options.rest_s;
    o.sample_rate_hz = fs;
    o.seed = options.first_seed + 17 * static_cast<std::uint64_t>(c);
    o.peak_displacement_m = options.peak_displacement_m;
    o.peak_velocity_m_s = options.peak_velocity_m_s;
    r.drives.col(c).segment(rest, n - 2 * rest) = correction::SynthesizeRoadReference(o);
  }
  r.samples = rig.Play(r.drives, fs, {options.noise_stream}).samples;
  for (const auto& channel : rig.response_channels()) r.names.push_back(channel.name);
  return r;
}

}  // namespace rigloop::testing
