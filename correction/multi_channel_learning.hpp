// Learning the rig's matrix of incremental frequency responses along the reference's trajectory
// from the replays themselves, for several drives and controlled channels (docs/correction.md,
// "Learning G from the replays"): trajectory_learning.hpp for an n_r x n_d G.
//
// Every replay k after the first was computed from the best iteration b; per bin of the
// inverse's grid the pair
//   DU = FFT(u_k - u_b) (n_d),   DY = FFT(y_k - y_b) (n_r)
// is a secant of the rig's drive-to-response map along the trajectory, kept or rolled back alike.
// One pair gives rank-one information per bin (one drive direction), so the estimate pools the
// 2 h + 1 neighbouring bins (h: smoothing_bins), where G varies slowly and the steps' directions
// differ, as the single-channel secant does. Per controlled channel i (row G_i, 1 x n_d), with
//   P = sum over the window of S_uu (n_d x n_d),  c_i = sum over the window of S_yu,i (1 x n_d),
//   mu_i = (2 h + 1) S_nn,i / (prior_std^2 s_i^2),  s_i^2 = |G_m,i|^2 / n_d (the row's mean
//   squared entry of the identified model G_m at the bin),
//   S_nn,i the noise power per bin of DY_i, measured on the bins above the inverse's stop
//   frequency, where no drive has content,
// the estimate is the posterior mean under a prior row G0_i with standard deviation
// prior_std s_i per entry:
//   G_i (P + mu_i I) = c_i + mu_i G0_i.
// Two forms:
//   least_squares: S_uu = sum over the pairs of f^age DU DU^H, S_yu = sum of f^age DY DU^H
//                  (forgetting f), G0 = G_m: every pair of the window and of the past replays
//                  at once, the identified model as the prior (the 1 x 1 case is
//                  trajectory_learning.hpp's estimate);
//   broyden:       S_uu = DU DU^H, S_yu = DY DU^H of the newest pair only, G0 = the previous
//                  estimate (G_m before the first pair): G <- G + (c - G P)(P + mu I)^-1, the
//                  damped "good" Broyden update, rank one per bin when h = 0.
// For a diagonal inverse (CouplingMode::kDiagonal: coupling ignored) the estimate ignores it too:
// G_ii (P_ii + mu_i) = C_ii + mu_i G0_ii with s_i^2 = |G_m,ii|^2, drive i's step and channel i's
// response alone, the single-channel secant per channel; the off-diagonal entries keep the prior.
// The prior's standard deviation (prior: uniform) is prior_std on every bin; with prior:
// measured it is, per bin k and controlled channel i, the model's measured distance from the H1
// matrix d_ki (MultiChannelInverse::model_distance(), frf_matrix.hpp's ModelDistanceFromH1)
// where it was measured, at least prior_std_min (the H1 is measured at the identification's
// small amplitude, the replays run along the reference's large one), and prior_std where it was
// not (the incoherent bins): the replays are trusted where the model was seen to be wrong or
// could not be checked, the model where it was seen to be right.
// Where the steps carry no energy against the noise, mu dominates and G stays the prior. The
// window's bins are correlated by the zero padding, so the window counts as one measurement
// ((2 h + 1) in mu), as for one channel.
// The origin pair (origin: always): iteration 0's own replay as a secant through the rig at rest,
//   DU = FFT(u_0),   DY = FFT(y_0 - y_rest)
// (y_rest per controlled channel the response before the drive moves: a force channel carries
// its static load, an acceleration or displacement 0), added before the first correction, which
// then uses G learned along this trajectory with gamma x origin_step_gain instead of the model's
// inverse: on the road simulators the identification is incoherent in the 1-2 Hz ride band where
// the road's drive is (docs/correction.md, "The first correction from iteration 0, for several
// channels").
// Units: as the signals (drives m, responses in their SI units).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "correction/multi_channel_inverse.hpp"

