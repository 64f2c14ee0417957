#include "correction/multi_channel_learning.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "correction/spectral.hpp"

namespace rigloop::correction {
namespace {

using Complex = std::complex<double>;

// Per bin k, with P and C the sums of uu, yu over [k - h, k + h] (clipped at the grid's ends,
// summed directly as trajectory_learning.cpp does), each row i of G solves
// G_i (P + mu_i I) = C_i + mu_i G0_i; a row whose model vanishes keeps its prior.
// yy and weight (the sum of f^age over the pairs) only for the residual noise (yy empty: the
// transducer noise alone).
Eigen::MatrixXcd Posterior(const MultiChannelInverse& inverse, const MatrixLearningOptions& options,
                           const Eigen::MatrixXcd& uu, const Eigen::MatrixXcd& yu,
                           const Eigen::VectorXd& noise, const Eigen::MatrixXcd& prior,
                           const Eigen::MatrixXd& yy = {}, double weight = 0.0) {
  const Eigen::Index nd = inverse.drives();
  const Eigen::Index nr = inverse.responses();
  const Eigen::Index bins = inverse.grid().bins();
  const Eigen::Index h = options.smoothing_bins;
  const double prior_var = options.prior_std * options.prior_std;
  const Eigen::MatrixXd& distance = inverse.model_distance();
  const bool measured = options.prior == MatrixLearningPrior::kMeasured && distance.size() != 0;
  // The prior's variance for channel i at bin k.
  const auto variance = [&](Eigen::Index k, Eigen::Index i) {
    if (!measured || distance(k, i) < 0) return prior_var;
    const double s = std::max(options.prior_std_min, distance(k, i));
    return s * s;
  };
  const double window = static_cast<double>(2 * h + 1);
  const Eigen::VectorXd& band = inverse.active_band();
  Eigen::MatrixXcd g = prior;
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (band[k] == 0) continue;  // L = 0 there whatever G: the prior stays
    Eigen::RowVectorXcd p_flat = Eigen::RowVectorXcd::Zero(nd * nd);
    Eigen::RowVectorXcd c_flat = Eigen::RowVectorXcd::Zero(nr * nd);
    Eigen::RowVectorXd y_sum = Eigen::RowVectorXd::Zero(nr);
    const bool residual = yy.size() != 0;
    const Eigen::Index first = std::max<Eigen::Index>(0, k - h);
    const Eigen::Index last = std::min(bins - 1, k + h);
    for (Eigen::Index j = first; j <= last; ++j) {
      p_flat += uu.row(j);
      c_flat += yu.row(j);
      if (residual) y_sum += yy.row(j);
    }
    // The residual's degrees of freedom per row: the window's samples (bins x pairs' weight)
    // less the row's unknowns.
    const double samples = static_cast<double>(last - first + 1) * weight;

    const Eigen::MatrixXcd p = p_flat.transpose().reshaped(nd, nd);
    const Eigen::MatrixXcd c = c_flat.transpose().reshaped(nr, nd);
    const Eigen::MatrixXcd model = inverse.ModelAt(k);
    const Eigen::MatrixXcd g0 = prior.row(k).transpose().reshaped(nr, nd);
    Eigen::MatrixXcd gk = g0;
    if (inverse.mode() == CouplingMode::kDiagonal) {
      // Coupling ignored in the estimate as in the inverse: G_ii from drive i's step and
      // channel i's response alone (the single-channel secant per channel); the off-diagonal
      // entries, which L does not use, keep the prior.
      for (Eigen::Index i = 0; i < nd; ++i) {
        const double s2 = std::norm(model(i, i));
        if (!(s2 > 0)) continue;
        double mu = window * noise[i] / (variance(k, i) * s2);
        gk(i, i) = (c(i, i) + mu * g0(i, i)) / (p(i, i).real() + mu);
        if (residual && samples - 1.0 >= 1.0) {
          const double r = y_sum[i] - 2.0 * std::real(c(i, i) * std::conj(gk(i, i))) +
                           std::norm(gk(i, i)) * p(i, i).real();
          const double fitted = std::max(0.0, r) / (samples - 1.0) * weight;
          if (fitted > noise[i]) {
            mu = window * fitted / (variance(k, i) * s2);
            gk(i, i) = (c(i, i) + mu * g0(i, i)) / (p(i, i).real() + mu);
          }
        }
      }
      g.row(k) = gk.reshaped().transpose();
      continue;
    }
    for (Eigen::Index i = 0; i < nr; ++i) {
      const double s2 = model.row(i).squaredNorm() / static_cast<double>(nd);
      if (!(s2 > 0)) continue;
      const auto solve = [&](double mu) -> Eigen::RowVectorXcd {
        const Eigen::MatrixXcd a = p + mu * Eigen::MatrixXcd::Identity(nd, nd);
        // G_i A = b_i  <=>  A^H G_i^H = b_i^H, and A is Hermitian.
        const Eigen::VectorXcd rhs = (c.row(i) + mu * g0.row(i)).adjoint();
        return a.llt().solve(rhs).adjoint();
      };
      gk.row(i) = solve(window * noise[i] / (variance(k, i) * s2));
      const double dof = samples - static_cast<double>(nd);
      if (residual && dof >= 1.0) {
        // sum |y - G u|^2 = yy - 2 Re(c G^H) + G P G^H for the row's estimate.
        const Eigen::RowVectorXcd gi = gk.row(i);
        const double r = y_sum[i] - 2.0 * std::real(c.row(i).dot(gi)) +
                         std::real((gi * p * gi.adjoint())(0, 0));
        const double fitted = std::max(0.0, r) / dof * weight;
        if (fitted > noise[i]) gk.row(i) = solve(window * fitted / (variance(k, i) * s2));
      }
    }
    g.row(k) = gk.reshaped().transpose();
  }
  return g;
}

Eigen::MatrixXcd ModelOnGrid(const MultiChannelInverse& inverse) {
  const Eigen::Index bins = inverse.grid().bins();
  Eigen::MatrixXcd g(bins, inverse.responses() * inverse.drives());
  for (Eigen::Index k = 0; k < bins; ++k) g.row(k) = inverse.ModelAt(k).reshaped().transpose();
  return g;
}

}  // namespace

