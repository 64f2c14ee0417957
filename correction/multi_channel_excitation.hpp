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
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "correction/drive_safety.hpp"
#include "correction/excitation.hpp"
#include "correction/multi_channel_signals.hpp"

namespace rigloop::correction {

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
    const DriveSafetyOptions& safety);

}  // namespace rigloop::correction
