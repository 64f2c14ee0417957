#include "services/campaign/campaign.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <tuple>

#include "core/checksum.hpp"
#include "core/drive_check.hpp"
#include "core/model_selection.hpp"
#include "correction/drive_safety.hpp"
#include "correction/reference_synthesis.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {
namespace {

using Clock = std::chrono::steady_clock;

// A stop request (SIGINT/SIGTERM) seen where no replay is under way.
struct Stopped : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The rig refused to play a drive on its limits: every rig says so with "drive refused: " (the
// rig node's and the bridge's drive check, rig_sim::Plant's, the simulator's motion guard), and
// nothing of the drive was played. Other rejections (a response file the bridge refuses, a
// controller's interlock) are failures the campaign can be resumed after.
struct DriveRefused : std::runtime_error {
  using std::runtime_error::runtime_error;
};
constexpr std::string_view kDriveRefused = "drive refused: ";

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string FrfJson(const correction::FrfEstimate& frf, double threshold, double coherent_hz_low,
                    double coherent_hz_high) {
  std::ostringstream out;
  out.precision(17);
  out << "{\"spec\":\"frf\",\"structure\":\"frf-h1\",\"segments\":" << frf.segments
      << ",\"segment_length\":" << (frf.frequency_hz.size() - 1) * 2
      << ",\"coherence_threshold\":" << threshold << ",\"coherent_band_hz\":[" << coherent_hz_low
      << "," << coherent_hz_high << "]}";
  return out.str();
}

// G of a given model, and its name, fit, JSON and G on the H1 bins into *result.
correction::FrequencyResponseFn GivenModel(const SavedModel& model, double fs,
                                           const correction::WelchOptions& welch,
                                           CampaignResult* result) {
  result->model_spec = model.spec;
  result->model_fit = model.fit;
  result->model_json = model.json;
  correction::FrequencyResponseFn g = ModelFrequencyResponse(model.coefficients);
  const Eigen::Index bins = welch.segment_length / 2 + 1;
  result->model_frequency_hz = Eigen::VectorXd::LinSpaced(bins, 0.0, 0.5 * fs);
  result->model_response = g(result->model_frequency_hz * (2.0 * std::numbers::pi / fs));
  return g;
}

}  // namespace

std::string ToString(CorrectionMethod method) {
  return method == CorrectionMethod::kParametric ? "parametric" : "frf";
}

CorrectionMethod CorrectionMethodFromString(const std::string& name) {
  if (name == "parametric") return CorrectionMethod::kParametric;
  if (name == "frf") return CorrectionMethod::kFrf;
  throw std::invalid_argument("unknown correction method '" + name + "' (expected parametric or frf)");
}

std::string ToString(TrajectoryIdentification mode) {
  switch (mode) {
    case TrajectoryIdentification::kRest:
      return "rest";
    case TrajectoryIdentification::kSuperposed:
      return "superposed";
    case TrajectoryIdentification::kAuto:
      return "auto";
    case TrajectoryIdentification::kPair:
      return "pair";
  }
  return "unknown";
}

TrajectoryIdentification TrajectoryIdentificationFromString(const std::string& name) {
  if (name == "rest") return TrajectoryIdentification::kRest;
  if (name == "superposed") return TrajectoryIdentification::kSuperposed;
  if (name == "auto") return TrajectoryIdentification::kAuto;
  if (name == "pair") return TrajectoryIdentification::kPair;
  throw std::invalid_argument("unknown trajectory identification '" + name +
                              "' (expected rest, superposed, auto or pair)");
}

bool CampaignSettings::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (campaign_id.empty()) return fail("campaign_id must not be empty");
  if (method == CorrectionMethod::kParametric && candidates.empty()) {
    return fail("the parametric method needs at least one candidate structure");
  }
  try {
    (void)core::CheckModelSpecs(candidates, core::DataShape{});  // the specs alone
  } catch (const std::invalid_argument& e) {
    return fail(std::string("candidates: ") + e.what());
  }
  if (!(estimation_fraction > 0.1 && estimation_fraction < 1.0)) {
    return fail("estimation_fraction must lie in (0.1, 1)");
  }
  if (!(coherence_threshold > 0 && coherence_threshold < 1)) {
    return fail("coherence_threshold must lie in (0, 1)");
  }
  if (!(measurement_noise_rms_m >= 0)) return fail("measurement_noise_rms_m must be >= 0");
  if (!(trajectory_level_m > 0) || !std::isfinite(trajectory_level_m)) {
    return fail("identification.trajectory_level_m must be finite and > 0");
  }
  if (!(trajectory_drift_limit >= 1) || !std::isfinite(trajectory_drift_limit)) {
    return fail("identification.trajectory_drift_limit must be finite and >= 1");
  }
  if (!(harmonics_level_m > 0) || !std::isfinite(harmonics_level_m)) {
    return fail("inverse.harmonics.level_m must be finite and > 0");
  }
  if (!(harmonics_from_hz >= 0) || !(harmonics_from_hz <= inverse.band_high_hz)) {
    return fail("inverse.harmonics.from_hz must lie in [0, inverse.band_high_hz]");
  }
  if (harmonics == correction::LearningOrigin::kSteady) {
    // The band follows the error where the content drifts; steady is the nonlinear model's.
    return fail("inverse.harmonics.use must be none, drifting or always");
  }
  std::string inner;
  if (!harmonic_band.Validate(&inner)) return fail("inverse.harmonics." + inner);
  if (!correction.Validate(&inner)) return fail("correction: " + inner);
  if (!welch.Validate(&inner)) return fail("welch: " + inner);
  // Each refitted model replaces the inverse, and a replaced inverse starts the nonlinear model's
  // sums anew (its branch is fitted through G), so no correction would come from it. steady (the
  // default) is left out with update_model (SessionOptions).
  if (update_model && correction.nonlinear.use != correction::LearningOrigin::kNone &&
      correction.nonlinear.use != correction::LearningOrigin::kSteady) {
    return fail("update_model: true cannot be combined with correction.nonlinear.use: " +
                correction::ToString(correction.nonlinear.use) +
                " (each refitted model would discard the nonlinear model's fit)");
  }
  return true;
}

