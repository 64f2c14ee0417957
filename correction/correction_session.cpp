#include "correction/correction_session.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "correction/measured_step.hpp"
#include "correction/option_fields.hpp"
#include "correction/reference_synthesis.hpp"
#include "correction/session_rules.hpp"
#include "correction/state_text.hpp"

namespace rigloop::correction {
namespace {

// /2: the learning options and the learned sums (a /1 file predates learning and is refused);
// /3: options.learning.step_gain; /4: the replay scatter (options.scatter_band, floor_replays,
// the noise floor, the streak's excess, the best drive's replay sums, the records' and the
// pending drive's repeat and within_scatter flags); /5: options.learning.origin,
// origin_drift_limit and origin_step_gain; /6: options.learning.frames, frame_s,
// frame_smoothing_bins, frame_floor, the frames' learned sums and the pairs learned from outside
// the iteration (LearnPair); /7: options.nonlinear.* and the nonlinear model's normal equations;
// /8: band_high_hz (WidenBand); /9: options.learning.measured_step, measured_step_target,
// measured_window_s and the measured gains; /10: options.change.* and the change branch's
// parameters.
constexpr const char* kStateSchema = "rigloop.correction_session/10";

void RequireValid(const CorrectionOptions& options, const core::RigLimits& limits) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument("correction options: " + error);
  if (!limits.Validate(&error)) throw std::invalid_argument("rig limits: " + error);
}

// Whether iteration 0 is learned from as a secant through the origin (LearningOptions::origin).
// A reference too short for ContentDrift's parts counts as steady (JudgeContentDrift), as the
// campaign's identification.trajectory auto takes it.
bool DriftRule(const LearningOptions& learning, LearningOrigin choice,
               const Eigen::VectorXd& reference_m, double sample_rate_hz) {
  if (learning.mode != LearningMode::kSecant || choice == LearningOrigin::kNone) return false;
  if (choice == LearningOrigin::kAlways) return true;
  const bool drifting =
      JudgeContentDrift(reference_m, sample_rate_hz, learning.origin_drift_limit).drifting;
  return choice == LearningOrigin::kSteady ? !drifting : drifting;
}

}  // namespace

bool UsesNonlinearModel(const CorrectionOptions& options, const Eigen::VectorXd& reference_m,
                        double sample_rate_hz) {
  // The same rule as learning.origin's, whatever the learning mode.
  LearningOptions rule = options.learning;
  rule.mode = LearningMode::kSecant;
  return DriftRule(rule, options.nonlinear.use, reference_m, sample_rate_hz);
}

EvaluationWindow RequireUsableReference(const Eigen::Ref<const Eigen::VectorXd>& reference_m,
                                        double sample_rate_hz, const core::RigLimits& limits,
                                        const CorrectionOptions& options) {
  RequireValid(options, limits);
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    throw std::invalid_argument("correction session: sample rate must be finite and > 0");
  }
  RequireReferenceWithinLimits(reference_m, sample_rate_hz, limits);
  const EvaluationWindow window =
      RequireEvaluationWindow(reference_m.size(), sample_rate_hz, options.safety.taper_s,
                              options.evaluation_begin_s, options.evaluation_end_s);
  if (!(reference_m.segment(window.begin, window.size()).norm() > 0)) {
    throw std::invalid_argument("reference refused: it is zero over the evaluation window");
  }
  return window;
}

std::string ToString(InitialDrive kind) {
  return kind == InitialDrive::kReference ? "reference" : "inverse";
}

InitialDrive InitialDriveFromString(const std::string& name) {
  if (name == "reference") return InitialDrive::kReference;
  if (name == "inverse") return InitialDrive::kInverse;
  throw std::invalid_argument("unknown initial drive '" + name + "' (expected reference or inverse)");
}

std::string ToString(SessionStatus status) {
  switch (status) {
    case SessionStatus::kRunning: return "running";
    case SessionStatus::kConverged: return "converged";
    case SessionStatus::kStalled: return "stalled";
    case SessionStatus::kMaxIterations: return "max_iterations";
    case SessionStatus::kDiverged: return "diverged";
    case SessionStatus::kRefused: return "refused";
    case SessionStatus::kAtFloor:
      return "at_floor";
  }
  return "unknown";
}

SessionStatus SessionStatusFromString(const std::string& name) {
  for (SessionStatus s :
       {SessionStatus::kRunning, SessionStatus::kConverged, SessionStatus::kStalled,
        SessionStatus::kMaxIterations, SessionStatus::kDiverged, SessionStatus::kRefused,
        SessionStatus::kAtFloor}) {
    if (ToString(s) == name) return s;
  }
  throw std::invalid_argument("unknown session status '" + name + "'");
}

bool CorrectionOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!ValidateStepRules(*this, error)) return false;
  if (!(scatter_band >= 0 && scatter_band <= 10)) return fail("scatter_band must lie in [0, 10]");
  if (floor_replays < 0 || floor_replays > 8) return fail("floor_replays must lie in [0, 8]");
  if (!ValidateWindowAndSafety(*this, error)) return false;
  if (!learning.Validate(error)) return false;
  if (!nonlinear.Validate(error)) return false;
  if (!change.Validate(error)) return false;
  return true;
}

