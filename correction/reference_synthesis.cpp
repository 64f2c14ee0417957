#include "correction/reference_synthesis.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <stdexcept>

#include "correction/drive_safety.hpp"
#include "correction/spectral.hpp"

namespace rigloop::correction {

bool RoadReferenceOptions::Validate(std::string* error) const {
  auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) return fail("sample_rate_hz must be > 0");
  if (!(duration_s > 0) || !std::isfinite(duration_s)) return fail("duration_s must be > 0");
  if (duration_s * sample_rate_hz < 64) return fail("duration_s gives fewer than 64 samples");
  if (!(band_low_hz >= 0)) return fail("band_low_hz must be >= 0");
  if (!(band_high_hz > band_low_hz) || !(band_high_hz < 0.5 * sample_rate_hz)) {
    return fail("band_high_hz must lie in (band_low_hz, fs/2)");
  }
  if (!(transition_hz >= 0)) return fail("transition_hz must be >= 0");
  if (!(corner_hz >= 0)) return fail("corner_hz must be >= 0");
  if (!(waviness >= 0 && waviness <= 4)) return fail("waviness must lie in [0, 4]");
  if (!(events_per_minute >= 0)) return fail("events_per_minute must be >= 0");
  if (!(event_level >= 0)) return fail("event_level must be >= 0");
  if (!(peak_displacement_m > 0)) return fail("peak_displacement_m must be > 0");
  if (!(peak_velocity_m_s > 0)) return fail("peak_velocity_m_s must be > 0");
  if (!(taper_s >= 0) || 2 * taper_s >= duration_s) {
    return fail("taper_s must be >= 0 and shorter than half the duration");
  }
  return true;
}

Eigen::VectorXd SynthesizeRoadReference(const RoadReferenceOptions& o) {
  std::string error;
  if (!o.Validate(&error)) throw std::invalid_argument("road reference: " + error);
  const auto n = static_cast<Eigen::Index>(std::lround(o.duration_s * o.sample_rate_hz));
  const double fs = o.sample_rate_hz;
  std::mt19937_64 rng(o.seed);

  // Random part: white Gaussian noise shaped by sqrt(S(f)) and the band.
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = normal(rng);
  const FrequencyGrid grid = FrequencyGrid::ForRecord(n, n / 8);
  const Eigen::VectorXd f = grid.FrequenciesHz(fs);
  const Eigen::VectorXd band = CosineBandMask(f, o.band_low_hz, o.band_high_hz, o.transition_hz);
  Eigen::VectorXcd shape(grid.bins());
  const double fc2 = std::max(o.corner_hz * o.corner_hz, 1e-6);
  for (Eigen::Index k = 0; k < grid.bins(); ++k) {
    shape[k] = band[k] * std::pow(f[k] * f[k] + fc2, -0.25 * o.waviness);
  }
  x = FilterOnGrid(x, shape, grid.fft_length);
  x.array() -= x.mean();

  // Events: half-cosine bumps (+) and potholes (-), kept clear of the ramps.
  const double peak_random = x.cwiseAbs().maxCoeff();
  const auto events = static_cast<int>(std::lround(o.events_per_minute * o.duration_s / 60.0));
  const Eigen::Index taper = TaperSamples(o.taper_s, fs);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::VectorXd bumps = Eigen::VectorXd::Zero(n);
  for (int e = 0; e < events; ++e) {
    const double length_s = 0.04 + 0.21 * unit(rng);
    const auto length = std::max<Eigen::Index>(4, static_cast<Eigen::Index>(length_s * fs));
    const Eigen::Index room = n - 2 * taper - length;
    if (room <= 0) break;
    const Eigen::Index start =
        taper + std::min<Eigen::Index>(room - 1, static_cast<Eigen::Index>(unit(rng) * room));
    const double sign = unit(rng) < 0.5 ? -1.0 : 1.0;
    const double amplitude = sign * o.event_level * peak_random * (0.5 + 0.5 * unit(rng));
    for (Eigen::Index i = 0; i < length; ++i) {
      bumps[start + i] += amplitude * 0.5 *
                          (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(i) /
                                          static_cast<double>(length)));
    }
  }
  // Band-limit the events too: below the band they are a slow offset, above it the rig cannot go.
  x += FilterOnGrid(bumps, band.cast<std::complex<double>>(), grid.fft_length);
  x.array() -= x.mean();
  ApplyCosineTaper(x, taper);

  const double peak_x = x.cwiseAbs().maxCoeff();
  const Eigen::VectorXd v = (x.segment(2, n - 2) - x.segment(0, n - 2)) * (0.5 * fs);
  const double peak_v = v.cwiseAbs().maxCoeff();
  if (!(peak_x > 0) || !(peak_v > 0)) throw std::invalid_argument("road reference: the profile is zero");
  return x * std::min(o.peak_displacement_m / peak_x, o.peak_velocity_m_s / peak_v);
}

