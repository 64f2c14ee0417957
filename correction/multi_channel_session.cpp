#include "correction/multi_channel_session.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/drive_check.hpp"
#include "correction/session_rules.hpp"
#include "correction/state_text.hpp"

namespace rigloop::correction {
namespace {

constexpr const char* kStateSchema = "rigloop.multi_channel_session/6";
// /5: as /6 without options.learning.step_gain_high and step_gain_high_hz (read as 1 and 0, off:
// the behaviour /5 had).
constexpr const char* kStateSchema5 = "rigloop.multi_channel_session/5";
// /4: as /5 without options.learning.step_gain_low and step_gain_low_hz (read as 1 and 0, off:
// the behaviour /4 had).
constexpr const char* kStateSchema4 = "rigloop.multi_channel_session/4";
// /3: as /4 without options.learning.prior, prior_std_min and noise and learned.yy (read as
// uniform, 0.1, transducer and none: the behaviour /3 had).
constexpr const char* kStateSchema3 = "rigloop.multi_channel_session/3";
// /2: as /3 without options.learning.origin, origin_step_gain and origin_error_limit_percent
// (read as none, 1 and 20: the behaviour /2 had).
constexpr const char* kStateSchema2 = "rigloop.multi_channel_session/2";

// "a 0.12 %, b 0.3 %".
std::string PerChannel(const std::vector<std::string>& names, const std::vector<double>& percent) {
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < percent.size(); ++i) {
    if (i > 0) out += ", ";
    out += names[i] + " " + PercentText(percent[i]);
  }
  return out;
}

std::vector<std::string> DriveNames(const std::vector<DriveChannelLimits>& drives) {
  std::vector<std::string> names;
  for (const DriveChannelLimits& d : drives) names.push_back(d.name);
  return names;
}

void RequireValid(const std::vector<DriveChannelLimits>& drives,
                  const std::vector<std::string>& controlled, const MultiChannelOptions& options,
                  double sample_rate_hz) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument("correction options: " + error);
  if (drives.empty()) throw std::invalid_argument("correction session: no drive channels");
  if (controlled.empty()) throw std::invalid_argument("correction session: no controlled channels");
  for (const DriveChannelLimits& d : drives) {
    if (d.name.empty())
      throw std::invalid_argument("correction session: a drive channel has no name");
    if (!d.limits.Validate(&error)) {
      throw std::invalid_argument("correction session: drive channel '" + d.name +
                                  "': limits: " + error);
    }
  }
  for (const std::string& name : controlled) {
    if (name.empty())
      throw std::invalid_argument("correction session: a controlled channel has no name");
  }
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    throw std::invalid_argument("correction session: sample rate must be finite and > 0");
  }
}

// Each controlled channel's level before the drive moves: the mean of the record's first
// max(1, taper / 8) samples, where every offered drive is still within 1 % of its taper's end
// value (the ramp is (1 - cos)/2). What a channel reads at rest: 0 for an acceleration or an
// actuator displacement, the static load for a force.
Eigen::RowVectorXd RestLevel(const Eigen::Ref<const Eigen::MatrixXd>& response,
                             Eigen::Index taper_samples) {
  const Eigen::Index n = std::min(response.rows(), std::max<Eigen::Index>(1, taper_samples / 8));
  return response.topRows(n).colwise().mean();
}

// Whether iteration 0 (worst e_rel e0) is learned as the origin pair: the session's options and
// its first record decide, so a resumed session decides as the uninterrupted one.
bool UsesOrigin(const MatrixLearningOptions& learning, double e0) {
  if (learning.mode == MatrixLearningMode::kNone) return false;
  switch (learning.origin) {
    case MatrixLearningOrigin::kNone:
      return false;
    case MatrixLearningOrigin::kAlways:
      return true;
    case MatrixLearningOrigin::kAuto:
      return e0 > learning.origin_error_limit_percent;
  }
  return false;
}

// The learned sums hold the origin pair alone: the next correction is the first, learned from it.
bool OriginPairOnly(const MultiChannelSessionState& s) {
  return s.learned.pairs == 1 && !s.history.empty() &&
         UsesOrigin(s.options.learning, s.history.front().worst_percent);
}

}  // namespace