CorrectionSession::CorrectionSession(Eigen::VectorXd reference_m, double sample_rate_hz,
                                     const core::RigLimits& limits,
                                     const CorrectionOptions& options,
                                     std::shared_ptr<const FrequencyDomainInverse> inverse)
    : CorrectionSession(
          [&] {
            SessionState s;
            s.reference_m = std::move(reference_m);
            s.sample_rate_hz = sample_rate_hz;
            s.limits = limits;
            s.options = options;
            s.gain = options.gain;
            return s;
          }(),
          std::move(inverse), false) {}

CorrectionSession CorrectionSession::Resume(SessionState state,
                                            std::shared_ptr<const FrequencyDomainInverse> inverse) {
  return CorrectionSession(std::move(state), std::move(inverse), true);
}

CorrectionSession::CorrectionSession(SessionState state,
                                     std::shared_ptr<const FrequencyDomainInverse> inverse,
                                     bool resumed)
    : state_(std::move(state)), inverse_(std::move(inverse)), effective_(inverse_) {
  RequireValid(state_.options, state_.limits);
  if (!inverse_) throw std::invalid_argument("correction session: no inverse given");
  if (!(state_.sample_rate_hz > 0) || !std::isfinite(state_.sample_rate_hz)) {
    throw std::invalid_argument("correction session: sample rate must be finite and > 0");
  }
  window_ = RequireUsableReference(state_.reference_m, state_.sample_rate_hz, state_.limits,
                                   state_.options);
  taper_samples_ = TaperSamples(state_.options.safety.taper_s, state_.sample_rate_hz);
  const Eigen::Index n = state_.reference_m.size();
  if (n != inverse_->grid().record_length) {
    throw std::invalid_argument("correction session: the reference has " + std::to_string(n) +
                                " samples, the inverse was built for " +
                                std::to_string(inverse_->grid().record_length));
  }
  if (!core::SameSampleRate(inverse_->sample_rate_hz(), state_.sample_rate_hz)) {
    throw std::invalid_argument("correction session: the reference rate differs from the inverse's");
  }
  if (state_.band_high_hz > 0) {
    // A saved session whose band was widened (WidenBand): the same widening of the inverse.
    inverse_ = std::make_shared<const FrequencyDomainInverse>(inverse_->WithBand(state_.band_high_hz));
    effective_ = inverse_;
  }
  if (state_.options.learning.mode == LearningMode::kSecant &&
      !(inverse_->StopFrequencyHz() < 0.5 * state_.sample_rate_hz)) {
    throw std::invalid_argument(
        "correction session: learning.mode secant measures the noise above the inverse's stop "
        "frequency (" + std::to_string(inverse_->StopFrequencyHz()) +
        " Hz), which must lie below fs/2; lower inverse.band_high_hz or use learning.mode none");
  }

  const LearningOptions& learning = state_.options.learning;
  origin_pair_ = DriftRule(learning, learning.origin, state_.reference_m, state_.sample_rate_hz);
  frames_ = DriftRule(learning, learning.frames, state_.reference_m, state_.sample_rate_hz);
  nonlinear_ = UsesNonlinearModel(state_.options, state_.reference_m, state_.sample_rate_hz);
  measured_ = DriftRule(learning, learning.measured_step, state_.reference_m, state_.sample_rate_hz);
  change_ = DriftRule(learning, state_.options.change.use, state_.reference_m, state_.sample_rate_hz);
  measured_window_ = std::max<Eigen::Index>(
      1, static_cast<Eigen::Index>(std::llround(learning.measured_window_s * state_.sample_rate_hz)));
  if (frames_) frame_grid_ = FrameGrid::ForRecord(n, state_.sample_rate_hz, learning.frame_s);

  if (resumed) {
    if (state_.status == SessionStatus::kRunning &&
        state_.pending.drive_m.size() != n) {
      throw std::invalid_argument("correction session: the saved pending drive has the wrong length");
    }
    if (state_.best_index >= 0 &&
        (state_.best_drive_m.size() != n || state_.best_error_m.size() != n)) {
      throw std::invalid_argument("correction session: the saved best drive has the wrong length");
    }
    if (state_.best_error_sum_m.size() != 0 && state_.best_error_sum_m.size() != window_.size()) {
      throw std::invalid_argument(
          "correction session: the saved best replays' sum does not fit the evaluation window");
    }
    if (!state_.learned.empty() && (state_.learned.cross.size() != inverse_->grid().bins() ||
                                    state_.learned.power.size() != inverse_->grid().bins())) {
      throw std::invalid_argument("correction session: the saved learned response has the wrong length");
    }
    if (!state_.learned_frames.empty()) {
      bool fits = frames_ && static_cast<Eigen::Index>(state_.learned_frames.size()) ==
                                 frame_grid_.frames();
      for (const SecantSums& f : state_.learned_frames) {
        fits = fits && f.pairs == state_.learned.pairs && f.cross.size() == frame_grid_.bins() &&
               f.power.size() == frame_grid_.bins();
      }
      if (!fits) {
        throw std::invalid_argument(
            "correction session: the saved frames' learned sums do not fit learning.frames");
      }
    }
    if (state_.measured_gains.size() != 0 &&
        (!measured_ || state_.measured_gains.size() != (n + measured_window_ - 1) / measured_window_)) {
      throw std::invalid_argument(
          "correction session: the saved measured gains do not fit learning.measured_step");
    }
    if (!state_.nonlinear_sums.empty() &&
        (!nonlinear_ ||
         state_.nonlinear_sums.gram.rows() != NonlinearModel::Parameters(state_.options.nonlinear.taps))) {
      throw std::invalid_argument(
          "correction session: the saved nonlinear model's sums do not fit options.nonlinear");
    }
    if (state_.change_theta.size() != 0 &&
        (!change_ || state_.change_theta.size() != ChangeBranch::Parameters(state_.options.change))) {
      throw std::invalid_argument(
          "correction session: the saved change branch does not fit options.change");
    }
    Learn();
    return;
  }
  if (state_.options.initial_drive == InitialDrive::kReference) {
    Offer(state_.reference_m, 0, 0.0);
  } else {
    const Eigen::VectorXd predicted =
        FilterOnGrid(state_.reference_m, inverse_->model_response(), inverse_->grid().fft_length);
    Eigen::VectorXd predicted_error = state_.reference_m - predicted;
    ApplyCosineTaper(predicted_error, taper_samples_);
    Offer(inverse_->Update(state_.reference_m, predicted_error, 1.0), 0, 0.0);
  }
}

