#include "services/campaign/multi_channel_reference.hpp"

#include <algorithm>
#include <stdexcept>

namespace rigloop::services {
namespace {

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// SI units per unit of `unit` for a channel measuring `quantity`; "" is SI.
// @throws std::invalid_argument naming the unit and what the channel takes.
double SiPerUnit(const std::string& unit, rig_sim::ChannelQuantity quantity) {
  if (unit.empty()) return 1.0;
  switch (quantity) {
    case rig_sim::ChannelQuantity::kDisplacement:
      try {
        return io::MetresPerLengthUnit(unit);
      } catch (const std::invalid_argument&) {
        throw std::invalid_argument("not a length unit (m, mm, cm, um, in, ft)");
      }
    case rig_sim::ChannelQuantity::kAcceleration:
      if (unit == "m/s^2" || unit == "m/s2" || unit == "m/s**2") return 1.0;
      if (unit == "g") return 9.80665;
      throw std::invalid_argument("not an acceleration unit (m/s^2, m/s2, g)");
    case rig_sim::ChannelQuantity::kForce:
      if (unit == "N") return 1.0;
      if (unit == "kN") return 1e3;
      throw std::invalid_argument("not a force unit (N, kN)");
  }
  throw std::invalid_argument("unknown quantity");
}

}  // namespace

MultiChannelReference ReadMultiChannelReference(
    const std::string& path, io::TimeHistoryFormat format,
    const std::vector<std::string>& controlled,
    const std::vector<rig_sim::ResponseChannel>& channels) {
  const io::TimeHistory file = io::ReadTimeHistory(path, format);
  for (std::size_t i = 0; i < file.names.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (file.names[i] == file.names[j]) {
        throw std::invalid_argument(path + ": channel '" + file.names[i] +
                                    "' appears twice (channels " + std::to_string(j + 1) + " and " +
                                    std::to_string(i + 1) + ")");
      }
    }
  }
  for (const std::string& name : file.names) {
    if (std::find(controlled.begin(), controlled.end(), name) == controlled.end()) {
      throw std::invalid_argument(path + ": channel '" + name +
                                  "' is not a controlled channel (controlled: " + Join(controlled) +
                                  ")");
    }
  }
  if (!(file.sample_rate_hz > 0)) {
    throw std::invalid_argument(path + ": no 't' column: the reference's sample rate is unknown");
  }
  MultiChannelReference out;
  out.sample_rate_hz = file.sample_rate_hz;
  out.values.resize(file.samples(), static_cast<Eigen::Index>(controlled.size()));
  for (std::size_t c = 0; c < controlled.size(); ++c) {
    const auto it = std::find(file.names.begin(), file.names.end(), controlled[c]);
    if (it == file.names.end()) {
      throw std::invalid_argument(path + ": no channel '" + controlled[c] + "' (controlled: " +
                                  Join(controlled) + "; the file has: " + Join(file.names) + ")");
    }
    const std::size_t k = static_cast<std::size_t>(it - file.names.begin());
    const rig_sim::ResponseChannel* channel = nullptr;
    for (const auto& r : channels) {
      if (r.name == controlled[c]) channel = &r;
    }
    if (channel == nullptr) {
      throw std::invalid_argument(path + ": the rig has no response channel '" + controlled[c] +
                                  "'");
    }
    const std::string& unit = file.units[k];
    double scale = 1.0;
    try {
      scale = SiPerUnit(unit, channel->quantity);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(path + ": channel '" + controlled[c] + "' is in '" + unit +
                                  "', " + e.what() + " for a " +
                                  rig_sim::ToString(channel->quantity));
    }
    out.values.col(static_cast<Eigen::Index>(c)) =
        file.values.col(static_cast<Eigen::Index>(k)) * scale;
  }
  return out;
}

}  // namespace rigloop::services