double IdentificationMemoryBytes(const CampaignSettings& settings, double sample_rate_hz) {
  return settings.excitation.duration_s * sample_rate_hz * kIdentificationBytesPerSample;
}

void RequireWithinBounds(const CampaignSettings& settings, double sample_rate_hz) {
  const double duration = settings.excitation.duration_s;
  if (duration > kMaxIdentificationDuration_s) {
    std::ostringstream out;
    out.precision(10);
    const double samples = duration * sample_rate_hz;
    out << "identification.duration_s = " << duration << " s is beyond the "
        << kMaxIdentificationDuration_s << " s bound: " << std::fixed << std::setprecision(0)
        << samples << " samples at " << sample_rate_hz << " Hz would take about "
        << std::setprecision(1) << IdentificationMemoryBytes(settings, sample_rate_hz) / 1e9
        << " GB of memory and " << samples * 1e-4 / 60.0
        << " min of fitting (30 s, the default, fits the MSP25 to 89 %)";
    throw std::invalid_argument(out.str());
  }
}

void RequireFittableCandidates(const CampaignSettings& settings, double sample_rate_hz) {
  if (settings.method != CorrectionMethod::kParametric) return;
  // The split of the identification run that Identify below makes.
  const auto samples =
      static_cast<Eigen::Index>(std::lround(settings.excitation.duration_s * sample_rate_hz));
  const auto estimation = static_cast<Eigen::Index>(settings.estimation_fraction * samples);
  std::vector<core::ModelSpec> specs;
  try {
    specs = core::CheckModelSpecs(settings.candidates, core::DataShape{estimation, 1, 1});
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("candidates: " + std::string(e.what()));
  }
  for (const core::ModelSpec& spec : specs) {
    // The polynomial families' orders are counts of coefficients but for the delay (last).
    if (core::FindModelFamily(spec).order_count == 0) continue;
    Eigen::Index parameters = 0;
    for (std::size_t i = 0; i + 1 < spec.orders.size(); ++i) parameters += spec.orders[i];
    if (parameters * kMinSamplesPerParameter > estimation) {
      throw std::invalid_argument(
          "candidates: model '" + spec.text + "' has " + std::to_string(parameters) +
          " parameters, more than 1/" + std::to_string(kMinSamplesPerParameter) + " of the " +
          std::to_string(estimation) + " estimation samples of the identification run (at most " +
          std::to_string(estimation / kMinSamplesPerParameter) + ")");
    }
  }
}

void RequireResumedReference(const correction::SessionState& state,
                             const Eigen::VectorXd& reference_m) {
  if (state.reference_m.size() != reference_m.size() ||
      (state.reference_m - reference_m).cwiseAbs().maxCoeff() > 1e-9) {
    throw std::invalid_argument("cannot resume: the reference differs from the interrupted campaign's");
  }
}

int RecordedReplays(const ResumePoint& resume) {
  return (resume.model ? 0 : 1) + static_cast<int>(resume.state.history.size()) +
         (resume.trajectory_excitation_m.size() > 0 ? 1 : 0);
}

double CampaignResult::noise_floor_ratio() const {
  return noise_floor_percent > 0 ? final_rel_rms_error_percent / noise_floor_percent : 0.0;
}

int CampaignResult::rollbacks() const {
  int count = 0;
  for (const correction::IterationRecord& record : iterations) count += record.rolled_back ? 1 : 0;
  return count;
}

CampaignRunner::CampaignRunner(RigPort& rig, IdentifierPort& identifier, CampaignSettings settings)
    : rig_(rig), identifier_(identifier), settings_(std::move(settings)) {
  std::string error;
  if (!settings_.Validate(&error)) throw std::invalid_argument("campaign settings: " + error);
  RequireWithinBounds(settings_, rig_.info().sample_rate_hz);
  settings_.excitation.sample_rate_hz = rig_.info().sample_rate_hz;
  if (!settings_.excitation.Validate(&error)) throw std::invalid_argument("excitation: " + error);
  RequireFittableCandidates(settings_, rig_.info().sample_rate_hz);
  if (!settings_.inverse.Validate(rig_.info().sample_rate_hz, &error)) {
    throw std::invalid_argument("inverse: " + error);
  }
}

void CampaignRunner::UseModel(SavedModel model) {
  if (settings_.method != CorrectionMethod::kParametric) {
    throw std::invalid_argument("a given model needs the parametric method, not " +
                                ToString(settings_.method));
  }
  given_model_ = std::move(model);
}