EvaluationWindow RequireUsableMultiChannelReference(
    const Eigen::Ref<const Eigen::MatrixXd>& reference, double sample_rate_hz,
    const std::vector<DriveChannelLimits>& drives, const std::vector<std::string>& controlled,
    const MultiChannelOptions& options) {
  RequireValid(drives, controlled, options, sample_rate_hz);
  RequireChannelColumns(reference, controlled, "reference refused: the reference");
  RequireFiniteChannels(reference, controlled, "reference refused");
  const EvaluationWindow window =
      RequireEvaluationWindow(reference.rows(), sample_rate_hz, options.safety.taper_s,
                              options.evaluation_begin_s, options.evaluation_end_s);
  for (Eigen::Index c = 0; c < reference.cols(); ++c) {
    if (!(reference.col(c).segment(window.begin, window.size()).norm() > 0)) {
      throw std::invalid_argument("reference refused: channel '" +
                                  controlled[static_cast<std::size_t>(c)] +
                                  "' is zero over the evaluation window");
    }
  }
  return window;
}

bool MultiChannelOptions::Validate(std::string* error) const {
  return ValidateStepRules(*this, error) && ValidateWindowAndSafety(*this, error) &&
         learning.Validate(error);
}

MultiChannelSession::MultiChannelSession(Eigen::MatrixXd reference, double sample_rate_hz,
                                         std::vector<DriveChannelLimits> drives,
                                         std::vector<std::string> controlled,
                                         const MultiChannelOptions& options,
                                         std::shared_ptr<const MultiChannelInverse> inverse,
                                         OwnDrives own_drives)
    : MultiChannelSession(
          [&] {
            MultiChannelSessionState s;
            s.reference = std::move(reference);
            s.sample_rate_hz = sample_rate_hz;
            s.drives = std::move(drives);
            s.controlled = std::move(controlled);
            s.options = options;
            s.gain = options.gain;
            return s;
          }(),
          std::move(inverse), false, own_drives) {}

MultiChannelSession MultiChannelSession::Resume(MultiChannelSessionState state,
                                                std::shared_ptr<const MultiChannelInverse> inverse,
                                                OwnDrives own_drives) {
  return MultiChannelSession(std::move(state), std::move(inverse), true, own_drives);
}

void MultiChannelSession::RequireFittingInverse(const MultiChannelInverse* inverse) const {
  if (inverse == nullptr) throw std::invalid_argument("correction session: no inverse given");
  const Eigen::Index n = state_.reference.rows();
  const auto nd = static_cast<Eigen::Index>(state_.drives.size());
  const auto nr = static_cast<Eigen::Index>(state_.controlled.size());
  if (inverse->drives() != nd || inverse->responses() != nr) {
    throw std::invalid_argument("correction session: the inverse is for " +
                                std::to_string(inverse->drives()) + " drive and " +
                                std::to_string(inverse->responses()) +
                                " controlled channels, the session has " + std::to_string(nd) +
                                " (" + JoinNames(DriveNames(state_.drives)) + ") and " +
                                std::to_string(nr) + " (" + JoinNames(state_.controlled) + ")");
  }
  if (n != inverse->grid().record_length) {
    throw std::invalid_argument("correction session: the reference has " + std::to_string(n) +
                                " samples, the inverse was built for " +
                                std::to_string(inverse->grid().record_length));
  }
  if (!core::SameSampleRate(inverse->sample_rate_hz(), state_.sample_rate_hz)) {
    std::ostringstream out;
    out << "correction session: the reference is at " << state_.sample_rate_hz
        << " Hz, the inverse was built for " << inverse->sample_rate_hz() << " Hz";
    throw std::invalid_argument(out.str());
  }
}

