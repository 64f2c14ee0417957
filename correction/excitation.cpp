#include "correction/excitation.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include "correction/drive_safety.hpp"
#include "correction/spectral.hpp"

namespace rigloop::correction {
namespace {

// Feedback taps (1-based register stages) of maximum-length Fibonacci LFSRs, orders 2..20.
const std::array<std::vector<int>, 21>& LfsrTaps() {
  static const std::array<std::vector<int>, 21> taps = {{
      {}, {}, {2, 1}, {3, 2}, {4, 3}, {5, 3}, {6, 5}, {7, 6}, {8, 6, 5, 4}, {9, 5}, {10, 7},
      {11, 9}, {12, 6, 4, 1}, {13, 4, 3, 1}, {14, 5, 3, 1}, {15, 14}, {16, 15, 13, 4}, {17, 14},
      {18, 11}, {19, 6, 2, 1}, {20, 17},
  }};
  return taps;
}

Eigen::VectorXd BandLimit(const Eigen::VectorXd& x, const ExcitationOptions& o) {
  const Eigen::Index n = x.size();
  const Eigen::Index m = FastFftLength(n);
  const FrequencyGrid grid = FrequencyGrid::ForRecord(n, m - n);
  const Eigen::VectorXd mask = CosineBandMask(grid.FrequenciesHz(o.sample_rate_hz), o.band_low_hz,
                                              o.band_high_hz, o.transition_hz);
  return FilterOnGrid(x, mask.cast<std::complex<double>>(), grid.fft_length);
}

}  // namespace

std::string ToString(ExcitationKind kind) {
  switch (kind) {
    case ExcitationKind::kUniformNoise: return "uniform_noise";
    case ExcitationKind::kPrbs: return "prbs";
    case ExcitationKind::kMultisine: return "multisine";
  }
  return "unknown";
}

ExcitationKind ExcitationKindFromString(const std::string& name) {
  if (name == "uniform_noise") return ExcitationKind::kUniformNoise;
  if (name == "prbs") return ExcitationKind::kPrbs;
  if (name == "multisine") return ExcitationKind::kMultisine;
  throw std::invalid_argument("unknown excitation '" + name +
                              "' (expected uniform_noise, prbs or multisine)");
}

std::string ToString(LevelKind kind) { return kind == LevelKind::kPeak ? "peak" : "rms"; }

LevelKind LevelKindFromString(const std::string& name) {
  if (name == "peak") return LevelKind::kPeak;
  if (name == "rms") return LevelKind::kRms;
  throw std::invalid_argument("unknown level kind '" + name + "' (expected peak or rms)");
}

bool ExcitationOptions::Validate(std::string* error) const {
  auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    return fail("sample_rate_hz must be finite and > 0");
  }
  if (!(duration_s > 0) || !std::isfinite(duration_s)) return fail("duration_s must be > 0");
  if (duration_s * sample_rate_hz < 16) return fail("duration_s gives fewer than 16 samples");
  if (!std::isfinite(band_low_hz)) return fail("band_low_hz must be finite");
  if (!(band_high_hz > std::max(0.0, band_low_hz)) || !(band_high_hz <= 0.5 * sample_rate_hz)) {
    return fail("band_high_hz must lie in (max(band_low_hz, 0), fs/2]");
  }
  if (!(transition_hz >= 0) || !std::isfinite(transition_hz)) return fail("transition_hz must be >= 0");
  if (!(level_m > 0) || !std::isfinite(level_m)) return fail("level_m must be finite and > 0");
  if (!(taper_s >= 0) || 2 * taper_s >= duration_s) {
    return fail("taper_s must be >= 0 and shorter than half the duration");
  }
  if (prbs_order != 0 && (prbs_order < 2 || prbs_order > 20)) {
    return fail("prbs_order must be 0 (automatic) or 2..20");
  }
  if (prbs_clock_divider < 0) return fail("prbs_clock_divider must be >= 0");
  return true;
}