std::string ToString(MatrixLearningMode mode) {
  switch (mode) {
    case MatrixLearningMode::kNone:
      return "none";
    case MatrixLearningMode::kBroyden:
      return "broyden";
    case MatrixLearningMode::kLeastSquares:
      return "least_squares";
  }
  return "unknown";
}

MatrixLearningMode MatrixLearningModeFromString(const std::string& name) {
  if (name == "none") return MatrixLearningMode::kNone;
  if (name == "broyden") return MatrixLearningMode::kBroyden;
  if (name == "least_squares") return MatrixLearningMode::kLeastSquares;
  throw std::invalid_argument("unknown learning mode '" + name +
                              "' (none | broyden | least_squares)");
}

std::string ToString(MatrixLearningOrigin origin) {
  switch (origin) {
    case MatrixLearningOrigin::kNone:
      return "none";
    case MatrixLearningOrigin::kAlways:
      return "always";
    case MatrixLearningOrigin::kAuto:
      return "auto";
  }
  return "unknown";
}

MatrixLearningOrigin MatrixLearningOriginFromString(const std::string& name) {
  if (name == "none") return MatrixLearningOrigin::kNone;
  if (name == "always") return MatrixLearningOrigin::kAlways;
  if (name == "auto") return MatrixLearningOrigin::kAuto;
  throw std::invalid_argument("unknown learning origin '" + name + "' (none | always | auto)");
}

std::string ToString(MatrixLearningPrior prior) {
  return prior == MatrixLearningPrior::kMeasured ? "measured" : "uniform";
}

MatrixLearningPrior MatrixLearningPriorFromString(const std::string& name) {
  if (name == "uniform") return MatrixLearningPrior::kUniform;
  if (name == "measured") return MatrixLearningPrior::kMeasured;
  throw std::invalid_argument("unknown value '" + name + "' (uniform | measured)");
}

std::string ToString(MatrixLearningNoise noise) {
  return noise == MatrixLearningNoise::kResidual ? "residual" : "transducer";
}

MatrixLearningNoise MatrixLearningNoiseFromString(const std::string& name) {
  if (name == "transducer") return MatrixLearningNoise::kTransducer;
  if (name == "residual") return MatrixLearningNoise::kResidual;
  throw std::invalid_argument("unknown value '" + name + "' (transducer | residual)");
}

