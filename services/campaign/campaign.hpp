// One drive-correction campaign: excite, identify, invert, iterate (docs/architecture.md).
// CampaignRunner owns the logic and talks to the rig only through RigPort and to the model
// fitting only through IdentifierPort, so the same class runs in process (PlantRigPort +
// LocalIdentifier) and in the corrector node over DDS (DdsRigPort + DdsIdentifierPort).
// The iteration itself is correction::CorrectionSession; a CampaignObserver sees (and persists)
// every step: the identification run, the model, each iteration's drive and response.
//
// Replays: one identification run, one replay around the trajectory after iteration 0
// (settings.trajectory superposed; auto on a road only with a given model or without the
// nonlinear model's first correction), one replay for the harmonics after iteration 0
// (settings.harmonics, on a sweep) and one per iteration (summary "replays").
// Methods: parametric = the inverse of the chosen identified model's G; frf = the inverse of the
// H1 estimate of the identification run (Welch), masked to the bins with coherence >= threshold.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "correction/correction_session.hpp"
#include "correction/excitation.hpp"
#include "correction/fatigue.hpp"
#include "correction/frf.hpp"
#include "correction/inverse.hpp"
#include "services/campaign/campaign_outcome.hpp"
#include "services/campaign/identifier_port.hpp"
#include "services/campaign/model_file.hpp"
#include "services/campaign/rig_port.hpp"