Eigen::VectorXd CampaignRunner::Play(const Eigen::VectorXd& drive_m, std::uint32_t iteration,
                                     DriveKind kind, const std::string& label) {
  // The one drive check, with the campaign's margin, before the drive leaves for the rig (which
  // checks it again against its own limits). The session never offers a drive that fails it.
  core::DriveCheckOptions check;
  check.margin = settings_.correction.safety.margin;
  const core::DriveVerdict verdict = core::CheckDrive(
      drive_m, rig_.info().sample_rate_hz, rig_.info().sample_rate_hz, rig_.info().limits, check);
  if (!verdict.accepted) throw std::logic_error("refusing to play drive: " + verdict.message);
  DriveRecord drive;
  drive.rig_id = rig_.info().rig_id;
  drive.campaign_id = settings_.campaign_id;
  drive.iteration = iteration;
  drive.kind = kind;
  drive.noise_stream = settings_.noise_seed * 1000 + static_cast<std::uint64_t>(replays_);
  drive.sample_rate_hz = rig_.info().sample_rate_hz;
  drive.drive_m = drive_m;
  ++replays_;
  const double seconds = static_cast<double>(drive_m.size()) / rig_.info().sample_rate_hz;
  char what[96];
  std::snprintf(what, sizeof what, "%s (%.1f s drive)",
                !label.empty() ? label.c_str()
                : kind == DriveKind::kIdentification
                    ? "identification run"
                    : ("replay of iteration " + std::to_string(iteration)).c_str(),
                seconds);
  if (observer_ != nullptr) {
    observer_->OnStepBegin(what, replay_s_per_sample_ * static_cast<double>(drive_m.size()));
  }
  const auto started = Clock::now();
  ResponseRecord response;
  try {
    response = rig_.Play(drive);
  } catch (...) {
    if (observer_ != nullptr) observer_->OnStepEnd();
    throw;
  }
  if (observer_ != nullptr) observer_->OnStepEnd();
  replay_s_per_sample_ = SecondsSince(started) / static_cast<double>(std::max<Eigen::Index>(drive_m.size(), 1));
  if (response.rejected) {
    if (std::string_view(response.error).starts_with(kDriveRefused)) {
      --replays_;  // not played: the next drive gets this one's noise stream
      throw DriveRefused("the rig rejected the drive: " + response.error);
    }
    throw std::runtime_error("the rig rejected the drive: " + response.error);
  }
  if (response.displacement_m.size() != drive_m.size()) {
    throw std::runtime_error("the rig answered " + std::to_string(response.displacement_m.size()) +
                             " samples for a drive of " + std::to_string(drive_m.size()));
  }
  return response.displacement_m;
}

Eigen::VectorXd IdentificationDrive(CampaignSettings settings, double sample_rate_hz,
                                    const core::RigLimits& limits) {
  settings.excitation.sample_rate_hz = sample_rate_hz;
  const Eigen::VectorXd raw = correction::GenerateExcitation(settings.excitation);
  correction::DriveSafetyOptions safety = settings.correction.safety;
  safety.taper_s = settings.excitation.taper_s;
  // The excitation keeps its shape (its spectrum is its purpose): scaled, never clipped, unless
  // the policy refuses (docs/safety.md).
  if (safety.policy != correction::SafetyPolicy::kRefuse) safety.policy = correction::SafetyPolicy::kScale;
  correction::SafeDrive safe = correction::MakeSafeDrive(raw, sample_rate_hz, limits, safety);
  if (safe.refused) throw std::invalid_argument("identification drive: " + safe.message);
  return std::move(safe.drive_m);
}

std::pair<Eigen::VectorXd, Eigen::VectorXd> CampaignRunner::RunIdentificationReplay() {
  Eigen::VectorXd u = IdentificationDrive(settings_, rig_.info().sample_rate_hz, rig_.info().limits);
  Eigen::VectorXd y = Play(u, 0, DriveKind::kIdentification);
  id_u_ = u;
  id_y_ = y;
  return {std::move(u), std::move(y)};
}

correction::FrequencyResponseFn CampaignRunner::ChooseModel(const Eigen::VectorXd& u,
                                                            const Eigen::VectorXd& y,
                                                            CampaignResult* result,
                                                            correction::WeightFn* weight) {
  const double fs = rig_.info().sample_rate_hz;
  if (settings_.method == CorrectionMethod::kFrf) {
    const correction::FrfEstimate frf = correction::EstimateFrfH1(u, y, fs, settings_.welch);
    double lo = -1, hi = -1;
    for (Eigen::Index k = 0; k < frf.coherence.size(); ++k) {
      if (frf.coherence[k] >= settings_.coherence_threshold) {
        if (lo < 0) lo = frf.frequency_hz[k];
        hi = frf.frequency_hz[k];
      }
    }
    result->model_spec = "frf";
    result->model_json = WithSampleRate(FrfJson(frf, settings_.coherence_threshold, lo, hi), fs);
    result->model_frequency_hz = frf.frequency_hz;
    result->model_response = frf.response;
    *weight = correction::CoherenceWeight(frf, settings_.coherence_threshold);
    return correction::TabulatedResponse(frf);
  }
  IdentificationJob job;
  job.rig_id = rig_.info().rig_id;
  job.campaign_id = settings_.campaign_id;
  job.request_id = 1;
  job.sample_period_s = 1.0 / fs;
  job.input = u;
  job.output = y;
  job.candidates = settings_.candidates;
  const auto split = static_cast<Eigen::Index>(settings_.estimation_fraction * u.size());
  job.estimation_begin = 0;
  job.estimation_end = split;
  job.validation_begin = split;
  job.validation_end = 0;
  job.detrend = settings_.detrend;
  if (observer_ != nullptr) {
    // About 0.1 ms of fitting per identification sample with the default candidates
    // (kIdentificationBytesPerSample's measurement), in proportion to their number.
    observer_->OnStepBegin("fitting " + std::to_string(job.candidates.size()) + " candidates on " +
                               std::to_string(u.size()) + " samples",
                           1e-4 * static_cast<double>(u.size()) *
                               static_cast<double>(job.candidates.size()) / 6.0);
  }
  try {
    result->identification = identifier_.Identify(job);
  } catch (...) {
    if (observer_ != nullptr) observer_->OnStepEnd();
    throw;
  }
  if (observer_ != nullptr) observer_->OnStepEnd();
  const IdentificationOutcome& outcome = result->identification;
  if (outcome.chosen < 0 || outcome.chosen >= static_cast<int>(outcome.models.size())) {
    throw std::runtime_error("identification failed: " +
                             (outcome.error.empty() ? std::string("no model chosen") : outcome.error));
  }
  const CandidateResult& chosen = outcome.models[static_cast<std::size_t>(outcome.chosen)];
  result->model_spec = chosen.spec;
  result->model_fit = chosen.fit_simulation_validation;
  result->model_json = WithSampleRate(chosen.json, fs);
  *weight = {};
  correction::FrequencyResponseFn g = ModelFrequencyResponse(chosen.coefficients);
  const Eigen::Index bins = settings_.welch.segment_length / 2 + 1;
  result->model_frequency_hz = Eigen::VectorXd::LinSpaced(bins, 0.0, 0.5 * fs);
  result->model_response = g(result->model_frequency_hz * (2.0 * std::numbers::pi / fs));
  return g;
}

