#include "correction/frf_matrix.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

#include "correction/spectral.hpp"

namespace rigloop::correction {
namespace {

// Linear interpolation position in a table on the uniform grid 0 .. (bins-1) df, clamped.
struct Position {
  Eigen::Index k = 0;
  double t = 0.0;
};
Position Locate(double f, double df, Eigen::Index bins) {
  const Eigen::Index last = bins - 1;
  const double x = std::clamp(f / df, 0.0, static_cast<double>(last));
  Position p;
  p.k = std::min<Eigen::Index>(static_cast<Eigen::Index>(x), last);
  p.t = x - static_cast<double>(p.k);
  if (p.k == last) p.t = 0.0;
  return p;
}

}  // namespace

FrfMatrixEstimate EstimateFrfMatrixH1(const Eigen::Ref<const Eigen::MatrixXd>& u,
                                      const Eigen::Ref<const Eigen::MatrixXd>& y,
                                      double sample_rate_hz,
                                      const std::vector<std::string>& drive_names,
                                      const std::vector<std::string>& response_names,
                                      const WelchOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument("Welch options: " + error);
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    throw std::invalid_argument("FRF matrix: sample rate must be finite and > 0");
  }
  RequireChannelColumns(u, drive_names, "FRF matrix: the drive");
  RequireChannelColumns(y, response_names, "FRF matrix: the response");
  if (u.rows() != y.rows()) {
    throw std::invalid_argument("FRF matrix: the drive (" + std::to_string(u.rows()) +
                                " samples) and the response (" + std::to_string(y.rows()) +
                                ") differ in length");
  }
  RequireFiniteChannels(u, drive_names, "FRF matrix: the drive");
  RequireFiniteChannels(y, response_names, "FRF matrix: the response");
  const Eigen::Index m = options.segment_length;
  if (u.rows() < m) {
    throw std::invalid_argument("FRF matrix: " + std::to_string(u.rows()) +
                                " samples are fewer than one segment of " + std::to_string(m));
  }
  const Eigen::Index nd = u.cols();
  const Eigen::Index nr = y.cols();
  const Eigen::Index hop = options.Hop();
  const Eigen::VectorXd window = options.Window();
  const Eigen::Index bins = m / 2 + 1;

  // Spectra of every segment, bins x channels, accumulated into the spectral matrices per bin.
  std::vector<Eigen::MatrixXcd> suu(static_cast<std::size_t>(bins), Eigen::MatrixXcd::Zero(nd, nd));
  std::vector<Eigen::MatrixXcd> syu(static_cast<std::size_t>(bins), Eigen::MatrixXcd::Zero(nr, nd));
  Eigen::MatrixXd syy = Eigen::MatrixXd::Zero(bins, nr);
  Eigen::MatrixXcd uf(bins, nd);
  Eigen::MatrixXcd yf(bins, nr);
  Eigen::Index count = 0;
  for (Eigen::Index start = 0; start + m <= u.rows(); start += hop) {
    for (Eigen::Index c = 0; c < nd; ++c) {
      uf.col(c) = RealFft(u.col(c).segment(start, m).cwiseProduct(window), m);
    }
    for (Eigen::Index c = 0; c < nr; ++c) {
      yf.col(c) = RealFft(y.col(c).segment(start, m).cwiseProduct(window), m);
    }
    for (Eigen::Index k = 0; k < bins; ++k) {
      const auto uk = uf.row(k);
      const auto yk = yf.row(k);
      suu[static_cast<std::size_t>(k)] += uk.transpose() * uk.conjugate();
      syu[static_cast<std::size_t>(k)] += yk.transpose() * uk.conjugate();
    }
    syy += yf.cwiseAbs2();
    ++count;
  }