namespace rigloop::services {

enum class CorrectionMethod { kParametric, kFrf };
std::string ToString(CorrectionMethod method);  // "parametric", "frf"
CorrectionMethod CorrectionMethodFromString(const std::string& name);

// Where the model the corrections invert is identified (docs/correction.md, "Identification
// around the trajectory"):
//  kRest:       the identification run alone (band-limited noise around rest);
//  kSuperposed: after iteration 0 (u_0, from the model of the identification run), one more
//               replay u_0 + e, e the identification excitation at trajectory_level_m on the
//               reference's length (seed identification.seed + 1); the chosen structure is fitted
//               to (e, y(u_0 + e) - y(u_0)): the rig's incremental dynamics along this very
//               trajectory. The corrections (and the learning's prior) invert that model.
//  kAuto:       kSuperposed when the reference's content stays put along the record
//               (correction::ContentDrift <= trajectory_drift_limit: a road profile) and the
//               first correction is not the nonlinear model's, else kRest (a sweep: the model
//               around the trajectory averages the rig over the whole record at every
//               frequency, where a sweep is at each frequency at one time only; a road with
//               correction.nonlinear.use steady, the default: the nonlinear model fitted to
//               iteration 0 makes the first correction, one replay fewer); always kSuperposed
//               for a given model (UseModel): it is then the only identification on this rig,
//               what makes a model from another rig recover.
//  kPair:       the model of the identification run is inverted (as kRest), and the same replay
//               u_0 + e as kSuperposed is learned from as a secant pair (e, y(u_0 + e) - y(u_0))
//               (CorrectionSession::LearnPair): e has energy at every frequency of the band at
//               every time, so with correction.learning.frames each time frame learns the rig's
//               incremental response there, at the harmonics too.
enum class TrajectoryIdentification { kRest, kSuperposed, kAuto, kPair };
std::string ToString(TrajectoryIdentification mode);  // "rest", "superposed", "auto", "pair"
TrajectoryIdentification TrajectoryIdentificationFromString(const std::string& name);

struct CampaignSettings {
  std::string campaign_id = "campaign";
  CorrectionMethod method = CorrectionMethod::kParametric;
  // The seed paper's experimental set (plus ssest:4).
  std::vector<std::string> candidates = {"arx:4,3,1", "arx:10,6,1", "oe:3,4,1", "bj:3,3,4,4,1",
                                         "armax:4,4,4,1", "ssest:4"};
  // Identification run; its sample rate is taken from the rig.
  correction::ExcitationOptions excitation = [] {
    correction::ExcitationOptions e;
    // Small enough that the velocity stays well inside the limits (no scaling by the safety
    // check, which would leave a saturating, nonlinear run), wide enough to cover the inverse's
    // band. See docs/correction.md for the choice.
    e.duration_s = 30.0;
    e.band_high_hz = 150.0;
    e.transition_hz = 20.0;
    e.level_m = 0.001;
    e.taper_s = 0.5;
    return e;
  }();
  double estimation_fraction = 0.7;  // first part estimates, the rest validates
  std::string detrend = "mean";
  correction::InverseOptions inverse = [] {
    correction::InverseOptions o;
    o.band_high_hz = 160.0;  // above the road's content and its harmonics, below the excitation's edge
    o.transition_hz = 30.0;
    o.q_transition_hz = 30.0;
    return o;
  }();
  // The library's defaults but for two: on a steady reference (a road) the nonlinear model
  // fitted to iteration 0 makes the first correction, the learning the later ones
  // (nonlinear.use kSteady, corrections 1), and identification.trajectory auto then saves the
  // replay around the trajectory (docs/correction.md, "One replay fewer on a road"). The frf
  // baseline and update_model run without it (kSteady only; an explicit use applies as set).
  // On a drifting reference (a sweep) every correction after the first comes from the branch
  // fitted on the last replay's change (change.use kDrifting, corrections 0; docs/correction.md,
  // "The second step from a branch fitted on the change").
  correction::CorrectionOptions correction = [] {
    correction::CorrectionOptions o;
    o.nonlinear.use = correction::LearningOrigin::kSteady;
    o.nonlinear.corrections = 1;
    o.change.use = correction::LearningOrigin::kDrifting;
    o.change.corrections = 0;
    return o;
  }();
  correction::WelchOptions welch;        // the FRF of the identification run
  double coherence_threshold = 0.8;      // frf method: the band the inverse knows
  std::uint64_t noise_seed = 1;          // noise streams are noise_seed * 1000 + replay index
  // rms of the transducer noise and quantisation, sqrt(sigma^2 + q^2 / 12), m, for a rig that
  // does not know its own (a controller bridge); 0: the rig's (RigInfoRecord). Gives the noise
  // floor 100 noise_rms / rms(r) reported with the result; a value given here wins.
  double measurement_noise_rms_m = 0.0;
  // Model update between iterations (parametric only): after each accepted iteration, re-fit
  // the chosen structure on the identification run followed by that iteration's (u_k, y_k),
  // which excite the rig where the reference drives it, and rebuild the inverse.
  bool update_model = false;
  // Identification around the operating trajectory (parametric only; one replay more).
  TrajectoryIdentification trajectory = TrajectoryIdentification::kAuto;
  double trajectory_level_m = 0.0005;  // peak of e; > 0
  // kAuto: the largest content drift (correction::ContentDrift, 4 parts) still superposed; >= 1.
  double trajectory_drift_limit = 4.0;
  // The band that follows the error (docs/correction.md, "The band that follows the error";
  // parametric with learning.mode secant, not with a model fitted around the trajectory, whose
  // replay it would take): after iteration 0, where r - y_0 exceeds harmonic_band.ratio x the
  // noise's share above the inverse's band (correction::FindHarmonicBand), one replay of u_0 +
  // e_h, e_h the identification excitation's kind in [inverse.band_high_hz, the band found] at
  // harmonics_level_m peak (seed identification.seed + 2; from harmonics_from_hz when set), learned from as a secant pair, and
  // the inverse's band widened to the band found (CorrectionSession::WidenBand). kDrifting:
  // only on a reference whose content drifts (correction::ContentDrift above
  // trajectory_drift_limit: a sweep), so a road campaign plays exactly what it did.
  correction::LearningOrigin harmonics = correction::LearningOrigin::kDrifting;
  correction::HarmonicBandOptions harmonic_band;
  double harmonics_level_m = 0.00025;  // peak of e_h; > 0
  // The lower edge of e_h's band, Hz: 0 is inverse.band_high_hz (e_h covers only the added
  // band); lower, it also covers the band's upper part, where the harmonics of a sweep's
  // middle lie; in [0, inverse.band_high_hz].
  double harmonics_from_hz = 0.0;
  bool Validate(std::string* error) const;
};

struct CampaignResult {
  CampaignOutcome outcome = CampaignOutcome::kFailed;
  std::string message;
  CorrectionMethod method = CorrectionMethod::kParametric;
  std::string model_spec;   // the chosen model ("frf" for the baseline)
  double model_fit = 0.0;   // its validation simulation fit, %
  std::string model_json;   // the chosen model's JSON object (the FRF summary for frf)
  IdentificationOutcome identification;
  correction::ConvergenceReport convergence_check;  // before the first replay
  std::vector<correction::IterationRecord> iterations;  // each says whether it was rolled back
  Eigen::VectorXd final_drive_m;
  // The chosen model's G(e^{j 2 pi f / fs}) on the bins of the identification run's H1 (settings'
  // Welch segments): what the report draws against H1 (for frf, H1 itself).
  Eigen::VectorXd model_frequency_hz;
  Eigen::VectorXcd model_response;
  double final_peak_error_m = 0.0;  // of the best iteration
  // The best iteration's response against the reference over the evaluation window; empty when
  // that response is not in memory (no iteration, or a resumed campaign whose best iteration was
  // played before the resume).
  std::optional<correction::FatigueComparison> fatigue;
  int replays = 0;
  // The replay (1 = the first the campaign played, the identification run included) each entry
  // of `iterations` was, and the replay of the first kept one within
  // correction.tolerance_percent: what reaching the tolerance cost in rig time (-1: not reached).
  std::vector<int> iteration_replays;
  int replays_to_tolerance = -1;
  double final_rel_rms_error_percent = 0.0;  // of the best iteration (its first replay)
  // The kept drive honestly (docs/correction.md, "Stopping at the floor"): its replays (1, or
  // more when the session replayed it to measure the scatter) and its e_rel as their rms; the
  // floor those replays measured (0: not replayed) and the band two replays of one drive differ
  // in e_rel by, scatter_band x the floor (0 when no floor is known).
  int kept_drive_replays = 0;
  double kept_drive_rel_rms_error_percent = 0.0;
  double non_repeating_floor_percent = 0.0;
  double replay_scatter_percent = 0.0;
  double noise_floor_percent = 0.0;  // rms(noise) / rms(r): see docs/correction.md; 0: not known
  // Where the noise rms came from: "rig" (its transducer, RigInfoRecord), "setting"
  // (measurement_noise_rms_m) or "not known".
  std::string noise_floor_source = "not known";
  // Which model the corrections invert and why, one line ("model around the trajectory: rest
  // (auto: the reference's content drift 26.6 > 4)"); parametric only, else empty.
  std::string trajectory_choice;
  // Whether the band followed the error and why, one line ("band: widened to 300 Hz (the error
  // exceeds 2 x the noise up to 300 Hz ...)"); empty when the rule did not apply.
  std::string band_choice;
  double wall_s = 0.0;
  double identification_s = 0.0;    // excitation replay + fitting
  double inversion_s = 0.0;
  double iteration_mean_s = 0.0;    // one replay + update