const PendingDrive& CorrectionSession::pending() const {
  if (done()) throw std::logic_error("correction session is done: no drive pending");
  return state_.pending;
}

void CorrectionSession::Learn() {
  effective_ = inverse_;
  frame_inverse_.reset();
  nonlinear_model_.reset();
  // The next correction's number: every replay so far but the best drive's repeats (iteration 0
  // is the first), so the first correction is number 1.
  const auto played = std::count_if(state_.history.begin(), state_.history.end(),
                                    [](const IterationRecord& r) { return !r.repeat; });
  const int limit = state_.options.nonlinear.corrections;
  if (nonlinear_ && !state_.nonlinear_sums.empty() && (limit == 0 || played <= limit)) {
    nonlinear_model_ = std::make_shared<const NonlinearModel>(
        NonlinearModel::Fit(*inverse_, state_.options.nonlinear, state_.nonlinear_sums));
  }
  // The change branch makes corrections 2 .. 1 + change.corrections (the first has no pair).
  const int change_limit = state_.options.change.corrections;
  change_next_ = change_ && !nonlinear_model_ && state_.change_theta.size() != 0 &&
                 (change_limit == 0 || played <= 1 + change_limit);
  if (state_.options.learning.mode == LearningMode::kNone || state_.learned.empty()) return;
  effective_ = std::make_shared<const FrequencyDomainInverse>(inverse_->WithModelResponse(
      LearnedResponse(*inverse_, state_.options.learning, state_.learned)));
  if (frames_ && !state_.learned_frames.empty()) {
    // The record-long estimate is the frames' prior: where a frame's change has no energy of
    // its own the correction is the record-long secant's.
    frame_inverse_ = std::make_shared<const FrameInverse>(
        FrameInverse::Learn(*inverse_, effective_->model_response(), frame_grid_,
                            state_.options.learning, state_.learned_frames));
  }
}

Eigen::VectorXd CorrectionSession::NextDrive(double gamma) const {
  if (nonlinear_model_) {
    // The model iterations from the best iteration b: y_b = r - e_b.
    const FrequencyDomainInverse& linear =
        state_.options.nonlinear.linear == NonlinearLinearPart::kLearned ? *effective_ : *inverse_;
    const ModelDriveResult step = nonlinear_model_->Drive(
        linear, state_.reference_m, state_.best_drive_m,
        state_.reference_m - state_.best_error_m, window_, taper_samples_);
    // No finite prediction on any model iteration (a fit with huge parameters): the model has
    // no drive to give, and the correction is the linear one below.
    if (step.drive_step.size() == state_.best_drive_m.size() && step.drive_step.allFinite()) {
      const Eigen::VectorXd next = state_.best_drive_m + gamma * step.drive_step;
      return FilterOnGrid(next, inverse_->robustness_filter().cast<std::complex<double>>(),
                          inverse_->grid().fft_length);
    }
  }
  if (change_next_) {
    // The model's inverse of the step the change branch says makes y = r (change_branch.hpp).
    Eigen::VectorXd error =
        ChangeBranch::Error(*inverse_, state_.options.change, state_.change_theta,
                            state_.reference_m, state_.reference_m - state_.best_error_m);
    ApplyCosineTaper(error, taper_samples_);
    return inverse_->Update(state_.best_drive_m, error, gamma);
  }
  Eigen::VectorXd error = state_.best_error_m;
  ApplyCosineTaper(error, taper_samples_);
  if (state_.measured_gains.size() != 0) {
    // The measured step: the error's share each window's step is meant to remove.
    error.array() *= GainProfile(state_.measured_gains, measured_window_, error.size()).array();
  }
  if (frame_inverse_) return frame_inverse_->Update(state_.best_drive_m, error, gamma);
  return effective_->Update(state_.best_drive_m, error, gamma);
}

void CorrectionSession::AddPair(const Eigen::VectorXd& du, const Eigen::VectorXd& dy, bool age) {
  LearningOptions learning = state_.options.learning;
  if (!age) learning.forgetting = 1.0;
  AddSecantPair(*inverse_, learning, du, dy, &state_.learned);
  if (frames_) AddFramePair(*inverse_, frame_grid_, learning, du, dy, &state_.learned_frames);
}

void CorrectionSession::LearnPair(const Eigen::VectorXd& du, const Eigen::VectorXd& dy) {
  if (done() || state_.best_index < 0 || state_.options.learning.mode != LearningMode::kSecant) {
    throw std::logic_error("correction session: a pair is learned from while running, after iteration 0, with learning.mode secant");
  }
  AddPair(du, dy, false);
  ++state_.outside_pairs;
  Learn();
  if (state_.pending.repeat) return;
  const double gamma = StepGain();
  Offer(NextDrive(gamma), state_.pending.index, gamma);
}