bool MatrixLearningOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(forgetting >= 0 && forgetting <= 1)) return fail("learning.forgetting must lie in [0, 1]");
  if (smoothing_bins < 0) return fail("learning.smoothing_bins must be >= 0");
  if (!(prior_std > 0) || !std::isfinite(prior_std)) {
    return fail("learning.prior_std must be finite and > 0");
  }
  if (!(prior_std_min > 0) || !std::isfinite(prior_std_min)) {
    return fail("learning.prior_std_min must be finite and > 0");
  }
  if (noise == MatrixLearningNoise::kResidual && mode == MatrixLearningMode::kBroyden) {
    return fail("learning.noise residual needs learning.mode least_squares");
  }
  if (!(step_gain > 0 && step_gain <= 1)) return fail("learning.step_gain must lie in (0, 1]");
  if (!(step_gain_low > 0 && step_gain_low <= 1)) {
    return fail("learning.step_gain_low must lie in (0, 1]");
  }
  if (!(step_gain_low_hz >= 0) || !std::isfinite(step_gain_low_hz)) {
    return fail("learning.step_gain_low_hz must be finite and >= 0");
  }
  if (!(step_gain_high > 0 && step_gain_high <= 1)) {
    return fail("learning.step_gain_high must lie in (0, 1]");
  }
  if (!(step_gain_high_hz >= 0) || !std::isfinite(step_gain_high_hz)) {
    return fail("learning.step_gain_high_hz must be finite and >= 0");
  }
  if (!(origin_step_gain > 0 && origin_step_gain <= 1)) {
    return fail("learning.origin_step_gain must lie in (0, 1]");
  }
  if (!(origin_error_limit_percent >= 0) || !std::isfinite(origin_error_limit_percent)) {
    return fail("learning.origin_error_limit_percent must be finite and >= 0");
  }
  return true;
}

void AddMatrixSecantPair(const MultiChannelInverse& inverse, const MatrixLearningOptions& options,
                         const Eigen::Ref<const Eigen::MatrixXd>& du,
                         const Eigen::Ref<const Eigen::MatrixXd>& dy, MatrixSecantSums* sums) {
  if (options.mode == MatrixLearningMode::kNone) {
    throw std::invalid_argument("learning: mode none learns nothing");
  }
  const FrequencyGrid& grid = inverse.grid();
  const Eigen::Index nd = inverse.drives();
  const Eigen::Index nr = inverse.responses();
  if (du.rows() != grid.record_length || dy.rows() != grid.record_length || du.cols() != nd ||
      dy.cols() != nr) {
    throw std::invalid_argument("learning: a drive/response change must be " +
                                std::to_string(grid.record_length) + " x " + std::to_string(nd) +
                                " / " + std::to_string(nr));
  }
  if (!du.allFinite() || !dy.allFinite()) throw std::invalid_argument("learning: change not finite");
  const Eigen::Index bins = grid.bins();
  const Eigen::VectorXd f = grid.FrequenciesHz(inverse.sample_rate_hz());
  const double stop_hz = inverse.StopFrequencyHz();
  Eigen::MatrixXcd u(bins, nd);
  Eigen::MatrixXcd y(bins, nr);
  for (Eigen::Index c = 0; c < nd; ++c) u.col(c) = RealFft(du.col(c), grid.fft_length);
  for (Eigen::Index c = 0; c < nr; ++c) y.col(c) = RealFft(dy.col(c), grid.fft_length);
  Eigen::VectorXd noise = Eigen::VectorXd::Zero(nr);
  Eigen::Index noise_bins = 0;
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (f[k] >= stop_hz) {
      noise += y.row(k).cwiseAbs2().transpose();
      ++noise_bins;
    }
  }
  if (noise_bins == 0) {
    throw std::invalid_argument("learning: no frequency above the inverse's stop frequency (" +
                                std::to_string(stop_hz) +
                                " Hz) to measure the noise on; use learning.mode none");
  }
  noise /= static_cast<double>(noise_bins);
  const Eigen::MatrixXd y2 = y.cwiseAbs2();
  // This pair's outer products per bin.
  Eigen::MatrixXcd uu(bins, nd * nd);
  Eigen::MatrixXcd yu(bins, nr * nd);
  for (Eigen::Index k = 0; k < bins; ++k) {
    const Eigen::RowVectorXcd uk = u.row(k);
    const Eigen::RowVectorXcd yk = y.row(k);
    uu.row(k) = (uk.transpose() * uk.conjugate()).reshaped().transpose();
    yu.row(k) = (yk.transpose() * uk.conjugate()).reshaped().transpose();
  }

  if (options.mode == MatrixLearningMode::kBroyden) {
    if (sums->empty()) {
      sums->g = ModelOnGrid(inverse);
    } else if (sums->g.rows() != bins || sums->g.cols() != nr * nd) {
      throw std::invalid_argument("learning: the learned response was made on another grid");
    }
    sums->uu.resize(0, 0);
    sums->yu.resize(0, 0);
    sums->noise = noise;
    sums->g = Posterior(inverse, options, uu, yu, noise, sums->g);
    ++sums->pairs;
    return;
  }
  if (sums->empty()) {
    sums->uu = Eigen::MatrixXcd::Zero(bins, nd * nd);
    sums->yu = Eigen::MatrixXcd::Zero(bins, nr * nd);
    sums->noise = Eigen::VectorXd::Zero(nr);
    sums->yy = Eigen::MatrixXd::Zero(bins, nr);
    sums->g.resize(0, 0);
  } else if (sums->uu.rows() != bins || sums->uu.cols() != nd * nd || sums->yu.rows() != bins ||
             sums->yu.cols() != nr * nd || sums->noise.size() != nr ||
             (options.noise == MatrixLearningNoise::kResidual &&
              (sums->yy.rows() != bins || sums->yy.cols() != nr))) {
    throw std::invalid_argument("learning: the sums were made on another grid");
  }
  const double age = options.forgetting;
  sums->uu = age * sums->uu + uu;
  sums->yu = age * sums->yu + yu;
  if (sums->yy.rows() == bins && sums->yy.cols() == nr) sums->yy = age * sums->yy + y2;
  sums->noise = age * sums->noise + noise;
  ++sums->pairs;
}

