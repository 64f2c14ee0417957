#include "correction/frame_learning.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <stdexcept>
#include <string>

#include "correction/spectral.hpp"

namespace rigloop::correction {
namespace {

// Linear interpolation of values on the inverse's grid (bin k at k fs / M) at the frames' bins.
template <typename Vector>
Vector OnFrames(const FrequencyDomainInverse& inverse, const FrameGrid& frames, const Vector& v) {
  const double ratio =
      static_cast<double>(inverse.grid().fft_length) / static_cast<double>(frames.fft_length);
  const Eigen::Index last = v.size() - 1;
  Vector out(frames.bins());
  for (Eigen::Index k = 0; k < frames.bins(); ++k) {
    const double x = static_cast<double>(k) * ratio;
    const auto i = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(x)), last);
    if (i >= last) {
      out[k] = v[last];
      continue;
    }
    const double t = x - static_cast<double>(i);
    out[k] = (1.0 - t) * v[i] + t * v[i + 1];
  }
  return out;
}

Eigen::VectorXd FrameFrequenciesHz(const FrameGrid& frames, double sample_rate_hz) {
  return Eigen::VectorXd::LinSpaced(frames.bins(), 0.0,
                                    0.5 * static_cast<double>(frames.fft_length)) *
         (sample_rate_hz / static_cast<double>(frames.fft_length));
}

}  // namespace

FrameGrid FrameGrid::ForRecord(Eigen::Index record_length, double sample_rate_hz, double frame_s) {
  if (record_length < 2) throw std::invalid_argument("frames: the record needs >= 2 samples");
  if (!std::isfinite(frame_s) || !(frame_s * sample_rate_hz >= 4)) {
    throw std::invalid_argument("frames: learning.frame_s " + std::to_string(frame_s) +
                                " s holds fewer than 4 samples");
  }
  FrameGrid grid;
  grid.record_length = record_length;
  grid.hop = std::max<Eigen::Index>(2, std::llround(0.5 * frame_s * sample_rate_hz));
  grid.fft_length = FastFftLength(4 * grid.hop);
  return grid;
}

Eigen::Index FrameGrid::frames() const {
  return (record_length - 1 + hop - 1) / hop + 1;  // J = ceil((N - 1) / H), frames 0 .. J
}

Eigen::Index FrameGrid::Begin(Eigen::Index j) const {
  return std::max<Eigen::Index>(0, (j - 1) * hop);
}

Eigen::Index FrameGrid::Length(Eigen::Index j) const {
  return std::min(record_length, (j + 1) * hop) - Begin(j);
}

Eigen::VectorXd FrameGrid::Window(Eigen::Index j) const {
  const Eigen::Index begin = Begin(j);
  Eigen::VectorXd w(Length(j));
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    // n - c_j + H with c_j = j H
    const double s = static_cast<double>(begin + i - (j - 1) * hop);
    const double x = std::sin(std::numbers::pi * s / static_cast<double>(2 * hop));
    w[i] = x * x;
  }
  return w;
}

Eigen::VectorXcd ModelOnFrames(const FrequencyDomainInverse& inverse, const FrameGrid& frames) {
  return OnFrames(inverse, frames, inverse.model_response());
}

Eigen::VectorXd BandOnFrames(const FrequencyDomainInverse& inverse, const FrameGrid& frames) {
  return OnFrames(inverse, frames, inverse.active_band());
}

void AddFramePair(const FrequencyDomainInverse& inverse, const FrameGrid& frames,
                  const LearningOptions& options, const Eigen::Ref<const Eigen::VectorXd>& du,
                  const Eigen::Ref<const Eigen::VectorXd>& dy, std::vector<SecantSums>* sums) {
  if (du.size() != frames.record_length || dy.size() != frames.record_length) {
    throw std::invalid_argument("learning: a drive/response change must have " +
                                std::to_string(frames.record_length) + " samples");
  }
  if (!du.allFinite() || !dy.allFinite())
    throw std::invalid_argument("learning: change not finite");
  const Eigen::Index count = frames.frames();
  if (sums->empty()) sums->resize(static_cast<std::size_t>(count));
  if (static_cast<Eigen::Index>(sums->size()) != count) {
    throw std::invalid_argument("learning: the frame sums were made on other frames");
  }
  const Eigen::VectorXd f = FrameFrequenciesHz(frames, inverse.sample_rate_hz());
  for (Eigen::Index j = 0; j < count; ++j) {
    const Eigen::VectorXd w = frames.Window(j);
    const Eigen::Index b = frames.Begin(j);
    const Eigen::VectorXd u = w.cwiseProduct(du.segment(b, w.size()));
    const Eigen::VectorXd y = w.cwiseProduct(dy.segment(b, w.size()));
    AccumulateSecantPair(RealFft(u, frames.fft_length), RealFft(y, frames.fft_length), f,
                         inverse.StopFrequencyHz(), options.forgetting,
                         &(*sums)[static_cast<std::size_t>(j)]);
  }
}