void CorrectionSession::WidenBand(double band_high_hz) {
  if (done()) throw std::logic_error("correction session is done: no band to widen");
  if (!(band_high_hz > inverse_->options().band_high_hz)) {
    throw std::invalid_argument("correction session: a widened band must exceed the inverse's (" +
                                std::to_string(inverse_->options().band_high_hz) + " Hz)");
  }
  auto widened = std::make_shared<const FrequencyDomainInverse>(inverse_->WithBand(band_high_hz));
  if (state_.options.learning.mode == LearningMode::kSecant &&
      !(widened->StopFrequencyHz() < 0.5 * state_.sample_rate_hz)) {
    throw std::invalid_argument(
        "correction session: a band to " + std::to_string(band_high_hz) +
        " Hz stops Q at or beyond fs/2, where learning.mode secant measures the noise");
  }
  inverse_ = std::move(widened);
  state_.band_high_hz = band_high_hz;
  Learn();
  if (state_.best_index < 0 || state_.pending.repeat) return;  // u_0 stays as offered
  const double gamma = StepGain();
  Offer(NextDrive(gamma), state_.pending.index, gamma);
}

double CorrectionSession::StepGain() const {
  if (nonlinear_model_) return state_.gain * state_.options.nonlinear.step_gain;
  if (change_next_) return state_.gain * state_.options.change.step_gain;
  const LearningOptions& learning = state_.options.learning;
  const bool learned = learning.mode != LearningMode::kNone && !state_.learned.empty();
  if (!learned) return state_.gain;
  if (state_.measured_gains.size() != 0) return state_.gain;  // the gains per window in NextDrive
  // The origin pair alone: the first correction (iteration 0 was its only replay).
  const bool origin_only = origin_pair_ && state_.learned.pairs == 1 + state_.outside_pairs;
  return state_.gain * (origin_only ? learning.origin_step_gain : learning.step_gain);
}

void CorrectionSession::MeasureStep(const Eigen::VectorXd& du, const Eigen::VectorXd& dy) {
  // The response the next step will be computed from, predicted for the step just measured.
  const Eigen::VectorXd predicted =
      FilterOnGrid(du, effective_->model_response(), inverse_->grid().fft_length);
  const LearningOptions& learning = state_.options.learning;
  state_.measured_gains = MeasuredStepGains(predicted, dy, measured_window_,
                                            learning.measured_step_target, learning.step_gain);
}

void CorrectionSession::Stop(SessionStatus status, const std::string& message) {
  state_.status = status;
  state_.message = message;
  state_.pending = PendingDrive{};
}

void CorrectionSession::Offer(const Eigen::VectorXd& raw_drive, int index, double gain) {
  SafeDrive safe =
      MakeSafeDrive(raw_drive, state_.sample_rate_hz, state_.limits, state_.options.safety);
  if (safe.refused) {
    Stop(SessionStatus::kRefused, "iteration " + std::to_string(index) + ": " + safe.message);
    return;
  }
  state_.pending.index = index;
  state_.pending.drive_m = std::move(safe.drive_m);
  state_.pending.gain = gain;
  state_.pending.clipped = safe.clipped;
  state_.pending.scale = safe.scale;
  state_.pending.note = safe.message;
}