std::vector<int> MaximumLengthSequence(int order) {
  if (order < 2 || order > 20) {
    throw std::invalid_argument("PRBS order " + std::to_string(order) + " is not in 2..20");
  }
  const std::vector<int>& taps = LfsrTaps()[static_cast<std::size_t>(order)];
  const std::uint32_t period = (1u << order) - 1u;
  std::uint32_t reg = 1u;  // any non-zero seed
  std::vector<int> out(period);
  for (std::uint32_t i = 0; i < period; ++i) {
    out[i] = (reg & 1u) != 0 ? 1 : -1;
    std::uint32_t bit = 0;
    for (int t : taps) bit ^= (reg >> (order - t)) & 1u;
    reg = (reg >> 1) | (bit << (order - 1));
  }
  return out;
}

Eigen::VectorXd GenerateExcitation(const ExcitationOptions& o) {
  std::string error;
  if (!o.Validate(&error)) throw std::invalid_argument("excitation options: " + error);
  const auto n = static_cast<Eigen::Index>(std::lround(o.duration_s * o.sample_rate_hz));
  std::mt19937_64 rng(o.seed);
  Eigen::VectorXd x(n);
  switch (o.kind) {
    case ExcitationKind::kUniformNoise: {
      std::uniform_real_distribution<double> uniform(-1.0, 1.0);
      for (Eigen::Index i = 0; i < n; ++i) x[i] = uniform(rng);
      x = BandLimit(x, o);
      break;
    }
    case ExcitationKind::kPrbs: {
      const int divider = o.prbs_clock_divider > 0
                              ? o.prbs_clock_divider
                              : std::max(1, static_cast<int>(0.4 * o.sample_rate_hz / o.band_high_hz));
      int order = o.prbs_order;
      if (order == 0) {
        order = 2;
        while (order < 20 && ((1LL << order) - 1) * divider < n) ++order;
      }
      const std::vector<int> mls = MaximumLengthSequence(order);
      // A seeded start offset into the sequence, so different seeds give different drives.
      const auto offset = static_cast<std::size_t>(rng() % mls.size());
      for (Eigen::Index i = 0; i < n; ++i) {
        x[i] = mls[(offset + static_cast<std::size_t>(i / divider)) % mls.size()];
      }
      x = BandLimit(x, o);
      break;
    }
    case ExcitationKind::kMultisine: {
      std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
      x.setZero();
      const double df = o.sample_rate_hz / static_cast<double>(n);
      const auto k_lo = std::max<Eigen::Index>(
          o.band_low_hz > 0 ? static_cast<Eigen::Index>(std::ceil(o.band_low_hz / df)) : 1, 1);
      const auto k_hi = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(o.band_high_hz / df)),
                                               (n - 1) / 2);
      if (k_hi < k_lo) throw std::invalid_argument("excitation options: the band holds no multisine line");
      if (n % 4 == 0) {
        // The inverse FFT of unit lines with random phases is the same sum, in O(n log n).
        Eigen::VectorXcd spectrum = Eigen::VectorXcd::Zero(n / 2 + 1);
        for (Eigen::Index k = k_lo; k <= k_hi; ++k) spectrum[k] = std::polar(1.0, phase(rng));
        x = InverseRealFft(spectrum, n, n);
      } else {
        for (Eigen::Index k = k_lo; k <= k_hi; ++k) {
          const double ph = phase(rng);
          const double w = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
          for (Eigen::Index i = 0; i < n; ++i) x[i] += std::cos(w * static_cast<double>(i) + ph);
        }
      }
      break;
    }
  }
  x.array() -= x.mean();
  ApplyCosineTaper(x, TaperSamples(o.taper_s, o.sample_rate_hz));
  const double measure = o.level_kind == LevelKind::kPeak
                             ? x.cwiseAbs().maxCoeff()
                             : std::sqrt(x.squaredNorm() / static_cast<double>(n));
  if (!(measure > 0)) throw std::invalid_argument("excitation: the generated signal is zero");
  return x * (o.level_m / measure);
}

}  // namespace rigloop::correction
