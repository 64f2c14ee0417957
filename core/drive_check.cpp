#include "core/drive_check.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace rigloop::core {
namespace {

// x_i for i in [-2, N + 1]: the rest position outside the drive when from_rest.
class Padded {
 public:
  Padded(const Eigen::Ref<const Eigen::VectorXd>& x, const DriveCheckOptions& o)
      : x_(x), rest_(o.rest_position_m), from_rest_(o.from_rest) {}
  double operator()(Eigen::Index i) const {
    return i < 0 || i >= x_.size() ? rest_ : x_[i];
  }
  // Index ranges of the differences (inclusive): velocity pairs (i-1, i), acceleration triples
  // (i-1, i, i+1).
  Eigen::Index velocity_begin() const { return from_rest_ ? 0 : 1; }
  Eigen::Index velocity_end() const { return from_rest_ ? x_.size() : x_.size() - 1; }
  Eigen::Index acceleration_begin() const { return from_rest_ ? -1 : 1; }
  Eigen::Index acceleration_end() const { return from_rest_ ? x_.size() : x_.size() - 2; }

 private:
  const Eigen::Ref<const Eigen::VectorXd>& x_;
  double rest_;
  bool from_rest_;
};

struct Peak {
  double value = 0.0;
  Eigen::Index at = -1;
};

Peak StrokePeak(const Eigen::Ref<const Eigen::VectorXd>& x) {
  Peak p;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (std::abs(x[i]) > p.value) p = {std::abs(x[i]), i};
  }
  return p;
}

Peak VelocityPeak(const Padded& x, double fs) {
  Peak p;
  for (Eigen::Index i = x.velocity_begin(); i <= x.velocity_end(); ++i) {
    const double v = std::abs(x(i) - x(i - 1)) * fs;
    if (v > p.value) p = {v, i};
  }
  return p;
}

Peak AccelerationPeak(const Padded& x, double fs) {
  Peak p;
  for (Eigen::Index i = x.acceleration_begin(); i <= x.acceleration_end(); ++i) {
    const double a = std::abs(x(i + 1) - 2.0 * x(i) + x(i - 1)) * fs * fs;
    if (a > p.value) p = {a, i};
  }
  return p;
}

DriveVerdict Refused(DriveQuantity quantity, Eigen::Index sample, double value, double limit,
                     std::string message) {
  DriveVerdict v;
  v.accepted = false;
  v.quantity = quantity;
  v.sample = sample;
  v.value = value;
  v.limit = limit;
  v.message = std::move(message);
  return v;
}

// "at sample 12 (t = 0.0117 s)", with the rest jumps named.
std::string Where(Eigen::Index sample, Eigen::Index n, double fs, const DriveCheckOptions& o) {
  std::ostringstream out;
  if (sample < 0) {
    out << "before sample 0 (the start from rest at " << o.rest_position_m << " m)";
  } else if (sample >= n) {
    out << "after the last sample " << n - 1 << " (the return to rest at " << o.rest_position_m
        << " m)";
  } else {
    out << "at sample " << sample << " (t = " << static_cast<double>(sample) / fs << " s";
    if (o.from_rest && sample == 0) out << ", the jump from rest at " << o.rest_position_m << " m";
    out << ")";
  }
  return out.str();
}

DriveVerdict Exceeded(DriveQuantity quantity, const Peak& peak, double limit, const char* unit,
                      Eigen::Index n, double fs, const DriveCheckOptions& o) {
  std::ostringstream out;
  out.precision(6);
  out << ToString(quantity) << " " << peak.value << " " << unit << " exceeds the limit " << limit
      << " " << unit;
  if (o.margin > 0) out << " (" << 100.0 * o.margin << " % margin)";
  out << " " << Where(peak.at, n, fs, o);
  return Refused(quantity, peak.at, peak.value, limit, out.str());
}

}  // namespace