MultiChannelSession::MultiChannelSession(MultiChannelSessionState state,
                                         std::shared_ptr<const MultiChannelInverse> inverse,
                                         bool resumed, OwnDrives own_drives)
    : state_(std::move(state)),
      inverse_(std::move(inverse)),
      effective_(inverse_),
      own_drives_(own_drives) {
  if (!inverse_) throw std::invalid_argument("correction session: no inverse given");
  window_ = RequireUsableMultiChannelReference(state_.reference, state_.sample_rate_hz,
                                               state_.drives, state_.controlled, state_.options);
  taper_samples_ = TaperSamples(state_.options.safety.taper_s, state_.sample_rate_hz);
  RequireFittingInverse(inverse_.get());
  const Eigen::Index n = state_.reference.rows();
  const auto nd = static_cast<Eigen::Index>(state_.drives.size());
  const auto nr = static_cast<Eigen::Index>(state_.controlled.size());
  if ((state_.options.initial_drive == InitialDrive::kReference ||
       state_.options.initial_around_reference) &&
      nd != nr) {
    throw std::invalid_argument(
        "correction session: initial_drive reference and initial_around_reference take the "
        "reference as a drive and need as many drive as controlled channels (" +
        std::to_string(nd) + " and " + std::to_string(nr) + ")");
  }
  if (state_.options.learning.mode != MatrixLearningMode::kNone &&
      !(inverse_->StopFrequencyHz() < 0.5 * state_.sample_rate_hz)) {
    std::ostringstream out;
    out << "correction session: learning.mode " << ToString(state_.options.learning.mode)
        << " measures the noise above the inverse's stop frequency (" << inverse_->StopFrequencyHz()
        << " Hz), which must lie below fs/2; lower inverse.band_high_hz or use learning.mode none";
    throw std::invalid_argument(out.str());
  }
  if (resumed) {
    if (state_.status == SessionStatus::kRunning &&
        (state_.pending.drive_m.rows() != n || state_.pending.drive_m.cols() != nd)) {
      throw std::invalid_argument(
          "correction session: the saved pending drive has the wrong shape");
    }
    if (state_.best_index >= 0 &&
        (state_.best_drive_m.rows() != n || state_.best_drive_m.cols() != nd ||
         state_.best_error.rows() != n || state_.best_error.cols() != nr ||
         static_cast<Eigen::Index>(state_.best_channel_percent.size()) != nr)) {
      throw std::invalid_argument(
          "correction session: the saved best drive or error has the wrong shape");
    }
    if (!state_.learned.empty()) {
      const Eigen::Index bins = inverse_->grid().bins();
      const MatrixSecantSums& l = state_.learned;
      const bool broyden = state_.options.learning.mode == MatrixLearningMode::kBroyden;
      const bool fits =
          state_.options.learning.mode != MatrixLearningMode::kNone && l.noise.size() == nr &&
          (broyden ? (l.g.rows() == bins && l.g.cols() == nr * nd)
                   : (l.uu.rows() == bins && l.uu.cols() == nd * nd && l.yu.rows() == bins &&
                      l.yu.cols() == nr * nd &&
                      (state_.options.learning.noise != MatrixLearningNoise::kResidual ||
                       (l.yy.rows() == bins && l.yy.cols() == nr))));
      if (!fits) {
        throw std::invalid_argument(
            "correction session: the saved learned sums do not fit the inverse or the mode");
      }
    }
    Learn();
    return;
  }
  if (state_.options.initial_drive == InitialDrive::kReference) {
    Offer(state_.reference, 0, 0.0);
  } else if (state_.options.initial_around_reference) {
    // As CorrectionSession: the model's predicted error of playing r, tapered, corrected once.
    Eigen::MatrixXd predicted_error = state_.reference - inverse_->ApplyModel(state_.reference);
    for (Eigen::Index c = 0; c < nr; ++c) ApplyCosineTaper(predicted_error.col(c), taper_samples_);
    Offer(inverse_->Update(state_.reference, predicted_error, 1.0), 0, 0.0);
  } else {
    Eigen::MatrixXd r = state_.reference;
    for (Eigen::Index c = 0; c < nr; ++c) ApplyCosineTaper(r.col(c), taper_samples_);
    Offer(inverse_->Update(Eigen::MatrixXd::Zero(n, nd), r, 1.0), 0, 0.0);
  }
}

const MultiChannelPendingDrive& MultiChannelSession::pending() const {
  if (done()) throw std::logic_error("correction session is done: no drive pending");
  return state_.pending;
}

void MultiChannelSession::Learn() {
  effective_ = inverse_;
  if (state_.options.learning.mode == MatrixLearningMode::kNone || state_.learned.empty()) return;
  effective_ = std::make_shared<const MultiChannelInverse>(inverse_->WithModelResponse(
      LearnedMatrixResponse(*inverse_, state_.options.learning, state_.learned)));
}

double MultiChannelSession::StepGain() const {
  const MatrixLearningOptions& learning = state_.options.learning;
  if (learning.mode == MatrixLearningMode::kNone || state_.learned.empty()) return state_.gain;
  // The origin pair is the first one when it is learned: one pair is the origin's alone.
  return state_.gain *
         (OriginPairOnly(state_) ? learning.origin_step_gain : learning.step_gain);
}

bool MultiChannelSession::LowBandStepGain() const {
  const MatrixLearningOptions& learning = state_.options.learning;
  return learning.mode != MatrixLearningMode::kNone && !state_.learned.empty() &&
         learning.step_gain_low_hz > 0 && !OriginPairOnly(state_);
}

bool MultiChannelSession::HighBandStepGain() const {
  const MatrixLearningOptions& learning = state_.options.learning;
  return learning.mode != MatrixLearningMode::kNone && !state_.learned.empty() &&
         learning.step_gain_high_hz > 0;
}

