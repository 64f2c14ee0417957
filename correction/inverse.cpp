#include "correction/inverse.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace rigloop::correction {
namespace {

// Q passes up to here (InverseOptions::q_high_hz; 0: band_high_hz + transition_hz).
double QHighHz(const InverseOptions& options) {
  return options.q_high_hz > 0 ? options.q_high_hz : options.band_high_hz + options.transition_hz;
}

}  // namespace

bool InverseOptions::Validate(double sample_rate_hz, std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    return fail("sample rate must be finite and > 0");
  }
  const double nyquist = 0.5 * sample_rate_hz;
  if (!std::isfinite(band_low_hz)) return fail("band_low_hz must be finite");
  if (!(band_high_hz > std::max(band_low_hz, 0.0)) || !(band_high_hz <= nyquist)) {
    return fail("band_high_hz must lie in (max(band_low_hz, 0), fs/2]");
  }
  if (!(transition_hz >= 0) || !std::isfinite(transition_hz)) {
    return fail("transition_hz must be finite and >= 0");
  }
  if (!(regularisation > 0) || !std::isfinite(regularisation)) {
    return fail("regularisation must be finite and > 0");
  }
  if (!(q_high_hz >= 0) || !std::isfinite(q_high_hz)) return fail("q_high_hz must be >= 0");
  if (q_high_hz > 0 && q_high_hz < band_high_hz) {
    return fail("q_high_hz must be 0 (automatic) or >= band_high_hz");
  }
  if (!(q_transition_hz >= 0) || !std::isfinite(q_transition_hz)) {
    return fail("q_transition_hz must be finite and >= 0");
  }
  if (pad_samples < -1) return fail("pad_samples must be -1 (automatic) or >= 0");
  return true;
}

FrequencyDomainInverse FrequencyDomainInverse::Build(const FrequencyResponseFn& g,
                                                     Eigen::Index record_length,
                                                     double sample_rate_hz,
                                                     const InverseOptions& options,
                                                     const WeightFn& weight) {
  std::string error;
  if (!options.Validate(sample_rate_hz, &error)) {
    throw std::invalid_argument("inverse options: " + error);
  }
  if (!g) throw std::invalid_argument("inverse: no frequency response given");
  const Eigen::Index pad = options.pad_samples >= 0
                               ? options.pad_samples
                               : std::max<Eigen::Index>(record_length / 4, 4096);
  FrequencyDomainInverse inv;
  inv.grid_ = FrequencyGrid::ForRecord(record_length, pad);
  inv.sample_rate_hz_ = sample_rate_hz;
  inv.options_ = options;
  const Eigen::Index bins = inv.grid_.bins();
  inv.g_ = g(inv.grid_.omega);
  if (inv.g_.size() != bins) {
    throw std::invalid_argument("inverse: the frequency response returned " +
                                std::to_string(inv.g_.size()) + " values for " +
                                std::to_string(bins) + " frequencies");
  }
  if (!inv.g_.allFinite()) throw std::invalid_argument("inverse: the frequency response is not finite");

  const Eigen::VectorXd f = inv.grid_.FrequenciesHz(sample_rate_hz);
  inv.band_ = CosineBandMask(f, options.band_low_hz, options.band_high_hz, options.transition_hz);
  if (weight) {
    const Eigen::VectorXd w = weight(inv.grid_.omega);
    if (w.size() != bins || !w.allFinite()) {
      throw std::invalid_argument("inverse: the validity weight has the wrong size or is not finite");
    }
    inv.band_ = inv.band_.cwiseProduct(w.cwiseMax(0.0).cwiseMin(1.0));
    inv.weighted_ = true;
  }
  const Eigen::VectorXd g2 = inv.g_.cwiseAbs2();
  double g2_max = 0.0;
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (inv.band_[k] > 0) g2_max = std::max(g2_max, g2[k]);
  }
  if (!(g2_max > 0)) {
    throw std::invalid_argument("inverse: the model response vanishes over the whole band");
  }
  inv.lambda_ = options.regularisation * g2_max;
  inv.l_.resize(bins);
  for (Eigen::Index k = 0; k < bins; ++k) {
    inv.l_[k] = inv.band_[k] * std::conj(inv.g_[k]) / (g2[k] + inv.lambda_);
  }
  inv.q_ = CosineBandMask(f, 0.0, QHighHz(options), options.q_transition_hz);
  return inv;
}

