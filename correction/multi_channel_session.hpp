// The drive-correction iteration for several drive channels and several controlled response
// channels, as a step-wise state machine (docs/correction.md, "Several channels"): the same
// machine as CorrectionSession (correction_session.hpp) on matrices. It offers the next drive
// (N x n_d), accepts the measured controlled responses (N x n_r) and decides; it never calls a
// plant.
//
// The law, with L, Q from MultiChannelInverse (full or diagonal), e_k = r - y_k (N x n_r):
//   u_0     = Q[L r]                  (InitialDrive::kInverse; the reference is not a drive when
//                                      the controlled channels are remote accelerations), or
//   u_0     = Q[r + L (r - G r)]      (kInverse with initial_around_reference: the single-channel
//                                      session's u_0, the model inverse of r in band and r itself
//                                      where L is masked; only when n_d = n_r and the controlled
//                                      channels are the drives' own displacements);
//   u_0     = r                       (kReference; only when n_d = n_r, e.g. actuator
//                                      displacements controlled);
//   u_{k+1} = Q[u_b + gamma_k L T(e_b)],  b the best iteration so far, T the cosine taper
//                                        (gamma_k per bin with learning.step_gain_low and
//                                        learning.step_gain_high).
// Error per controlled channel i over the evaluation window: e_rel,i = 100 ||r_i - y_i|| / ||r_i||;
// the decisions use the worst channel, E = max_i e_rel,i (converged means every channel within
// tolerance, and a step that makes any channel the new worst is not an improvement):
//   E better than the best -> accepted; converged if E <= tolerance; stalled if the relative
//                             improvement is below stall_threshold; max_iterations at the limit;
//   not better             -> rolled back (best kept), gamma *= gain_reduction; after
//                             max_consecutive_rollbacks in a row: diverged (best drive kept).
// Every drive passes MakeSafeDrive column by column against its own channel's limits before it is
// offered; a channel that had to be scaled or clipped is named in the note, one that cannot be
// brought within its limits ends the session "refused" naming it, as does a drive the plant itself
// refuses (RefusePending); with OwnDrives::kReplaced only a drive that would be played ends it so.
// Learning (options.learning, multi_channel_learning.hpp): every replay k >= 1 adds the pair
// (u_k - u_b, y_k - y_b) to the learned sums, and every correction after it is computed from the
// inverse of the learned G (WithModelResponse: the same band, weight, Q and lambda) with gamma_k
// x step_gain; a kept step after a roll-back lets gamma grow back by one halving, as for one
// channel. With learning.origin (always, or auto when iteration 0's worst e_rel exceeds
// origin_error_limit_percent) iteration 0 itself is the first pair, (u_0, y_0 - y_rest) through
// the rig at rest, and the first correction uses its learned G with gamma x origin_step_gain.
// Units: drives m, responses in their channels' SI units, s.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "correction/correction_session.hpp"
#include "correction/drive_safety.hpp"
#include "correction/error_metrics.hpp"
#include "correction/multi_channel_inverse.hpp"
#include "correction/multi_channel_learning.hpp"
#include "correction/multi_channel_signals.hpp"