  FrfMatrixEstimate frf;
  frf.sample_rate_hz = sample_rate_hz;
  frf.segments = count;
  frf.frequency_hz = Eigen::VectorXd::LinSpaced(bins, 0.0, 0.5 * sample_rate_hz);
  frf.response.assign(static_cast<std::size_t>(bins), Eigen::MatrixXcd::Zero(nr, nd));
  frf.multiple_coherence = Eigen::MatrixXd::Zero(bins, nr);
  frf.excited = Eigen::VectorXd::Zero(bins);
  Eigen::VectorXd lowest(bins);
  double highest = 0.0;
  for (Eigen::Index k = 0; k < bins; ++k) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXcd> eig(suu[static_cast<std::size_t>(k)],
                                                              Eigen::EigenvaluesOnly);
    lowest[k] = eig.eigenvalues().minCoeff();
    highest = std::max(highest, eig.eigenvalues().maxCoeff());
  }
  if (!(highest > 0)) throw std::invalid_argument("FRF matrix: the drive has no power");
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (!(lowest[k] >= kExcitationFloor * highest)) continue;
    const auto i = static_cast<std::size_t>(k);
    const Eigen::MatrixXcd g =
        suu[i].transpose().partialPivLu().solve(syu[i].transpose()).transpose();
    frf.response[i] = g;  // S_yu S_uu^-1 (S_uu is Hermitian: solve S_uu^T G^T = S_yu^T)
    frf.excited[k] = 1.0;
    const Eigen::MatrixXcd explained = g * syu[i].adjoint();  // S_yu S_uu^-1 S_uy
    for (Eigen::Index r = 0; r < nr; ++r) {
      const double total = syy(k, r);
      frf.multiple_coherence(k, r) =
          total > 1e-300 ? std::clamp(explained(r, r).real() / total, 0.0, 1.0) : 0.0;
    }
  }
  return frf;
}

MatrixResponseFn TabulatedMatrixResponse(const FrfMatrixEstimate& frf) {
  if (frf.response.size() < 2)
    throw std::invalid_argument("FRF matrix table has fewer than 2 bins");
  const double df = frf.frequency_hz[1] - frf.frequency_hz[0];
  const double fs = frf.sample_rate_hz;
  std::vector<Eigen::MatrixXcd> table = frf.response;
  return [table, df, fs](const Eigen::VectorXd& omega) {
    std::vector<Eigen::MatrixXcd> out;
    out.reserve(static_cast<std::size_t>(omega.size()));
    const auto bins = static_cast<Eigen::Index>(table.size());
    for (Eigen::Index i = 0; i < omega.size(); ++i) {
      const Position p = Locate(omega[i] * fs / (2.0 * std::numbers::pi), df, bins);
      const auto k = static_cast<std::size_t>(p.k);
      out.push_back(p.t > 0 ? Eigen::MatrixXcd(table[k] * (1.0 - p.t) + table[k + 1] * p.t)
                            : table[k]);
    }
    return out;
  };
}

WeightFn MultipleCoherenceWeight(const FrfMatrixEstimate& frf, double threshold) {
  if (!(threshold > 0 && threshold < 1)) {
    throw std::invalid_argument("coherence threshold must lie in (0, 1)");
  }
  const Eigen::Index bins = frf.frequency_hz.size();
  if (bins < 2) throw std::invalid_argument("FRF matrix table has fewer than 2 bins");
  Eigen::VectorXd good(bins);
  for (Eigen::Index k = 0; k < bins; ++k) {
    good[k] =
        frf.excited[k] > 0.5 && frf.multiple_coherence.row(k).minCoeff() >= threshold ? 1.0 : 0.0;
  }
  const double df = frf.frequency_hz[1] - frf.frequency_hz[0];
  const double fs = frf.sample_rate_hz;
  return [good, df, fs](const Eigen::VectorXd& omega) {
    Eigen::VectorXd w(omega.size());
    for (Eigen::Index i = 0; i < omega.size(); ++i) {
      const Position p = Locate(omega[i] * fs / (2.0 * std::numbers::pi), df, good.size());
      w[i] = p.t > 0 ? good[p.k] * (1.0 - p.t) + good[p.k + 1] * p.t : good[p.k];
    }
    return w;
  };
}

