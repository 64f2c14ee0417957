#include "correction/multi_channel_excitation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "correction/spectral.hpp"

namespace rigloop::correction {
namespace {

// One channel's noise with the shape's spectrum, tapered and scaled to the level as
// GenerateExcitation's own.
Eigen::VectorXd ShapedNoise(const ExcitationOptions& options, const ExcitationShape& shape) {
  if (shape.spectrum == ExcitationSpectrum::kFlat) return GenerateExcitation(options);
  ExcitationOptions raw_options = options;
  raw_options.taper_s = 0.0;
  Eigen::VectorXd x = GenerateExcitation(raw_options);
  const Eigen::Index n = x.size();
  const Eigen::Index m = FastFftLength(2 * n);  // zero padding: no wrap-around of the filter
  Eigen::VectorXcd h(m / 2 + 1);
  for (Eigen::Index k = 0; k < h.size(); ++k) {
    const double f = options.sample_rate_hz * static_cast<double>(k) / static_cast<double>(m);
    h[k] = std::sqrt(shape.corner_hz / std::max(f, shape.corner_hz));
  }
  x = FilterOnGrid(x, h, m);
  x.array() -= x.mean();
  ApplyCosineTaper(x, TaperSamples(options.taper_s, options.sample_rate_hz));
  const double measure = options.level_kind == LevelKind::kPeak
                             ? x.cwiseAbs().maxCoeff()
                             : std::sqrt(x.squaredNorm() / static_cast<double>(n));
  if (!(measure > 0)) throw std::invalid_argument("excitation: the generated signal is zero");
  return x * (options.level_m / measure);
}

}  // namespace

std::string ToString(ExcitationSpectrum spectrum) {
  return spectrum == ExcitationSpectrum::kPink ? "pink" : "flat";
}

ExcitationSpectrum ExcitationSpectrumFromString(const std::string& name) {
  if (name == "flat") return ExcitationSpectrum::kFlat;
  if (name == "pink") return ExcitationSpectrum::kPink;
  throw std::invalid_argument("unknown excitation spectrum '" + name + "' (expected flat or pink)");
}

bool ExcitationShape::Validate(std::string* error) const {
  if (!(corner_hz > 0) || !std::isfinite(corner_hz)) {
    if (error != nullptr) *error = "corner_hz must be > 0";
    return false;
  }
  return true;
}

std::uint64_t ChannelSeed(std::uint64_t seed, Eigen::Index channel) {
  return seed + static_cast<std::uint64_t>(channel) * 0x9E3779B97F4A7C15ULL;
}

MultiChannelExcitation GenerateMultiChannelExcitation(
    const ExcitationOptions& options, const std::vector<DriveChannelLimits>& channels,
    const DriveSafetyOptions& safety, const ExcitationShape& shape) {
  if (channels.empty()) throw std::invalid_argument("identification drive: no drive channels");
  if (channels.size() > 1 && options.kind != ExcitationKind::kUniformNoise) {
    throw std::invalid_argument("identification drive: excitation '" + ToString(options.kind) +
                                "' cannot excite " + std::to_string(channels.size()) +
                                " drive channels without correlating them; use uniform_noise");
  }
  std::string error;
  if (!shape.Validate(&error)) throw std::invalid_argument("identification drive: shape: " + error);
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
    const Eigen::VectorXd raw = ShapedNoise(o, shape);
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
