// The drive-correction iteration as a step-wise state machine. A CorrectionSession offers the next
// drive to play, accepts the measured response and decides; it never calls a plant, so the same
// session runs in process (RunSession below), behind DDS (a corrector node sends the pending drive
// and submits the response when it arrives) and across a crash (SessionState is plain data,
// SerializeSessionState / DeserializeSessionState persist it after every step).
//
// The law (docs/correction.md; step 3 of docs/architecture.md, "A campaign"): e_k = r - y_k,
//   u_0     = Q[r + L (r - G r)]       (InitialDrive::kInverse: the model inverse of r in band,
//                                       r itself outside it), or u_0 = r (kReference);
//   u_{k+1} = Q[u_b + gamma_k L_k T(e_b)],
// with b the best iteration so far (lowest e_rel), T the cosine taper and L, Q from
// FrequencyDomainInverse. L_k is the model's inverse, or (options.learning.mode secant, the
// default) from the second correction on the inverse of the response learned from the replays
// so far (trajectory_learning.hpp; per time frame with learning.frames, frame_learning.hpp), or (learning.origin, on a reference whose content drifts
// such as a sweep) from the first correction on, iteration 0 being learned from against the rig
// at rest (u = 0, y = 0). With options.nonlinear.use the corrections instead come from a
// nonlinear model fitted to every replay (nonlinear_model.hpp): u_{k+1} = Q[u_b + gamma_k du],
// du the model iterations' drive step from the best iteration. Every drive passes MakeSafeDrive (taper, limits) before it is offered.
// With learning.measured_step (on a drifting reference by default, measured_step.hpp) a learned
// correction after the first weights T(e_b) per time window by g_w = clamp(target / rho_w,
// 0.25, 1), rho_w how the rig answered the last learned step against the learned response's
// prediction in that window, and gamma_k is then not multiplied by learning.step_gain.
// With options.change.use (on a drifting reference in a campaign, change_branch.hpp) the
// corrections after the first are u_{k+1} = Q[u_b + gamma_k L T((r - y_b) - (N(r) - N(y_b)))],
// N a branch of the measured response fitted on the last replay's change against its best.
// Decisions after the response to iteration k (e_rel over the evaluation window):
//   better than the best  -> accepted; converged if e_rel <= tolerance; stalled if the relative
//                            improvement is below stall_threshold; max_iterations if k reached it;
//                            else the next drive is computed from it.
//   not better            -> not kept (the next correction starts from the best again),
//                            gamma *= gain_reduction, and judged against the replay scatter
//                            B = scatter_band * f, f the non-repeating floor (the larger of the
//                            noise floor SetNoiseFloor gives and the one measured by replaying
//                            the best drive): e_rel <= best + B is within the scatter (a replay
//                            of the best drive itself could have measured it), beyond that it is
//                            rolled back (worse).
//   max_consecutive_rollbacks not-better iterations in a row end the session: if every one of
//   them lies within the widest band the floor allows (f <= best e_rel, and f <=
//   kMaxFloorOverNoiseFloor x a known noise floor), the best drive is first
//   replayed floor_replays times more (fresh noise): that measures f and the kept drive's own
//   e_rel; then all within B -> at_floor when the kept drive's e_rel (rms over its replays) is
//   <= kAtFloorRatio * f, stalled otherwise; else diverged (best drive kept).
// With learning (options.learning.mode secant) a kept step also undoes one reduction:
// gamma <- min(gain, gamma / gain_reduction).
// Iteration 0 is the replay of u_0; iteration k the replay after the k-th correction (or a
// repeat of the best drive, IterationRecord::repeat); at most max_iterations + 1 +
// floor_replays replays.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/rig_limits.hpp"
#include "correction/drive_safety.hpp"
#include "correction/error_metrics.hpp"
#include "correction/frame_learning.hpp"
#include "correction/inverse.hpp"
#include "correction/change_branch.hpp"
#include "correction/nonlinear_model.hpp"
#include "correction/trajectory_learning.hpp"

