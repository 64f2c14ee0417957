#include "correction/trajectory_learning.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>
#include <stdexcept>

#include "correction/spectral.hpp"

namespace rigloop::correction {

std::string ToString(LearningMode mode) {
  switch (mode) {
    case LearningMode::kNone:
      return "none";
    case LearningMode::kSecant:
      return "secant";
  }
  return "unknown";
}

LearningMode LearningModeFromString(const std::string& name) {
  if (name == "none") return LearningMode::kNone;
  if (name == "secant") return LearningMode::kSecant;
  throw std::invalid_argument("unknown learning mode '" + name + "' (none | secant)");
}

std::string ToString(LearningOrigin origin) {
  switch (origin) {
    case LearningOrigin::kNone:
      return "none";
    case LearningOrigin::kDrifting:
      return "drifting";
    case LearningOrigin::kAlways:
      return "always";
    case LearningOrigin::kSteady:
      return "steady";
  }
  return "unknown";
}

LearningOrigin LearningOriginFromString(const std::string& name) {
  if (name == "none") return LearningOrigin::kNone;
  if (name == "drifting") return LearningOrigin::kDrifting;
  if (name == "always") return LearningOrigin::kAlways;
  if (name == "steady") return LearningOrigin::kSteady;
  throw std::invalid_argument("unknown value '" + name + "' (none | drifting | steady | always)");
}

bool LearningOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(forgetting >= 0 && forgetting <= 1)) return fail("learning.forgetting must lie in [0, 1]");
  if (smoothing_bins < 0) return fail("learning.smoothing_bins must be >= 0");
  if (!(prior_std > 0) || !std::isfinite(prior_std)) {
    return fail("learning.prior_std must be finite and > 0");
  }
  if (!(step_gain > 0 && step_gain <= 1)) return fail("learning.step_gain must lie in (0, 1]");
  if (!(origin_drift_limit >= 1) || !std::isfinite(origin_drift_limit)) {
    return fail("learning.origin_drift_limit must be finite and >= 1");
  }
  if (!(origin_step_gain > 0 && origin_step_gain <= 1)) {
    return fail("learning.origin_step_gain must lie in (0, 1]");
  }
  if (!(frame_s > 0) || !std::isfinite(frame_s)) {
    return fail("learning.frame_s must be finite and > 0");
  }
  if (frame_smoothing_bins < 0) return fail("learning.frame_smoothing_bins must be >= 0");
  if (!(frame_floor >= 0 && frame_floor <= 1)) return fail("learning.frame_floor must lie in [0, 1]");
  if (!(measured_step_target > 0 && measured_step_target <= 1)) {
    return fail("learning.measured_step_target must lie in (0, 1]");
  }
  if (!(measured_window_s > 0) || !std::isfinite(measured_window_s)) {
    return fail("learning.measured_window_s must be finite and > 0");
  }
  return true;
}

void AccumulateSecantPair(const Eigen::VectorXcd& du_spectrum, const Eigen::VectorXcd& dy_spectrum,
                          const Eigen::VectorXd& frequencies_hz, double stop_hz, double forgetting,
                          SecantSums* sums) {
  const Eigen::Index bins = frequencies_hz.size();
  if (du_spectrum.size() != bins || dy_spectrum.size() != bins) {
    throw std::invalid_argument("learning: the spectra of a change have the wrong number of bins");
  }
  const Eigen::VectorXcd& u = du_spectrum;
  const Eigen::VectorXcd& y = dy_spectrum;
  const Eigen::VectorXd& f = frequencies_hz;
  double noise = 0.0;
  Eigen::Index noise_bins = 0;
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (f[k] >= stop_hz) {
      noise += std::norm(y[k]);
      ++noise_bins;
    }
  }
  if (noise_bins == 0) {
    throw std::invalid_argument("learning: no frequency above the inverse's stop frequency (" +
                                std::to_string(stop_hz) +
                                " Hz) to measure the noise on; use learning.mode none");
  }
  if (sums->empty()) {
    sums->cross = Eigen::VectorXcd::Zero(bins);
    sums->power = Eigen::VectorXd::Zero(bins);
    sums->noise = 0.0;
  } else if (sums->cross.size() != bins || sums->power.size() != bins) {
    throw std::invalid_argument("learning: the sums were made on another grid");
  }
  const double age = forgetting;
  sums->cross = age * sums->cross + u.conjugate().cwiseProduct(y);
  sums->power = age * sums->power + u.cwiseAbs2();
  sums->noise = age * sums->noise + noise / static_cast<double>(noise_bins);
  ++sums->pairs;
}

void AddSecantPair(const FrequencyDomainInverse& inverse, const LearningOptions& options,
                   const Eigen::Ref<const Eigen::VectorXd>& du,
                   const Eigen::Ref<const Eigen::VectorXd>& dy, SecantSums* sums) {
  const FrequencyGrid& grid = inverse.grid();
  if (du.size() != grid.record_length || dy.size() != grid.record_length) {
    throw std::invalid_argument("learning: a drive/response change must have " +
                                std::to_string(grid.record_length) + " samples");
  }
  if (!du.allFinite() || !dy.allFinite()) throw std::invalid_argument("learning: change not finite");
  AccumulateSecantPair(RealFft(du, grid.fft_length), RealFft(dy, grid.fft_length),
                       grid.FrequenciesHz(inverse.sample_rate_hz()), inverse.StopFrequencyHz(),
                       options.forgetting, sums);
}

void PoolSecantSums(const SecantSums& sums, int smoothing_bins, Eigen::VectorXcd* cross,
                    Eigen::VectorXd* power) {
  assert(sums.cross.size() == sums.power.size() && smoothing_bins >= 0);
  const Eigen::Index bins = sums.power.size();
  const Eigen::Index h = smoothing_bins;
  cross->resize(bins);
  power->resize(bins);
  for (Eigen::Index k = 0; k < bins; ++k) {
    std::complex<double> c = 0.0;
    double p = 0.0;
    for (Eigen::Index j = std::max<Eigen::Index>(0, k - h); j <= std::min(bins - 1, k + h); ++j) {
      c += sums.cross[j];
      p += sums.power[j];
    }
    (*cross)[k] = c;
    (*power)[k] = p;
  }
}

Eigen::VectorXcd SecantEstimate(const Eigen::VectorXcd& model, const SecantSums& sums,
                                int smoothing_bins, double prior_std) {
  const Eigen::Index bins = model.size();
  if (sums.empty() || sums.cross.size() != bins || sums.power.size() != bins) {
    throw std::invalid_argument("learning: no pair on this grid to learn from");
  }
  const double prior_var = prior_std * prior_std;
  const double window_noise = static_cast<double>(2 * smoothing_bins + 1) * sums.noise;
  Eigen::VectorXcd cross;
  Eigen::VectorXd power;
  PoolSecantSums(sums, smoothing_bins, &cross, &power);
  Eigen::VectorXcd g(bins);
  for (Eigen::Index k = 0; k < bins; ++k) {
    const double m2 = std::norm(model[k]);
    if (!(m2 > 0)) {
      g[k] = model[k];  // no prior to scale: the model's zero stays
      continue;
    }
    const double p = window_noise / (prior_var * m2);
    g[k] = (cross[k] + p * model[k]) / (power[k] + p);
  }
  return g;
}

Eigen::VectorXcd LearnedResponse(const FrequencyDomainInverse& inverse, const LearningOptions& options,
                                 const SecantSums& sums) {
  return SecantEstimate(inverse.model_response(), sums, options.smoothing_bins, options.prior_std);
}

}  // namespace rigloop::correction