FrameInverse FrameInverse::Learn(const FrequencyDomainInverse& inverse, const FrameGrid& frames,
                                 const LearningOptions& options,
                                 const std::vector<SecantSums>& sums) {
  return Learn(inverse, inverse.model_response(), frames, options, sums);
}

FrameInverse FrameInverse::Learn(const FrequencyDomainInverse& inverse,
                                 const Eigen::VectorXcd& prior, const FrameGrid& frames,
                                 const LearningOptions& options,
                                 const std::vector<SecantSums>& sums) {
  if (prior.size() != inverse.grid().bins() || !prior.allFinite()) {
    throw std::invalid_argument("learning: the frames' prior needs one finite value per bin");
  }
  if (static_cast<Eigen::Index>(sums.size()) != frames.frames()) {
    throw std::invalid_argument("learning: " + std::to_string(sums.size()) + " frame sums for " +
                                std::to_string(frames.frames()) + " frames");
  }
  if (frames.record_length != inverse.grid().record_length) {
    throw std::invalid_argument("learning: the frames were made for another record length");
  }
  FrameInverse out;
  out.frames_ = frames;
  out.q_ = inverse.robustness_filter();
  out.record_fft_ = inverse.grid().fft_length;
  const Eigen::VectorXcd model = OnFrames(inverse, frames, prior);
  const Eigen::VectorXd band = BandOnFrames(inverse, frames);
  const double lambda = inverse.lambda();
  const Eigen::Index bins = frames.bins();
  const Eigen::Index h = options.frame_smoothing_bins;
  const double prior_var = options.prior_std * options.prior_std;
  for (const SecantSums& s : sums) {
    if (s.empty() || s.cross.size() != bins || s.power.size() != bins) {
      throw std::invalid_argument("learning: a frame has no pair on the frames' bins");
    }
    // The windows' sums, then the estimate with the prior weight p_j + floor * max S_uu,j.
    Eigen::VectorXcd cross;
    Eigen::VectorXd power;
    PoolSecantSums(s, options.frame_smoothing_bins, &cross, &power);
    const double floor = options.frame_floor * power.maxCoeff();
    const double window_noise = static_cast<double>(2 * h + 1) * s.noise;
    Eigen::VectorXcd g(bins);
    for (Eigen::Index k = 0; k < bins; ++k) {
      const double m2 = std::norm(model[k]);
      if (!(m2 > 0)) {
        g[k] = model[k];
        continue;
      }
      const double p = window_noise / (prior_var * m2) + floor;
      g[k] = (cross[k] + p * model[k]) / (power[k] + p);
    }
    Eigen::VectorXcd l(g.size());
    for (Eigen::Index k = 0; k < g.size(); ++k) {
      l[k] = band[k] * std::conj(g[k]) / (std::norm(g[k]) + lambda);
    }
    out.g_.push_back(std::move(g));
    out.l_.push_back(std::move(l));
  }
  return out;
}

Eigen::VectorXd FrameInverse::Update(const Eigen::Ref<const Eigen::VectorXd>& u,
                                     const Eigen::Ref<const Eigen::VectorXd>& e,
                                     double gamma) const {
  const Eigen::Index n = frames_.record_length;
  if (u.size() != n || e.size() != n) {
    throw std::invalid_argument("update: drive and error must have " + std::to_string(n) +
                                " samples");
  }
  // sum_j L_j (w_j e): each frame filtered circularly on M_f samples; the samples past the
  // frame's end and (wrapped to the end of the buffer) before its start are its tails.
  Eigen::VectorXd step = Eigen::VectorXd::Zero(n);
  const Eigen::Index m = frames_.fft_length;
  for (Eigen::Index j = 0; j < frames_.frames(); ++j) {
    const Eigen::VectorXd w = frames_.Window(j);
    const Eigen::Index b = frames_.Begin(j);
    const Eigen::Index len = w.size();
    const Eigen::VectorXd x = w.cwiseProduct(e.segment(b, len));
    const Eigen::VectorXd y =
        InverseRealFft(l_[static_cast<std::size_t>(j)].cwiseProduct(RealFft(x, m)), m, m);
    const Eigen::Index ahead = (m - len) / 2;  // causal tail kept after the frame
    for (Eigen::Index i = 0; i < m; ++i) {
      const Eigen::Index at = i < len + ahead ? b + i : b + i - m;
      if (at >= 0 && at < n) step[at] += y[i];
    }
  }
  const Eigen::VectorXd next = u + gamma * step;
  return FilterOnGrid(next, q_.cast<std::complex<double>>(), record_fft_);
}

}  // namespace rigloop::correction