namespace rigloop::correction {

enum class InitialDrive { kReference, kInverse };
std::string ToString(InitialDrive kind);
InitialDrive InitialDriveFromString(const std::string& name);  // "reference" | "inverse"

enum class SessionStatus {
  kRunning,
  kConverged,
  kStalled,
  kMaxIterations,
  kDiverged,
  kRefused,
  kAtFloor,  // the error stopped falling within the replay scatter, at the non-repeating floor
};
// "running", "converged", "stalled", "max_iterations", "diverged", "refused", "at_floor".
std::string ToString(SessionStatus status);
SessionStatus SessionStatusFromString(const std::string& name);

struct CorrectionOptions {
  double gain = 1.0;                   // gamma, (0, 2)
  double tolerance_percent = 0.2;      // converged when e_rel <= this; >= 0
  double stall_threshold = 0.02;       // stalled when (best - e_rel) / best < this; [0, 1)
  int max_iterations = 10;             // corrections after iteration 0; >= 0
  int max_consecutive_rollbacks = 2;   // rollbacks in a row that end the session "diverged"; >= 1
  double gain_reduction = 0.5;         // gamma <- gamma * gain_reduction on a rollback; (0, 1)
  // The replay scatter band in units of the non-repeating floor f (percent of r): two replays of
  // one drive differ in e_rel by at most ||n_a - n_b|| / ||r||, whose rms is sqrt(2) f. 0: no
  // band (every iteration not better than the best is rolled back); [0, 10].
  double scatter_band = 1.4142135623730951;
  // Replays of the best drive that measure f and the kept drive's e_rel before a streak of
  // iterations within the scatter ends the session; [0, 8].
  int floor_replays = 2;
  InitialDrive initial_drive = InitialDrive::kInverse;
  // Evaluation window in s from the start; < 0: everything but the taper at each end.
  double evaluation_begin_s = -1.0;
  double evaluation_end_s = -1.0;
  DriveSafetyOptions safety;
  // Learning the rig's response along the trajectory from the replays (trajectory_learning.hpp).
  LearningOptions learning;
  // The corrections from a nonlinear model of the rig fitted to the replays, iterated on before
  // the rig plays (nonlinear_model.hpp).
  NonlinearModelOptions nonlinear;
  // The corrections after the first from a branch of the response fitted on the change between
  // the last replay and the best one it was computed from (change_branch.hpp).
  ChangeBranchOptions change;
  bool Validate(std::string* error) const;
};

// A drive the session wants played next.
struct PendingDrive {
  int index = 0;            // iteration index of this drive
  Eigen::VectorXd drive_m;  // within the rig limits, tapered
  double gain = 0.0;        // gamma used to compute it (0 for u_0)
  bool clipped = false;     // MakeSafeDrive had to scale or clip it
  double scale = 1.0;
  std::string note;         // MakeSafeDrive's message, if any
  bool repeat = false;      // a replay of the best drive (floor_replays), not a correction
};

// One replayed iteration.
struct IterationRecord {
  int index = 0;
  IterationMetrics metrics;
  double gain = 0.0;
  bool clipped = false;
  double drive_scale = 1.0;
  bool rolled_back = false;  // worse than the best by more than the replay scatter: discarded
  // Not better than the best but within the replay scatter: not kept either, not a roll-back.
  bool within_scatter = false;
  bool repeat = false;  // a replay of the best drive (floor_replays), not a correction
  std::string note;
};

// At the end of a streak within the scatter: at_floor when the kept drive's e_rel is at most
// this times the non-repeating floor (issue 19's bound), else stalled.
inline constexpr double kAtFloorRatio = 1.5;
// Before it is measured, the non-repeating floor is taken to be at most this times a known noise
// floor (the lab rigs' is 1.8-2x their transducer's: docs/correction.md): a streak worse than
// scatter_band times that is a divergence without repeats of the best drive.
inline constexpr double kMaxFloorOverNoiseFloor = 10.0;

// Everything a session is, as plain data (the inverse is rebuilt from the model on resume).
struct SessionState {
  Eigen::VectorXd reference_m;
  double sample_rate_hz = 0.0;
  core::RigLimits limits;
  CorrectionOptions options;
  SessionStatus status = SessionStatus::kRunning;
  std::string message;
  double gain = 1.0;  // current gamma
  int consecutive_rollbacks = 0;
  PendingDrive pending;            // valid while status == kRunning
  int best_index = -1;             // -1: nothing played yet
  double best_error_percent = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_drive_m;    // the deliverable
  Eigen::VectorXd best_error_m;    // r - y of the best iteration
  std::vector<IterationRecord> history;
  // What the replays taught (options.learning): every played iteration after the first as the
  // pair (u_k - u_b, y_k - y_b) against the best iteration b it was computed from.
  SecantSums learned;
  // The same pairs per time frame (options.learning.frames, frame_learning.hpp): one sum per
  // frame; empty unless the session learns per frame.
  std::vector<SecantSums> learned_frames;
  int outside_pairs = 0;  // of them, pairs LearnPair added (not a correction's)
  // The inverse's band widened to this upper edge (WidenBand); 0: the inverse's own band.
  double band_high_hz = 0.0;
  // The next learned correction's gain per time window (options.learning.measured_step,
  // measured_step.hpp), measured from the last learned step; empty until one was measured.
  Eigen::VectorXd measured_gains;
  // The nonlinear model's normal equations over every replay (options.nonlinear; empty unless
  // the session uses it), made with the current inverse's model (ReplaceInverse clears them).
  NonlinearSums nonlinear_sums;
  // The change branch's parameters (options.change), fitted on the last correction's pair;
  // empty until one was fitted, and after ReplaceInverse (they were fitted against the old model).
  Eigen::VectorXd change_theta;
  // The replay scatter (docs/correction.md, "Stopping at the floor"):
  double noise_floor_percent = 0.0;  // given (SetNoiseFloor): the rig's or the setting's; 0: none
  // The current streak of not-better iterations: the largest e_rel - best among them.
  double streak_excess_percent = 0.0;
  // The best drive's replays over the evaluation window: their count (1 after it was measured,
  // more after repeats), sum of (r - y) and sum of ||r - y||^2; floor_nr^2 = (K sum ||.||^2 -
  // ||sum||^2) / (K (K - 1) ||r||^2) over the K replays (the mean over pairs of
  // ||y_a - y_b||^2 / (2 ||r||^2)), and the kept drive's e_rel^2 = the mean of their e_rel^2.
  int best_replays = 0;
  Eigen::VectorXd best_error_sum_m;
  double best_error_square_sum = 0.0;
  double best_rel_square_sum = 0.0;  // sum of e_rel^2 (percent^2) of the best drive's replays
};

// A versioned text form ("rigloop.correction_session/10"), doubles to 17 significant digits.
std::string SerializeSessionState(const SessionState& state);
// @throws std::invalid_argument naming the first malformed field.
SessionState DeserializeSessionState(const std::string& text);

// Whether a session with `options` on this reference fits the nonlinear model to its replays
// (options.nonlinear.use, resolved by the reference's ContentDrift against
// learning.origin_drift_limit; a reference too short to measure counts as steady). The campaign
// asks it before the first replay (identification.trajectory auto).
bool UsesNonlinearModel(const CorrectionOptions& options, const Eigen::VectorXd& reference_m,
                        double sample_rate_hz);

// The checks a reference must pass before anything is played for it (a campaign calls this
// before its identification replay): options and limits valid, finite, within the limits
// (RequireReferenceWithinLimits), long enough for the two tapers, an evaluation window inside
// the record, not zero over it. Returns that window.
// @throws std::invalid_argument "reference refused: ..." naming the problem.
EvaluationWindow RequireUsableReference(const Eigen::Ref<const Eigen::VectorXd>& reference_m,
                                        double sample_rate_hz, const core::RigLimits& limits,
                                        const CorrectionOptions& options);

class CorrectionSession {
 public:
  // Starts a session and computes u_0.
  // @throws std::invalid_argument if the reference is beyond the limits ("reference refused:
  //         velocity limit exceeded ..."), empty or not finite, its length differs from the
  //         inverse's record length, the rates differ, or options/limits are invalid.
  CorrectionSession(Eigen::VectorXd reference_m, double sample_rate_hz,
                    const core::RigLimits& limits, const CorrectionOptions& options,
                    std::shared_ptr<const FrequencyDomainInverse> inverse);
  // Continues a saved session with the inverse rebuilt from the same model.
  // @throws std::invalid_argument if state and inverse do not fit together.
  static CorrectionSession Resume(SessionState state,
                                  std::shared_ptr<const FrequencyDomainInverse> inverse);

