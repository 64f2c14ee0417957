// The regularised, band-limited, zero-phase frequency-domain inverse L of a model G, and the
// robustness filter Q of the iteration u_{k+1} = Q[u_k + gamma L e_k]. One inversion path serves
// the parametric method (G from an identified polynomial or state-space model) and the FRF
// baseline (G an interpolated H1 table, masked where the identification run had no coherence).
//
// On the bins of a FrequencyGrid (see spectral.hpp), with B the band mask and W an optional
// validity weight (0 .. 1):
//   L(w) = W(w) B(w) conj(G(w)) / (|G(w)|^2 + lambda),  lambda = regularisation * max_band |G|^2
//   Q(w) = raised-cosine low-pass, 1 up to q_high_hz, 0 beyond q_high_hz + q_transition_hz.
// L G = W B |G|^2 / (|G|^2 + lambda) is real and >= 0: the inverse corrects phase exactly (zero
// phase) and is stable for any G, minimum phase or not (a non-minimum-phase zero becomes an
// anti-causal tail, which is fine off-line). Iteration convergence needs |Q (1 - gamma L G)| < 1
// over the band, where G is the true plant; CheckConvergence evaluates it for a given G estimate.
#pragma once

#include <string>

#include <Eigen/Core>

#include "correction/spectral.hpp"

namespace rigloop::correction {

// A validity weight W(omega) in [0, 1] per normalised frequency (rad/sample).
using WeightFn = std::function<Eigen::VectorXd(const Eigen::VectorXd& omega_rad_per_sample)>;

struct InverseOptions {
  double band_low_hz = 0.0;       // lower edge of the band L acts on; <= 0 keeps DC
  double band_high_hz = 50.0;     // upper edge of the band, Hz
  double transition_hz = 20.0;    // raised-cosine roll-off width at the band edges, Hz
  double regularisation = 1e-4;   // lambda relative to max |G|^2 over the band; > 0
  double q_high_hz = 0.0;         // Q passes up to here; 0: band_high_hz + transition_hz
  double q_transition_hz = 20.0;  // Q roll-off width, Hz
  Eigen::Index pad_samples = -1;  // zero padding of the record; -1: max(N / 4, 4096)

  // True when the options are consistent for the sample rate; else names the field in *error.
  bool Validate(double sample_rate_hz, std::string* error) const;
};

// The worst |Q (1 - gamma L G)| over the band (bins where the inverse is active, B W >= 0.5).
struct ConvergenceReport {
  bool ok = false;                // max_factor < 1
  double max_factor = 0.0;        // max over the checked bins
  double worst_frequency_hz = 0.0;
  Eigen::Index checked_bins = 0;
  std::string message;            // one line
};

class FrequencyDomainInverse {
 public:
  // Builds L and Q for records of `record_length` samples at `sample_rate_hz` from G evaluated on
  // the grid. `weight` (optional) multiplies the band mask, e.g. an FRF's coherence mask.
  // @throws std::invalid_argument if the options are invalid, G returns the wrong number of values
  //         or non-finite values, or G vanishes over the whole band.
  static FrequencyDomainInverse Build(const FrequencyResponseFn& g, Eigen::Index record_length,
                                      double sample_rate_hz, const InverseOptions& options,
                                      const WeightFn& weight = {});

  const FrequencyGrid& grid() const { return grid_; }
  double sample_rate_hz() const { return sample_rate_hz_; }
  const InverseOptions& options() const { return options_; }
  const Eigen::VectorXcd& model_response() const { return g_; }    // G on the grid
  const Eigen::VectorXcd& inverse_response() const { return l_; }  // L on the grid
  const Eigen::VectorXd& robustness_filter() const { return q_; }  // Q on the grid (real)
  const Eigen::VectorXd& active_band() const { return band_; }     // B W on the grid
  double lambda() const { return lambda_; }

