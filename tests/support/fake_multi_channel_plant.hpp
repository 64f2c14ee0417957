// A linear coupled fake rig for the multi-channel correction tests, with known discrete transfer
// functions: a modal state-space model (core::StateSpaceModel)
//   G(z) = sum over modes m of w_m H_m(z) phi_m phi_m^T,   n drives = n responses,
// H_m a second-order resonator (poles r e^{+-j theta} from f_m, zeta_m; one sample of delay; unit
// DC gain), phi_m the mode shape over the channels (the heave and pitch of a two-post rig, heave,
// pitch, roll and warp of a four-poster, or one channel's local wheel-hop mode). Plays a drive
// (N x n) from rest: every column checked with core::CheckDrive against its channel's limits (the
// worst violation recorded by channel name), y = G u + sigma n with seeded Gaussian noise per
// output and stream. Units: m (drives), the responses in the same unit (displacement-like).
#pragma once

#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "core/drive_check.hpp"
#include "core/state_space_model.hpp"
#include "correction/multi_channel_signals.hpp"

namespace rigloop::testing {

struct FakeMode {
  double frequency_hz = 10.0;
  double zeta = 0.3;
  double weight = 1.0;
  Eigen::VectorXd shape;  // n
};

class FakeMultiChannelPlant {
 public:
  FakeMultiChannelPlant(const std::vector<FakeMode>& modes, double sample_rate_hz,
                        double noise_sigma, core::RigLimits limits)
      : fs_(sample_rate_hz), sigma_(noise_sigma) {
    const Eigen::Index n = modes.front().shape.size();
    const auto m = static_cast<Eigen::Index>(modes.size());
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2 * m, 2 * m);
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(2 * m, n);
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(n, 2 * m);
    for (Eigen::Index i = 0; i < m; ++i) {
      const FakeMode& mode = modes[static_cast<std::size_t>(i)];
      const double wn = 2.0 * std::numbers::pi * mode.frequency_hz / fs_;
      const double r = std::exp(-mode.zeta * wn);
      const double theta = wn * std::sqrt(1.0 - mode.zeta * mode.zeta);
      Eigen::Matrix2d am;
      am << r * std::cos(theta), -r * std::sin(theta), r * std::sin(theta), r * std::cos(theta);
      // H(z) = [1 0] (zI - A_m)^-1 [1; 0] / H(1): unit DC gain.
      const double h1 = (Eigen::Matrix2d::Identity() - am).inverse()(0, 0);
      a.block(2 * i, 2 * i, 2, 2) = am;
      b.row(2 * i) = mode.weight * mode.shape.transpose();
      c.col(2 * i) = mode.shape / h1;
    }
    model_ = core::StateSpaceModel(a, b, c, Eigen::MatrixXd::Zero(n, n), {}, {}, 1.0 / fs_);
    for (Eigen::Index i = 0; i < n; ++i) {
      drives_.push_back({"drive" + std::to_string(i), limits});
      responses_.push_back("response" + std::to_string(i));
    }
  }

  Eigen::MatrixXd Simulate(const Eigen::MatrixXd& u) const { return model_.Simulate(u); }

  // y = G u + noise of `stream`, every column of u checked against its channel's limits first.
  Eigen::MatrixXd Play(const Eigen::MatrixXd& u, std::uint64_t stream) {
    ++plays_;
    for (Eigen::Index c = 0; c < u.cols(); ++c) {
      const core::DriveVerdict verdict =
          core::CheckDrive(u.col(c), fs_, fs_, drives_[static_cast<std::size_t>(c)].limits);
      if (!verdict.accepted)
        violations_.push_back(drives_[static_cast<std::size_t>(c)].name + ": " + verdict.message);
    }
    Eigen::MatrixXd y = Simulate(u);
    if (sigma_ > 0) {
      for (Eigen::Index c = 0; c < y.cols(); ++c) {
        std::mt19937_64 rng(0x5eedULL ^ (stream * 0x9E3779B97F4A7C15ULL) ^
                            (static_cast<std::uint64_t>(c) << 32));
        std::normal_distribution<double> normal(0.0, sigma_);
        for (Eigen::Index i = 0; i < y.rows(); ++i) y(i, c) += normal(rng);
      }
    }
    return y;
  }

