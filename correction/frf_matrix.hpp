// The nonparametric frequency-response matrix of a rig with several drives and responses (H1 by
// Welch, as frf.hpp for one channel), and the parametric one of a MIMO state-space model, both as
// the MatrixResponseFn the multi-channel inverse is built from (docs/correction.md, "Several
// channels").
//   segments as frf.hpp (periodic Hann window w, hop S): U_i (n_d), Y_i (n_r) per bin;
//   S_uu = mean U_i U_i^H (n_d x n_d), S_yu = mean Y_i U_i^H (n_r x n_d), S_yy,r = mean |Y_i,r|^2;
//   H1 = S_yu S_uu^-1 (n_r x n_d),
//   multiple coherence of output r: gamma_r^2 = (S_yu S_uu^-1 S_yu^H)_rr / S_yy,r  (0 .. 1),
// the fraction of output r's power explained linearly by all the drives together. A bin is
// "excited" when the smallest eigenvalue of S_uu is at least kExcitationFloor times the largest
// eigenvalue of S_uu over all bins: below it (outside the excitation's band, or drives that were
// correlated there) G is not identifiable and is set to 0, its coherence to 0.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/state_space_model.hpp"
#include "correction/frf.hpp"
#include "correction/inverse.hpp"
#include "correction/multi_channel_signals.hpp"

namespace rigloop::correction {

struct FrfMatrixEstimate {
  double sample_rate_hz = 0.0;
  Eigen::VectorXd frequency_hz;            // M/2 + 1 bins
  std::vector<Eigen::MatrixXcd> response;  // H1 per bin, n_r x n_d
  Eigen::MatrixXd multiple_coherence;      // bins x n_r
  Eigen::VectorXd excited;                 // per bin: 1 where S_uu is usable, else 0
  Eigen::Index segments = 0;
  Eigen::Index drives() const { return response.empty() ? 0 : response.front().cols(); }
  Eigen::Index responses() const { return response.empty() ? 0 : response.front().rows(); }
};

// -80 dB: an excitation band-limited by a raised cosine is zero beyond its transition up to
// rounding (1e-30 of the band's power), a usable drive is within a few dB of the others.
inline constexpr double kExcitationFloor = 1e-8;

// u is N x n_d (columns named by drive_names), y N x n_r (response_names).
// @throws std::invalid_argument if the options are invalid, the column counts differ from the
//         names, u and y differ in length, a channel holds NaN or inf (naming it), the record is
//         shorter than one segment, the rate is not > 0, or no bin is excited.
FrfMatrixEstimate EstimateFrfMatrixH1(const Eigen::Ref<const Eigen::MatrixXd>& u,
                                      const Eigen::Ref<const Eigen::MatrixXd>& y,
                                      double sample_rate_hz,
                                      const std::vector<std::string>& drive_names,
                                      const std::vector<std::string>& response_names,
                                      const WelchOptions& options = {});

// G(omega) by linear interpolation of every entry of the H1 table.
// @throws std::invalid_argument if the table has fewer than 2 bins.
MatrixResponseFn TabulatedMatrixResponse(const FrfMatrixEstimate& frf);
// W(omega) in [0, 1]: linear interpolation of [excited and every output's multiple coherence >=
// threshold]: one weight per bin for the whole matrix (an error in one output corrects every
// drive, so a bin is trusted only when every output is). @throws unless 0 < threshold < 1.
WeightFn MultipleCoherenceWeight(const FrfMatrixEstimate& frf, double threshold);

// G = W measured + (1 - W) model per frequency, W = trusted(omega) in [0, 1]: the measured table
// where it is trusted (MultipleCoherenceWeight), a parametric model where the measurement is not
// (the "hybrid" model of the multi-channel campaign). Both must give the same shapes.
// @throws std::invalid_argument (when called) if the shapes or counts differ.
MatrixResponseFn BlendedMatrixResponse(MatrixResponseFn measured, WeightFn trusted,
                                       MatrixResponseFn model);

// How far a model is from the H1 matrix, per frequency and controlled channel r (a relative
// standard deviation of the model's row, the per-bin prior of multi_channel_learning.hpp):
//   d_r(w) = ||G_m,r(w) - H1_r(w)|| / ||G_m,r(w)|| + sqrt(1 - gamma_r^2) / (gamma_r sqrt(2 n))
// (rows over the drives, 2-norm; the second term the H1's own relative random error with n
// Welch segments, Bendat & Piersol's, overlap ignored), on the trusted frequencies
// (MultipleCoherenceWeight(h1, threshold) >= 0.5) where the row does not vanish; -1 elsewhere
// (not measured). `model` one n_r x n_d matrix per entry of omega (rad/sample).
// @throws std::invalid_argument if the counts or shapes differ from h1's, or unless
//         0 < threshold < 1.
Eigen::MatrixXd ModelDistanceFromH1(const FrfMatrixEstimate& h1,
                                    const std::vector<Eigen::MatrixXcd>& model,
                                    const Eigen::VectorXd& omega, double threshold);

// G(e^{j omega}) = C (e^{j omega} I - A)^-1 B + D of a MIMO state-space model (the `ss:` /
// `ssest:` estimators' result), ny x nu per frequency. The model is copied.
MatrixResponseFn StateSpaceMatrixResponse(const core::StateSpaceModel& model);

}  // namespace rigloop::correction