FrequencyDomainInverse FrequencyDomainInverse::WithModelResponse(const Eigen::VectorXcd& g_on_grid) const {
  if (g_on_grid.size() != grid_.bins() || !g_on_grid.allFinite()) {
    throw std::invalid_argument("inverse: a replacement response needs " +
                                std::to_string(grid_.bins()) + " finite values");
  }
  FrequencyDomainInverse inv = *this;
  inv.g_ = g_on_grid;
  for (Eigen::Index k = 0; k < grid_.bins(); ++k) {
    inv.l_[k] = band_[k] * std::conj(g_on_grid[k]) / (std::norm(g_on_grid[k]) + lambda_);
  }
  return inv;
}

FrequencyDomainInverse FrequencyDomainInverse::WithBand(double band_high_hz) const {
  if (weighted_) {
    throw std::logic_error("inverse: a band cannot be widened past a validity weight");
  }
  InverseOptions options = options_;
  options.band_high_hz = band_high_hz;
  // Q follows the widened band, unless an explicit edge of the settings already lies above it.
  if (options.q_high_hz <= band_high_hz + options.transition_hz) options.q_high_hz = 0.0;
  std::string error;
  if (!options.Validate(sample_rate_hz_, &error)) {
    throw std::invalid_argument("inverse: widened band: " + error);
  }
  FrequencyDomainInverse inv = *this;
  inv.options_ = options;
  const Eigen::VectorXd f = grid_.FrequenciesHz(sample_rate_hz_);
  inv.band_ = CosineBandMask(f, options.band_low_hz, options.band_high_hz, options.transition_hz);
  for (Eigen::Index k = 0; k < grid_.bins(); ++k) {
    inv.l_[k] = inv.band_[k] * std::conj(g_[k]) / (std::norm(g_[k]) + lambda_);
  }
  inv.q_ = CosineBandMask(f, 0.0, QHighHz(options), options.q_transition_hz);
  return inv;
}

double FrequencyDomainInverse::StopFrequencyHz() const {
  return QHighHz(options_) + options_.q_transition_hz;
}

Eigen::VectorXd FrequencyDomainInverse::ApplyInverse(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  if (x.size() != grid_.record_length) {
    throw std::invalid_argument("inverse: signal has " + std::to_string(x.size()) +
                                " samples, the inverse was built for " +
                                std::to_string(grid_.record_length));
  }
  return FilterOnGrid(x, l_, grid_.fft_length);
}

Eigen::VectorXd FrequencyDomainInverse::Update(const Eigen::Ref<const Eigen::VectorXd>& u,
                                               const Eigen::Ref<const Eigen::VectorXd>& e,
                                               double gamma) const {
  if (u.size() != grid_.record_length || e.size() != grid_.record_length) {
    throw std::invalid_argument("update: drive and error must have " +
                                std::to_string(grid_.record_length) + " samples");
  }
  const Eigen::VectorXcd uf = RealFft(u, grid_.fft_length);
  const Eigen::VectorXcd ef = RealFft(e, grid_.fft_length);
  const Eigen::VectorXcd next =
      q_.cast<std::complex<double>>().cwiseProduct(uf + gamma * l_.cwiseProduct(ef));
  return InverseRealFft(next, grid_.fft_length, grid_.record_length);
}