bool SweepReferenceOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    return fail("sample_rate_hz must be finite and > 0");
  }
  if (!(duration_s > 0) || !std::isfinite(duration_s)) return fail("duration_s must be finite and > 0");
  if (!(start_hz > 0) || !std::isfinite(start_hz)) return fail("start_hz must be finite and > 0");
  if (!(end_hz > start_hz) || !(end_hz < 0.5 * sample_rate_hz)) {
    return fail("end_hz must lie in (start_hz, fs/2)");
  }
  if (!(amplitude_m > 0) || !std::isfinite(amplitude_m)) return fail("amplitude_m must be finite and > 0");
  if (!(taper_s >= 0) || !(2.0 * taper_s < duration_s)) {
    return fail("taper_s must be >= 0 and shorter than half the duration");
  }
  return true;
}

Eigen::VectorXd SynthesizeSweepReference(const SweepReferenceOptions& o) {
  std::string error;
  if (!o.Validate(&error)) throw std::invalid_argument("sweep reference: " + error);
  const auto n = static_cast<Eigen::Index>(std::llround(o.duration_s * o.sample_rate_hz));
  const double c = std::log(o.end_hz / o.start_hz) / o.duration_s;
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / o.sample_rate_hz;
    x[i] = o.amplitude_m * std::sin(2.0 * std::numbers::pi * o.start_hz * std::expm1(c * t) / c);
  }
  ApplyCosineTaper(x, TaperSamples(o.taper_s, o.sample_rate_hz));
  return x;
}

bool ContentDriftOptions::Validate(std::string* error) const {
  auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (segments < 2) return fail("segments must be >= 2");
  if (!(skip_s >= 0) || !std::isfinite(skip_s)) return fail("skip_s must be finite and >= 0");
  return true;
}

double ContentDrift(const Eigen::VectorXd& r, double sample_rate_hz, const ContentDriftOptions& o) {
  std::string error;
  if (!o.Validate(&error)) throw std::invalid_argument("content drift: " + error);
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    throw std::invalid_argument("content drift: the sample rate must be > 0");
  }
  if (!r.allFinite()) throw std::invalid_argument("content drift: the reference holds NaN or inf");
  const auto skip = static_cast<Eigen::Index>(std::llround(o.skip_s * sample_rate_hz));
  const Eigen::Index usable = r.size() - 2 * skip;
  const Eigen::Index part = usable > 0 ? usable / o.segments : 0;
  if (part < 64) {
    throw std::invalid_argument(
        "content drift: " + std::to_string(r.size()) + " samples give parts of " +
        std::to_string(std::max<Eigen::Index>(part, 0)) + " samples (at least 64 needed)");
  }
  const Eigen::Index m = FastFftLength(part);
  Eigen::VectorXd window(part);
  for (Eigen::Index i = 0; i < part; ++i) {
    window[i] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(i) /
                                     static_cast<double>(part - 1));
  }
  double lowest = 0.0, highest = 0.0;
  int with_power = 0;
  for (int s = 0; s < o.segments; ++s) {
    const Eigen::VectorXd x = r.segment(skip + s * part, part);
    const Eigen::VectorXd windowed = ((x.array() - x.mean()) * window.array()).matrix();
    const Eigen::VectorXcd spectrum = RealFft(windowed, m);
    double power = 0.0, weighted_log = 0.0;
    for (Eigen::Index k = 1; k < spectrum.size(); ++k) {
      const double p = std::norm(spectrum[k]);
      power += p;
      weighted_log +=
          p * std::log(static_cast<double>(k) * sample_rate_hz / static_cast<double>(m));
    }
    if (!(power > 0)) continue;
    const double centre = std::exp(weighted_log / power);
    lowest = with_power == 0 ? centre : std::min(lowest, centre);
    highest = with_power == 0 ? centre : std::max(highest, centre);
    ++with_power;
  }
  return with_power < 2 ? 1.0 : highest / lowest;
}

DriftVerdict JudgeContentDrift(const Eigen::VectorXd& r, double sample_rate_hz, double limit,
                               const ContentDriftOptions& options) {
  DriftVerdict verdict;
  const auto skip = static_cast<Eigen::Index>(std::llround(options.skip_s * sample_rate_hz));
  if (r.size() - 2 * skip < 64 * options.segments) return verdict;
  verdict.measured = true;
  verdict.drift = ContentDrift(r, sample_rate_hz, options);
  verdict.drifting = verdict.drift > limit;
  return verdict;
}

}  // namespace rigloop::correction