MatrixResponseFn BlendedMatrixResponse(MatrixResponseFn measured, WeightFn trusted,
                                       MatrixResponseFn model) {
  return [measured = std::move(measured), trusted = std::move(trusted),
          model = std::move(model)](const Eigen::VectorXd& omega) {
    std::vector<Eigen::MatrixXcd> out = measured(omega);
    const std::vector<Eigen::MatrixXcd> fallback = model(omega);
    const Eigen::VectorXd w = trusted(omega);
    if (out.size() != fallback.size() || w.size() != omega.size() ||
        static_cast<Eigen::Index>(out.size()) != omega.size()) {
      throw std::invalid_argument(
          "blended response: the measured table, its weight and the model "
          "give different numbers of frequencies");
    }
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (out[i].rows() != fallback[i].rows() || out[i].cols() != fallback[i].cols()) {
        throw std::invalid_argument(
            "blended response: the measured table is " + std::to_string(out[i].rows()) + " x " +
            std::to_string(out[i].cols()) + ", the model " + std::to_string(fallback[i].rows()) +
            " x " + std::to_string(fallback[i].cols()));
      }
      const double wi = w[static_cast<Eigen::Index>(i)];
      out[i] = wi * out[i] + (1.0 - wi) * fallback[i];
    }
    return out;
  };
}

Eigen::MatrixXd ModelDistanceFromH1(const FrfMatrixEstimate& h1,
                                    const std::vector<Eigen::MatrixXcd>& model,
                                    const Eigen::VectorXd& omega, double threshold) {
  if (static_cast<Eigen::Index>(model.size()) != omega.size()) {
    throw std::invalid_argument("model distance: " + std::to_string(model.size()) +
                                " model matrices for " + std::to_string(omega.size()) +
                                " frequencies");
  }
  const Eigen::VectorXd trusted = MultipleCoherenceWeight(h1, threshold)(omega);
  const std::vector<Eigen::MatrixXcd> measured = TabulatedMatrixResponse(h1)(omega);
  const Eigen::Index nr = h1.responses();
  const Eigen::Index nd = h1.drives();
  const Eigen::Index bins = h1.frequency_hz.size();
  const double df = h1.frequency_hz[1] - h1.frequency_hz[0];
  const double segments = static_cast<double>(std::max<Eigen::Index>(1, h1.segments));
  Eigen::MatrixXd d = Eigen::MatrixXd::Constant(omega.size(), nr, -1.0);
  for (Eigen::Index i = 0; i < omega.size(); ++i) {
    const Eigen::MatrixXcd& g = model[static_cast<std::size_t>(i)];
    if (g.rows() != nr || g.cols() != nd) {
      throw std::invalid_argument("model distance: the model at frequency " + std::to_string(i) +
                                  " is " + std::to_string(g.rows()) + " x " +
                                  std::to_string(g.cols()) + ", the H1 " + std::to_string(nr) +
                                  " x " + std::to_string(nd));
    }
    if (trusted[i] < 0.5) continue;
    const Position p = Locate(omega[i] * h1.sample_rate_hz / (2.0 * std::numbers::pi), df, bins);
    for (Eigen::Index r = 0; r < nr; ++r) {
      const double norm = g.row(r).norm();
      if (!(norm > 0)) continue;
      const double c2 = p.t > 0 ? h1.multiple_coherence(p.k, r) * (1.0 - p.t) +
                                      h1.multiple_coherence(p.k + 1, r) * p.t
                                : h1.multiple_coherence(p.k, r);
      const double random = c2 > 0 ? std::sqrt(std::max(0.0, 1.0 - c2) / (2.0 * segments * c2))
                                   : 0.0;
      d(i, r) = (g.row(r) - measured[static_cast<std::size_t>(i)].row(r)).norm() / norm + random;
    }
  }
  return d;
}

MatrixResponseFn StateSpaceMatrixResponse(const core::StateSpaceModel& model) {
  return [model](const Eigen::VectorXd& omega) { return model.FrequencyResponse(omega); };
}

}  // namespace rigloop::correction