bool SameSampleRate(double a_hz, double b_hz) {
  return std::abs(a_hz - b_hz) <= kSampleRateTolerance * std::max(std::abs(a_hz), std::abs(b_hz));
}

bool DriveCheckOptions::Validate(std::string* error) const {
  auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!std::isfinite(rest_position_m)) return fail("rest_position_m must be finite");
  if (!(margin >= 0 && margin < 0.5)) return fail("margin must lie in [0, 0.5)");
  return true;
}

const char* ToString(DriveQuantity quantity) {
  switch (quantity) {
    case DriveQuantity::kNone: return "none";
    case DriveQuantity::kSamples: return "samples";
    case DriveQuantity::kSampleRate: return "sample rate";
    case DriveQuantity::kStroke: return "stroke";
    case DriveQuantity::kVelocity: return "velocity";
    case DriveQuantity::kAcceleration: return "acceleration";
  }
  return "unknown";
}

DrivePeaks DrivePeaksOf(const Eigen::Ref<const Eigen::VectorXd>& x, double sample_rate_hz,
                        const DriveCheckOptions& options) {
  const Padded padded(x, options);
  DrivePeaks p;
  p.stroke_m = StrokePeak(x).value;
  p.velocity_m_s = VelocityPeak(padded, sample_rate_hz).value;
  p.acceleration_m_s2 = AccelerationPeak(padded, sample_rate_hz).value;
  return p;
}

DriveVerdict CheckDrive(const Eigen::Ref<const Eigen::VectorXd>& drive, double drive_rate_hz,
                        double rig_rate_hz, const RigLimits& limits,
                        const DriveCheckOptions& options) {
  std::string error;
  if (!limits.Validate(&error)) throw std::invalid_argument("rig limits: " + error);
  if (!options.Validate(&error)) throw std::invalid_argument("drive check: " + error);
  if (!(rig_rate_hz > 0) || !std::isfinite(rig_rate_hz)) {
    throw std::invalid_argument("rig sample rate must be finite and > 0");
  }
  const Eigen::Index n = drive.size();
  if (n == 0) return Refused(DriveQuantity::kSamples, -1, 0.0, 0.0, "the drive has no samples");
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(drive[i])) {
      return Refused(DriveQuantity::kSamples, i, drive[i], 0.0,
                     "the drive holds NaN or inf at sample " + std::to_string(i));
    }
  }
  if (!(drive_rate_hz > 0) || !std::isfinite(drive_rate_hz) ||
      !SameSampleRate(drive_rate_hz, rig_rate_hz)) {
    std::ostringstream out;
    out.precision(10);
    out << "the drive is sampled at " << drive_rate_hz << " Hz but the rig plays at "
        << rig_rate_hz << " Hz (resample it first; rates agree within "
        << kSampleRateTolerance * 1e6 << " ppm)";
    return Refused(DriveQuantity::kSampleRate, -1, drive_rate_hz, rig_rate_hz, out.str());
  }
  const double keep = 1.0 - options.margin;
  const double fs = rig_rate_hz;
  const Padded padded(drive, options);
  const Peak stroke = StrokePeak(drive);
  if (stroke.value > keep * limits.stroke_m) {
    return Exceeded(DriveQuantity::kStroke, stroke, keep * limits.stroke_m, "m", n, fs, options);
  }
  const Peak velocity = VelocityPeak(padded, fs);
  if (velocity.value > keep * limits.velocity_m_s) {
    return Exceeded(DriveQuantity::kVelocity, velocity, keep * limits.velocity_m_s, "m/s", n, fs,
                    options);
  }
  if (limits.acceleration_m_s2 > 0) {
    const Peak acceleration = AccelerationPeak(padded, fs);
    if (acceleration.value > keep * limits.acceleration_m_s2) {
      return Exceeded(DriveQuantity::kAcceleration, acceleration,
                      keep * limits.acceleration_m_s2, "m/s^2", n, fs, options);
    }
  }
  return {};
}

}  // namespace rigloop::core
