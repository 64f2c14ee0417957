// The one drive-safety check: every path that can move a rig (a campaign's drives, `rigloop
// simulate`, the rig-sim node, a controller bridge) asks CheckDrive before a sample is played,
// and the correction library brings its drives within the limits with the same peaks
// (DrivePeaksOf). SI units: m, m/s, m/s^2, Hz.
//
// The drive is checked as the rig sees it. The rig rests at rest_position_m before the first
// sample and returns there after the last, so with x_{-2} = x_{-1} = x_N = x_{N+1} = rest:
//   stroke        |x_i|                                  <= (1 - margin) stroke_m,   i = 0..N-1
//   velocity      |x_i - x_{i-1}| f_s                     <= (1 - margin) velocity_m_s, i = 0..N
//   acceleration  |x_{i+1} - 2 x_i + x_{i-1}| f_s^2       <= (1 - margin) acceleration_m_s2,
//                                                           i = -1..N (when acceleration_m_s2 > 0)
// Velocity uses one-sided differences between consecutive samples: a central difference
// (x_{i+1} - x_{i-1}) f_s / 2 is the mean of two of them and cannot see a drive that alternates
// every sample. The drive's rate must be the rig's (SameSampleRate); a drive at another rate is
// refused, never resampled here.
#pragma once

#include <string>

#include <Eigen/Core>

#include "core/rig_limits.hpp"

namespace rigloop::core {

// The one tolerance rule for "the same sample rate", used wherever two rates meet (CSV files,
// campaign references, drives, rig nodes): |a - b| <= 1e-6 max(|a|, |b|). A rate derived from a
// time column written with 7 or more significant digits is within it.
inline constexpr double kSampleRateTolerance = 1e-6;
bool SameSampleRate(double a_hz, double b_hz);

struct DriveCheckOptions {
  // Count the jumps from rest to the first sample and from the last sample back to rest. Off
  // only for signals that are never played as they are (a reference, which the correction
  // tapers into the drive).
  bool from_rest = true;
  double rest_position_m = 0.0;  // where the rig rests (mid-stroke for every rigloop plant)
  double margin = 0.0;           // the limits are reduced to (1 - margin) x limits; [0, 0.5)
  // Returns false with a message naming the field when an option is out of range.
  bool Validate(std::string* error) const;
};

enum class DriveQuantity { kNone, kSamples, kSampleRate, kStroke, kVelocity, kAcceleration };
const char* ToString(DriveQuantity quantity);

// The verdict of CheckDrive. When refused, `message` is one line naming the quantity, the
// sample, the value and the limit, e.g. "velocity 128 m/s exceeds the limit 2 m/s at sample 0
// (t = 0 s, the jump from rest at 0 m)".
struct DriveVerdict {
  bool accepted = true;
  DriveQuantity quantity = DriveQuantity::kNone;
  Eigen::Index sample = -1;  // the offending sample; N for the return to rest
  double value = 0.0;        // the offending value (m, m/s, m/s^2 or Hz)
  double limit = 0.0;        // the limit it exceeded (margin applied)
  std::string message;
};

// The peaks the check compares with the limits, by the same differences (for the correction
// library's scale and clip policies).
struct DrivePeaks {
  double stroke_m = 0.0;
  double velocity_m_s = 0.0;
  double acceleration_m_s2 = 0.0;
};
// @pre x is finite and sample_rate_hz > 0.
DrivePeaks DrivePeaksOf(const Eigen::Ref<const Eigen::VectorXd>& x, double sample_rate_hz,
                        const DriveCheckOptions& options);

// Checks `drive` (m, sampled at drive_rate_hz) for a rig that plays at rig_rate_hz within
// `limits`. Never throws for a bad drive (empty, NaN/inf, wrong or invalid rate, beyond a
// limit): that is a refused verdict.
// @throws std::invalid_argument if `limits` or `options` are invalid (a configuration error).
DriveVerdict CheckDrive(const Eigen::Ref<const Eigen::VectorXd>& drive, double drive_rate_hz,
                        double rig_rate_hz, const RigLimits& limits,
                        const DriveCheckOptions& options = {});

}  // namespace rigloop::core
