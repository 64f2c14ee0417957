#include "correction/multi_channel_inverse.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

namespace rigloop::correction {
namespace {

using Complex = std::complex<double>;

// Q passes up to here, as inverse.cpp (InverseOptions::q_high_hz; 0: band_high_hz + transition_hz).
double QHighHz(const InverseOptions& options) {
  return options.q_high_hz > 0 ? options.q_high_hz : options.band_high_hz + options.transition_hz;
}

double LargestSingularValue(const Eigen::MatrixXcd& m) {
  if (m.rows() == 1 && m.cols() == 1) return std::abs(m(0, 0));
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(m).singularValues()[0];
}

}  // namespace

std::string ToString(CouplingMode mode) {
  return mode == CouplingMode::kFull ? "full" : "diagonal";
}

CouplingMode CouplingModeFromString(const std::string& name) {
  if (name == "full") return CouplingMode::kFull;
  if (name == "diagonal") return CouplingMode::kDiagonal;
  throw std::invalid_argument("unknown coupling mode '" + name + "' (expected full or diagonal)");
}

MultiChannelInverse MultiChannelInverse::Build(const MatrixResponseFn& g,
                                               Eigen::Index record_length, double sample_rate_hz,
                                               const InverseOptions& options, CouplingMode mode,
                                               const WeightFn& weight) {
  std::string error;
  if (!options.Validate(sample_rate_hz, &error)) {
    throw std::invalid_argument("inverse options: " + error);
  }
  if (!g) throw std::invalid_argument("multi-channel inverse: no frequency response given");
  const Eigen::Index pad = options.pad_samples >= 0
                               ? options.pad_samples
                               : std::max<Eigen::Index>(record_length / 4, 4096);
  MultiChannelInverse inv;
  inv.grid_ = FrequencyGrid::ForRecord(record_length, pad);
  inv.sample_rate_hz_ = sample_rate_hz;
  inv.options_ = options;
  inv.mode_ = mode;
  const Eigen::Index bins = inv.grid_.bins();
  const std::vector<Eigen::MatrixXcd> gm = g(inv.grid_.omega);
  if (static_cast<Eigen::Index>(gm.size()) != bins) {
    throw std::invalid_argument("multi-channel inverse: the frequency response returned " +
                                std::to_string(gm.size()) + " matrices for " +
                                std::to_string(bins) + " frequencies");
  }
  const Eigen::Index nr = gm.front().rows();
  const Eigen::Index nd = gm.front().cols();
  if (nr == 0 || nd == 0)
    throw std::invalid_argument("multi-channel inverse: G is an empty matrix");
  if (mode == CouplingMode::kDiagonal && nr != nd) {
    throw std::invalid_argument(
        "multi-channel inverse: the diagonal inverse pairs drive i with "
        "controlled channel i and needs a square G, not " +
        std::to_string(nr) + " x " + std::to_string(nd));
  }
  inv.nr_ = nr;
  inv.nd_ = nd;
  inv.g_.resize(bins, nr * nd);
  for (Eigen::Index k = 0; k < bins; ++k) {
    const Eigen::MatrixXcd& gk = gm[static_cast<std::size_t>(k)];
    if (gk.rows() != nr || gk.cols() != nd) {
      throw std::invalid_argument("multi-channel inverse: G at bin " + std::to_string(k) + " is " +
                                  std::to_string(gk.rows()) + " x " + std::to_string(gk.cols()) +
                                  ", expected " + std::to_string(nr) + " x " + std::to_string(nd));
    }
    if (!gk.allFinite()) {
      throw std::invalid_argument(
          "multi-channel inverse: the frequency response is not finite at bin " +
          std::to_string(k));
    }
    inv.g_.row(k) = gk.reshaped().transpose();
  }

  const Eigen::VectorXd f = inv.grid_.FrequenciesHz(sample_rate_hz);
  inv.band_ = CosineBandMask(f, options.band_low_hz, options.band_high_hz, options.transition_hz);
  if (weight) {
    const Eigen::VectorXd w = weight(inv.grid_.omega);
    if (w.size() != bins || !w.allFinite()) {
      throw std::invalid_argument(
          "multi-channel inverse: the validity weight has the wrong size or is not finite");
    }
    inv.band_ = inv.band_.cwiseProduct(w.cwiseMax(0.0).cwiseMin(1.0));
  }
  inv.q_ = CosineBandMask(f, 0.0, QHighHz(options), options.q_transition_hz);
  inv.l_ = Eigen::MatrixXcd::Zero(bins, nd * nr);

  if (mode == CouplingMode::kDiagonal) {
    inv.lambda_.resize(nd);
    for (Eigen::Index i = 0; i < nd; ++i) {
      const auto gii = inv.g_.col(i + nr * i);
      double g2_max = 0.0;
      for (Eigen::Index k = 0; k < bins; ++k) {
        if (inv.band_[k] > 0) g2_max = std::max(g2_max, std::norm(gii[k]));
      }
      if (!(g2_max > 0)) {
        throw std::invalid_argument("multi-channel inverse: G's diagonal entry of channel " +
                                    std::to_string(i) + " vanishes over the whole band");
      }
      inv.lambda_[i] = options.regularisation * g2_max;
      for (Eigen::Index k = 0; k < bins; ++k) {
        inv.l_(k, i + nd * i) =
            inv.band_[k] * std::conj(gii[k]) / (std::norm(gii[k]) + inv.lambda_[i]);
      }
    }
    return inv;
  }

  double s2_max = 0.0;
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (inv.band_[k] > 0) {
      const double s = LargestSingularValue(inv.ModelAt(k));
      s2_max = std::max(s2_max, s * s);
    }
  }
  if (!(s2_max > 0)) {
    throw std::invalid_argument(
        "multi-channel inverse: the model response vanishes over the whole band");
  }
  const double lambda = options.regularisation * s2_max;
  inv.lambda_ = Eigen::VectorXd::Constant(nd, lambda);
  const Eigen::MatrixXcd identity = Eigen::MatrixXcd::Identity(nd, nd);
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (inv.band_[k] == 0) continue;  // L = 0 there (B W = 0)
    const Eigen::MatrixXcd gk = inv.ModelAt(k);
    const Eigen::MatrixXcd normal = gk.adjoint() * gk + lambda * identity;
    const Eigen::MatrixXcd lk = inv.band_[k] * normal.llt().solve(gk.adjoint());
    inv.l_.row(k) = lk.reshaped().transpose();
  }
  return inv;
}

