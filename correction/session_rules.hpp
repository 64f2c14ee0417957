// The bookkeeping the two correction sessions share, written once: CorrectionSession (one
// channel, correction_session.hpp) and MultiChannelSession (several, multi_channel_session.hpp)
// judge their e_rel (one channel's, or the worst channel's E) by the same options under the same
// names, evaluate over the same window, refuse a drive with the same message and persist the
// same leading fields. What is a session's own stays in it: the decision after a response (one
// channel's replay scatter, streak and repeats of the best drive; several channels' plain
// roll-back) and its messages, which differ in every branch.
//
// The options both sessions have, checked in this order (ValidateStepRules):
//   gain in (0, 2), tolerance_percent finite and >= 0, stall_threshold in [0, 1),
//   max_iterations >= 0, max_consecutive_rollbacks >= 1, gain_reduction in (0, 1);
// then (ValidateWindowAndSafety) evaluation_begin_s and evaluation_end_s finite, the end after
// the begin when both are given (>= 0), and safety (DriveSafetyOptions::Validate).
// Units: s, percent of the reference's rms over the evaluation window.
#pragma once

#include <cmath>
#include <string>

#include <Eigen/Core>

#include "correction/correction_session.hpp"
#include "correction/error_metrics.hpp"
#include "correction/state_text.hpp"

namespace rigloop::correction {

// "0.1234 %": an e_rel in a session's messages, 4 significant digits.
std::string PercentText(double percent);

// The step rules of `options` (CorrectionOptions, MultiChannelOptions: the fields above). Returns
// false with the first failure, naming the field, in *error (when not null).
template <class Options>
bool ValidateStepRules(const Options& options, std::string* error) {
  const auto fail = [error](const char* what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!(options.gain > 0 && options.gain < 2)) return fail("gain must lie in (0, 2)");
  if (!(options.tolerance_percent >= 0) || !std::isfinite(options.tolerance_percent)) {
    return fail("tolerance_percent must be finite and >= 0");
  }
  if (!(options.stall_threshold >= 0 && options.stall_threshold < 1)) {
    return fail("stall_threshold must lie in [0, 1)");
  }
  if (options.max_iterations < 0) return fail("max_iterations must be >= 0");
  if (options.max_consecutive_rollbacks < 1) return fail("max_consecutive_rollbacks must be >= 1");
  if (!(options.gain_reduction > 0 && options.gain_reduction < 1)) {
    return fail("gain_reduction must lie in (0, 1)");
  }
  return true;
}

// The evaluation window's bounds and the safety options of `options`, as above.
template <class Options>
bool ValidateWindowAndSafety(const Options& options, std::string* error) {
  const auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!std::isfinite(options.evaluation_begin_s) || !std::isfinite(options.evaluation_end_s)) {
    return fail("evaluation window bounds must be finite");
  }
  if (options.evaluation_begin_s >= 0 && options.evaluation_end_s >= 0 &&
      options.evaluation_end_s <= options.evaluation_begin_s) {
    return fail("evaluation_end_s must exceed evaluation_begin_s");
  }
  std::string safety_error;
  if (!options.safety.Validate(&safety_error)) return fail("safety: " + safety_error);
  return true;
}

// The evaluation window of a reference of `samples` samples at `sample_rate_hz` whose drives are
// tapered over taper_s at each end: everything but the tapers, or [begin_s, end_s) where given
// (>= 0). @pre sample_rate_hz finite and > 0.
// @throws std::invalid_argument "reference refused: ..." if the two tapers do not fit in the
//         record (naming correction.safety.taper_s) or the window lies outside it.
EvaluationWindow RequireEvaluationWindow(Eigen::Index samples, double sample_rate_hz,
                                         double taper_s, double begin_s, double end_s);

// The message a session ends refused with when the rig refused its pending drive `index`:
// "iteration k: <why>; best drive kept (iteration b, <error_name> E %)", or "...; no drive was
// measured" before any (best_index < 0). error_name: "e_rel", or "worst e_rel" for several
// channels.
std::string RefusalMessage(int index, const std::string& why, int best_index,
                           const std::string& error_name, double best_error_percent);

// The fields both saved session states begin with after their own header (SessionState,
// MultiChannelSessionState): status, message, gain, consecutive_rollbacks, pending.index,
// pending.gain, pending.clipped, in that order and under those keys.
template <class State>
void WriteProgress(state_text::Writer& w, const State& s) {
  w.Line("status", ToString(s.status));
  w.Text("message", s.message);
  w.Value("gain", s.gain);
  w.Value("consecutive_rollbacks", s.consecutive_rollbacks);
  w.Value("pending.index", s.pending.index);
  w.Value("pending.gain", s.pending.gain);
  w.Value("pending.clipped", s.pending.clipped ? 1 : 0);
}

// Reads what WriteProgress wrote. @throws std::invalid_argument naming a malformed field.
template <class State>
void ReadProgress(state_text::Reader& r, State* s) {
  s->status = SessionStatusFromString(r.Rest("status"));
  s->message = r.Text("message");
  s->gain = r.Double("gain");
  s->consecutive_rollbacks = static_cast<int>(r.Int("consecutive_rollbacks"));
  s->pending.index = static_cast<int>(r.Int("pending.index"));
  s->pending.gain = r.Double("pending.gain");
  s->pending.clipped = r.Bool("pending.clipped");
}

// The synchronous driver of either session: plays its pending drives until it is done, each
// response submitted, each record shown to on_iteration (when set).
template <class Session, class Play, class OnIteration>
void RunUntilDone(Session& session, const Play& play, const OnIteration& on_iteration) {
  while (!session.done()) {
    const auto response = play(session.pending());
    const auto record = session.SubmitResponse(response);
    if (on_iteration) on_iteration(record);
  }
}

}  // namespace rigloop::correction
