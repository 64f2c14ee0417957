// The reference of a multi-channel campaign from a file: a CSV with a `t` column and one named
// column per controlled channel, or a multi-channel RPC III file whose channel names (DESC) are
// the controlled channels' names; in any order, every controlled channel exactly once and
// nothing else. Values are converted to each channel's SI unit (rig_sim::UnitOf): a CSV is SI
// already; an RPC III channel's UNITS must be a length unit (m, mm, cm, um, in, ft) for a
// displacement, m/s^2 (also m/s2) or g (9.80665 m/s^2) for an acceleration, N or kN for a force.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rig_sim/multi_channel_plant.hpp"
#include "services/io/time_history.hpp"

namespace rigloop::services {

struct MultiChannelReference {
  Eigen::MatrixXd values;       // N x controlled.size(), in the controlled order, SI units
  double sample_rate_hz = 0.0;  // from the file (CSV `t`, RPC III DELTA_T)
};

// @throws std::invalid_argument "<path>: ..." for an unreadable or malformed file (the reader's
//         line), a CSV without `t`, a channel named twice, a controlled channel missing, a
//         channel that is not controlled, or a unit that does not fit its channel; and for a
//         controlled name `channels` does not have.
MultiChannelReference ReadMultiChannelReference(
    const std::string& path, io::TimeHistoryFormat format,
    const std::vector<std::string>& controlled,
    const std::vector<rig_sim::ResponseChannel>& channels);

}  // namespace rigloop::services
