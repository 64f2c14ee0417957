// Learning the rig's incremental frequency response along the reference's trajectory from the
// replays themselves (docs/correction.md, "Learning from every replay").
//
// The identified model G_m is the rig's small-signal response around rest; a correction is a
// small change of drive along the reference's large-signal trajectory, where friction, the
// orifice law and the damper act differently (on the simulated MSP25 a correction of a few
// micrometres sees up to 1.2-1.8 times the model's gain above 10 Hz). Every replay k after the
// first is such a change against the best iteration b it was computed from:
//   du = u_k - u_b,   dy = y_k - y_b   (per bin: DU, DY on the inverse's grid),
// a secant of the rig's drive-to-response map. The estimate per bin is the posterior mean of G
// under a prior G ~ G_m with standard deviation prior_std |G_m| and the measured pairs:
//   G(w) = (S_uy(w) + p(w) G_m(w)) / (S_uu(w) + p(w)),
//   S_uy = sum over the pairs of f^age conj(DU) DY, S_uu = sum of f^age |DU|^2 (f: forgetting),
//   both summed over the 2 h + 1 neighbouring bins (h: smoothing_bins),
//   p(w) = (2 h + 1) S_nn / (prior_std^2 |G_m(w)|^2),
// with S_nn the same forgetting sum of the noise power per bin of DY, measured on the bins above
// the inverse's stop frequency, where no drive has content and DY is measurement noise alone.
// Where the drive changes carry no energy, p dominates and G stays G_m; where they do, G follows
// the rig. The bins of one smoothing window are correlated by the zero padding, so the window
// counts as one measurement ((2 h + 1) in p): a conservative prior. The forgetting factor lets the
// estimate follow the correction as its steps shrink (smaller steps see a larger gain on the
// MSP25: the response is not linear in the step).
#pragma once

#include <string>

#include <Eigen/Core>

#include "correction/inverse.hpp"