void MultiChannelSession::OfferCorrection(int index) {
  Eigen::MatrixXd error = state_.best_error;
  for (Eigen::Index c = 0; c < error.cols(); ++c) ApplyCosineTaper(error.col(c), taper_samples_);
  const double gamma = StepGain();
  const bool low_band = LowBandStepGain();
  const bool high_band = HighBandStepGain();
  if (!low_band && !high_band) {
    Offer(effective_->Update(state_.best_drive_m, error, gamma), index, gamma);
    return;
  }
  // gamma x step_gain_low below step_gain_low_hz, gamma x step_gain from 2 Hz above it, a
  // raised cosine between; then x step_gain_high from 10 Hz above step_gain_high_hz, a raised
  // cosine between (the record's gain is gamma).
  const MatrixLearningOptions& learning = state_.options.learning;
  const double low = state_.gain * learning.step_gain_low;
  const Eigen::VectorXd f = effective_->grid().FrequenciesHz(state_.sample_rate_hz);
  Eigen::VectorXd per_bin = Eigen::VectorXd::Constant(f.size(), gamma);
  for (Eigen::Index k = 0; k < f.size(); ++k) {
    if (low_band) {
      const double x = (f[k] - learning.step_gain_low_hz) / kStepGainLowTransitionHz;
      const double w = x <= 0 ? 1.0 : (x >= 1 ? 0.0 : 0.5 * (1.0 + std::cos(std::numbers::pi * x)));
      per_bin[k] = gamma + (low - gamma) * w;
    }
    if (high_band) {
      const double z = (f[k] - learning.step_gain_high_hz) / kStepGainHighTransitionHz;
      const double v = z <= 0 ? 0.0 : (z >= 1 ? 1.0 : 0.5 * (1.0 - std::cos(std::numbers::pi * z)));
      per_bin[k] *= 1.0 + (learning.step_gain_high - 1.0) * v;
    }
  }
  Offer(effective_->Update(state_.best_drive_m, error, per_bin), index, gamma);
}

void MultiChannelSession::Stop(SessionStatus status, const std::string& message) {
  state_.status = status;
  state_.message = message;
  state_.pending = MultiChannelPendingDrive{};
}

void MultiChannelSession::Offer(const Eigen::MatrixXd& raw_drive, int index, double gain,
                                bool own) {
  MultiChannelPendingDrive next;
  next.index = index;
  next.gain = gain;
  next.drive_m.resize(raw_drive.rows(), raw_drive.cols());
  for (std::size_t c = 0; c < state_.drives.size(); ++c) {
    const auto col = static_cast<Eigen::Index>(c);
    SafeDrive safe = MakeSafeDrive(raw_drive.col(col), state_.sample_rate_hz,
                                   state_.drives[c].limits, state_.options.safety);
    if (safe.refused) {
      const std::string why = "iteration " + std::to_string(index) + ": drive channel '" +
                              state_.drives[c].name + "': " + safe.message;
      if (own && own_drives_ == OwnDrives::kReplaced) {
        // Never played: the caller's drive takes its place (OfferDrive) or it refuses.
        MultiChannelPendingDrive rest;
        rest.index = index;
        rest.gain = gain;
        rest.drive_m = Eigen::MatrixXd::Zero(raw_drive.rows(), raw_drive.cols());
        rest.scale.assign(state_.drives.size(), 1.0);
        rest.note = "the session's own candidate, to be replaced: " + why;
        state_.pending = std::move(rest);
        return;
      }
      Stop(SessionStatus::kRefused, why);
      return;
    }
    next.drive_m.col(col) = safe.drive_m;
    next.scale.push_back(safe.scale);
    if (safe.clipped) {
      next.clipped = true;
      if (!next.note.empty()) next.note += "; ";
      next.note += "drive channel '" + state_.drives[c].name + "': " + safe.message;
    }
  }
  state_.pending = std::move(next);
}