IterationRecord CorrectionSession::SubmitResponse(const Eigen::Ref<const Eigen::VectorXd>& response_m) {
  if (done()) throw std::logic_error("correction session is done: no response expected");
  const Eigen::Index n = state_.reference_m.size();
  if (response_m.size() != n) {
    throw std::invalid_argument("response has " + std::to_string(response_m.size()) +
                                " samples, the drive had " + std::to_string(n));
  }
  if (!response_m.allFinite()) throw std::invalid_argument("response holds NaN or inf");

  const PendingDrive played = state_.pending;
  // Whether this drive was a learned step (not the model's, the nonlinear model's or the origin
  // pair's own first correction): the steps whose response measures the next one's gain. Not
  // with time frames (learning.frames): their steps come from the frames' inverses, not from the
  // learned response the gains are measured against.
  const bool learned_step =
      measured_ && !frames_ && !played.repeat && !nonlinear_model_ && !change_next_ &&
      state_.best_index >= 0 &&
      !state_.learned.empty() && !(origin_pair_ && state_.learned.pairs == 1 + state_.outside_pairs);
  IterationRecord record;
  record.index = played.index;
  record.metrics = ComputeMetrics(state_.reference_m, response_m, played.drive_m, window_);
  record.gain = played.gain;
  record.clipped = played.clipped;
  record.drive_scale = played.scale;
  record.note = played.note;
  const double e = record.metrics.rel_rms_error_percent;
  const CorrectionOptions& opt = state_.options;
  const int k = played.index;
  if (played.repeat) {
    // The best drive once more, with fresh noise: what its replays scatter by, and its own e_rel.
    record.repeat = true;
    state_.history.push_back(record);
    AddBestReplay(state_.reference_m - response_m, e);
    EndStreak(k);
    return record;
  }
  if (nonlinear_) {
    NonlinearModel::AddReplay(*inverse_, opt.nonlinear, window_, played.drive_m, response_m,
                              &state_.nonlinear_sums);
  }
  if (change_ && state_.best_index >= 0) {
    // The pair against the best replay this drive was computed from, fitted only while the
    // next correction can still be the branch's (correction number played + 1, as Learn counts).
    const auto played_before = std::count_if(state_.history.begin(), state_.history.end(),
                                             [](const IterationRecord& r) { return !r.repeat; });
    if (opt.change.corrections == 0 || played_before <= opt.change.corrections) {
      state_.change_theta = ChangeBranch::FitPair(*inverse_, opt.change, window_, played.drive_m,
                                                  response_m, state_.best_drive_m,
                                                  state_.reference_m - state_.best_error_m);
    }
  }
  Eigen::VectorXd step_du, step_dy;
  if (opt.learning.mode == LearningMode::kSecant && state_.best_index >= 0) {
    // The step from the best iteration b this drive was computed from: (u_k - u_b, y_k - y_b),
    // with y_b = r - e_b and y_k = response. A rolled-back step teaches as much as a kept one.
    step_du = played.drive_m - state_.best_drive_m;
    step_dy = state_.best_error_m - (state_.reference_m - response_m);
    AddPair(step_du, step_dy);
  } else if (origin_pair_) {
    // Iteration 0 against the rig at rest (u = 0, y = 0): the large-signal secant along the
    // whole trajectory, the first correction's response.
    AddPair(played.drive_m, response_m);
  }

  if (state_.best_index < 0 || e < state_.best_error_percent) {
    const bool first = state_.best_index < 0;
    const double improvement =
        first ? 1.0 : (state_.best_error_percent - e) / state_.best_error_percent;
    state_.best_index = k;
    state_.best_error_percent = e;
    state_.best_drive_m = played.drive_m;
    state_.best_error_m = state_.reference_m - response_m;
    state_.best_replays = 0;
    AddBestReplay(state_.best_error_m, e);
    state_.consecutive_rollbacks = 0;
    state_.streak_excess_percent = 0.0;
    if (opt.learning.mode == LearningMode::kSecant && !first) {
      // A roll-back halved gamma because the inverse was wrong; the step that was just kept was
      // learned from, so gamma grows back towards the configured gain, one halving per kept
      // step (without it a model a third of the rig's gain converges by 0.5 per replay once
      // the learned response is right).
      state_.gain = std::min(opt.gain, state_.gain / opt.gain_reduction);
    }
    state_.history.push_back(record);
    if (e <= opt.tolerance_percent) {
      Stop(SessionStatus::kConverged, "converged: e_rel " + PercentText(e) + " <= tolerance " +
                                          PercentText(opt.tolerance_percent) + " at iteration " +
                                          std::to_string(k));
    } else if (!first && improvement < opt.stall_threshold) {
      Stop(SessionStatus::kStalled, "stalled: e_rel " + PercentText(e) + " improved by only " +
                                        PercentText(100.0 * improvement) + " (relative) at iteration " +
                                        std::to_string(k));
    } else if (k >= opt.max_iterations) {
      Stop(SessionStatus::kMaxIterations,
           "maximum iterations reached: best e_rel " + PercentText(e) + " at iteration " +
               std::to_string(k));
    }
  } else {
    // Not better. Within the scatter a replay of the best drive itself has, it says nothing
    // about the correction; beyond it the correction made things worse. Either way the next
    // correction starts from the best again, with a smaller gamma (at the floor a smaller step
    // also feeds less of the last replay's non-repeating disturbance back into the drive).
    const double excess = e - state_.best_error_percent;
    record.within_scatter = opt.scatter_band > 0 && excess <= scatter_percent();
    record.rolled_back = !record.within_scatter;
    state_.history.push_back(record);
    ++state_.consecutive_rollbacks;
    state_.gain *= opt.gain_reduction;
    state_.streak_excess_percent = std::max(state_.streak_excess_percent, excess);
    if (state_.consecutive_rollbacks >= opt.max_consecutive_rollbacks) {
      EndStreak(k);
    } else if (k >= opt.max_iterations) {
      Stop(SessionStatus::kMaxIterations,
           "maximum iterations reached: best e_rel " + PercentText(state_.best_error_percent) +
               " at iteration " + std::to_string(state_.best_index));
    }
  }
  if (!done() && !state_.pending.repeat) {
    Learn();
    if (learned_step) MeasureStep(step_du, step_dy);
    const double gamma = StepGain();
    Offer(NextDrive(gamma), k + 1, gamma);
  }
  return record;
}

void CorrectionSession::AddBestReplay(const Eigen::VectorXd& error, double e_rel_percent) {
  const auto w = error.segment(window_.begin, window_.size());
  if (state_.best_replays == 1 && state_.best_error_sum_m.size() == 0) {
    // One replay so far: its sum is best_error_m itself (kept out of the saved state until a
    // repeat needs it).
    state_.best_error_sum_m = state_.best_error_m.segment(window_.begin, window_.size());
  }
  if (state_.best_replays == 0) {
    state_.best_error_sum_m.resize(0);
    state_.best_error_square_sum = w.squaredNorm();
    state_.best_rel_square_sum = e_rel_percent * e_rel_percent;
  } else {
    state_.best_error_sum_m += w;
    state_.best_error_square_sum += w.squaredNorm();
    state_.best_rel_square_sum += e_rel_percent * e_rel_percent;
  }
  ++state_.best_replays;
}