  // The iterations rolled back (worse than the best so far, discarded).
  int rollbacks() const;
  // final_rel_rms_error_percent / noise_floor_percent; 0 when the floor is not known.
  double noise_floor_ratio() const;
};

// Sees every step; the in-process campaign writes the campaign directory from it, the corrector
// node publishes status. Default: do nothing.
class CampaignObserver {
 public:
  virtual ~CampaignObserver() = default;
  virtual void OnIdentificationRun(const Eigen::VectorXd& drive_m, const Eigen::VectorXd& response_m) {
    (void)drive_m;
    (void)response_m;
  }
  virtual void OnModel(const CampaignResult& partial) { (void)partial; }
  // The replay around the trajectory (settings.trajectory superposed): the excitation e as
  // played (u_0 + e after the safety check, minus u_0) and the response change y(u_0 + e) - y(u_0).
  virtual void OnTrajectoryRun(const Eigen::VectorXd& excitation_m,
                               const Eigen::VectorXd& response_change_m) {
    (void)excitation_m;
    (void)response_change_m;
  }
  // A long step starts: the identification run, the fit, a replay ("replay of iteration 2 (60.0
  // s drive)"); `expected_s` is its expected duration, <= 0 when not known yet. OnStepEnd()
  // follows when it is over, before the step's own callback.
  virtual void OnStepBegin(const std::string& what, double expected_s) {
    (void)what;
    (void)expected_s;
  }
  virtual void OnStepEnd() {}
  // The band's choice after iteration 0 (CampaignResult::band_choice, settings.harmonics), made
  // before that iteration is recorded: what a resumed campaign reports again.
  virtual void OnBandChoice(const std::string& band_choice) { (void)band_choice; }
  // After the session decided on the iteration; `state` is what to persist to resume.
  virtual void OnIteration(const correction::PendingDrive& drive, const Eigen::VectorXd& response_m,
                           const correction::IterationRecord& record,
                           const correction::SessionState& state) {
    (void)drive;
    (void)response_m;
    (void)record;
    (void)state;
  }
};

// Where an interrupted campaign stands: the identification run (the model is fitted again from
// it, deterministically, without a replay) and the session state after the last recorded
// iteration (its pending drive is the next to play).
struct ResumePoint {
  Eigen::VectorXd identification_drive_m;
  Eigen::VectorXd identification_response_m;
  correction::SessionState state;
  // A campaign started with a given model (--model) has no identification run: its model.json
  // is the model (identification_* are empty then).
  std::optional<SavedModel> model;
  // The response to the best iteration so far (state.best_index), for the fatigue comparison of
  // the summary; empty when it is not recorded (then summary.json's "fatigue" is null).
  Eigen::VectorXd best_response_m;
  // The replay around the trajectory, when the campaign made it (empty otherwise): the model the
  // corrections invert is fitted again from it.
  Eigen::VectorXd trajectory_excitation_m;
  Eigen::VectorXd trajectory_response_change_m;
  // The band's choice after iteration 0 (OnBandChoice); empty when none was made.
  std::string band_choice;
  // The replay of iteration state.pending.index when it is on disk but the session state saved
  // after it is not (a process killed between the iteration's files and session_state.txt):
  // iterations/NNN_drive.csv and NNN_response.csv (UnsavedReplay). The resumed campaign adopts it
  // as the replay of the drive it plays next when that drive is unsaved_drive_m bit for bit,
  // instead of playing the drive again; empty when there is none (a half-written iteration:
  // played again).
  Eigen::VectorXd unsaved_drive_m;
  Eigen::VectorXd unsaved_response_m;
};

// The replays `resume` records as played: the identification run (none for a given model), every
// recorded iteration and the replay after iteration 0 when it was made (around the trajectory or
// for the harmonics). A resumed campaign's replay count and noise streams go on from there, and
// so does the corrector node's progress count. An unsaved replay (ResumePoint::
// unsaved_response_m) is not counted: the resumed campaign counts it when it adopts it.
int RecordedReplays(const ResumePoint& resume);

// Refuses to resume `state` with another reference than the one it records (its length, each
// sample within 1e-9 m): a resumed campaign reproduces the reference it ran with.
// @throws std::invalid_argument "cannot resume: the reference differs from the interrupted
//         campaign's".
void RequireResumedReference(const correction::SessionState& state,
                             const Eigen::VectorXd& reference_m);

// Bounds that keep a campaign within this machine's memory and a sensible time, from the
// identification run measured on the MSP25 with the default candidates (docs/correction.md):
// about 760 bytes of memory and 0.1 ms of fitting per identification sample.
inline constexpr double kMaxIdentificationDuration_s = 600.0;
inline constexpr double kIdentificationBytesPerSample = 760.0;
// The memory the identification run takes at `sample_rate_hz`, in bytes.
double IdentificationMemoryBytes(const CampaignSettings& settings, double sample_rate_hz);
// @throws std::invalid_argument "identification.duration_s = 1e+05 s is beyond the 600 s bound:
//         102400000 samples at 1024 Hz would take about 78 GB ..." when the settings exceed it.
void RequireWithinBounds(const CampaignSettings& settings, double sample_rate_hz);
// A polynomial candidate may have at most one parameter per this many estimation samples. The
// estimators' own bound (about two samples per parameter) lets arx:4000,4000,1 through on the
// default 30 s run (8000 parameters, 21504 samples): a QR least squares of hours whose every block
// of 1024 rows costs about 2 (d + 1024) d^2 flops (minutes), too long for a stop request to be
// seen between blocks. Ten samples per parameter is the usual least for a meaningful fit, and
// bounds a block on the default run to about 4 s at d = 2150.
inline constexpr Eigen::Index kMinSamplesPerParameter = 10;

// Every candidate spec checked against the estimation range of the identification run it will be
// fitted on (duration_s x rate x estimation_fraction samples), before anything is played, and
// each polynomial one against kMinSamplesPerParameter.
// @throws std::invalid_argument "candidates: model 'arx:400,400,1': ... too large for the data",
//         "candidates: model 'arx:4000,4000,1' has 8000 parameters, more than 1/10 of the 21504
//         estimation samples of the identification run (at most 2150)".
void RequireFittableCandidates(const CampaignSettings& settings, double sample_rate_hz);

// The identification run's drive on a rig of `sample_rate_hz` and `limits`: the settings'
// excitation, tapered and brought within the limits by correction::MakeSafeDrive, scaled (its
// shape kept) unless the settings' safety policy is refuse. Deterministic, so `rigloop campaign` checks it before a node starts.
// @throws std::invalid_argument "identification drive: drive refused: ..." when the policy
//         refuses it (safety.policy: refuse and an excitation beyond the limits).
Eigen::VectorXd IdentificationDrive(CampaignSettings settings, double sample_rate_hz,
                                    const core::RigLimits& limits);

class CampaignRunner {
 public:
  // Ports are not owned and must outlive the runner.
  // @throws std::invalid_argument if the settings are invalid, beyond RequireWithinBounds or
  //         name a candidate RequireFittableCandidates refuses.
  CampaignRunner(RigPort& rig, IdentifierPort& identifier, CampaignSettings settings);