MultiChannelRecord MultiChannelSession::SubmitResponse(
    const Eigen::Ref<const Eigen::MatrixXd>& response) {
  if (done()) throw std::logic_error("correction session is done: no response expected");
  RequireChannelColumns(response, state_.controlled, "the response");
  const Eigen::Index n = state_.reference.rows();
  if (response.rows() != n) {
    throw std::invalid_argument("the response has " + std::to_string(response.rows()) +
                                " samples, the drive had " + std::to_string(n));
  }
  RequireFiniteChannels(response, state_.controlled, "the response");

  const MultiChannelPendingDrive played = state_.pending;
  MultiChannelRecord record;
  record.index = played.index;
  record.metrics =
      ComputeChannelMetrics(state_.reference, response, played.drive_m, window_, state_.controlled);
  record.worst_percent = record.metrics.WorstPercent();
  record.gain = played.gain;
  record.clipped = played.clipped;
  record.note = played.note;
  const double e = record.worst_percent;
  const MultiChannelOptions& opt = state_.options;
  const int k = played.index;
  if (opt.learning.mode != MatrixLearningMode::kNone && state_.best_index >= 0) {
    // The step from the best iteration b this drive was computed from: (u_k - u_b, y_k - y_b),
    // y_b = r - e_b. A rolled-back step teaches as much as a kept one.
    AddMatrixSecantPair(*inverse_, opt.learning, played.drive_m - state_.best_drive_m,
                        state_.best_error - (state_.reference - response), &state_.learned);
  } else if (UsesOrigin(opt.learning, record.worst_percent)) {
    // Iteration 0 as a step from the rig at rest: (u_0 - 0, y_0 - y_rest).
    AddMatrixSecantPair(*inverse_, opt.learning, played.drive_m,
                        response.rowwise() - RestLevel(response, taper_samples_), &state_.learned);
  }

  if (state_.best_index < 0 || e < state_.best_error_percent) {
    const bool first = state_.best_index < 0;
    const double improvement =
        first ? 1.0 : (state_.best_error_percent - e) / state_.best_error_percent;
    state_.best_index = k;
    state_.best_error_percent = e;
    state_.best_channel_percent = record.metrics.rel_rms_error_percent;
    state_.best_drive_m = played.drive_m;
    state_.best_error = state_.reference - response;
    state_.consecutive_rollbacks = 0;
    if (opt.learning.mode != MatrixLearningMode::kNone && !first) {
      // As for one channel: a kept step was learned from, so gamma grows back towards the
      // configured gain by one halving.
      state_.gain = std::min(opt.gain, state_.gain / opt.gain_reduction);
    }
    state_.history.push_back(record);
    const std::string channels =
        " (" + PerChannel(state_.controlled, state_.best_channel_percent) + ")";
    if (e <= opt.tolerance_percent) {
      Stop(SessionStatus::kConverged, "converged: every channel's e_rel <= tolerance " +
                                          PercentText(opt.tolerance_percent) + " at iteration " +
                                          std::to_string(k) + channels);
    } else if (!first && improvement < opt.stall_threshold) {
      Stop(SessionStatus::kStalled, "stalled: the worst e_rel " + PercentText(e) +
                                        " improved by only " + PercentText(100.0 * improvement) +
                                        " (relative) at iteration " + std::to_string(k) + channels);
    } else if (k >= opt.max_iterations) {
      Stop(SessionStatus::kMaxIterations, "maximum iterations reached: worst e_rel " + PercentText(e) +
                                              " at iteration " + std::to_string(k) + channels);
    }
  } else {
    record.rolled_back = true;
    state_.history.push_back(record);
    ++state_.consecutive_rollbacks;
    state_.gain *= opt.gain_reduction;
    const std::string best = "best drive kept (iteration " + std::to_string(state_.best_index) +
                             ", worst e_rel " + PercentText(state_.best_error_percent) + ")";
    if (state_.consecutive_rollbacks >= opt.max_consecutive_rollbacks) {
      Stop(SessionStatus::kDiverged, "diverged: the worst e_rel rose in " +
                                         std::to_string(state_.consecutive_rollbacks) +
                                         " consecutive iterations; " + best);
    } else if (k >= opt.max_iterations) {
      Stop(SessionStatus::kMaxIterations, "maximum iterations reached: " + best);
    }
  }
  if (!done()) {
    Learn();
    OfferCorrection(k + 1);
  }
  return record;
}

void MultiChannelSession::RefusePending(const std::string& why) {
  if (done()) throw std::logic_error("correction session is done: no drive pending to refuse");
  Stop(SessionStatus::kRefused, RefusalMessage(state_.pending.index, why, state_.best_index,
                                               "worst e_rel", state_.best_error_percent));
}

void MultiChannelSession::OfferDrive(const Eigen::MatrixXd& raw_drive) {
  if (done()) throw std::logic_error("correction session is done: no drive pending to replace");
  if (raw_drive.rows() != state_.reference.rows() ||
      raw_drive.cols() != static_cast<Eigen::Index>(state_.drives.size())) {
    throw std::invalid_argument(
        "correction session: the drive offered is " + std::to_string(raw_drive.rows()) + " x " +
        std::to_string(raw_drive.cols()) + ", not the pending drive's " +
        std::to_string(state_.reference.rows()) + " x " + std::to_string(state_.drives.size()));
  }
  if (!raw_drive.allFinite()) {
    throw std::invalid_argument("correction session: the drive offered holds NaN or inf");
  }
  Offer(raw_drive, state_.pending.index, state_.pending.gain, false);
}

