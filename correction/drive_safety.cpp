#include "correction/drive_safety.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace rigloop::correction {
namespace {

// The largest factor s <= 1 with s * peaks within the limits (acceleration only when checked).
// The peaks are the drive check's own (core::DrivePeaksOf, from rest), so a scaled drive passes
// it; the factor keeps one part in 1e12 in hand against rounding.
double FitFactor(const core::DrivePeaks& p, const core::RigLimits& lim) {
  double s = 1.0;
  if (p.stroke_m > lim.stroke_m) s = std::min(s, lim.stroke_m / p.stroke_m);
  if (p.velocity_m_s > lim.velocity_m_s) s = std::min(s, lim.velocity_m_s / p.velocity_m_s);
  if (lim.acceleration_m_s2 > 0 && p.acceleration_m_s2 > lim.acceleration_m_s2) {
    s = std::min(s, lim.acceleration_m_s2 / p.acceleration_m_s2);
  }
  return s < 1.0 ? s * (1.0 - 1e-12) : 1.0;
}

core::RigLimits Reduced(const core::RigLimits& limits, double margin) {
  core::RigLimits r = limits;
  r.stroke_m *= 1.0 - margin;
  r.velocity_m_s *= 1.0 - margin;
  r.acceleration_m_s2 *= 1.0 - margin;
  return r;
}

}  // namespace

std::string ToString(SafetyPolicy policy) {
  switch (policy) {
    case SafetyPolicy::kScale: return "scale";
    case SafetyPolicy::kClip: return "clip";
    case SafetyPolicy::kRefuse: return "refuse";
  }
  return "unknown";
}

SafetyPolicy SafetyPolicyFromString(const std::string& name) {
  if (name == "scale") return SafetyPolicy::kScale;
  if (name == "clip") return SafetyPolicy::kClip;
  if (name == "refuse") return SafetyPolicy::kRefuse;
  throw std::invalid_argument("unknown drive safety policy '" + name +
                              "' (expected scale, clip or refuse)");
}

bool DriveSafetyOptions::Validate(std::string* error) const {
  auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(taper_s >= 0) || !std::isfinite(taper_s)) return fail("taper_s must be finite and >= 0");
  if (!(margin >= 0 && margin < 0.5)) return fail("margin must lie in [0, 0.5)");
  return true;
}

Eigen::Index TaperSamples(double taper_s, double sample_rate_hz) {
  return static_cast<Eigen::Index>(std::lround(taper_s * sample_rate_hz));
}

namespace {

// Each end's ramp through `apply` (w_n = (1 - cos(pi (n + 1) / (taper_samples + 1))) / 2).
template <typename Apply>
void ForEachRampSample(Eigen::Ref<Eigen::VectorXd> x, Eigen::Index taper_samples, Apply apply) {
  const Eigen::Index n = x.size();
  if (taper_samples < 0 || 2 * taper_samples > n) {
    throw std::invalid_argument("taper of " + std::to_string(taper_samples) +
                                " samples per end does not fit a record of " + std::to_string(n));
  }
  for (Eigen::Index i = 0; i < taper_samples; ++i) {
    const double w = 0.5 * (1.0 - std::cos(std::numbers::pi * static_cast<double>(i + 1) /
                                           static_cast<double>(taper_samples + 1)));
    apply(x[i], w);
    apply(x[n - 1 - i], w);
  }
}

}  // namespace

void ApplyCosineTaper(Eigen::Ref<Eigen::VectorXd> x, Eigen::Index taper_samples) {
  ForEachRampSample(x, taper_samples, [](double& v, double w) { v *= w; });
}

void UndoCosineTaper(Eigen::Ref<Eigen::VectorXd> x, Eigen::Index taper_samples) {
  ForEachRampSample(x, taper_samples, [](double& v, double w) { v /= w; });
}

SafeDrive MakeSafeDrive(const Eigen::Ref<const Eigen::VectorXd>& drive, double sample_rate_hz,
                        const core::RigLimits& limits, const DriveSafetyOptions& options) {
  std::string error;
  if (!limits.Validate(&error)) throw std::invalid_argument("rig limits: " + error);
  if (!options.Validate(&error)) throw std::invalid_argument("drive safety options: " + error);
  if (drive.size() == 0) throw std::invalid_argument("drive is empty");
  if (!drive.allFinite()) throw std::invalid_argument("drive holds NaN or inf");
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    throw std::invalid_argument("sample rate must be finite and > 0");
  }
  SafeDrive out;
  out.drive_m = drive;
  ApplyCosineTaper(out.drive_m, TaperSamples(options.taper_s, sample_rate_hz));

  // The drive as the rig sees it: from rest at 0, back to rest after the last sample.
  core::DriveCheckOptions from_rest;
  const core::RigLimits target = Reduced(limits, options.margin);
  core::DriveVerdict verdict =
      core::CheckDrive(out.drive_m, sample_rate_hz, sample_rate_hz, target, from_rest);
  if (!verdict.accepted) {
    std::ostringstream note;
    switch (options.policy) {
      case SafetyPolicy::kRefuse:
        out.refused = true;
        out.drive_m.resize(0);
        out.message = "drive refused: " + verdict.message;
        return out;
      case SafetyPolicy::kClip: {
        const double s_lim = target.stroke_m;
        out.drive_m = out.drive_m.cwiseMax(-s_lim).cwiseMin(s_lim);
        // Slew limit from rest, with the check's one-sided differences. Values stay within the
        // stroke (convex hull of the clipped drive and the rest position).
        const double step = target.velocity_m_s / sample_rate_hz;
        double previous = from_rest.rest_position_m;
        for (Eigen::Index i = 0; i < out.drive_m.size(); ++i) {
          out.drive_m[i] = previous + std::clamp(out.drive_m[i] - previous, -step, step);
          previous = out.drive_m[i];
        }
        note << "drive clipped (" << verdict.message << ")";
        break;
      }
      case SafetyPolicy::kScale:
        note << "drive scaled (" << verdict.message << ")";
        break;
    }
    const double s = FitFactor(core::DrivePeaksOf(out.drive_m, sample_rate_hz, from_rest), target);
    if (s < 1.0) {
      out.drive_m *= s;
      out.scale = s;
      note << ", scale " << s;
    }
    out.clipped = true;
    out.message = note.str();
  }
  // The guarantee: what leaves here passes the drive check within the margin-reduced limits.
  verdict = core::CheckDrive(out.drive_m, sample_rate_hz, sample_rate_hz, target, from_rest);
  if (!verdict.accepted) {
    out.refused = true;
    out.drive_m.resize(0);
    out.message = "drive refused: could not be brought within limits: " + verdict.message;
  }
  return out;
}

void RequireReferenceWithinLimits(const Eigen::Ref<const Eigen::VectorXd>& reference,
                                  double sample_rate_hz, const core::RigLimits& limits) {
  if (reference.size() == 0) throw std::invalid_argument("reference refused: it has no samples");
  if (!reference.allFinite()) throw std::invalid_argument("reference refused: it holds NaN or inf");
  // A reference is not played as it is (the drive tapers in and out), so its own start and end
  // need not be at rest; within the record it must be what the rig can do.
  core::DriveCheckOptions within;
  within.from_rest = false;
  const core::DriveVerdict verdict =
      core::CheckDrive(reference, sample_rate_hz, sample_rate_hz, limits, within);
  if (!verdict.accepted) throw std::invalid_argument("reference refused: " + verdict.message);
}

}  // namespace rigloop::correction