double CorrectionSession::measured_floor_percent() const {
  const int k = state_.best_replays;
  if (k < 2 || state_.best_error_sum_m.size() != window_.size()) return 0.0;
  const double r2 = state_.reference_m.segment(window_.begin, window_.size()).squaredNorm();
  const double pairs = k * state_.best_error_square_sum - state_.best_error_sum_m.squaredNorm();
  return 100.0 * std::sqrt(std::max(0.0, pairs) / (k * (k - 1.0) * r2));
}

double CorrectionSession::floor_percent() const {
  return std::max(state_.noise_floor_percent, measured_floor_percent());
}

double CorrectionSession::scatter_percent() const {
  return state_.options.scatter_band * floor_percent();
}

double CorrectionSession::kept_drive_error_percent() const {
  if (state_.best_replays <= 0) return state_.best_error_percent;
  return std::sqrt(state_.best_rel_square_sum / state_.best_replays);
}

void CorrectionSession::SetNoiseFloor(double percent) {
  if (!(percent >= 0) || !std::isfinite(percent)) {
    throw std::invalid_argument(
        "correction session: the noise floor must be finite and >= 0, not " +
        std::to_string(percent));
  }
  state_.noise_floor_percent = percent;
}

void CorrectionSession::EndStreak(int index) {
  const CorrectionOptions& opt = state_.options;
  const std::string best = "iteration " + std::to_string(state_.best_index);
  // The non-repeating floor cannot exceed the error of a replay, nor (while unmeasured) be more
  // than kMaxFloorOverNoiseFloor times a known noise floor, so no scatter reaches beyond
  // scatter_band times that: a streak beyond it is a divergence whatever a repeat would measure,
  // and the rig's time is not spent on repeats.
  double largest_floor = state_.best_error_percent;
  if (state_.noise_floor_percent > 0) {
    largest_floor = std::min(largest_floor, kMaxFloorOverNoiseFloor * state_.noise_floor_percent);
  }
  const double widest = opt.scatter_band * std::max(largest_floor, floor_percent());
  const bool plausible = opt.scatter_band > 0 && state_.streak_excess_percent <= widest;
  if (plausible && state_.best_replays - 1 < opt.floor_replays) {
    state_.pending = PendingDrive{};
    state_.pending.index = index + 1;
    state_.pending.drive_m = state_.best_drive_m;  // played before: within the limits as it is
    state_.pending.repeat = true;
    state_.pending.note = "repeat of " + best + " (the kept drive): the replay scatter";
    return;
  }
  if (plausible && state_.streak_excess_percent <= scatter_percent()) {
    // Judged again with the floor the repeats measured: every iteration since the best lies
    // within the scatter, whatever the floor known when it was recorded said.
    for (IterationRecord& r : state_.history) {
      if (r.index > state_.best_index && !r.repeat) {
        r.rolled_back = false;
        r.within_scatter = true;
      }
    }
    const double kept = kept_drive_error_percent();
    const double f = floor_percent();
    std::ostringstream what;
    what << "e_rel stopped falling within the replay scatter (+-" << PercentText(scatter_percent())
         << ") of " << best << "; the kept drive's e_rel " << PercentText(kept) << " over "
         << state_.best_replays << " replays";
    if (f > 0) {
      what << ", " << std::setprecision(3) << kept / f << "x the non-repeating floor "
           << PercentText(f);
    }
    if (f > 0 && kept <= kAtFloorRatio * f) {
      Stop(SessionStatus::kAtFloor, "at floor: " + what.str());
    } else {
      Stop(SessionStatus::kStalled,
           "stalled: " + what.str() + (f > 0 ? " (above 1.5x)" : " (the floor is not known)"));
    }
    return;
  }
  Stop(SessionStatus::kDiverged, "diverged: e_rel rose in " +
                                     std::to_string(state_.consecutive_rollbacks) +
                                     " consecutive iterations; best drive kept (" + best +
                                     ", e_rel " + PercentText(state_.best_error_percent) + ")");
}

void CorrectionSession::RefusePending(const std::string& why) {
  if (done()) throw std::logic_error("correction session is done: no drive pending to refuse");
  Stop(SessionStatus::kRefused, RefusalMessage(state_.pending.index, why, state_.best_index,
                                               "e_rel", state_.best_error_percent));
}

void CorrectionSession::ReplaceInverse(std::shared_ptr<const FrequencyDomainInverse> inverse) {
  if (done()) throw std::logic_error("correction session is done: nothing to re-plan");
  if (!inverse || inverse->grid().record_length != state_.reference_m.size() ||
      std::abs(inverse->sample_rate_hz() - state_.sample_rate_hz) > 1e-9 * state_.sample_rate_hz) {
    throw std::invalid_argument("replacement inverse does not fit the session's record");
  }
  // A band widened by WidenBand stays widened: the replacement (a refitted model) is inverted
  // on the same band, as a resumed session's is.
  if (state_.band_high_hz > inverse->options().band_high_hz) {
    inverse = std::make_shared<const FrequencyDomainInverse>(inverse->WithBand(state_.band_high_hz));
  }
  inverse_ = std::move(inverse);
  // The nonlinear model's residuals were taken against the old model: refitted from the next
  // replay on.
  state_.nonlinear_sums = NonlinearSums{};
  state_.change_theta.resize(0);  // fitted against the old model too
  Learn();  // the learned sums stay: they are measurements, the new model is their prior
  if (state_.best_index < 0) return;  // u_0 stays as offered
  const double gamma = StepGain();
  Offer(NextDrive(gamma), state_.pending.index, gamma);
}