MultiChannelInverse MultiChannelInverse::WithModelResponse(
    const std::vector<Eigen::MatrixXcd>& g_on_grid) const {
  const Eigen::Index bins = grid_.bins();
  if (static_cast<Eigen::Index>(g_on_grid.size()) != bins) {
    throw std::invalid_argument("multi-channel inverse: a replacement response needs " +
                                std::to_string(bins) + " matrices");
  }
  MultiChannelInverse inv = *this;
  const Eigen::MatrixXcd identity = Eigen::MatrixXcd::Identity(nd_, nd_);
  for (Eigen::Index k = 0; k < bins; ++k) {
    const Eigen::MatrixXcd& gk = g_on_grid[static_cast<std::size_t>(k)];
    if (gk.rows() != nr_ || gk.cols() != nd_ || !gk.allFinite()) {
      throw std::invalid_argument("multi-channel inverse: the replacement response at bin " +
                                  std::to_string(k) + " is not a finite " + std::to_string(nr_) +
                                  " x " + std::to_string(nd_) + " matrix");
    }
    inv.g_.row(k) = gk.reshaped().transpose();
    if (band_[k] == 0) continue;  // L = 0 there
    if (mode_ == CouplingMode::kDiagonal) {
      for (Eigen::Index i = 0; i < nd_; ++i) {
        inv.l_(k, i + nd_ * i) =
            band_[k] * std::conj(gk(i, i)) / (std::norm(gk(i, i)) + lambda_[i]);
      }
    } else {
      const Eigen::MatrixXcd normal = gk.adjoint() * gk + lambda_[0] * identity;
      const Eigen::MatrixXcd lk = band_[k] * normal.llt().solve(gk.adjoint());
      inv.l_.row(k) = lk.reshaped().transpose();
    }
  }
  return inv;
}

MultiChannelInverse MultiChannelInverse::WithModelDistance(const Eigen::MatrixXd& distance) const {
  if (distance.size() != 0 &&
      (distance.rows() != grid_.bins() || distance.cols() != nr_ || !distance.allFinite())) {
    throw std::invalid_argument("multi-channel inverse: a model distance must be a finite " +
                                std::to_string(grid_.bins()) + " x " + std::to_string(nr_) +
                                " matrix (bins x controlled channels)");
  }
  MultiChannelInverse inv = *this;
  inv.model_distance_ = distance;
  return inv;
}

