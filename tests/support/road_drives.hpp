// Road-like drives for the multi-channel tests: one seeded road per drive channel
// (correction::SynthesizeRoadReference), at rest at each end for longer than the 1 s taper every
// offered drive gets, so that a drive reproducing a response to them exists. Units: m, m/s, s, Hz.
#pragma once

#include <Eigen/Core>

#include <cstdint>

#include "correction/reference_synthesis.hpp"

namespace rigloop::testing {

struct RoadDriveOptions {
  double duration_s = 8.0;       // the whole record, the rests included
  double rest_s = 1.5;           // at rest at each end
  std::uint64_t first_seed = 5;  // channel c's road from seed first_seed + seed_step c
  std::uint64_t seed_step = 17;
  double peak_displacement_m = 0.02;
  double peak_velocity_m_s = 0.3;
};

// duration_s x sample_rate_hz samples (rounded down) by `channels` columns.
inline Eigen::MatrixXd RoadDrives(Eigen::Index channels, double sample_rate_hz,
                                  const RoadDriveOptions& options = {}) {
  const auto n = static_cast<Eigen::Index>(options.duration_s * sample_rate_hz);
  const auto rest = static_cast<Eigen::Index>(options.rest_s * sample_rate_hz);
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(n, channels);
  for (Eigen::Index c = 0; c < channels; ++c) {
    correction::RoadReferenceOptions o;
    o.duration_s = options.duration_s - 2.0 * options.rest_s;
    o.sample_rate_hz = sample_rate_hz;
    o.seed = options.first_seed + options.seed_step * static_cast<std::uint64_t>(c);
    o.peak_displacement_m = options.peak_displacement_m;
    o.peak_velocity_m_s = options.peak_velocity_m_s;
    u.col(c).segment(rest, n - 2 * rest) = correction::SynthesizeRoadReference(o);
  }
  return u;
}

}  // namespace rigloop::testing