namespace rigloop::correction {

enum class LearningMode {
  kNone,    // the identified model's inverse throughout
  kSecant,  // the inverse of the learned response from the second correction on
};
std::string ToString(LearningMode mode);  // "none", "secant"
// @throws std::invalid_argument naming the known modes.
LearningMode LearningModeFromString(const std::string& name);

// When iteration 0's replay is learned from as a secant through the origin (LearningOptions), and
// likewise when the frames and the nonlinear model are used: never, when the reference's content
// drifts along the record (ContentDrift above learning.origin_drift_limit: a sweep), when it stays
// put (at most the limit, or too short to measure: a road), or always.
enum class LearningOrigin { kNone, kDrifting, kAlways, kSteady };
std::string ToString(LearningOrigin origin);  // "none", "drifting", "always", "steady"
// @throws std::invalid_argument naming the known values.
LearningOrigin LearningOriginFromString(const std::string& name);

struct LearningOptions {
  LearningMode mode = LearningMode::kSecant;
  double forgetting = 0.3;   // weight of a pair one replay older than the newest; [0, 1]
  int smoothing_bins = 8;    // h: 2 h + 1 bins per estimate; >= 0
  double prior_std = 0.5;    // the model's relative uncertainty; > 0
  // gamma of a correction computed from a learned response is gain x step_gain: a learned step
  // is smaller than the one it learned from and sees a larger gain on the MSP25; (0, 1].
  double step_gain = 0.7;
  // Iteration 0's own replay as a secant through the origin, the pair (u_0 - 0, y_0 - 0), added
  // to the sums before the first correction, so that the first correction already inverts the
  // rig along this trajectory (docs/correction.md, "The first correction from iteration 0"). On
  // a reference whose content drifts along the record (a sweep) each bin belongs to one time
  // window, and Y_0 / U_0 is the rig's describing function at the reference's amplitude there;
  // on a road every bin averages the whole record. kDrifting: when ContentDrift of the reference
  // (reference_synthesis.hpp) exceeds origin_drift_limit.
  LearningOrigin origin = LearningOrigin::kDrifting;
  double origin_drift_limit = 4.0;  // >= 1
  // gamma x this (instead of step_gain) for the correction learned from the origin pair alone
  // (the first correction); (0, 1].
  double origin_step_gain = 1.0;
  // The secant per time frame (frame_learning.hpp) instead of per bin of the whole record: the
  // inverse of frame j's learned response corrects the error within frame j, so that on a
  // reference whose content drifts (a sweep) a harmonic at time t is corrected with what the
  // replays measured at time t. kDrifting: when ContentDrift exceeds origin_drift_limit (the
  // same rule as origin; a road keeps the record-long secant).
  LearningOrigin frames = LearningOrigin::kNone;
  double frame_s = 2.0;          // the frame length (50 % overlap), s; > 0
  int frame_smoothing_bins = 2;  // h on the frame's bins (fs / M_f apart); >= 0
  // A frame's bins whose change power is below this fraction of the frame's largest keep the
  // prior (frame_learning.hpp); [0, 1].
  double frame_floor = 0.01;
  // The gain of a learned correction per time window, measured from the last learned step
  // (measured_step.hpp: how much more the rig responded to it than the learned response says)
  // instead of step_gain; step_gain stays for the first learned step, the first with a
  // measurement to go on. kDrifting: when ContentDrift exceeds origin_drift_limit (a sweep).
  LearningOrigin measured_step = LearningOrigin::kDrifting;
  double measured_step_target = 0.7;  // the share of the error a step is meant to remove; (0, 1]
  double measured_window_s = 1.0;     // the windows' length, s; > 0
  // True when the options are consistent; else names the field in *error ("learning.forgetting").
  bool Validate(std::string* error) const;
};

// The sums the estimate is made of, as plain data (persisted with the session state).
struct SecantSums {
  Eigen::VectorXcd cross;  // S_uy per bin (empty until the first pair)
  Eigen::VectorXd power;   // S_uu per bin
  double noise = 0.0;      // S_nn
  int pairs = 0;
  bool empty() const { return pairs == 0; }
};

// Adds the pair (du, dy) (time records of grid.record_length samples) to `sums`, after ageing
// the earlier pairs by `options.forgetting`. The noise power is the mean |DY|^2 over the bins at
// or above inverse.StopFrequencyHz().
// @throws std::invalid_argument if the records have the wrong length or are not finite, or if the
//         grid has no bin at or above the stop frequency (no noise reference: learning refused).
void AddSecantPair(const FrequencyDomainInverse& inverse, const LearningOptions& options,
                   const Eigen::Ref<const Eigen::VectorXd>& du,
                   const Eigen::Ref<const Eigen::VectorXd>& dy, SecantSums* sums);

// The two steps above on any grid (the record's, or a time frame's, frame_learning.hpp): adds
// the pair's spectra (one value per frequency) to `sums`, the noise the mean |DY|^2 over the
// frequencies at or above stop_hz. @throws std::invalid_argument as AddSecantPair.
void AccumulateSecantPair(const Eigen::VectorXcd& du_spectrum, const Eigen::VectorXcd& dy_spectrum,
                          const Eigen::VectorXd& frequencies_hz, double stop_hz, double forgetting,
                          SecantSums* sums);
// The sums pooled over the 2 h + 1 bins [k - h, k + h] around every bin k, clipped at the ends
// of the grid (h = smoothing_bins): *cross[k] = sum_j sums.cross[j], *power[k] = sum_j
// sums.power[j], each summed directly in increasing j (a running sum would carry the rounding of
// the large low-frequency terms into the small ones). The record-long estimate below and the
// frames' (frame_learning.hpp) both pool this way.
// @pre sums.cross and sums.power have the same length; smoothing_bins >= 0.
void PoolSecantSums(const SecantSums& sums, int smoothing_bins, Eigen::VectorXcd* cross,
                    Eigen::VectorXd* power);
// G per bin from `sums` and the model G_m on the same bins (h = smoothing_bins).
// @throws std::invalid_argument if the sums are empty or of another length.
Eigen::VectorXcd SecantEstimate(const Eigen::VectorXcd& model, const SecantSums& sums,
                                int smoothing_bins, double prior_std);

// G on the inverse's grid from `sums` and the model's response inverse.model_response().
// @pre !sums.empty() and the sums were made on this grid (throws std::invalid_argument otherwise).
Eigen::VectorXcd LearnedResponse(const FrequencyDomainInverse& inverse, const LearningOptions& options,
                                 const SecantSums& sums);

}  // namespace rigloop::correction
