#include "correction/multi_channel_excitation.hpp"

#include <stdexcept>

namespace rigloop::correction {

std::uint64_t ChannelSeed(std::uint64_t seed, Eigen::Index channel) {
  return seed + static_cast<std::uint64_t>(channel) * 0x9E3779B97F4A7C15ULL;
}

MultiChannelExcitation GenerateMultiChannelExcitation(
    const ExcitationOptions& options, const std::vector<DriveChannelLimits>& channels,
    const DriveSafetyOptions& safety) {
  if (channels.empty()) throw std::invalid_argument("identification drive: no drive channels");
  if (channels.size() > 1 && options.kind != ExcitationKind::kUniformNoise) {
    throw std::invalid_argument("identification drive: excitation '" + ToString(options.kind) +
                                "' cannot excite " + std::to_string(channels.size()) +
                                " drive channels without correlating them; use uniform_noise");
  }
  std::string error;
  for (const DriveChannelLimits& c : channels) {
    if (!c.limits.Validate(&error)) {
      throw std::invalid_argument("identification drive: channel '" + c.name +
                                  "': limits: " + error);
    }
  }
  DriveSafetyOptions pass = safety;
  pass.taper_s = options.taper_s;
  if (pass.policy != SafetyPolicy::kRefuse) pass.policy = SafetyPolicy::kScale;

  MultiChannelExcitation out;
  for (std::size_t c = 0; c < channels.size(); ++c) {
    ExcitationOptions o = options;
    o.seed = ChannelSeed(options.seed, static_cast<Eigen::Index>(c));
    const Eigen::VectorXd raw = GenerateExcitation(o);
    SafeDrive safe = MakeSafeDrive(raw, options.sample_rate_hz, channels[c].limits, pass);
    if (safe.refused) {
      throw std::invalid_argument("identification drive refused: channel '" + channels[c].name +
                                  "': " + safe.message);
    }
    if (c == 0) out.drive_m.resize(safe.drive_m.size(), static_cast<Eigen::Index>(channels.size()));
    out.drive_m.col(static_cast<Eigen::Index>(c)) = safe.drive_m;
    out.scale.push_back(safe.scale);
    if (safe.clipped) {
      if (!out.note.empty()) out.note += "; ";
      out.note += "channel '" + channels[c].name + "': " + safe.message;
    }
  }
  return out;
}

}  // namespace rigloop::correction