correction::FrequencyResponseFn CampaignRunner::UpdatedModel(const std::string& spec,
                                                             const Eigen::VectorXd& u,
                                                             const Eigen::VectorXd& y) {
  IdentificationJob job;
  job.rig_id = rig_.info().rig_id;
  job.campaign_id = settings_.campaign_id;
  job.request_id = static_cast<std::uint32_t>(replays_ + 1);
  job.sample_period_s = 1.0 / rig_.info().sample_rate_hz;
  job.input.resize(id_u_.size() + u.size());
  job.input << id_u_, u;
  job.output.resize(id_y_.size() + y.size());
  job.output << id_y_, y;
  job.candidates = {spec};
  job.detrend = settings_.detrend;
  const IdentificationOutcome outcome = identifier_.Identify(job);
  if (outcome.chosen < 0) return {};
  return ModelFrequencyResponse(outcome.models[static_cast<std::size_t>(outcome.chosen)].coefficients);
}

correction::FrequencyResponseFn CampaignRunner::TrajectoryModel(const std::string& spec,
                                                                const Eigen::VectorXd& e,
                                                                const Eigen::VectorXd& dy) {
  IdentificationJob job;
  job.rig_id = rig_.info().rig_id;
  job.campaign_id = settings_.campaign_id;
  job.request_id = static_cast<std::uint32_t>(replays_ + 1);
  job.sample_period_s = 1.0 / rig_.info().sample_rate_hz;
  job.input = e;
  job.output = dy;
  job.candidates = {spec};
  job.detrend = settings_.detrend;
  if (observer_ != nullptr) {
    // About 0.1 ms of fitting per sample for six candidates (ChooseModel), one here.
    observer_->OnStepBegin("fitting " + spec + " around the trajectory on " +
                               std::to_string(e.size()) + " samples",
                           1e-4 * static_cast<double>(e.size()) / 6.0);
  }
  IdentificationOutcome outcome;
  try {
    outcome = identifier_.Identify(job);
  } catch (...) {
    if (observer_ != nullptr) observer_->OnStepEnd();
    throw;
  }
  if (observer_ != nullptr) observer_->OnStepEnd();
  if (outcome.chosen < 0) return {};
  return ModelFrequencyResponse(outcome.models[static_cast<std::size_t>(outcome.chosen)].coefficients);
}