void MultiChannelSession::ReplaceInverse(std::shared_ptr<const MultiChannelInverse> inverse) {
  if (done()) throw std::logic_error("correction session is done: nothing to re-plan");
  RequireFittingInverse(inverse.get());
  inverse_ = std::move(inverse);
  Learn();  // the learned sums stay: they are measurements, the new model is their prior
  if (state_.best_index < 0) return;  // u_0 stays as offered
  OfferCorrection(state_.pending.index);
}

void RunMultiChannelSession(MultiChannelSession& session, const MultiChannelReplayFn& play,
                            const std::function<void(const MultiChannelRecord&)>& on_iteration) {
  RunUntilDone(session, play, on_iteration);
}

// ---- persistence -------------------------------------------------------------------------------

namespace {

void WriteDoubles(state_text::Writer& w, const std::string& key, const std::vector<double>& v) {
  w.Vector(key, Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())));
}

std::vector<double> ReadDoubles(state_text::Reader& r, const std::string& key) {
  const Eigen::VectorXd v = r.Vector(key);
  return std::vector<double>(v.data(), v.data() + v.size());
}

void WriteLimits(state_text::Writer& w, const std::string& prefix, const core::RigLimits& l) {
  w.Value(prefix + ".stroke_m", l.stroke_m);
  w.Value(prefix + ".velocity_m_s", l.velocity_m_s);
  w.Value(prefix + ".acceleration_m_s2", l.acceleration_m_s2);
  w.Value(prefix + ".force_n", l.force_n);
}

core::RigLimits ReadLimits(state_text::Reader& r, const std::string& prefix) {
  core::RigLimits l;
  l.stroke_m = r.Double(prefix + ".stroke_m");
  l.velocity_m_s = r.Double(prefix + ".velocity_m_s");
  l.acceleration_m_s2 = r.Double(prefix + ".acceleration_m_s2");
  l.force_n = r.Double(prefix + ".force_n");
  return l;
}

void WriteComplex(state_text::Writer& w, const std::string& key, const Eigen::MatrixXcd& m) {
  w.Matrix(key + "_re", m.real());
  w.Matrix(key + "_im", m.imag());
}

Eigen::MatrixXcd ReadComplex(state_text::Reader& r, const std::string& key) {
  const Eigen::MatrixXd re = r.Matrix(key + "_re");
  const Eigen::MatrixXd im = r.Matrix(key + "_im");
  if (re.rows() != im.rows() || re.cols() != im.cols()) {
    r.Fail(key + "_im", "differs in shape from " + key + "_re");
  }
  Eigen::MatrixXcd m(re.rows(), re.cols());
  m.real() = re;
  m.imag() = im;
  return m;
}

// Channel counts and record lengths beyond these are damage, not a rig.
constexpr long long kMaxChannels = 4096;
constexpr long long kMaxRecords = 1000000;

}  // namespace

