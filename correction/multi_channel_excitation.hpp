// Identification drives for several actuators at once (docs/correction.md, "Several channels"):
// every drive channel gets its own band-limited uniform noise (excitation.hpp, kUniformNoise) from
// its own seeded stream, so the channels are uncorrelated and the input spectral matrix S_uu of
// the H1 matrix estimate is well conditioned in the band. Channel 0 uses options.seed itself (a
// one-channel excitation is the single-channel one, sample for sample), channel c the seed
// options.seed + c * 0x9E3779B97F4A7C15 (mod 2^64). Each column then passes the single-channel
// excitation's safety pass: MakeSafeDrive against its own channel's limits with the excitation's
// taper and the scale policy (an excitation keeps its spectrum: it is scaled, never clipped),
// or refuse when the given policy is refuse. Units: m, Hz, s.
//
// PRBS and multisine are refused for more than one channel: shifted copies of one maximum-length
// sequence are correlated at the shift, and one random-phase multisine realisation gives every
// Welch segment the same relative phase between channels per line, so S_uu would be rank one
// per bin and G = S_yu S_uu^-1 undefined (several realisations or orthogonal multisines would
// be needed; not built).
//
// The spectrum of each channel's displacement noise (ExcitationShape): flat in the band (the
// single-channel excitation's), or pink, PSD(f) proportional to 1/max(f, corner_hz) in the band
// (amplitude H(f) = sqrt(corner_hz / max(f, corner_hz)) applied to the band-limited noise before
// its taper and level): the same power in every octave above the corner, so the 1-2 Hz body
// modes of a vehicle on a road simulator are excited as much as the 100 Hz ones, as a road
// profile does (docs/correction.md, "Several channels on the road simulators").
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "correction/drive_safety.hpp"
#include "correction/excitation.hpp"
#include "correction/multi_channel_signals.hpp"

namespace rigloop::correction {

enum class ExcitationSpectrum { kFlat, kPink };
std::string ToString(ExcitationSpectrum spectrum);  // "flat", "pink"
// @throws std::invalid_argument naming the known spectra.
ExcitationSpectrum ExcitationSpectrumFromString(const std::string& name);

struct ExcitationShape {
  ExcitationSpectrum spectrum = ExcitationSpectrum::kFlat;
  double corner_hz = 0.5;  // kPink: flat below this; > 0
  bool Validate(std::string* error) const;
};

struct MultiChannelExcitation {
  Eigen::MatrixXd drive_m;    // N x n_d, every column within its channel's (1 - margin) limits
  std::vector<double> scale;  // per channel: the factor MakeSafeDrive scaled it by (1: none)
  std::string note;           // the channels that had to be scaled, by name; empty otherwise
};

// The seed of drive channel `channel` (channel 0: seed itself).
std::uint64_t ChannelSeed(std::uint64_t seed, Eigen::Index channel);

// @throws std::invalid_argument if the options are invalid, channels is empty, a channel's limits
//         are invalid (naming it), the kind is not uniform noise for more than one channel, or
//         the policy is refuse and a channel's excitation exceeds its limits ("identification
//         drive refused: channel '<name>': ...").
MultiChannelExcitation GenerateMultiChannelExcitation(
    const ExcitationOptions& options, const std::vector<DriveChannelLimits>& channels,
    const DriveSafetyOptions& safety, const ExcitationShape& shape = {});

}  // namespace rigloop::correction