namespace rigloop::correction {

struct MultiChannelOptions {
  double gain = 1.0;                  // gamma, (0, 2)
  double tolerance_percent = 0.2;     // converged when every channel's e_rel <= this; >= 0
  double stall_threshold = 0.02;      // stalled when (best - E) / best < this; [0, 1)
  int max_iterations = 10;            // corrections after iteration 0; >= 0
  int max_consecutive_rollbacks = 2;  // roll-backs in a row that end the session; >= 1
  double gain_reduction = 0.5;        // gamma <- gamma * gain_reduction on a roll-back; (0, 1)
  InitialDrive initial_drive = InitialDrive::kInverse;
  // kInverse only: u_0 = Q[r + L (r - G r)] instead of Q[L r] (needs n_d = n_r; for controlled
  // channels that are the drives' own displacements, where r is the best drive L knows nothing of).
  bool initial_around_reference = false;
  // Evaluation window in s from the start; < 0: everything but the taper at each end.
  double evaluation_begin_s = -1.0;
  double evaluation_end_s = -1.0;
  DriveSafetyOptions safety;  // applied to every drive channel against its own limits
  MatrixLearningOptions learning;  // G learned from the replays (multi_channel_learning.hpp)
  bool Validate(std::string* error) const;
};

// What the session's own drives are: the drives played (kPlayed), or candidates that the caller
// replaces with OfferDrive (or refuses, RefusePending) before anything is played (kReplaced: the
// campaign's correction on a vehicle model, services/campaign/vehicle_model.hpp). A candidate the
// safety pass refuses ends a kPlayed session refused; in a kReplaced one it is never played, so it
// ends nothing: the pending drive is then rest (zeros) with the refusal in its note, until the
// caller offers its own.
enum class OwnDrives { kPlayed, kReplaced };

struct MultiChannelPendingDrive {
  int index = 0;
  Eigen::MatrixXd drive_m;    // N x n_d, every column tapered and within its channel's limits
  double gain = 0.0;          // gamma used to compute it (0 for u_0)
  bool clipped = false;       // some channel had to be scaled or clipped
  std::vector<double> scale;  // per drive channel (1 = none)
  std::string note;           // the channels MakeSafeDrive changed, by name, and why
};

struct MultiChannelRecord {
  int index = 0;
  ChannelMetrics metrics;      // per controlled channel and per drive channel
  double worst_percent = 0.0;  // E = max_i e_rel,i: what the decision used
  double gain = 0.0;
  bool clipped = false;
  bool rolled_back = false;
  std::string note;
};

// Everything a session is, as plain data (the inverse is rebuilt from the model on resume).
struct MultiChannelSessionState {
  Eigen::MatrixXd reference;  // N x n_r, in the controlled channels' units
  double sample_rate_hz = 0.0;
  std::vector<DriveChannelLimits> drives;  // n_d
  std::vector<std::string> controlled;     // n_r names
  MultiChannelOptions options;
  SessionStatus status = SessionStatus::kRunning;
  std::string message;
  double gain = 1.0;
  int consecutive_rollbacks = 0;
  MultiChannelPendingDrive pending;  // valid while status == kRunning
  int best_index = -1;
  double best_error_percent = std::numeric_limits<double>::infinity();  // E of the best
  std::vector<double> best_channel_percent;                             // e_rel,i of the best
  Eigen::MatrixXd best_drive_m;                                         // the deliverable
  Eigen::MatrixXd best_error;  // r - y of the best iteration
  std::vector<MultiChannelRecord> history;
  MatrixSecantSums learned;  // what options.learning learned so far (empty: nothing yet)
};

// A versioned text form ("rigloop.multi_channel_session/6"; /2 added the learning options and
// the learned sums, /3 the origin options, /4 the prior and noise options and the summed
// response power, /5 step_gain_low and step_gain_low_hz, /6 step_gain_high and
// step_gain_high_hz: a /5 file is read with the high-band gain off, a /4 file also with the
// low-band gain off, a /3 file also with the uniform prior and the transducer noise, a /2 file
// also with origin none, as they ran; a /1 file is refused), doubles to 17 significant digits.
std::string SerializeMultiChannelState(const MultiChannelSessionState& state);
// @throws std::invalid_argument naming the first malformed field.
MultiChannelSessionState DeserializeMultiChannelState(const std::string& text);

// The checks a multi-channel reference must pass before anything is played for it (a campaign
// calls this before its identification replay): options and every drive channel's limits valid,
// one column per controlled name, finite, long enough for the two tapers, an evaluation window
// inside the record, no channel zero over it. No limits check on the reference: a controlled
// channel need not be a displacement (every drive is checked instead). Returns the window.
// @throws std::invalid_argument "reference refused: ..." (or the options' or limits' line)
//         naming the channel.
EvaluationWindow RequireUsableMultiChannelReference(
    const Eigen::Ref<const Eigen::MatrixXd>& reference, double sample_rate_hz,
    const std::vector<DriveChannelLimits>& drives, const std::vector<std::string>& controlled,
    const MultiChannelOptions& options);

class MultiChannelSession {
 public:
  // Starts a session and computes u_0.
  // @throws std::invalid_argument (one line naming the channel where there is one) if the
  //         options or a channel's limits are invalid, the reference has not one column per
  //         controlled name, holds NaN or inf, is zero over the evaluation window in a channel or
  //         is too short for the tapers, the inverse has other channel counts, record length or
  //         rate, or kReference is asked with n_d != n_r.
  MultiChannelSession(Eigen::MatrixXd reference, double sample_rate_hz,
                      std::vector<DriveChannelLimits> drives, std::vector<std::string> controlled,
                      const MultiChannelOptions& options,
                      std::shared_ptr<const MultiChannelInverse> inverse,
                      OwnDrives own_drives = OwnDrives::kPlayed);
  // Continues a saved session with the inverse rebuilt from the same model.
  // @throws std::invalid_argument if state and inverse do not fit together.
  static MultiChannelSession Resume(MultiChannelSessionState state,
                                    std::shared_ptr<const MultiChannelInverse> inverse,
                                    OwnDrives own_drives = OwnDrives::kPlayed);