namespace rigloop::correction {

enum class MatrixLearningMode {
  kNone,          // the identified model's inverse throughout
  kBroyden,       // damped Broyden update along each step, pooled over the window
  kLeastSquares,  // the pooled posterior of all pairs (with forgetting), G_m as the prior
};
std::string ToString(MatrixLearningMode mode);  // "none", "broyden", "least_squares"
// @throws std::invalid_argument naming the known modes.
MatrixLearningMode MatrixLearningModeFromString(const std::string& name);

enum class MatrixLearningOrigin {
  kNone,    // the first correction from the identified model's inverse
  kAlways,  // iteration 0's replay (u_0, y_0 - y_rest) is the first pair
  // kAlways when iteration 0's worst e_rel exceeds origin_error_limit_percent: u_0 is the model's
  // inverse of r, so e_0 is how far the model is from the rig along this trajectory; a model that
  // close is a better guide than the large-signal secant of one replay (docs/correction.md).
  kAuto,
};
std::string ToString(MatrixLearningOrigin origin);  // "none", "always", "auto"
// @throws std::invalid_argument naming the known values.
MatrixLearningOrigin MatrixLearningOriginFromString(const std::string& name);

enum class MatrixLearningPrior {
  kUniform,   // prior_std on every bin
  kMeasured,  // the model's distance from the H1 per bin (at least prior_std_min), else prior_std
};
std::string ToString(MatrixLearningPrior prior);  // "uniform", "measured"
// @throws std::invalid_argument naming the known values.
MatrixLearningPrior MatrixLearningPriorFromString(const std::string& name);

enum class MatrixLearningNoise {
  kTransducer,  // S_nn measured above the inverse's stop frequency: the transducer noise alone
  // least_squares: per bin and row the larger of that and the residual of the pooled fit
  // itself, sum |DY_i - G_i DU|^2 over the window and the pairs / (window x weight - n_d): what
  // no G constant over the window explains (nonlinear and time-varying response, other
  // frequencies' intermodulation) counts as noise, so the prior weighs more where the pairs do
  // not agree with a linear G.
  kResidual,
};
std::string ToString(MatrixLearningNoise noise);  // "transducer", "residual"
// @throws std::invalid_argument naming the known values.
MatrixLearningNoise MatrixLearningNoiseFromString(const std::string& name);

// The width of step_gain_low's raised-cosine roll-off, Hz.
inline constexpr double kStepGainLowTransitionHz = 2.0;
// The width of step_gain_high's raised-cosine roll-on, Hz.
inline constexpr double kStepGainHighTransitionHz = 10.0;

struct MatrixLearningOptions {
  MatrixLearningMode mode = MatrixLearningMode::kLeastSquares;
  double forgetting = 0.3;  // least_squares: weight of a pair one replay older; [0, 1]
  int smoothing_bins = 4;   // h: 2 h + 1 bins per estimate; >= 0
  double prior_std = 0.5;   // the model's (or the previous estimate's) relative uncertainty; > 0
  MatrixLearningPrior prior = MatrixLearningPrior::kUniform;
  // kMeasured: the least relative uncertainty a measured bin gets; > 0.
  double prior_std_min = 0.1;
  MatrixLearningNoise noise = MatrixLearningNoise::kTransducer;
  // gamma of a correction computed from a learned response is gain x step_gain, as for one
  // channel: a learned step is smaller than the one it learned from and the rig answers it with
  // a larger gain (two-post displacements: 0.330 % after 3 with 1, 0.188 % with 0.7); (0, 1].
  double step_gain = 0.7;
  // Below step_gain_low_hz (a raised cosine from there to step_gain_low_hz +
  // kStepGainLowTransitionHz) a correction from learned pairs uses gain x step_gain_low instead:
  // the ride band, where the pairs carry the road's drive and the learned G is right, contracts
  // by 0.47-0.57 per replay at 0.7 (two-post body accelerations 2.03 -> 1.80 % with 1 below
  // 5 Hz; docs/correction.md, "The cross-frequency step, measured, and the ride band's gain");
  // the first correction from the origin pair alone keeps origin_step_gain.
  // step_gain_low in (0, 1]; step_gain_low_hz >= 0, 0: off.
  double step_gain_low = 1.0;
  double step_gain_low_hz = 5.0;
  // Above step_gain_high_hz (a raised cosine from there to step_gain_high_hz +
  // kStepGainHighTransitionHz) every correction from learned pairs, the origin pair's included,
  // has its gain multiplied by step_gain_high: with an inverse's band above the wheel-hop band a
  // step's part above 50-100 Hz moves the 10-20 Hz band through the dampers (docs/correction.md,
  // "What the wheel-hop error is"), and that effect is linear in the step, so a small high-band
  // step does little harm there and still converges where the four-poster's error repeats
  // (0-160 Hz band, x 0.3 above 70 Hz: four-poster 2.14 -> 1.73 %; "What of the error repeats,
  // per band"). Not the default: the 160 Hz band moves displacements 61 0.2068 -> 0.2072 %.
  // step_gain_high in (0, 1]; step_gain_high_hz >= 0, 0: off.
  double step_gain_high = 1.0;
  double step_gain_high_hz = 0.0;
  // kAuto: the road simulators' remote accelerations (e_0 46-68 %) learn it, their actuator
  // displacements (e_0 5-6 %, where it made the end worse) do not (docs/correction.md).
  MatrixLearningOrigin origin = MatrixLearningOrigin::kAuto;
  // gamma x this for the first correction when it is learned from the origin pair alone; (0, 1].
  double origin_step_gain = 1.0;
  double origin_error_limit_percent = 20.0;  // kAuto: the origin pair above this e_0; >= 0
  // True when consistent; else names the field in *error ("learning.forgetting ...").
  bool Validate(std::string* error) const;
};

// What the estimate is made of, as plain data (persisted with the session state). One row per
// bin; layouts as MultiChannelInverse's: S_uu col(a + n_d b) = (DU DU^H)_ab, S_yu col(r + n_r d)
// = (DY DU^H)_rd, G col(r + n_r d) = G_rd.
struct MatrixSecantSums {
  Eigen::MatrixXcd uu;    // least_squares: S_uu per bin (empty for broyden)
  Eigen::MatrixXcd yu;    // least_squares: S_yu per bin (empty for broyden)
  Eigen::MatrixXd yy;     // least_squares: sum of f^age |DY_r|^2 per bin and row (empty: none)
  Eigen::VectorXd noise;  // S_nn per controlled channel (broyden: the newest pair's)
  Eigen::MatrixXcd g;     // broyden: the estimate per bin (empty for least_squares)
  int pairs = 0;
  bool empty() const { return pairs == 0; }
};

// Adds the pair (du, dy) (N x n_d, N x n_r, N = inverse.grid().record_length) to `sums`; the
// prior is `inverse`'s model (the identified one).
// @throws std::invalid_argument if options.mode is kNone, the records have the wrong shape or
//         are not finite, the sums were made on another grid or channel count, or the grid has
//         no bin at or above inverse.StopFrequencyHz() (no noise reference: learning refused).
void AddMatrixSecantPair(const MultiChannelInverse& inverse, const MatrixLearningOptions& options,
                         const Eigen::Ref<const Eigen::MatrixXd>& du,
                         const Eigen::Ref<const Eigen::MatrixXd>& dy, MatrixSecantSums* sums);

// The learned G on `inverse`'s grid, one n_r x n_d matrix per bin.
// @pre !sums.empty() and the sums were made on this grid with options.mode (throws
//      std::invalid_argument otherwise).
std::vector<Eigen::MatrixXcd> LearnedMatrixResponse(const MultiChannelInverse& inverse,
                                                    const MatrixLearningOptions& options,
                                                    const MatrixSecantSums& sums);

}  // namespace rigloop::correction
