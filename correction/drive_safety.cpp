#include "correction/drive_safety.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace rigloop::correction {
namespace {

struct Peaks {
  double stroke = 0.0;
  double velocity = 0.0;
  double acceleration = 0.0;
};

// Peaks with the same central differences core::DriveLimitViolation uses.
Peaks PeaksOf(const Eigen::VectorXd& x, double fs) {
  Peaks p;
  const Eigen::Index n = x.size();
  p.stroke = x.cwiseAbs().maxCoeff();
  if (n >= 3) {
    p.velocity = ((x.segment(2, n - 2) - x.segment(0, n - 2)) * (0.5 * fs)).cwiseAbs().maxCoeff();
    p.acceleration =
        ((x.segment(2, n - 2) - 2.0 * x.segment(1, n - 2) + x.segment(0, n - 2)) * (fs * fs))
            .cwiseAbs()
            .maxCoeff();
  }
  return p;
}

// The largest factor s <= 1 with s * peaks within the limits (acceleration only when checked).
double FitFactor(const Peaks& p, const core::RigLimits& lim) {
  double s = 1.0;
  if (p.stroke > lim.stroke_m) s = std::min(s, lim.stroke_m / p.stroke);
  if (p.velocity > lim.velocity_m_s) s = std::min(s, lim.velocity_m_s / p.velocity);
  if (lim.acceleration_m_s2 > 0 && p.acceleration > lim.acceleration_m_s2) {
    s = std::min(s, lim.acceleration_m_s2 / p.acceleration);
  }
  return s;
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

void ApplyCosineTaper(Eigen::Ref<Eigen::VectorXd> x, Eigen::Index taper_samples) {
  const Eigen::Index n = x.size();
  if (taper_samples < 0 || 2 * taper_samples > n) {
    throw std::invalid_argument("taper of " + std::to_string(taper_samples) +
                                " samples per end does not fit a record of " + std::to_string(n));
  }
  for (Eigen::Index i = 0; i < taper_samples; ++i) {
    const double w = 0.5 * (1.0 - std::cos(std::numbers::pi * static_cast<double>(i + 1) /
                                           static_cast<double>(taper_samples + 1)));
    x[i] *= w;
    x[n - 1 - i] *= w;
  }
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

  const core::RigLimits target = Reduced(limits, options.margin);
  std::string violation = core::DriveLimitViolation(out.drive_m, sample_rate_hz, target);
  if (!violation.empty()) {
    std::ostringstream note;
    switch (options.policy) {
      case SafetyPolicy::kRefuse:
        out.refused = true;
        out.drive_m.resize(0);
        out.message = "drive refused: " + violation;
        return out;
      case SafetyPolicy::kClip: {
        const double s_lim = target.stroke_m;
        out.drive_m = out.drive_m.cwiseMax(-s_lim).cwiseMin(s_lim);
        // Forward-difference slew limit; a central difference is the mean of two forward ones,
        // so it then stays within the limit too. Values stay within the stroke (convex hull).
        const double step = target.velocity_m_s / sample_rate_hz;
        for (Eigen::Index i = 1; i < out.drive_m.size(); ++i) {
          const double d = out.drive_m[i] - out.drive_m[i - 1];
          out.drive_m[i] = out.drive_m[i - 1] + std::clamp(d, -step, step);
        }
        note << "drive clipped (" << violation << ")";
        break;
      }
      case SafetyPolicy::kScale:
        note << "drive scaled (" << violation << ")";
        break;
    }
    const double s = FitFactor(PeaksOf(out.drive_m, sample_rate_hz), target);
    if (s < 1.0) {
      out.drive_m *= s;
      out.scale = s;
      note << ", scale " << s;
    }
    out.clipped = true;
    out.message = note.str();
  }
  // The guarantee: what leaves here is within the rig's own limits.
  violation = core::DriveLimitViolation(out.drive_m, sample_rate_hz, limits);
  if (!violation.empty()) {
    out.refused = true;
    out.drive_m.resize(0);
    out.message = "drive refused: could not be brought within limits: " + violation;
  }
  return out;
}

void RequireReferenceWithinLimits(const Eigen::Ref<const Eigen::VectorXd>& reference,
                                  double sample_rate_hz, const core::RigLimits& limits) {
  if (reference.size() == 0) throw std::invalid_argument("reference refused: it has no samples");
  if (!reference.allFinite()) throw std::invalid_argument("reference refused: it holds NaN or inf");
  const std::string violation = core::DriveLimitViolation(reference, sample_rate_hz, limits);
  if (!violation.empty()) throw std::invalid_argument("reference refused: " + violation);
}

}  // namespace rigloop::correction