Eigen::MatrixXcd MultiChannelInverse::ModelAt(Eigen::Index bin) const {
  return g_.row(bin).transpose().reshaped(nr_, nd_);
}

Eigen::MatrixXcd MultiChannelInverse::InverseAt(Eigen::Index bin) const {
  return l_.row(bin).transpose().reshaped(nd_, nr_);
}

std::vector<Eigen::MatrixXcd> MultiChannelInverse::ModelResponse() const {
  std::vector<Eigen::MatrixXcd> out;
  out.reserve(static_cast<std::size_t>(grid_.bins()));
  for (Eigen::Index k = 0; k < grid_.bins(); ++k) out.push_back(ModelAt(k));
  return out;
}

double MultiChannelInverse::StopFrequencyHz() const {
  return QHighHz(options_) + options_.q_transition_hz;
}

namespace {

// y_out = sum_in H_{out,in} .* FFT(x_in), per output column; h.col(o + outs * i) = H_oi.
Eigen::MatrixXcd ApplyOnGrid(const Eigen::MatrixXcd& h, Eigen::Index outs,
                             const Eigen::MatrixXcd& spectra) {
  Eigen::MatrixXcd out = Eigen::MatrixXcd::Zero(h.rows(), outs);
  for (Eigen::Index o = 0; o < outs; ++o) {
    for (Eigen::Index i = 0; i < spectra.cols(); ++i) {
      out.col(o) += h.col(o + outs * i).cwiseProduct(spectra.col(i));
    }
  }
  return out;
}

Eigen::MatrixXcd Spectra(const Eigen::Ref<const Eigen::MatrixXd>& x, Eigen::Index fft_length) {
  Eigen::MatrixXcd s(fft_length / 2 + 1, x.cols());
  for (Eigen::Index c = 0; c < x.cols(); ++c) s.col(c) = RealFft(x.col(c), fft_length);
  return s;
}

Eigen::MatrixXd Signals(const Eigen::MatrixXcd& spectra, Eigen::Index fft_length, Eigen::Index n) {
  Eigen::MatrixXd x(n, spectra.cols());
  for (Eigen::Index c = 0; c < spectra.cols(); ++c) {
    x.col(c) = InverseRealFft(spectra.col(c), fft_length, n);
  }
  return x;
}

void RequireShape(const Eigen::Ref<const Eigen::MatrixXd>& x, Eigen::Index rows, Eigen::Index cols,
                  const char* what) {
  if (x.rows() != rows || x.cols() != cols) {
    throw std::invalid_argument(std::string("multi-channel inverse: ") + what + " is " +
                                std::to_string(x.rows()) + " x " + std::to_string(x.cols()) +
                                ", expected " + std::to_string(rows) + " x " +
                                std::to_string(cols));
  }
}

}  // namespace

Eigen::MatrixXd MultiChannelInverse::ApplyInverse(
    const Eigen::Ref<const Eigen::MatrixXd>& e) const {
  RequireShape(e, grid_.record_length, nr_, "the error");
  return Signals(ApplyOnGrid(l_, nd_, Spectra(e, grid_.fft_length)), grid_.fft_length,
                 grid_.record_length);
}

Eigen::MatrixXd MultiChannelInverse::ApplyModel(const Eigen::Ref<const Eigen::MatrixXd>& u) const {
  RequireShape(u, grid_.record_length, nd_, "the drive");
  return Signals(ApplyOnGrid(g_, nr_, Spectra(u, grid_.fft_length)), grid_.fft_length,
                 grid_.record_length);
}

Eigen::MatrixXd MultiChannelInverse::Update(const Eigen::Ref<const Eigen::MatrixXd>& u,
                                            const Eigen::Ref<const Eigen::MatrixXd>& e,
                                            double gamma) const {
  RequireShape(u, grid_.record_length, nd_, "the drive");
  RequireShape(e, grid_.record_length, nr_, "the error");
  const Eigen::MatrixXcd correction = ApplyOnGrid(l_, nd_, Spectra(e, grid_.fft_length));
  Eigen::MatrixXcd next = Spectra(u, grid_.fft_length);
  const Eigen::VectorXcd q = q_.cast<Complex>();
  for (Eigen::Index c = 0; c < nd_; ++c) {
    next.col(c) = q.cwiseProduct(next.col(c) + gamma * correction.col(c));
  }
  return Signals(next, grid_.fft_length, grid_.record_length);
}