std::vector<Eigen::MatrixXcd> LearnedMatrixResponse(const MultiChannelInverse& inverse,
                                                    const MatrixLearningOptions& options,
                                                    const MatrixSecantSums& sums) {
  const Eigen::Index bins = inverse.grid().bins();
  const Eigen::Index nd = inverse.drives();
  const Eigen::Index nr = inverse.responses();
  Eigen::MatrixXcd g;
  if (options.mode == MatrixLearningMode::kBroyden) {
    if (sums.empty() || sums.g.rows() != bins || sums.g.cols() != nr * nd) {
      throw std::invalid_argument("learning: no learned response on this grid");
    }
    g = sums.g;
  } else if (options.mode == MatrixLearningMode::kLeastSquares) {
    if (sums.empty() || sums.uu.rows() != bins || sums.uu.cols() != nd * nd ||
        sums.yu.rows() != bins || sums.yu.cols() != nr * nd || sums.noise.size() != nr) {
      throw std::invalid_argument("learning: no pair on this grid to learn from");
    }
    if (options.noise == MatrixLearningNoise::kResidual) {
      if (sums.yy.rows() != bins || sums.yy.cols() != nr) {
        throw std::invalid_argument("learning: no response power summed for the residual noise");
      }
      // The pairs' total weight, sum of f^age.
      double weight = 0.0;
      for (int j = 0; j < sums.pairs; ++j) weight = options.forgetting * weight + 1.0;
      g = Posterior(inverse, options, sums.uu, sums.yu, sums.noise, ModelOnGrid(inverse), sums.yy,
                    weight);
    } else {
      g = Posterior(inverse, options, sums.uu, sums.yu, sums.noise, ModelOnGrid(inverse));
    }
  } else {
    throw std::invalid_argument("learning: mode none learns nothing");
  }
  std::vector<Eigen::MatrixXcd> out;
  out.reserve(static_cast<std::size_t>(bins));
  for (Eigen::Index k = 0; k < bins; ++k) out.push_back(g.row(k).transpose().reshaped(nr, nd));
  return out;
}

}  // namespace rigloop::correction