namespace {

// The band of an added excitation when it is not the identification excitation's own.
struct AddedBand {
  double low_hz = 0.0;
  double high_hz = 0.0;
};

// The excitation of a replay after iteration 0 (u_0 + e): the identification excitation's kind
// at `level_m` peak over the reference's `samples` with the session's taper and seed
// identification.seed + `seed_offset` (1: the replay around the trajectory, 2: the one for the
// harmonics); in the identification excitation's band, or in `band` (then a PRBS is clocked for
// that band: prbs_clock_divider 0).
Eigen::VectorXd AddedExcitation(const CampaignSettings& settings, Eigen::Index samples, double fs,
                                double level_m, std::uint64_t seed_offset,
                                const std::optional<AddedBand>& band = std::nullopt) {
  correction::ExcitationOptions e = settings.excitation;
  e.sample_rate_hz = fs;
  e.duration_s = static_cast<double>(samples) / fs;
  if (band) {
    e.band_low_hz = band->low_hz;
    e.band_high_hz = band->high_hz;
    e.prbs_clock_divider = 0;
  }
  e.level_m = level_m;
  e.taper_s = settings.correction.safety.taper_s;
  e.seed = settings.excitation.seed + seed_offset;
  Eigen::VectorXd x = correction::GenerateExcitation(e);
  if (x.size() != samples) x.conservativeResize(samples);  // the duration's rounding
  return x;
}

// The options the session runs with: the settings' correction, but nonlinear.use steady (the
// default) is the parametric method's without update_model: the frf baseline inverts H1 alone,
// and every refit of update_model would discard the nonlinear model's fit.
correction::CorrectionOptions SessionOptions(const CampaignSettings& settings) {
  correction::CorrectionOptions o = settings.correction;
  if (o.nonlinear.use == correction::LearningOrigin::kSteady &&
      (settings.method != CorrectionMethod::kParametric || settings.update_model)) {
    o.nonlinear.use = correction::LearningOrigin::kNone;
  }
  return o;
}

// Whether the corrections invert the model around the trajectory (settings.trajectory, kAuto
// resolved from the reference, or superposed for a given model), and the one line that says so.
// nonlinear_first: the nonlinear model fitted to iteration 0 makes the first correction, which
// takes the place of the model around the trajectory under kAuto.
bool AroundTrajectory(const CampaignSettings& settings, const Eigen::VectorXd& reference_m,
                      double fs, bool model_given, bool nonlinear_first, std::string* why) {
  if (settings.trajectory != TrajectoryIdentification::kAuto) {
    *why = "model around the trajectory: " + ToString(settings.trajectory) + " (the setting)";
    return settings.trajectory == TrajectoryIdentification::kSuperposed;
  }
  if (model_given) {
    // The replay around the trajectory is then the only identification on this rig: it is what
    // makes a model from another rig recover.
    *why = "model around the trajectory: superposed (auto: the model was given)";
    return true;
  }
  // 4 parts, without the 1 s taper at each end; too short to measure counts as steady.
  const correction::DriftVerdict content =
      correction::JudgeContentDrift(reference_m, fs, settings.trajectory_drift_limit);
  const char* const nonlinear_part =
      nonlinear_first ? ": the nonlinear model fitted to iteration 0 makes the first correction"
                      : "";
  if (!content.measured) {
    *why = std::string("model around the trajectory: ") +
           (nonlinear_first ? "rest" : "superposed") +
           " (auto: the reference is too short to measure its content drift" + nonlinear_part + ")";
    return !nonlinear_first;
  }
  const bool steady = !content.drifting;
  const bool superposed = steady && !nonlinear_first;
  char line[240];
  std::snprintf(
      line, sizeof line,
      "model around the trajectory: %s (auto: the reference's content drift %.3g %s %g%s)",
      superposed ? "superposed" : "rest", content.drift, steady ? "<=" : ">",
      settings.trajectory_drift_limit, steady ? nonlinear_part : "");
  *why = line;
  return superposed;
}

// Whether the band follows the error on this reference (settings.harmonics; the caller has
// excluded the cases whose replay after iteration 0 is taken), and the line that says why not.
bool HarmonicsApply(const CampaignSettings& settings, const Eigen::VectorXd& reference_m, double fs,
                    std::string* why) {
  if (settings.harmonics == correction::LearningOrigin::kNone) return false;
  if (settings.harmonics == correction::LearningOrigin::kAlways) return true;
  const correction::DriftVerdict content =
      correction::JudgeContentDrift(reference_m, fs, settings.trajectory_drift_limit);
  if (!content.measured) return false;  // too short to measure: steady
  if (content.drifting) return true;
  char line[160];
  std::snprintf(line, sizeof line,
                "band: the setting's (drifting: the reference's content drift %.3g <= %g)",
                content.drift, settings.trajectory_drift_limit);
  *why = line;
  return false;
}

}  // namespace

bool CampaignRunner::FollowTheError(correction::CorrectionSession& session,
                                    const Eigen::VectorXd& u_0, const Eigen::VectorXd& y_0,
                                    const Eigen::VectorXd& reference_m, double noise_rms_m,
                                    CampaignResult* result) {
  const double fs = rig_.info().sample_rate_hz;
  if (!(noise_rms_m > 0)) {
    result->band_choice = "band: the setting's (the noise floor is not known, so no error lies above it)";
    return false;
  }
  const correction::InverseOptions& inv = settings_.inverse;
  correction::HarmonicBandOptions options = settings_.harmonic_band;
  // Q's stop must leave bins below fs/2 for the learning's noise (and one band above it).
  options.max_hz = std::min(options.max_hz, 0.5 * fs - inv.transition_hz - inv.q_transition_hz -
                                                options.band_width_hz);
  const auto w = session.window();
  const Eigen::VectorXd error = (reference_m - y_0).segment(w.begin, w.size());
  const correction::HarmonicBand band =
      options.max_hz > inv.band_high_hz
          ? correction::FindHarmonicBand(error, fs, noise_rms_m, inv.band_high_hz, options)
          : correction::HarmonicBand{};
  if (!(band.band_high_hz > inv.band_high_hz)) {
    result->band_choice = "band: the setting's (" +
                          (band.message.empty() ? std::string("no room below fs/2") : band.message) + ")";
    return false;
  }
  char line[240];
  std::snprintf(line, sizeof line, "band: widened to %.0f Hz (%s)", band.band_high_hz,
                band.message.c_str());
  correction::SafeDrive safe = correction::MakeSafeDrive(
      u_0 + AddedExcitation(settings_, reference_m.size(), fs, settings_.harmonics_level_m, 2,
                            AddedBand{settings_.harmonics_from_hz > 0 ? settings_.harmonics_from_hz
                                                                      : inv.band_high_hz,
                                      band.band_high_hz}),
      fs, rig_.info().limits, settings_.correction.safety);
  if (safe.refused) {
    // Without its replay the added band would invert the model's extrapolation: not widened.
    result->band_choice = "band: the setting's (" + band.message + "; its replay was refused: " +
                          safe.message + ")";
    return false;
  }
  const Eigen::VectorXd e = safe.drive_m - u_0;
  char label[64];
  std::snprintf(label, sizeof label, "replay for the harmonics (band to %.0f Hz)", band.band_high_hz);
  Eigen::VectorXd y_e;
  try {
    y_e = Play(safe.drive_m, 0, DriveKind::kIdentification, label);
  } catch (const DriveRefused& refused) {
    // Refused by the rig: nothing was played, and the band stays as set.
    result->band_choice = "band: the setting's (" + band.message + "; its replay was refused: " +
                          refused.what() + ")";
    return false;
  }
  const Eigen::VectorXd dy = y_e - y_0;
  if (observer_ != nullptr) observer_->OnTrajectoryRun(e, dy);
  result->band_choice = line;
  // Widened before the pair is learned: its noise is measured above the widened band's stop.
  // The widening re-offers the next drive; if that is refused the session ends there.
  session.WidenBand(band.band_high_hz);
  if (!session.done()) session.LearnPair(e, dy);
  return true;
}