void RunSession(CorrectionSession& session, const ReplayFn& play,
                const std::function<void(const IterationRecord&)>& on_iteration) {
  RunUntilDone(session, play, on_iteration);
}

// ---- persistence -------------------------------------------------------------------------------

namespace {

// The text form shared with the multi-channel session (state_text.hpp).
using state_text::Reader;
using state_text::Writer;

}  // namespace

std::string SerializeSessionState(const SessionState& s) {
  Writer w;
  w.Line("schema", kStateSchema);
  w.Value("sample_rate_hz", s.sample_rate_hz);
  w.Value("limits.stroke_m", s.limits.stroke_m);
  w.Value("limits.velocity_m_s", s.limits.velocity_m_s);
  w.Value("limits.acceleration_m_s2", s.limits.acceleration_m_s2);
  w.Value("limits.force_n", s.limits.force_n);
  VisitFields(s.options, [&w](const char* name, const auto& field) {
    const std::string key = std::string("options.") + name;
    if constexpr (std::is_enum_v<std::decay_t<decltype(field)>>) {
      w.Line(key, ToString(field));
    } else {
      w.Value(key, field);
    }
  });
  WriteProgress(w, s);
  w.Value("pending.scale", s.pending.scale);
  w.Text("pending.note", s.pending.note);
  w.Value("pending.repeat", s.pending.repeat ? 1 : 0);
  w.Vector("pending.drive_m", s.pending.drive_m);
  w.Value("best_index", s.best_index);
  if (std::isinf(s.best_error_percent)) {
    w.Line("best_error_percent", "inf");
  } else {
    w.Value("best_error_percent", s.best_error_percent);
  }
  w.Vector("best_drive_m", s.best_drive_m);
  w.Vector("best_error_m", s.best_error_m);
  w.Value("history", s.history.size());
  for (const IterationRecord& r : s.history) {
    w.Value("record.index", r.index);
    w.Value("record.rel_rms_error_percent", r.metrics.rel_rms_error_percent);
    w.Value("record.peak_error_m", r.metrics.peak_error_m);
    w.Value("record.drive_peak_m", r.metrics.drive_peak_m);
    w.Value("record.gain", r.gain);
    w.Value("record.clipped", r.clipped ? 1 : 0);
    w.Value("record.drive_scale", r.drive_scale);
    w.Value("record.rolled_back", r.rolled_back ? 1 : 0);
    w.Value("record.within_scatter", r.within_scatter ? 1 : 0);
    w.Value("record.repeat", r.repeat ? 1 : 0);
    w.Text("record.note", r.note);
  }
  w.Vector("reference_m", s.reference_m);
  w.Value("learned.pairs", s.learned.pairs);
  w.Value("learned.noise", s.learned.noise);
  w.Vector("learned.cross_re", s.learned.cross.real());
  w.Vector("learned.cross_im", s.learned.cross.imag());
  w.Vector("learned.power", s.learned.power);
  w.Value("outside_pairs", s.outside_pairs);
  w.Value("band_high_hz", s.band_high_hz);
  w.Vector("measured_gains", s.measured_gains);
  w.Value("learned_frames", s.learned_frames.size());
  for (const SecantSums& f : s.learned_frames) {
    w.Value("frame.pairs", f.pairs);
    w.Value("frame.noise", f.noise);
    w.Vector("frame.cross_re", f.cross.real());
    w.Vector("frame.cross_im", f.cross.imag());
    w.Vector("frame.power", f.power);
  }
  w.Value("nonlinear.replays", s.nonlinear_sums.replays);
  w.Value("nonlinear.residual_square", s.nonlinear_sums.residual_square);
  w.Vector("nonlinear.gram", s.nonlinear_sums.gram.reshaped());
  w.Vector("nonlinear.moment", s.nonlinear_sums.moment);
  w.Vector("change.theta", s.change_theta);
  w.Value("noise_floor_percent", s.noise_floor_percent);
  w.Value("streak_excess_percent", s.streak_excess_percent);
  w.Value("best_replays", s.best_replays);
  w.Vector("best_error_sum_m", s.best_error_sum_m);
  w.Value("best_error_square_sum", s.best_error_square_sum);
  w.Value("best_rel_square_sum", s.best_rel_square_sum);
  return w.str();
}

