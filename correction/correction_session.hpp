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
// so far (trajectory_learning.hpp). Every drive passes MakeSafeDrive (taper, limits) before it is offered.
// Decisions after the response to iteration k (e_rel over the evaluation window):
//   better than the best  -> accepted; converged if e_rel <= tolerance; stalled if the relative
//                            improvement is below stall_threshold; max_iterations if k reached it;
//                            else the next drive is computed from it.
//   not better            -> rolled back (the best is kept), gamma *= gain_reduction; after
//                            max_consecutive_rollbacks in a row: diverged (best drive kept).
// With learning (options.learning.mode secant) a kept step also undoes one reduction:
// gamma <- min(gain, gamma / gain_reduction).
// Iteration 0 is the replay of u_0; iteration k the replay after the k-th correction; at most
// max_iterations + 1 replays.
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
#include "correction/inverse.hpp"
#include "correction/trajectory_learning.hpp"

namespace rigloop::correction {

enum class InitialDrive { kReference, kInverse };
std::string ToString(InitialDrive kind);
InitialDrive InitialDriveFromString(const std::string& name);  // "reference" | "inverse"

enum class SessionStatus { kRunning, kConverged, kStalled, kMaxIterations, kDiverged, kRefused };
// "running", "converged", "stalled", "max_iterations", "diverged", "refused".
std::string ToString(SessionStatus status);
SessionStatus SessionStatusFromString(const std::string& name);

struct CorrectionOptions {
  double gain = 1.0;                   // gamma, (0, 2)
  double tolerance_percent = 0.2;      // converged when e_rel <= this; >= 0
  double stall_threshold = 0.02;       // stalled when (best - e_rel) / best < this; [0, 1)
  int max_iterations = 10;             // corrections after iteration 0; >= 0
  int max_consecutive_rollbacks = 2;   // rollbacks in a row that end the session "diverged"; >= 1
  double gain_reduction = 0.5;         // gamma <- gamma * gain_reduction on a rollback; (0, 1)
  InitialDrive initial_drive = InitialDrive::kInverse;
  // Evaluation window in s from the start; < 0: everything but the taper at each end.
  double evaluation_begin_s = -1.0;
  double evaluation_end_s = -1.0;
  DriveSafetyOptions safety;
  // Learning the rig's response along the trajectory from the replays (trajectory_learning.hpp).
  LearningOptions learning;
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
};

// One replayed iteration.
struct IterationRecord {
  int index = 0;
  IterationMetrics metrics;
  double gain = 0.0;
  bool clipped = false;
  double drive_scale = 1.0;
  bool rolled_back = false;  // worse than the best so far: discarded
  std::string note;
};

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
};

// A versioned text form ("rigloop.correction_session/3"), doubles to 17 significant digits.
std::string SerializeSessionState(const SessionState& state);
// @throws std::invalid_argument naming the first malformed field.
SessionState DeserializeSessionState(const std::string& text);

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
  // for the same record length and rate. @throws std::invalid_argument otherwise.
  void ReplaceInverse(std::shared_ptr<const FrequencyDomainInverse> inverse);

 private:
  CorrectionSession(SessionState state, std::shared_ptr<const FrequencyDomainInverse> inverse,
                    bool resumed);
  void Offer(const Eigen::VectorXd& raw_drive, int index, double gain);
  void Stop(SessionStatus status, const std::string& message);
  void Learn();  // effective_ from inverse_ and state_.learned
  // gamma of the next correction: state_.gain, times learning.step_gain when it is computed
  // from a learned response.
  double StepGain() const;

  SessionState state_;
  std::shared_ptr<const FrequencyDomainInverse> inverse_;
  std::shared_ptr<const FrequencyDomainInverse> effective_;
  EvaluationWindow window_;
  Eigen::Index taper_samples_ = 0;
};

// The tiny synchronous driver for tests and in-process campaigns: plays pending drives until the
// session is done. `play` returns the measured displacement for a drive; `on_iteration` (optional)
// sees every record as it is made.
using ReplayFn = std::function<Eigen::VectorXd(const PendingDrive& drive)>;
void RunSession(CorrectionSession& session, const ReplayFn& play,
                const std::function<void(const IterationRecord&)>& on_iteration = {});

}  // namespace rigloop::correction