  // G(e^{j omega}), each entry times factor(r, d) when a factor matrix is given (a wrong model).
  std::vector<Eigen::MatrixXcd> Response(const Eigen::VectorXd& omega,
                                         const Eigen::MatrixXd& factor = {}) const {
    std::vector<Eigen::MatrixXcd> g = model_.FrequencyResponse(omega);
    if (factor.size() != 0) {
      for (Eigen::MatrixXcd& gk : g) gk = gk.cwiseProduct(factor.cast<std::complex<double>>());
    }
    return g;
  }

  double sample_rate_hz() const { return fs_; }
  Eigen::Index channels() const { return model_.nu(); }
  const core::StateSpaceModel& model() const { return model_; }
  const std::vector<correction::DriveChannelLimits>& drives() const { return drives_; }
  const std::vector<std::string>& responses() const { return responses_; }
  int plays() const { return plays_; }
  const std::vector<std::string>& violations() const { return violations_; }

 private:
  double fs_;
  double sigma_;
  core::StateSpaceModel model_;
  std::vector<correction::DriveChannelLimits> drives_;
  std::vector<std::string> responses_;
  int plays_ = 0;
  std::vector<std::string> violations_;
};

// A two-post-like plant: heave (6 Hz) and pitch (11 Hz) body modes over both channels and a
// 25 / 27 Hz local mode per channel. The DC gain matrix is [[1, k], [k, 1]], k = coupling in
// [0, 0.8); near the lightly damped heave mode the off-diagonal terms grow to about the diagonal's.
inline FakeMultiChannelPlant MakeTwoPostPlant(double fs, double coupling, double noise_sigma,
                                              core::RigLimits limits = {}) {
  const double s = std::sqrt(0.5);
  Eigen::VectorXd heave(2), pitch(2), left(2), right(2);
  heave << s, s;
  pitch << s, -s;
  left << 1, 0;
  right << 0, 1;
  // DC: w_h phi_h phi_h' + w_p phi_p phi_p' + w_l I = [[(w_h + w_p)/2 + w_l, (w_h - w_p)/2], ...]:
  // w_h = 2 k + 0.2, w_p = 0.2, w_l = 0.8 - k gives [[1, k], [k, 1]].
  return FakeMultiChannelPlant({{6.0, 0.25, 2.0 * coupling + 0.2, heave},
                                {11.0, 0.3, 0.2, pitch},
                                {25.0, 0.4, 0.8 - coupling, left},
                                {27.0, 0.4, 0.8 - coupling, right}},
                               fs, noise_sigma, limits);
}

// A four-poster-like plant: heave 5 Hz, pitch 8 Hz, roll 10 Hz, warp 14 Hz over the four corners
// (orthonormal shapes) and a local mode per corner at 22-28 Hz; body weights 0.6, 0.3, 0.2, 0.1
// and local 0.6: DC gains 0.9 on the diagonal, 0.05-0.15 off it.
inline FakeMultiChannelPlant MakeFourPosterPlant(double fs, double noise_sigma,
                                                 core::RigLimits limits = {}) {
  Eigen::VectorXd heave(4), pitch(4), roll(4), warp(4);
  heave << 0.5, 0.5, 0.5, 0.5;
  pitch << 0.5, 0.5, -0.5, -0.5;
  roll << 0.5, -0.5, 0.5, -0.5;
  warp << 0.5, -0.5, -0.5, 0.5;
  std::vector<FakeMode> modes = {{5.0, 0.25, 0.6, heave},
                                 {8.0, 0.3, 0.3, pitch},
                                 {10.0, 0.3, 0.2, roll},
                                 {14.0, 0.35, 0.1, warp}};
  for (int i = 0; i < 4; ++i) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(4);
    e[i] = 1.0;
    modes.push_back({22.0 + 2.0 * i, 0.4, 0.6, e});
  }
  return FakeMultiChannelPlant(modes, fs, noise_sigma, limits);
}

}  // namespace rigloop::testing