  // Runs the whole campaign on `reference_m` (sampled at the rig's rate).
  // @throws std::invalid_argument before anything is played if the reference is empty, not
  //         finite or beyond the rig's limits (naming the limit). Rig or identifier failures
  //         after that come back as outcome kFailed with the message; a stop request between
  //         two steps as kStopped.
  CampaignResult Run(const Eigen::VectorXd& reference_m, CampaignObserver* observer = nullptr);
  // Continues an interrupted campaign from `resume` instead of starting it: no identification
  // replay, the replay count and noise streams go on where they were, the model is fitted again
  // from the same identification run (bit for bit, identification.csv holds 17 digits) and the
  // best response so far is taken from `resume`, so the summary equals an uninterrupted run's but
  // for wall times (CampaignResume.*). (A model updated between iterations,
  // settings.update_model, is not restored: the resumed session inverts the identified model.)
  // @throws std::invalid_argument if `resume` does not fit the reference or the settings.
  CampaignResult Resume(const Eigen::VectorXd& reference_m, const ResumePoint& resume,
                        CampaignObserver* observer = nullptr);

  // Inverts `model` (an earlier campaign's model.json, rigloop campaign --model) instead of
  // identifying one: Run plays no identification run, so iteration 0 is the first replay, and
  // no convergence check is made (there is no measured H1). @pre settings().method is
  // parametric. @throws std::invalid_argument otherwise.
  void UseModel(SavedModel model);

