// Drive safety: every drive the correction library offers passes through MakeSafeDrive, which
// gives it a cosine ramp-in/out and brings it within the rig's limits reduced by the margin
// (stroke, velocity, optional acceleration, from rest: the one check, core::CheckDrive), or
// refuses it. A drive that fails the check is never returned. SI units: m, m/s, m/s^2, s.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "core/drive_check.hpp"
#include "core/rig_limits.hpp"

namespace rigloop::correction {

// What to do with a drive beyond the (margin-reduced) limits.
enum class SafetyPolicy {
  kScale,   // scale the whole drive down until it fits (keeps its shape)
  kClip,    // clip the stroke, slew-limit the velocity, then scale if acceleration still exceeds
            // (the default: it changes only the samples where a limit binds)
  kRefuse,  // refuse it
};
std::string ToString(SafetyPolicy policy);
// @throws std::invalid_argument for an unknown name ("scale", "clip", "refuse").
SafetyPolicy SafetyPolicyFromString(const std::string& name);

struct DriveSafetyOptions {
  double taper_s = 1.0;     // duration of each cosine ramp (start and end), s; >= 0
  double margin = 0.02;     // drives are brought within (1 - margin) x limits; [0, 0.5)
  // Clip: near the stroke limit scale stalls (it spreads the excess over every sample: 0.145 %
  // where clip reaches 0.012 %, docs/safety.md "Near the limit").
  SafetyPolicy policy = SafetyPolicy::kClip;
  bool Validate(std::string* error) const;
};

struct SafeDrive {
  Eigen::VectorXd drive_m;  // empty when refused
  bool refused = false;
  bool clipped = false;     // changed beyond the taper (scaled or clipped)
  double scale = 1.0;       // scale factor applied (1 = none)
  std::string message;      // why it was clipped or refused; empty otherwise
};

// Multiplies the first and last `taper_samples` samples of x by a raised-cosine ramp
// w_n = (1 - cos(pi (n + 1) / (taper_samples + 1))) / 2 (and mirrored), so x starts and ends
// at rest. @throws std::invalid_argument if 2 taper_samples > x.size().
void ApplyCosineTaper(Eigen::Ref<Eigen::VectorXd> x, Eigen::Index taper_samples);

// Divides the first and last `taper_samples` samples of x by the same ramp (w_n > 0 at every
// tapered sample): the drive whose taper is x, so that a correction adds to the drive as played
// instead of tapering it once more (every MakeSafeDrive tapers; a base drive already played
// through it would be tapered again, its ends shrinking by w per correction).
// @throws std::invalid_argument if 2 taper_samples > x.size().
void UndoCosineTaper(Eigen::Ref<Eigen::VectorXd> x, Eigen::Index taper_samples);

// Taper samples for a taper of taper_s at sample_rate_hz.
Eigen::Index TaperSamples(double taper_s, double sample_rate_hz);

// Tapers `drive`, then checks it against (1 - margin) limits and applies the policy. The result
// passes core::CheckDrive (from rest) against the (1 - margin) limits, or is refused.
// @throws std::invalid_argument if the drive is empty or not finite, the rate is not > 0, the
//         limits or options are invalid, or the taper is longer than half the drive.
SafeDrive MakeSafeDrive(const Eigen::Ref<const Eigen::VectorXd>& drive, double sample_rate_hz,
                        const core::RigLimits& limits, const DriveSafetyOptions& options);

// Refuses a reference that itself exceeds the limits (core::CheckDrive without the rest jumps):
// throws std::invalid_argument "reference refused: <stroke|velocity|acceleration> ... exceeds
// the limit ..." (or names NaN/inf).
void RequireReferenceWithinLimits(const Eigen::Ref<const Eigen::VectorXd>& reference,
                                  double sample_rate_hz, const core::RigLimits& limits);

}  // namespace rigloop::correction