SessionState DeserializeSessionState(const std::string& text) {
  Reader r(text, "session state");
  if (r.Rest("schema") != kStateSchema) r.Fail("schema", std::string("expected ") + kStateSchema);
  SessionState s;
  s.sample_rate_hz = r.Double("sample_rate_hz");
  s.limits.stroke_m = r.Double("limits.stroke_m");
  s.limits.velocity_m_s = r.Double("limits.velocity_m_s");
  s.limits.acceleration_m_s2 = r.Double("limits.acceleration_m_s2");
  s.limits.force_n = r.Double("limits.force_n");
  VisitFields(s.options, [&r](const char* name, auto& field) {
    const std::string key = std::string("options.") + name;
    using Field = std::remove_reference_t<decltype(field)>;
    if constexpr (std::is_same_v<Field, double>) {
      field = r.Double(key);
    } else if constexpr (std::is_same_v<Field, int>) {
      field = static_cast<int>(r.Int(key));
    } else {
      static_assert(std::is_enum_v<Field>, "a field kind VisitFields does not list");
      FromString(r.Rest(key), &field);
    }
  });
  ReadProgress(r, &s);
  s.pending.scale = r.Double("pending.scale");
  s.pending.note = r.Text("pending.note");
  s.pending.repeat = r.Bool("pending.repeat");
  s.pending.drive_m = r.Vector("pending.drive_m");
  s.best_index = static_cast<int>(r.Int("best_index"));
  s.best_error_percent = r.Double("best_error_percent");
  s.best_drive_m = r.Vector("best_drive_m");
  s.best_error_m = r.Vector("best_error_m");
  const long long records = r.Int("history");
  if (records < 0) r.Fail("history", "negative count");
  for (long long i = 0; i < records; ++i) {
    IterationRecord rec;
    rec.index = static_cast<int>(r.Int("record.index"));
    rec.metrics.rel_rms_error_percent = r.Double("record.rel_rms_error_percent");
    rec.metrics.peak_error_m = r.Double("record.peak_error_m");
    rec.metrics.drive_peak_m = r.Double("record.drive_peak_m");
    rec.gain = r.Double("record.gain");
    rec.clipped = r.Bool("record.clipped");
    rec.drive_scale = r.Double("record.drive_scale");
    rec.rolled_back = r.Bool("record.rolled_back");
    rec.within_scatter = r.Bool("record.within_scatter");
    rec.repeat = r.Bool("record.repeat");
    rec.note = r.Text("record.note");
    s.history.push_back(std::move(rec));
  }
  s.reference_m = r.Vector("reference_m");
  s.learned.pairs = static_cast<int>(r.Int("learned.pairs"));
  if (s.learned.pairs < 0) r.Fail("learned.pairs", "negative count");
  s.learned.noise = r.Double("learned.noise");
  const Eigen::VectorXd re = r.Vector("learned.cross_re");
  const Eigen::VectorXd im = r.Vector("learned.cross_im");
  s.learned.power = r.Vector("learned.power");
  if (re.size() != im.size() || re.size() != s.learned.power.size()) {
    r.Fail("learned.power", "the learned vectors differ in length");
  }
  if ((s.learned.pairs == 0) != (re.size() == 0)) {
    r.Fail("learned.pairs", "does not match the learned vectors");
  }
  s.learned.cross.resize(re.size());
  s.learned.cross.real() = re;
  s.learned.cross.imag() = im;
  s.outside_pairs = static_cast<int>(r.Int("outside_pairs"));
  if (s.outside_pairs < 0 || s.outside_pairs > s.learned.pairs) {
    r.Fail("outside_pairs", "must lie in [0, learned.pairs]");
  }
  s.band_high_hz = r.Double("band_high_hz");
  if (!(s.band_high_hz >= 0) || !std::isfinite(s.band_high_hz)) {
    r.Fail("band_high_hz", "must be finite and >= 0");
  }
  s.measured_gains = r.Vector("measured_gains");
  if (!s.measured_gains.allFinite() || (s.measured_gains.size() != 0 &&
                                        !(s.measured_gains.minCoeff() > 0 &&
                                          s.measured_gains.maxCoeff() <= 1))) {
    r.Fail("measured_gains", "must lie in (0, 1]");
  }
  const long long frames = r.Int("learned_frames");
  if (frames < 0) r.Fail("learned_frames", "negative count");
  for (long long i = 0; i < frames; ++i) {
    SecantSums f;
    f.pairs = static_cast<int>(r.Int("frame.pairs"));
    if (f.pairs <= 0) r.Fail("frame.pairs", "must be > 0");
    f.noise = r.Double("frame.noise");
    const Eigen::VectorXd fre = r.Vector("frame.cross_re");
    const Eigen::VectorXd fim = r.Vector("frame.cross_im");
    f.power = r.Vector("frame.power");
    if (fre.size() != fim.size() || fre.size() != f.power.size() || fre.size() == 0) {
      r.Fail("frame.power", "the frame's learned vectors differ in length or are empty");
    }
    f.cross.resize(fre.size());
    f.cross.real() = fre;
    f.cross.imag() = fim;
    s.learned_frames.push_back(std::move(f));
  }
  s.nonlinear_sums.replays = static_cast<int>(r.Int("nonlinear.replays"));
  if (s.nonlinear_sums.replays < 0) r.Fail("nonlinear.replays", "negative count");
  s.nonlinear_sums.residual_square = r.Double("nonlinear.residual_square");
  const Eigen::VectorXd gram = r.Vector("nonlinear.gram");
  s.nonlinear_sums.moment = r.Vector("nonlinear.moment");
  const Eigen::Index p = s.nonlinear_sums.moment.size();
  if (gram.size() != p * p || (s.nonlinear_sums.replays == 0) != (p == 0)) {
    r.Fail("nonlinear.gram", "does not match nonlinear.moment and nonlinear.replays");
  }
  s.nonlinear_sums.gram = gram.reshaped(p, p);
  s.change_theta = r.Vector("change.theta");
  s.noise_floor_percent = r.Double("noise_floor_percent");
  if (!(s.noise_floor_percent >= 0)) r.Fail("noise_floor_percent", "must be >= 0");
  s.streak_excess_percent = r.Double("streak_excess_percent");
  s.best_replays = static_cast<int>(r.Int("best_replays"));
  if (s.best_replays < 0) r.Fail("best_replays", "negative count");
  s.best_error_sum_m = r.Vector("best_error_sum_m");
  s.best_error_square_sum = r.Double("best_error_square_sum");
  s.best_rel_square_sum = r.Double("best_rel_square_sum");
  return s;
}

}  // namespace rigloop::correction
