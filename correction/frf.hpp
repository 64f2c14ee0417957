// The nonparametric frequency response of the classic baseline (MTS RPC / Siemens TWR style):
// H1 by Welch's method with coherence, and its use as a tabulated G for FrequencyDomainInverse.
//   segments x_i = w . u[i S .. i S + M), y_i likewise (w the periodic Hann window, S the hop);
//   S_uu = mean |U_i|^2, S_yy = mean |Y_i|^2, S_yu = mean Y_i conj(U_i);
//   H1 = S_yu / S_uu, coherence gamma^2 = |S_yu|^2 / (S_uu S_yy)   (0 .. 1)
// at f_k = k fs / M, k = 0 .. M/2. H1 is unbiased by output noise; coherence < 1 marks noise,
// nonlinearity or a lack of excitation.
#pragma once

#include <string>

#include <Eigen/Core>

#include "correction/inverse.hpp"
#include "correction/spectral.hpp"

namespace rigloop::correction {

struct WelchOptions {
  Eigen::Index segment_length = 2048;  // M: a multiple of 4, >= 8
  double overlap = 0.5;                // fraction of a segment shared with the next, [0, 1)
  bool Validate(std::string* error) const;
  // Samples from one segment's start to the next: max(1, round(M (1 - overlap))).
  Eigen::Index Hop() const;
  // The periodic Hann window of the segments, w_i = (1 - cos(2 pi i / M)) / 2, i = 0 .. M-1
  // (H1 here and the PSD of correction/psd.hpp use the same).
  Eigen::VectorXd Window() const;
};

struct FrfEstimate {
  double sample_rate_hz = 0.0;
  Eigen::VectorXd frequency_hz;  // M/2 + 1 bins
  Eigen::VectorXcd response;     // H1
  Eigen::VectorXd coherence;     // gamma^2
  Eigen::Index segments = 0;
};

// @throws std::invalid_argument if u and y differ in length, hold NaN, are shorter than one
//         segment, the options are invalid or u has no power.
FrfEstimate EstimateFrfH1(const Eigen::Ref<const Eigen::VectorXd>& u,
                          const Eigen::Ref<const Eigen::VectorXd>& y, double sample_rate_hz,
                          const WelchOptions& options = {});

// G(omega) by linear interpolation of the complex H1 table (omega in rad/sample -> f = omega fs/2pi).
FrequencyResponseFn TabulatedResponse(const FrfEstimate& frf);
// W(omega) in [0, 1]: linear interpolation of [coherence >= threshold] over the table: the band
// where the identification run had coherence. @throws std::invalid_argument unless 0 < threshold < 1.
WeightFn CoherenceWeight(const FrfEstimate& frf, double threshold);

}  // namespace rigloop::correction