  bool done() const { return state_.status != SessionStatus::kRunning; }
  SessionStatus status() const { return state_.status; }
  const std::string& message() const { return state_.message; }
  // The drive to play next. @pre !done() (throws std::logic_error otherwise).
  const PendingDrive& pending() const;
  // Takes the measured response to pending() and decides. Returns the iteration's record.
  // @throws std::logic_error if done(); std::invalid_argument if the response has the wrong
  //         length or is not finite (nothing changes then).
  IterationRecord SubmitResponse(const Eigen::Ref<const Eigen::VectorXd>& response_m);

  const SessionState& state() const { return state_; }
  const std::vector<IterationRecord>& history() const { return state_.history; }
  const Eigen::VectorXd& best_drive() const { return state_.best_drive_m; }
  double best_error_percent() const { return state_.best_error_percent; }
  EvaluationWindow window() const { return window_; }
  // The model's inverse (from the identified model, or the one ReplaceInverse gave).
  const FrequencyDomainInverse& inverse() const { return *inverse_; }
  // Model update between iterations (off-line adaptive): later drives use `inverse`, the pending
  // one is recomputed from the best iteration with it. @pre !done(); the inverse must be built
  // for the same record length and rate; a band widened by WidenBand is kept (the replacement
  // is widened to it). @throws std::invalid_argument otherwise.
  void ReplaceInverse(std::shared_ptr<const FrequencyDomainInverse> inverse);
  // A pair measured outside the iteration (the campaign's replay of u_0 + e around the
  // trajectory: du = e, dy = y(u_0 + e) - y(u_0)), added to the learned sums (and the frames')
  // without ageing them; the pending drive is recomputed from the best iteration with what was
  // learned. It does not count as a correction's pair (the first correction keeps
  // origin_step_gain). @pre !done(), learning.mode secant and the best iteration known
  // (std::logic_error otherwise); @throws std::invalid_argument as AddSecantPair.
  void LearnPair(const Eigen::VectorXd& du, const Eigen::VectorXd& dy);
  // The band widened to the harmonics the campaign measured (FindHarmonicBand, inverse.hpp):
  // later drives use inverse().WithBand(band_high_hz), the pending one is recomputed from the
  // best iteration with it; the learned sums stay (the same grid). Kept in the state, so a
  // resumed session widens the inverse it is given the same way.
  // @pre !done() (std::logic_error otherwise); @throws std::invalid_argument as WithBand, or if
  //      band_high_hz does not exceed the inverse's band or its stop frequency leaves no bin
  //      below fs/2 for the learning's noise.
  void WidenBand(double band_high_hz);
  // The noise floor known from outside (rig or setting), percent of r: a lower bound of the
  // non-repeating floor. @throws std::invalid_argument unless finite and >= 0.
  void SetNoiseFloor(double percent);
  // A drive the rig refused to play (its limits, or a simulator's motion guard): the session
  // ends refused there with the best drive and the history kept. @pre !done() (std::logic_error).
  void RefusePending(const std::string& why);