  bool done() const { return state_.status != SessionStatus::kRunning; }
  SessionStatus status() const { return state_.status; }
  const std::string& message() const { return state_.message; }
  // @pre !done() (throws std::logic_error otherwise).
  const MultiChannelPendingDrive& pending() const;
  // Takes the measured controlled responses (N x n_r) to pending() and decides.
  // @throws std::logic_error if done(); std::invalid_argument naming the channel if the response
  //         has the wrong shape or holds NaN/inf (nothing changes then).
  MultiChannelRecord SubmitResponse(const Eigen::Ref<const Eigen::MatrixXd>& response);
  // The plant refused pending() and played nothing of it (e.g. a rig's motion guard, which
  // predicts the closed loop where the drive check sees only the drive): the session ends
  // refused, "iteration k: <why>; best drive kept (iteration b, worst e_rel E %)", with the best
  // drive and the history as they are; no record is added (nothing was measured).
  // @throws std::logic_error if done().
  void RefusePending(const std::string& why);

  const MultiChannelSessionState& state() const { return state_; }
  const std::vector<MultiChannelRecord>& history() const { return state_.history; }
  const Eigen::MatrixXd& best_drive() const { return state_.best_drive_m; }
  double best_error_percent() const { return state_.best_error_percent; }
  EvaluationWindow window() const { return window_; }
  const MultiChannelInverse& inverse() const { return *inverse_; }
  // The inverse the next correction is computed from: of the learned G once something is learned.
  const MultiChannelInverse& effective_inverse() const { return *effective_; }
  // The pending drive replaced by one computed outside the session (the campaign's correction
  // on a nonlinear model of the rig, services/campaign/vehicle_model.hpp): `raw_drive` through
  // the same per-channel safety pass, with the pending drive's index and gain; the decisions on
  // its response are the session's own (best kept, roll-back, divergence). A channel the pass
  // cannot bring within its limits ends the session refused, as for the session's own drives.
  // @throws std::logic_error if done(); std::invalid_argument if the shape is not N x n_d or the
  //         drive holds NaN or inf.
  void OfferDrive(const Eigen::MatrixXd& raw_drive);
  // A model update between iterations (the campaign's model around the trajectory): later drives
  // use `inverse`, and the pending drive is recomputed with it from the best iteration (u_0 stays
  // as offered while nothing was measured). The saved state does not hold the inverse: a resumed
  // session must be given the replacement.
  // @throws std::logic_error if done(); std::invalid_argument if the inverse is null or built
  //         for other channel counts, record length or rate.
  void ReplaceInverse(std::shared_ptr<const MultiChannelInverse> inverse);

 private:
  MultiChannelSession(MultiChannelSessionState state,
                      std::shared_ptr<const MultiChannelInverse> inverse, bool resumed,
                      OwnDrives own_drives);
  // own: the session's own drive (OwnDrives applies), not one OfferDrive was given.
  void Offer(const Eigen::MatrixXd& raw_drive, int index, double gain, bool own = true);
  void Stop(SessionStatus status, const std::string& message);
  void RequireFittingInverse(const MultiChannelInverse* inverse) const;
  // effective_ = the inverse of the learned G, or inverse_ while nothing is learned.
  void Learn();
  double StepGain() const;  // gamma, x step_gain once a response is learned
  // learning.step_gain_low applies to the next correction (learned, not the origin pair alone).
  bool LowBandStepGain() const;
  // learning.step_gain_high applies to the next correction (any learned one).
  bool HighBandStepGain() const;
  void OfferCorrection(int index);

  MultiChannelSessionState state_;
  std::shared_ptr<const MultiChannelInverse> inverse_;    // of the identified model
  std::shared_ptr<const MultiChannelInverse> effective_;  // what the corrections use
  EvaluationWindow window_;
  Eigen::Index taper_samples_ = 0;
  OwnDrives own_drives_ = OwnDrives::kPlayed;
};

// Plays pending drives until the session is done: `play` returns the controlled responses.
using MultiChannelReplayFn = std::function<Eigen::MatrixXd(const MultiChannelPendingDrive& drive)>;
void RunMultiChannelSession(
    MultiChannelSession& session, const MultiChannelReplayFn& play,
    const std::function<void(const MultiChannelRecord&)>& on_iteration = {});

}  // namespace rigloop::correction