CampaignResult CampaignRunner::Run(const Eigen::VectorXd& reference_m, CampaignObserver* observer) {
  return Execute(reference_m, nullptr, observer);
}

CampaignResult CampaignRunner::Resume(const Eigen::VectorXd& reference_m,
                                      const ResumePoint& resume, CampaignObserver* observer) {
  RequireResumedReference(resume.state, reference_m);
  if (!resume.model && (resume.identification_drive_m.size() == 0 ||
                        resume.identification_drive_m.size() != resume.identification_response_m.size())) {
    throw std::invalid_argument("cannot resume: the identification run is missing or malformed");
  }
  return Execute(reference_m, &resume, observer);
}

CampaignResult CampaignRunner::Execute(const Eigen::VectorXd& reference_m, const ResumePoint* resume,
                                       CampaignObserver* observer) {
  const auto start = Clock::now();
  const double fs = rig_.info().sample_rate_hz;
  // Everything about the reference is checked before the identification replay.
  correction::RequireUsableReference(reference_m, fs, rig_.info().limits, settings_.correction);
  CampaignResult result;
  result.method = settings_.method;
  replays_ = 0;
  observer_ = observer;
  try {
    // 1-2. Excite and identify (or take the given model: no identification run).
    auto t = Clock::now();
    Eigen::VectorXd u_id, y_id;
    const std::optional<SavedModel>& given = resume != nullptr ? resume->model : given_model_;
    if (resume != nullptr) {
      u_id = resume->identification_drive_m;
      y_id = resume->identification_response_m;
      replays_ = RecordedReplays(*resume);
    } else if (!given) {
      if (StopRequested()) throw Stopped("before the identification run");
      std::tie(u_id, y_id) = RunIdentificationReplay();
      if (observer != nullptr) observer->OnIdentificationRun(u_id, y_id);
    }
    correction::WeightFn weight;
    const correction::FrequencyResponseFn g =
        given ? GivenModel(*given, fs, settings_.welch, &result) : ChooseModel(u_id, y_id, &result, &weight);
    result.identification_s = SecondsSince(t);

    // 3. Invert, and check |Q (1 - gamma L G)| < 1 against the measured FRF where it is coherent.
    t = Clock::now();
    auto inverse = std::make_shared<const correction::FrequencyDomainInverse>(
        correction::FrequencyDomainInverse::Build(g, reference_m.size(), fs, settings_.inverse,
                                                  weight));
    result.inversion_s = SecondsSince(t);
    if (given) {
      result.convergence_check.message =
          "convergence check: not made (the model " + given->spec +
          " was given: there is no identification run to measure H1 on)";
    } else {
      const correction::FrfEstimate measured = correction::EstimateFrfH1(u_id, y_id, fs, settings_.welch);
      const auto measured_g = correction::TabulatedResponse(measured);
      const auto trusted = correction::CoherenceWeight(measured, settings_.coherence_threshold);
      result.convergence_check = inverse->CheckConvergence(
          measured_g(inverse->grid().omega), settings_.correction.gain, trusted(inverse->grid().omega));
    }
    // The model around the trajectory: fitted after iteration 0 (below), or again from the
    // recorded replay on resume (the same doubles, so the same model).
    // kPair: the same replay, learned from as a secant pair instead of fitted (its sums are in
    // the session state, so nothing is rebuilt on resume).
    const bool pair = settings_.trajectory == TrajectoryIdentification::kPair &&
                      settings_.correction.learning.mode == correction::LearningMode::kSecant;
    const correction::CorrectionOptions session_options = SessionOptions(settings_);
    const bool around_trajectory =
        settings_.method == CorrectionMethod::kParametric &&
        AroundTrajectory(settings_, reference_m, fs, given.has_value(),
                         correction::UsesNonlinearModel(session_options, reference_m, fs),
                         &result.trajectory_choice);
    const bool trajectory_replay = around_trajectory || pair;
    // The band that follows the error: its replay after iteration 0 is the one a model around
    // the trajectory or a pair would take, so it applies only without them.
    const bool harmonics =
        settings_.method == CorrectionMethod::kParametric && !trajectory_replay &&
        settings_.correction.learning.mode == correction::LearningMode::kSecant &&
        HarmonicsApply(settings_, reference_m, fs, &result.band_choice);
    if (observer != nullptr) observer->OnModel(result);

    bool trajectory_done = false;
    // Whether the replay around the trajectory was played (it came right after iteration 0).
    bool trajectory_played = resume != nullptr && resume->trajectory_excitation_m.size() > 0;
    auto trajectory_inverse = [&](const Eigen::VectorXd& e, const Eigen::VectorXd& dy)
        -> std::shared_ptr<const correction::FrequencyDomainInverse> {
      const correction::FrequencyResponseFn g_traj = TrajectoryModel(result.model_spec, e, dy);
      if (!g_traj) return nullptr;
      return std::make_shared<const correction::FrequencyDomainInverse>(
          correction::FrequencyDomainInverse::Build(g_traj, reference_m.size(), fs,
                                                    settings_.inverse, weight));
    };
    std::shared_ptr<const correction::FrequencyDomainInverse> session_inverse = inverse;
    // Decided after iteration 0 and kept in the session state (its band, the pair's sums), the
    // line that says so in the campaign directory.
    bool harmonics_done = resume != nullptr && !resume->state.history.empty();
    if (harmonics && harmonics_done && !resume->band_choice.empty()) {
      result.band_choice = resume->band_choice;
    }
    // Resumed right after iteration 0 with the replay around the trajectory recorded, the model
    // around it replaces the inverse as it did after that replay (the saved state may be from
    // before the model's fit, when a stop request ended the fit; after it, replacing it again
    // gives the same state: the same sums, the same next drive).
    std::shared_ptr<const correction::FrequencyDomainInverse> replace_after_resume;
    if (resume != nullptr && resume->trajectory_excitation_m.size() > 0) {
      if (!around_trajectory) {
        // kPair: the pair's sums are in the saved state once it was learned from (a stop
        // between the replay and the state's save plays it again).
        trajectory_done = resume->state.outside_pairs > 0;
      } else {
        trajectory_done = true;
        if (auto traj = trajectory_inverse(resume->trajectory_excitation_m,
                                           resume->trajectory_response_change_m)) {
          const std::vector<correction::IterationRecord>& history = resume->state.history;
          if (history.size() == 1 && history.front().index == 0 &&
              resume->state.status == correction::SessionStatus::kRunning) {
            replace_after_resume = traj;
          } else {
            session_inverse = traj;
          }
        }
      }
    }

    // 4. Iterate.
    correction::CorrectionSession session =
        resume != nullptr ? correction::CorrectionSession::Resume(resume->state, session_inverse)
                          : correction::CorrectionSession(reference_m, fs, rig_.info().limits,
                                                          session_options, inverse);
    if (replace_after_resume) session.ReplaceInverse(replace_after_resume);
    // The noise floor: the setting when given, else the rig's own transducer noise.
    const double noise_rms = settings_.measurement_noise_rms_m > 0
                                 ? settings_.measurement_noise_rms_m
                                 : rig_.info().measurement_noise_rms_m;
    if (noise_rms > 0) {
      const auto w = session.window();
      const double r_rms = reference_m.segment(w.begin, w.size()).norm() / std::sqrt(w.size());
      result.noise_floor_percent = 100.0 * noise_rms / r_rms;
      result.noise_floor_source = settings_.measurement_noise_rms_m > 0 ? "setting" : "rig";
    }
    // The lower bound of the replay scatter's floor (docs/correction.md, "Stopping at the floor").
    session.SetNoiseFloor(result.noise_floor_percent);
    double iteration_total_s = 0.0;
    bool stopped = false;
    // The best accepted iteration's response, for the fatigue comparison (the session keeps
    // only its drive).
    Eigen::VectorXd best_response;
    int best_index = -1;
    if (resume != nullptr && resume->state.best_index >= 0 &&
        resume->best_response_m.size() == reference_m.size()) {
      best_response = resume->best_response_m;
      best_index = resume->state.best_index;
    }
    // Resumed with the pending drive's replay on disk but not the session state saved after it
    // (ResumePoint::unsaved_response_m): that replay is adopted, counted and not played again,
    // when the drive is the one the session plays next. The state on disk is always saved with
    // an iteration (OnIteration), so that replay is never iteration 0's, and what follows
    // iteration 0 (the replay around the trajectory or for the harmonics) is never re-made.
    bool adopt = resume != nullptr && resume->unsaved_response_m.size() > 0;
    while (!session.done()) {
      // SIGINT/SIGTERM: stop between replays (one replay of a 60 s drive takes about 1 s); every
      // finished iteration is already on disk, so the directory can be resumed.
      if (StopRequested()) {
        stopped = true;
        break;
      }
      const auto ti = Clock::now();
      const correction::PendingDrive drive = session.pending();
      Eigen::VectorXd y;
      if (adopt && drive.index == resume->state.pending.index &&
          drive.drive_m.size() == resume->unsaved_drive_m.size() &&
          drive.drive_m == resume->unsaved_drive_m) {
        y = resume->unsaved_response_m;
        ++replays_;  // played before the interruption, with this noise stream
      } else {
        try {
          y = Play(drive.drive_m, static_cast<std::uint32_t>(drive.index), DriveKind::kCorrection,
                   drive.repeat ? "replay of iteration " + std::to_string(drive.index) +
                                      " (the kept drive again)"
                                : std::string());
        } catch (const DriveRefused& e) {
          // Nothing was played: the campaign ends refused with the best drive and the history,
          // as the multi-channel campaign does (and as the session does when its own pass
          // refuses).
          session.RefusePending(e.what());
          break;
        }
      }
      adopt = false;
      const correction::IterationRecord record = session.SubmitResponse(y);
      iteration_total_s += SecondsSince(ti);
      if (record.index == session.state().best_index) {
        best_response = y;
        best_index = record.index;
      }
      if (trajectory_replay && !trajectory_done && record.index == 0 && !session.done()) {
        // One replay of u_0 + e: y(u_0 + e) - y(u_0) is the rig's response to e along the
        // trajectory. Its state (the next drive from the new inverse) is persisted with
        // iteration 0 below, the replay itself before it.
        trajectory_done = true;
        correction::SafeDrive safe = correction::MakeSafeDrive(
            drive.drive_m +
                AddedExcitation(settings_, reference_m.size(), fs, settings_.trajectory_level_m, 1),
            fs, rig_.info().limits, settings_.correction.safety);
        Eigen::VectorXd y_e;
        if (!safe.refused) {
          try {
            y_e = Play(safe.drive_m, 0, DriveKind::kIdentification, "replay around the trajectory");
          } catch (const DriveRefused&) {
            // Refused by the rig: nothing was played, the session goes on as if refused here.
          }
        }
        if (y_e.size() > 0) {
          const Eigen::VectorXd e = safe.drive_m - drive.drive_m;
          trajectory_played = true;
          const Eigen::VectorXd dy = y_e - y;
          if (observer != nullptr) observer->OnTrajectoryRun(e, dy);
          if (!around_trajectory) {
            session.LearnPair(e, dy);
          } else {
            std::shared_ptr<const correction::FrequencyDomainInverse> traj;
            try {
              traj = trajectory_inverse(e, dy);
            } catch (const IdentificationStopped&) {
              // A stop during the model's fit: iteration 0 is recorded as it stands (the replay
              // is on disk, OnTrajectoryRun above; a resume fits the model again and replaces
              // the inverse then), so the campaign stops with its history.
              if (observer != nullptr) observer->OnIteration(drive, y, record, session.state());
              stopped = true;
              break;
            }
            if (traj) session.ReplaceInverse(traj);
          }
        } else if (around_trajectory && given) {
          // No replay around the trajectory, so the given model stays: the nonlinear model's
          // sums of iteration 0 are residuals against a model from another campaign (perhaps
          // another rig), which this rig's model around the trajectory was to replace; they
          // start anew from the next replay, as ReplaceInverse starts them (the same inverse).
          session.ReplaceInverse(inverse);
        }
      }
      if (harmonics && !harmonics_done && record.index == 0 && !session.done()) {
        harmonics_done = true;
        // Its replay comes after iteration 0's as the trajectory's does (and is saved as it).
        if (FollowTheError(session, drive.drive_m, y, reference_m, noise_rms, &result)) {
          trajectory_played = true;
        }
        if (observer != nullptr) observer->OnBandChoice(result.band_choice);
      }
      if (observer != nullptr) observer->OnIteration(drive, y, record, session.state());
      if (settings_.update_model && settings_.method == CorrectionMethod::kParametric &&
          !given && !session.done() && !record.rolled_back) {
        correction::FrequencyResponseFn updated;
        try {
          updated = UpdatedModel(result.model_spec, drive.drive_m, y);
        } catch (const IdentificationStopped&) {
          // A stop during the refit: this iteration is on disk (OnIteration above), so the
          // campaign stops here with its history, as between two replays.
          stopped = true;
          break;
        }
        if (updated) {
          session.ReplaceInverse(std::make_shared<const correction::FrequencyDomainInverse>(
              correction::FrequencyDomainInverse::Build(updated, reference_m.size(), fs,
                                                        settings_.inverse, weight)));
        }
      }
    }
    result.iterations = session.history();
    // Replays in the order played: the identification run (none for a given model), iteration 0,
    // the replay around the trajectory or for the harmonics, then one per record (repeats of the
    // kept drive included).
    const int before_iterations = given ? 0 : 1;
    for (std::size_t j = 0; j < result.iterations.size(); ++j) {
      const int replay =
          before_iterations + static_cast<int>(j) + 1 + (j >= 1 && trajectory_played ? 1 : 0);
      result.iteration_replays.push_back(replay);
      const correction::IterationRecord& it = result.iterations[j];
      if (result.replays_to_tolerance < 0 && !it.rolled_back && !it.repeat &&
          it.metrics.rel_rms_error_percent <= settings_.correction.tolerance_percent) {
        result.replays_to_tolerance = replay;
      }
    }
    result.outcome = stopped ? CampaignOutcome::kStopped : OutcomeOf(session.status());
    result.message = stopped ? "stopped by SIGINT/SIGTERM after " + std::to_string(replays_) +
                                   " replays; continue it with --resume"
                             : session.message();
    result.final_drive_m = session.best_drive();
    result.final_rel_rms_error_percent = session.best_error_percent();
    result.kept_drive_replays = session.kept_drive_replays();
    result.kept_drive_rel_rms_error_percent = session.kept_drive_error_percent();
    result.non_repeating_floor_percent = session.measured_floor_percent();
    result.replay_scatter_percent = session.scatter_percent();
    for (const correction::IterationRecord& record : result.iterations) {
      if (record.index == session.state().best_index) {
        result.final_peak_error_m = record.metrics.peak_error_m;
        if (record.index == best_index && best_response.size() == reference_m.size()) {
          const auto w = session.window();
          result.fatigue = correction::CompareFatigue(best_response.segment(w.begin, w.size()),
                                                      reference_m.segment(w.begin, w.size()));
        }
        break;
      }
    }
    result.iteration_mean_s =
        result.iterations.empty() ? 0.0 : iteration_total_s / static_cast<double>(result.iterations.size());
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const Stopped& e) {
    result.outcome = CampaignOutcome::kStopped;
    result.message = std::string("stopped by SIGINT/SIGTERM ") + e.what();
  } catch (const IdentificationStopped& e) {
    result.outcome = CampaignOutcome::kStopped;
    result.message = std::string("stopped by SIGINT/SIGTERM ") + e.what() +
                     "; continue it with --resume";
  } catch (const std::exception& e) {
    result.outcome = CampaignOutcome::kFailed;
    result.message = e.what();
  }
  result.replays = replays_;
  result.wall_s = SecondsSince(start);
  return result;
}

}  // namespace rigloop::services