  // The non-repeating floor f: the larger of the given noise floor and the one measured from the
  // best drive's replays (0 when neither is known), percent.
  double floor_percent() const;
  // f measured from the best drive's replays (0 before a repeat).
  double measured_floor_percent() const;
  // The replay scatter band B = scatter_band * floor_percent(), percent.
  double scatter_percent() const;
  // The best drive's replays so far, and its e_rel as their rms (best_error_percent() is the
  // first of them, the one the stop rules compared with).
  int kept_drive_replays() const { return state_.best_replays; }
  double kept_drive_error_percent() const;

 private:
  CorrectionSession(SessionState state, std::shared_ptr<const FrequencyDomainInverse> inverse,
                    bool resumed);
  void Offer(const Eigen::VectorXd& raw_drive, int index, double gain);
  void Stop(SessionStatus status, const std::string& message);
  // The end of a streak of not-better iterations (or of the repeats that followed it).
  void EndStreak(int index);
  // Adds the replay of the best drive with error r - y = `error` to the floor sums.
  void AddBestReplay(const Eigen::VectorXd& error, double e_rel_percent);
  void Learn();  // effective_ (and frame_inverse_) from inverse_ and the learned sums
  // Q[u_b + gamma L T(e_b)] from the best iteration, L the effective inverse (per frame when
  // the session learns per frame and has learned).
  Eigen::VectorXd NextDrive(double gamma) const;
  // Adds the pair (du, dy) to the learned sums (and the frames' sums).
  void AddPair(const Eigen::VectorXd& du, const Eigen::VectorXd& dy, bool age = true);
  // gamma of the next correction: state_.gain, times learning.step_gain when it is computed
  // from a learned response (the measured gains instead, per window, once there are some).
  double StepGain() const;
  // Measures the gains of the next learned correction from the last learned step (du, dy).
  void MeasureStep(const Eigen::VectorXd& du, const Eigen::VectorXd& dy);

  SessionState state_;
  std::shared_ptr<const FrequencyDomainInverse> inverse_;
  std::shared_ptr<const FrequencyDomainInverse> effective_;
  EvaluationWindow window_;
  Eigen::Index taper_samples_ = 0;
  // Iteration 0 is learned from against the origin (options.learning.origin; derived from the
  // options and the reference, so the same on resume).
  bool origin_pair_ = false;
  // The secant is learned per time frame (options.learning.frames; derived likewise).
  bool frames_ = false;
  // A learned correction's gain is measured per time window (options.learning.measured_step;
  // derived likewise) in windows of this many samples.
  bool measured_ = false;
  Eigen::Index measured_window_ = 1;
  FrameGrid frame_grid_;
  std::shared_ptr<const FrameInverse> frame_inverse_;
  // The corrections come from the nonlinear model (options.nonlinear.use; derived likewise).
  bool nonlinear_ = false;
  std::shared_ptr<const NonlinearModel> nonlinear_model_;  // fitted in Learn()
  // The corrections after the first come from the change branch (options.change.use; derived),
  // and the next one does (set in Learn()).
  bool change_ = false;
  bool change_next_ = false;
};

// The tiny synchronous driver for tests and in-process campaigns: plays pending drives until the
// session is done. `play` returns the measured displacement for a drive; `on_iteration` (optional)
// sees every record as it is made.
using ReplayFn = std::function<Eigen::VectorXd(const PendingDrive& drive)>;
void RunSession(CorrectionSession& session, const ReplayFn& play,
                const std::function<void(const IterationRecord&)>& on_iteration = {});

}  // namespace rigloop::correction