  // The parts, for the corrector node and the benchmarks:
  // plays the identification drive; returns (u, y).
  std::pair<Eigen::VectorXd, Eigen::VectorXd> RunIdentificationReplay();
  // G for the inverse (and the model's name, fit and JSON into *result).
  correction::FrequencyResponseFn ChooseModel(const Eigen::VectorXd& u, const Eigen::VectorXd& y,
                                              CampaignResult* result,
                                              correction::WeightFn* weight);
  // Plays one drive on the rig. @throws std::runtime_error if the rig rejects it.
  // `label` names the step for the observer (default: "identification run" or "replay of
  // iteration N" by kind).
  Eigen::VectorXd Play(const Eigen::VectorXd& drive_m, std::uint32_t iteration, DriveKind kind,
                       const std::string& label = {});

  // The chosen structure re-fitted on the identification run followed by (u, y); empty when the
  // fit fails (the old model then stays).
  correction::FrequencyResponseFn UpdatedModel(const std::string& spec, const Eigen::VectorXd& u,
                                               const Eigen::VectorXd& y);

  // The structure `spec` fitted to (e, dy) of the replay around the trajectory; empty when the
  // fit fails (the model of the identification run then stays).
  correction::FrequencyResponseFn TrajectoryModel(const std::string& spec, const Eigen::VectorXd& e,
                                                  const Eigen::VectorXd& dy);

  const CampaignSettings& settings() const { return settings_; }
  int replays() const { return replays_; }

 private:
  CampaignResult Execute(const Eigen::VectorXd& reference_m, const ResumePoint* resume,
                         CampaignObserver* observer);
  // The band that follows the error (settings.harmonics), after iteration 0 (u_0, y_0): finds
  // where r - y_0 lies above the noise beyond the band, widens the session's band to it, plays
  // u_0 + e_h and learns from the pair; says what it did in result->band_choice. Returns whether
  // that replay was played.
  bool FollowTheError(correction::CorrectionSession& session, const Eigen::VectorXd& u_0,
                      const Eigen::VectorXd& y_0, const Eigen::VectorXd& reference_m,
                      double noise_rms_m, CampaignResult* result);

  RigPort& rig_;
  IdentifierPort& identifier_;
  CampaignSettings settings_;
  int replays_ = 0;
  CampaignObserver* observer_ = nullptr;  // of the run under way, for its steps
  double replay_s_per_sample_ = 0.0;      // of the last replay: the next one's expected time
  Eigen::VectorXd id_u_, id_y_;
  std::optional<SavedModel> given_model_;
};

}  // namespace rigloop::services