Eigen::MatrixXd MultiChannelInverse::Update(const Eigen::Ref<const Eigen::MatrixXd>& u,
                                            const Eigen::Ref<const Eigen::MatrixXd>& e,
                                            const Eigen::VectorXd& gamma) const {
  RequireShape(u, grid_.record_length, nd_, "the drive");
  RequireShape(e, grid_.record_length, nr_, "the error");
  if (gamma.size() != grid_.bins() || !gamma.allFinite()) {
    throw std::invalid_argument("update: the gain must have one finite value per grid bin (" +
                                std::to_string(grid_.bins()) + ")");
  }
  const Eigen::MatrixXcd correction = ApplyOnGrid(l_, nd_, Spectra(e, grid_.fft_length));
  Eigen::MatrixXcd next = Spectra(u, grid_.fft_length);
  const Eigen::VectorXcd q = q_.cast<Complex>();
  const Eigen::VectorXcd g = gamma.cast<Complex>();
  for (Eigen::Index c = 0; c < nd_; ++c) {
    next.col(c) = q.cwiseProduct(next.col(c) + g.cwiseProduct(correction.col(c)));
  }
  return Signals(next, grid_.fft_length, grid_.record_length);
}

MatrixConvergenceReport MultiChannelInverse::CheckConvergence(
    const std::vector<Eigen::MatrixXcd>& g_check, double gamma,
    const Eigen::VectorXd& trusted) const {
  if (static_cast<Eigen::Index>(g_check.size()) != grid_.bins()) {
    throw std::invalid_argument("convergence check: G must have one matrix per grid bin");
  }
  if (trusted.size() != 0 && trusted.size() != grid_.bins()) {
    throw std::invalid_argument("convergence check: trusted mask must have one value per bin");
  }
  MatrixConvergenceReport report;
  report.drive_space = nd_ <= nr_;
  const Eigen::VectorXd f = grid_.FrequenciesHz(sample_rate_hz_);
  const Eigen::Index dim = report.drive_space ? nd_ : nr_;
  const Eigen::MatrixXcd identity = Eigen::MatrixXcd::Identity(dim, dim);
  for (Eigen::Index k = 0; k < grid_.bins(); ++k) {
    if (band_[k] < 0.5) continue;
    if (trusted.size() != 0 && trusted[k] < 0.5) continue;
    const Eigen::MatrixXcd& gk = g_check[static_cast<std::size_t>(k)];
    if (gk.rows() != nr_ || gk.cols() != nd_) {
      throw std::invalid_argument("convergence check: G at bin " + std::to_string(k) + " is " +
                                  std::to_string(gk.rows()) + " x " + std::to_string(gk.cols()) +
                                  ", expected " + std::to_string(nr_) + " x " +
                                  std::to_string(nd_));
    }
    const Eigen::MatrixXcd lk = InverseAt(k);
    const Eigen::MatrixXcd m = report.drive_space ? Eigen::MatrixXcd(identity - gamma * lk * gk)
                                                  : Eigen::MatrixXcd(identity - gamma * gk * lk);
    const double factor = q_[k] * LargestSingularValue(m);
    ++report.checked_bins;
    if (factor > report.max_factor) {
      report.max_factor = factor;
      report.worst_frequency_hz = f[k];
    }
  }
  report.ok = report.checked_bins > 0 && report.max_factor < 1.0;
  std::ostringstream out;
  const char* form =
      report.drive_space ? "sigma_max(Q(I - gamma L G))" : "sigma_max(Q(I - gamma G L))";
  if (report.checked_bins == 0) {
    out << "convergence check: no trusted bins in the band";
  } else {
    out << "convergence check: max " << form << " = " << report.max_factor << " at "
        << report.worst_frequency_hz << " Hz over " << report.checked_bins << " bins"
        << (report.ok ? " (< 1: contraction)" : " (>= 1: the iteration may not converge there)");
  }
  report.message = out.str();
  return report;
}

}  // namespace rigloop::correction
