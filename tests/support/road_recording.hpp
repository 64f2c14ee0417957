// References for the multi-channel tests on the road simulators, for which an exact drive
// exists: every response channel of the rig played with road-like drives, one seeded road per
// actuator, at rest at each end, on a noise stream no campaign replay uses; and such a
// recording written as the reference file a campaign reads.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/time_history.hpp"
#include "tests/support/road_drives.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::testing {

// The drives (actuator c's road from seed first_seed + 17 c), and the replay's noise stream.
struct RoadRecordingOptions : RoadDriveOptions {
  std::uint64_t noise_stream = 999;
};

// The remote channels' reference roads of the two-post tests (multi_axis_campaign_test's seed
// 43): 20 s, 25 mm peak, 0.3 m/s, 1.5 s at rest at each end, noise stream 999.
inline RoadRecordingOptions RemoteRoads43() {
  RoadRecordingOptions o;
  o.duration_s = 20.0;
  o.first_seed = 43;
  o.peak_displacement_m = 0.025;
  return o;
}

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
  RoadRecording r;
  r.sample_rate_hz = fs;
  r.drives = RoadDrives(static_cast<Eigen::Index>(rig.drive_channels().size()), fs, options);
  r.samples = rig.Play(r.drives, fs, {options.noise_stream}).samples;
  for (const auto& channel : rig.response_channels()) r.names.push_back(channel.name);
  return r;
}

// The recording's columns `names`, in that order, as a reference file at `path` (CSV or RPC III
// by its extension; `units` one per column, default none: SI values). Returns `path`.
inline std::string WriteRecordedReference(const RoadRecording& recording, const std::string& path,
                                          const std::vector<std::string>& names,
                                          const services::io::TimeHistoryWriteOptions& options = {},
                                          const std::vector<std::string>& units = {}) {
  services::io::TimeHistory h;
  h.sample_rate_hz = recording.sample_rate_hz;
  h.names = names;
  h.units = units.empty() ? std::vector<std::string>(names.size(), "") : units;
  h.values = recording.Columns(names);
  services::io::WriteTimeHistory(path, h, options);
  return path;
}

// The two-post rig's (config/rigs/two_post_halfcar.yaml) front and rear displacements recorded
// on its roads (RecordRoads' defaults: 8 s, 1.5 s at rest at each end, seeds 5 and 22, 20 mm /
// 0.3 m/s, noise stream 999), as a CSV at `path`: the two-post campaign tests' reference.
// Returns `path`.
inline std::string WriteTwoPostReference(const std::string& path,
                                         const services::io::TimeHistoryWriteOptions& options = {}) {
  rig_sim::RoadSimulatorRig rig(
      services::LoadRoadRigConfig(SourcePath("config/rigs/two_post_halfcar.yaml")));
  return WriteRecordedReference(RecordRoads(rig), path, {"front.displacement", "rear.displacement"},
                                options);
}

}  // namespace rigloop::testing
