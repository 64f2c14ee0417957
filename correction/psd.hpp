// The one-sided power spectral density of a signal by Welch's method, on the segments and window
// of the FRF estimate (correction/frf.hpp: periodic Hann window w of M samples, hop S):
//   P_k = c_k mean_i |X_i(k)|^2 / (fs sum_n w_n^2),  c_k = 1 at k = 0 and k = M/2, else 2,
// at f_k = k fs / M, k = 0 .. M/2, in (unit of x)^2 / Hz (m^2/Hz for a displacement). Its sum
// times fs / M is the mean square of x (Parseval, up to the window's leakage).
#pragma once

#include <Eigen/Core>

#include "correction/frf.hpp"

namespace rigloop::correction {

struct PsdEstimate {
  Eigen::VectorXd frequency_hz;  // M/2 + 1 bins
  Eigen::VectorXd density;       // (unit)^2 / Hz
  Eigen::Index segments = 0;
};

// @throws std::invalid_argument if x holds NaN/inf, is shorter than one segment, fs <= 0 or the
//         options are invalid.
PsdEstimate EstimatePsdWelch(const Eigen::Ref<const Eigen::VectorXd>& x, double sample_rate_hz,
                             const WelchOptions& options = {});

}  // namespace rigloop::correction