ConvergenceReport FrequencyDomainInverse::CheckConvergence(const Eigen::VectorXcd& g_check,
                                                           double gamma,
                                                           const Eigen::VectorXd& trusted) const {
  if (g_check.size() != grid_.bins()) {
    throw std::invalid_argument("convergence check: G must have one value per grid bin");
  }
  if (trusted.size() != 0 && trusted.size() != grid_.bins()) {
    throw std::invalid_argument("convergence check: trusted mask must have one value per bin");
  }
  ConvergenceReport report;
  const Eigen::VectorXd f = grid_.FrequenciesHz(sample_rate_hz_);
  for (Eigen::Index k = 0; k < grid_.bins(); ++k) {
    if (band_[k] < 0.5) continue;
    if (trusted.size() != 0 && trusted[k] < 0.5) continue;
    const double factor = q_[k] * std::abs(1.0 - gamma * l_[k] * g_check[k]);
    ++report.checked_bins;
    if (factor > report.max_factor) {
      report.max_factor = factor;
      report.worst_frequency_hz = f[k];
    }
  }
  report.ok = report.checked_bins > 0 && report.max_factor < 1.0;
  std::ostringstream out;
  if (report.checked_bins == 0) {
    out << "convergence check: no trusted bins in the band";
  } else {
    out << "convergence check: max |Q(1 - gamma L G)| = " << report.max_factor << " at "
        << report.worst_frequency_hz << " Hz over " << report.checked_bins << " bins"
        << (report.ok ? " (< 1: contraction)" : " (>= 1: the iteration may not converge there)");
  }
  report.message = out.str();
  return report;
}

bool HarmonicBandOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(ratio > 0) || !std::isfinite(ratio)) return fail("ratio must be finite and > 0");
  if (!(band_width_hz > 0) || !std::isfinite(band_width_hz)) {
    return fail("band_width_hz must be finite and > 0");
  }
  if (!(max_hz > 0) || !std::isfinite(max_hz)) return fail("max_hz must be finite and > 0");
  return true;
}

HarmonicBand FindHarmonicBand(const Eigen::Ref<const Eigen::VectorXd>& error_m, double sample_rate_hz,
                              double noise_rms_m, double from_hz, const HarmonicBandOptions& options) {
  std::string why;
  if (!options.Validate(&why)) throw std::invalid_argument("harmonic band: " + why);
  if (error_m.size() < 2 || !error_m.allFinite()) {
    throw std::invalid_argument("harmonic band: the error needs at least 2 finite samples");
  }
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    throw std::invalid_argument("harmonic band: the sample rate must be finite and > 0");
  }
  if (!(noise_rms_m > 0) || !std::isfinite(noise_rms_m)) {
    throw std::invalid_argument("harmonic band: noise_rms_m must be finite and > 0");
  }
  const double nyquist = 0.5 * sample_rate_hz;
  if (!(from_hz >= 0) || !(from_hz < nyquist)) {
    throw std::invalid_argument("harmonic band: from_hz must lie in [0, fs/2)");
  }
  // The periodogram on the record's own bins (no padding): the sum over bins is the mean square.
  const Eigen::Index n = error_m.size();
  const Eigen::Index m = FastFftLength(n);
  const Eigen::VectorXcd spectrum = RealFft(error_m, m);
  const double df = sample_rate_hz / static_cast<double>(m);
  const double scale = 2.0 / (static_cast<double>(n) * static_cast<double>(m));
  const double noise_share = noise_rms_m * std::sqrt(options.band_width_hz / nyquist);
  HarmonicBand out;
  const double top = std::min(options.max_hz, nyquist);
  for (double lo = from_hz; lo + options.band_width_hz <= top + 1e-9; lo += options.band_width_hz) {
    const double hi = lo + options.band_width_hz;
    double power = 0.0;
    for (auto k = static_cast<Eigen::Index>(std::ceil(lo / df)); k < spectrum.size() && k * df < hi; ++k) {
      power += std::norm(spectrum[k]) * scale;
    }
    const double ratio = std::sqrt(power) / noise_share;
    if (ratio > out.largest_ratio) {
      out.largest_ratio = ratio;
      out.largest_ratio_hz = 0.5 * (lo + hi);
    }
    if (ratio >= options.ratio) out.band_high_hz = hi;
  }
  char line[200];
  if (out.band_high_hz > 0) {
    std::snprintf(line, sizeof line,
                  "the error exceeds %g x the noise up to %.0f Hz (at most %.3g x at %.0f Hz)",
                  options.ratio, out.band_high_hz, out.largest_ratio, out.largest_ratio_hz);
  } else {
    std::snprintf(line, sizeof line,
                  "the error above %.0f Hz stays within %g x the noise (at most %.3g x at %.0f Hz)",
                  from_hz, options.ratio, out.largest_ratio, out.largest_ratio_hz);
  }
  out.message = line;
  return out;
}

}  // namespace rigloop::correction
