// Fake plants for the correction tests: a discrete transfer function
//   A(q) y(t) = B(q) u(t - nk),  y_measured = y + sigma n(t),  n ~ N(0, 1) seeded per stream,
// with its exact frequency response. It checks every drive against the rig limits and records
// the worst violation, so a test can assert that no drive beyond the limits was ever played.
#pragma once

#include <complex>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/drive_check.hpp"
#include "core/rig_limits.hpp"
#include "correction/inverse.hpp"

namespace rigloop::correction::testing {

class FakeTfPlant {
 public:
  FakeTfPlant(std::vector<double> b, std::vector<double> a, int nk, double sample_rate_hz,
              double noise_sigma_m, core::RigLimits limits = {})
      : b_(std::move(b)), a_(std::move(a)), nk_(nk), fs_(sample_rate_hz), sigma_(noise_sigma_m),
        limits_(limits) {}

  // y = B/A u(t - nk) (+ noise from `stream`), from rest.
  Eigen::VectorXd Play(const Eigen::VectorXd& u, std::uint64_t stream) {
    ++plays_;
    const core::DriveVerdict verdict = core::CheckDrive(u, fs_, fs_, limits_);
    if (!verdict.accepted) violations_.push_back(verdict.message);
    Eigen::VectorXd y = Simulate(u);
    if (sigma_ > 0) {
      std::mt19937_64 rng(0x5eedULL ^ (stream * 0x9E3779B97F4A7C15ULL));
      std::normal_distribution<double> normal(0.0, sigma_);
      for (Eigen::Index i = 0; i < y.size(); ++i) y[i] += normal(rng);
    }
    return y;
  }

  Eigen::VectorXd Simulate(const Eigen::VectorXd& u) const {
    const Eigen::Index n = u.size();
    Eigen::VectorXd y = Eigen::VectorXd::Zero(n);
    for (Eigen::Index t = 0; t < n; ++t) {
      double acc = 0.0;
      for (std::size_t k = 0; k < b_.size(); ++k) {
        const Eigen::Index i = t - nk_ - static_cast<Eigen::Index>(k);
        if (i >= 0) acc += b_[k] * u[i];
      }
      for (std::size_t k = 1; k < a_.size(); ++k) {
        const Eigen::Index i = t - static_cast<Eigen::Index>(k);
        if (i >= 0) acc -= a_[k] * y[i];
      }
      y[t] = acc / a_[0];
    }
    return y;
  }

  // G(e^{j omega}) = e^{-j omega nk} B(e^{j omega}) / A(e^{j omega}), scaled by `gain`.
  Eigen::VectorXcd Response(const Eigen::VectorXd& omega, double gain = 1.0) const {
    Eigen::VectorXcd g(omega.size());
    for (Eigen::Index i = 0; i < omega.size(); ++i) {
      const std::complex<double> z1 = std::polar(1.0, -omega[i]);
      std::complex<double> num = 0.0, den = 0.0, zk = 1.0;
      for (double bk : b_) {
        num += bk * zk;
        zk *= z1;
      }
      zk = 1.0;
      for (double ak : a_) {
        den += ak * zk;
        zk *= z1;
      }
      g[i] = gain * std::pow(z1, nk_) * num / den;
    }
    return g;
  }

  double sample_rate_hz() const { return fs_; }
  const core::RigLimits& limits() const { return limits_; }
  int plays() const { return plays_; }
  const std::vector<std::string>& violations() const { return violations_; }

 private:
  std::vector<double> b_, a_;
  int nk_;
  double fs_;
  double sigma_;
  core::RigLimits limits_;
  int plays_ = 0;
  std::vector<std::string> violations_;
};

// A closed-position-loop-like plant at fs: a resonant pair at f_n Hz, damping zeta, unit DC gain,
// one sample of delay. With nmp_zero > 1, B gets a zero at z = nmp_zero (non-minimum phase).
inline FakeTfPlant MakeLoopPlant(double fs, double f_n, double zeta, double noise_sigma_m,
                                 double nmp_zero = 0.0) {
  const double pi = 3.14159265358979323846;
  const double wn = 2.0 * pi * f_n / fs;
  const double r = std::exp(-zeta * wn);
  const double theta = wn * std::sqrt(1.0 - zeta * zeta);
  std::vector<double> a = {1.0, -2.0 * r * std::cos(theta), r * r};
  const double a1 = a[0] + a[1] + a[2];
  std::vector<double> b;
  if (nmp_zero > 1.0) {
    // (1 - nmp_zero q^-1) scaled so that B(1) = A(1) (unit DC gain).
    const double c = a1 / (1.0 - nmp_zero);
    b = {c, -c * nmp_zero};
  } else {
    b = {0.5 * a1, 0.5 * a1};
  }
  return FakeTfPlant(b, a, 1, fs, noise_sigma_m);
}

// The inverse the session tests correct with: `gain` times model_of's response, band 0-40 Hz
// with a 20 Hz roll-off, records of n samples at sample_rate_hz.
inline std::shared_ptr<const FrequencyDomainInverse> InverseOf(const FakeTfPlant& model_of, double gain,
                                                               Eigen::Index n, double sample_rate_hz) {
  InverseOptions o;
  o.band_high_hz = 40.0;
  o.transition_hz = 20.0;
  return std::make_shared<const FrequencyDomainInverse>(FrequencyDomainInverse::Build(
      [&](const Eigen::VectorXd& w) { return model_of.Response(w, gain); }, n, sample_rate_hz, o));
}

}  // namespace rigloop::correction::testing