std::string SerializeMultiChannelState(const MultiChannelSessionState& s) {
  state_text::Writer w;
  w.Line("schema", kStateSchema);
  w.Value("sample_rate_hz", s.sample_rate_hz);
  w.Value("drives", s.drives.size());
  for (const DriveChannelLimits& d : s.drives) {
    w.Text("drive.name", d.name);
    WriteLimits(w, "drive.limits", d.limits);
  }
  w.Value("controlled", s.controlled.size());
  for (const std::string& name : s.controlled) w.Text("controlled.name", name);
  const MultiChannelOptions& o = s.options;
  w.Value("options.gain", o.gain);
  w.Value("options.tolerance_percent", o.tolerance_percent);
  w.Value("options.stall_threshold", o.stall_threshold);
  w.Value("options.max_iterations", o.max_iterations);
  w.Value("options.max_consecutive_rollbacks", o.max_consecutive_rollbacks);
  w.Value("options.gain_reduction", o.gain_reduction);
  w.Line("options.initial_drive", ToString(o.initial_drive));
  w.Value("options.initial_around_reference", o.initial_around_reference ? 1 : 0);
  w.Value("options.evaluation_begin_s", o.evaluation_begin_s);
  w.Value("options.evaluation_end_s", o.evaluation_end_s);
  w.Value("options.safety.taper_s", o.safety.taper_s);
  w.Value("options.safety.margin", o.safety.margin);
  w.Line("options.safety.policy", ToString(o.safety.policy));
  w.Line("options.learning.mode", ToString(o.learning.mode));
  w.Value("options.learning.forgetting", o.learning.forgetting);
  w.Value("options.learning.smoothing_bins", o.learning.smoothing_bins);
  w.Value("options.learning.prior_std", o.learning.prior_std);
  w.Value("options.learning.step_gain", o.learning.step_gain);
  w.Line("options.learning.origin", ToString(o.learning.origin));
  w.Value("options.learning.origin_step_gain", o.learning.origin_step_gain);
  w.Value("options.learning.origin_error_limit_percent", o.learning.origin_error_limit_percent);
  w.Line("options.learning.prior", ToString(o.learning.prior));
  w.Value("options.learning.prior_std_min", o.learning.prior_std_min);
  w.Line("options.learning.noise", ToString(o.learning.noise));
  w.Value("options.learning.step_gain_low", o.learning.step_gain_low);
  w.Value("options.learning.step_gain_low_hz", o.learning.step_gain_low_hz);
  w.Value("options.learning.step_gain_high", o.learning.step_gain_high);
  w.Value("options.learning.step_gain_high_hz", o.learning.step_gain_high_hz);
  WriteProgress(w, s);
  WriteDoubles(w, "pending.scale", s.pending.scale);
  w.Text("pending.note", s.pending.note);
  w.Matrix("pending.drive_m", s.pending.drive_m);
  w.Value("best_index", s.best_index);
  w.Double("best_error_percent", s.best_error_percent);
  WriteDoubles(w, "best_channel_percent", s.best_channel_percent);
  w.Matrix("best_drive_m", s.best_drive_m);
  w.Matrix("best_error", s.best_error);
  w.Value("history", s.history.size());
  for (const MultiChannelRecord& r : s.history) {
    w.Value("record.index", r.index);
    WriteDoubles(w, "record.rel_rms_error_percent", r.metrics.rel_rms_error_percent);
    WriteDoubles(w, "record.peak_error", r.metrics.peak_error);
    WriteDoubles(w, "record.drive_peak_m", r.metrics.drive_peak_m);
    w.Value("record.worst_percent", r.worst_percent);
    w.Value("record.gain", r.gain);
    w.Value("record.clipped", r.clipped ? 1 : 0);
    w.Value("record.rolled_back", r.rolled_back ? 1 : 0);
    w.Text("record.note", r.note);
  }
  w.Matrix("reference", s.reference);
  w.Value("learned.pairs", s.learned.pairs);
  w.Vector("learned.noise", s.learned.noise);
  WriteComplex(w, "learned.uu", s.learned.uu);
  WriteComplex(w, "learned.yu", s.learned.yu);
  WriteComplex(w, "learned.g", s.learned.g);
  w.Matrix("learned.yy", s.learned.yy);
  return w.str();
}