  // L x (non-causal, zero-padded). @pre x.size() == grid().record_length.
  Eigen::VectorXd ApplyInverse(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // Q[u + gamma L e]. @pre u and e have grid().record_length samples.
  Eigen::VectorXd Update(const Eigen::Ref<const Eigen::VectorXd>& u,
                         const Eigen::Ref<const Eigen::VectorXd>& e, double gamma) const;
  // The same inverse (grid, band, weight, Q and lambda) for another estimate of G on the grid:
  // how a session's learned response replaces the model's (trajectory_learning.hpp). Keeping
  // lambda from the model keeps the regularisation the same from iteration to iteration.
  // @throws std::invalid_argument if g_on_grid has not bins() values or is not finite.
  FrequencyDomainInverse WithModelResponse(const Eigen::VectorXcd& g_on_grid) const;
  // The same inverse (grid, model response, lambda) with the band's upper edge at
  // `band_high_hz` and Q's pass band following it (q_high_hz automatic: band_high_hz +
  // transition_hz, unless the options' own q_high_hz lies above that): how a campaign widens the band to the harmonics it measured
  // (harmonic_band.hpp). Keeping lambda keeps the regularisation of the narrower band.
  // @pre the inverse was built without a validity weight (std::logic_error otherwise: a weight
  //      is known only on the band it was built for).
  // @throws std::invalid_argument unless band_high_hz lies in (band_low_hz, fs/2].
  FrequencyDomainInverse WithBand(double band_high_hz) const;
  // Q is 0 at and beyond this frequency: no drive this inverse makes has content there.
  double StopFrequencyHz() const;
  // |Q (1 - gamma L G_check)| over the active band; G_check on the grid (bins() values), optional
  // per-bin mask of the bins where G_check is trusted (>= 0.5 checked; empty: all).
  ConvergenceReport CheckConvergence(const Eigen::VectorXcd& g_check, double gamma,
                                     const Eigen::VectorXd& trusted = {}) const;

 private:
  FrequencyGrid grid_;
  double sample_rate_hz_ = 0.0;
  InverseOptions options_;
  Eigen::VectorXcd g_;
  Eigen::VectorXcd l_;
  Eigen::VectorXd q_;
  Eigen::VectorXd band_;
  double lambda_ = 0.0;
  bool weighted_ = false;  // built with a validity weight
};

// Where a replay's error has energy above the noise beyond the inverse's band: the band a
// campaign widens the inverse to (docs/correction.md, "The band that follows the error"). On a
// 1-100 Hz sweep the rig's 2nd and 3rd harmonics of the 100 Hz end lie at 200-300 Hz, beyond a
// band that covers the reference's own content; no correction inside the band reaches them.
// The error e (the evaluation window's samples) in bands of band_width_hz from from_hz up to
// max_hz (and below fs/2): per band its rms, from the periodogram, against the share white noise
// of rms noise_rms_m puts there, noise_rms_m sqrt(band_width_hz / (fs / 2)). The band reaches
// the upper edge of the highest band whose rms is at least `ratio` times the noise's share.
// Units: m, Hz.
struct HarmonicBandOptions {
  double ratio = 2.0;           // error rms over the noise's share; > 0
  double band_width_hz = 10.0;  // > 0
  double max_hz = 400.0;        // the band reaches at most here; > 0
  // True when the options are consistent; else names the field in *error ("ratio").
  bool Validate(std::string* error) const;
};
struct HarmonicBand {
  double band_high_hz = 0.0;      // the band's new upper edge; 0: no band above the noise
  double largest_ratio = 0.0;     // the largest error / noise ratio over the bands scanned
  double largest_ratio_hz = 0.0;  // the centre of that band
  std::string message;            // one line: what was found
};
// @throws std::invalid_argument if the options are invalid, e has fewer than 2 samples or is not
//         finite, the rate or noise_rms_m is not finite and > 0, or from_hz is not in [0, fs/2).
HarmonicBand FindHarmonicBand(const Eigen::Ref<const Eigen::VectorXd>& error_m, double sample_rate_hz,
                              double noise_rms_m, double from_hz,
                              const HarmonicBandOptions& options = {});

}  // namespace rigloop::correction