MultiChannelSessionState DeserializeMultiChannelState(const std::string& text) {
  state_text::Reader r(text, "multi-channel session state");
  const std::string schema = r.Rest("schema");
  if (schema != kStateSchema && schema != kStateSchema5 && schema != kStateSchema4 &&
      schema != kStateSchema3 && schema != kStateSchema2) {
    r.Fail("schema", std::string("expected ") + kStateSchema + " (or " + kStateSchema5 + ", " +
                         kStateSchema4 + ", " + kStateSchema3 + ", " + kStateSchema2 + ")");
  }
  const bool since5 = schema == kStateSchema || schema == kStateSchema5;
  const bool since4 = since5 || schema == kStateSchema4;
  MultiChannelSessionState s;
  s.sample_rate_hz = r.Double("sample_rate_hz");
  const long long drives = r.Count("drives", kMaxChannels);
  for (long long i = 0; i < drives; ++i) {
    DriveChannelLimits d;
    d.name = r.Text("drive.name");
    d.limits = ReadLimits(r, "drive.limits");
    s.drives.push_back(std::move(d));
  }
  const long long controlled = r.Count("controlled", kMaxChannels);
  for (long long i = 0; i < controlled; ++i) s.controlled.push_back(r.Text("controlled.name"));
  MultiChannelOptions& o = s.options;
  o.gain = r.Double("options.gain");
  o.tolerance_percent = r.Double("options.tolerance_percent");
  o.stall_threshold = r.Double("options.stall_threshold");
  o.max_iterations = static_cast<int>(r.Int("options.max_iterations"));
  o.max_consecutive_rollbacks = static_cast<int>(r.Int("options.max_consecutive_rollbacks"));
  o.gain_reduction = r.Double("options.gain_reduction");
  o.initial_drive = InitialDriveFromString(r.Rest("options.initial_drive"));
  o.initial_around_reference = r.Bool("options.initial_around_reference");
  o.evaluation_begin_s = r.Double("options.evaluation_begin_s");
  o.evaluation_end_s = r.Double("options.evaluation_end_s");
  o.safety.taper_s = r.Double("options.safety.taper_s");
  o.safety.margin = r.Double("options.safety.margin");
  o.safety.policy = SafetyPolicyFromString(r.Rest("options.safety.policy"));
  o.learning.mode = MatrixLearningModeFromString(r.Rest("options.learning.mode"));
  o.learning.forgetting = r.Double("options.learning.forgetting");
  o.learning.smoothing_bins = static_cast<int>(r.Int("options.learning.smoothing_bins"));
  o.learning.prior_std = r.Double("options.learning.prior_std");
  o.learning.step_gain = r.Double("options.learning.step_gain");
  if (schema != kStateSchema2) {
    o.learning.origin = MatrixLearningOriginFromString(r.Rest("options.learning.origin"));
    o.learning.origin_step_gain = r.Double("options.learning.origin_step_gain");
    o.learning.origin_error_limit_percent = r.Double("options.learning.origin_error_limit_percent");
  } else {
    o.learning.origin = MatrixLearningOrigin::kNone;
    o.learning.origin_step_gain = 1.0;
    o.learning.origin_error_limit_percent = 20.0;
  }
  if (since4) {
    o.learning.prior = MatrixLearningPriorFromString(r.Rest("options.learning.prior"));
    o.learning.prior_std_min = r.Double("options.learning.prior_std_min");
    o.learning.noise = MatrixLearningNoiseFromString(r.Rest("options.learning.noise"));
  } else {
    o.learning.prior = MatrixLearningPrior::kUniform;
    o.learning.prior_std_min = 0.1;
    o.learning.noise = MatrixLearningNoise::kTransducer;
  }
  if (since5) {
    o.learning.step_gain_low = r.Double("options.learning.step_gain_low");
    o.learning.step_gain_low_hz = r.Double("options.learning.step_gain_low_hz");
  } else {
    o.learning.step_gain_low = 1.0;
    o.learning.step_gain_low_hz = 0.0;
  }
  if (schema == kStateSchema) {
    o.learning.step_gain_high = r.Double("options.learning.step_gain_high");
    o.learning.step_gain_high_hz = r.Double("options.learning.step_gain_high_hz");
  } else {
    o.learning.step_gain_high = 1.0;
    o.learning.step_gain_high_hz = 0.0;
  }
  ReadProgress(r, &s);
  s.pending.scale = ReadDoubles(r, "pending.scale");
  s.pending.note = r.Text("pending.note");
  s.pending.drive_m = r.Matrix("pending.drive_m");
  s.best_index = static_cast<int>(r.Int("best_index"));
  s.best_error_percent = r.Double("best_error_percent");
  s.best_channel_percent = ReadDoubles(r, "best_channel_percent");
  s.best_drive_m = r.Matrix("best_drive_m");
  s.best_error = r.Matrix("best_error");
  const long long records = r.Count("history", kMaxRecords);
  for (long long i = 0; i < records; ++i) {
    MultiChannelRecord rec;
    rec.index = static_cast<int>(r.Int("record.index"));
    rec.metrics.rel_rms_error_percent = ReadDoubles(r, "record.rel_rms_error_percent");
    rec.metrics.peak_error = ReadDoubles(r, "record.peak_error");
    rec.metrics.drive_peak_m = ReadDoubles(r, "record.drive_peak_m");
    rec.worst_percent = r.Double("record.worst_percent");
    rec.gain = r.Double("record.gain");
    rec.clipped = r.Bool("record.clipped");
    rec.rolled_back = r.Bool("record.rolled_back");
    rec.note = r.Text("record.note");
    s.history.push_back(std::move(rec));
  }
  s.reference = r.Matrix("reference");
  s.learned.pairs = static_cast<int>(r.Int("learned.pairs"));
  if (s.learned.pairs < 0) r.Fail("learned.pairs", "negative count");
  s.learned.noise = r.Vector("learned.noise");
  s.learned.uu = ReadComplex(r, "learned.uu");
  s.learned.yu = ReadComplex(r, "learned.yu");
  s.learned.g = ReadComplex(r, "learned.g");
  if (since4) s.learned.yy = r.Matrix("learned.yy");
  if ((s.learned.pairs == 0) != (s.learned.noise.size() == 0)) {
    r.Fail("learned.pairs", "does not match the learned vectors");
  }
  return s;
}

}  // namespace rigloop::correction
