// The in-process multi-channel campaign (issue 16, "Multi-axis rigs"; docs/correction.md,
// "Several channels"): on a rig_sim::MultiChannelPlant, an identification replay with
// uncorrelated band-limited noise on every drive channel, the H1 matrix of the controlled
// channels, a MIMO model (the H1 table itself, or a state-space model by subspace identification
// or state-space PEM), the matrix inverse, its convergence check against the H1 on the coherent
// bins, then the multi-channel session until it ends. Every drive passes the per-channel safety
// pass (correction/) before the plant's own RequireSafeDrives. `rigloop campaign` runs it on a
// road simulator (services/cli/multi_channel_campaign_command.cpp), in process or, with
// `--mode processes`, on the rig node over DDS (services/campaign/dds_multi_channel_plant.hpp);
// ResumeMultiChannelCampaign continues an interrupted one; RunMultiChannelCampaignWithModel
// inverts an earlier campaign's model (its model.json, multi_channel_model_file.hpp) instead of
// identifying one.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/estimation_result.hpp"
#include "core/state_space_subspace.hpp"
#include "correction/excitation.hpp"
#include "correction/frf.hpp"
#include "correction/inverse.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "correction/multi_channel_inverse.hpp"
#include "correction/multi_channel_session.hpp"
#include "rig_sim/multi_channel_plant.hpp"
#include "services/campaign/vehicle_model.hpp"

namespace rigloop::services {

struct MultiChannelModel;  // services/campaign/multi_channel_model_file.hpp

enum class MultiChannelMethod {
  kFrf,       // invert the H1 matrix, masked where the multiple coherence is low
  kSubspace,  // ss: a MIMO state-space model by subspace identification
  kPem,       // ssest: the subspace model refined by state-space PEM
};
std::string ToString(MultiChannelMethod method);  // "frf", "ss", "ssest"
// @throws std::invalid_argument naming the known methods.
MultiChannelMethod MultiChannelMethodFromString(const std::string& name);

// Which data the inverted model is fitted to: the identification run's only (rest), or, after
// iteration 0, a replay of u_0 + e with the fit to (e, y(u_0 + e) - y(u_0)) (superposed), the
// single-channel campaign's identification around the trajectory.
enum class MultiChannelTrajectory { kRest, kSuperposed };
std::string ToString(MultiChannelTrajectory trajectory);  // "rest", "superposed"
// @throws std::invalid_argument naming the known values.
MultiChannelTrajectory MultiChannelTrajectoryFromString(const std::string& name);

struct MultiChannelCampaignSettings {
  // The controlled response channels, by the plant's names, one per reference column.
  std::vector<std::string> controlled;
  // Identification drive on every drive channel (kind uniform_noise; sample rate: the plant's);
  // the single-channel campaign's defaults (CampaignSettings): 30 s, 0-150 Hz, 1 mm peak.
  correction::ExcitationOptions excitation = [] {
    correction::ExcitationOptions e;
    e.duration_s = 30.0;
    e.band_high_hz = 150.0;
    e.transition_hz = 20.0;
    e.level_m = 0.001;
    e.taper_s = 0.5;
    return e;
  }();
  // The identification noise's displacement spectrum (correction/multi_channel_excitation.hpp):
  // flat in the band, or pink above corner_hz.
  correction::ExcitationShape excitation_shape;
  MultiChannelMethod method = MultiChannelMethod::kSubspace;
  // State-space orders to fit (ss, ssest); 0 in the list: chosen from the singular values. With
  // several, the model inverted is the one whose inverse contracts best against the measured H1
  // (the smallest convergence check over the coherent bins): what decides the correction, as
  // the single-channel campaign ranks its candidates by validation fit. 12 and 16 for two or
  // four actuators under a vehicle, where 4-8 left the check above 1 (docs/correction.md).
  std::vector<Eigen::Index> orders = {4, 6, 8, 12, 16};
  // > 0 (ss, ssest): a second subspace fit for the low band: u and y low-passed (zero-phase,
  // flat to 0.75 low_band_hz, zero beyond low_band_hz) and decimated by low_band_decimation,
  // every order of low_band_orders fitted there, and G = that model below low_band_hz / 2, the
  // full-rate model above low_band_hz, a raised cosine between: a 1-2 Hz body mode is ~850
  // samples per period at 1024 Hz, beyond what a horizon of 15-40 samples resolves. The low
  // order chosen is the one whose blended inverse contracts best against the H1. 0: off (the
  // default: measured no better with flat noise, docs/correction.md). low_band_hz must be below
  // the decimated Nyquist frequency.
  double low_band_hz = 0.0;
  int low_band_decimation = 16;
  std::vector<Eigen::Index> low_band_orders = {4, 6, 8, 10};
  // MOESP, not the subspace default N4SID: on the coupled test plants N4SID's G was 37-120 %
  // off where MOESP's was within 0.02 % (docs/correction.md, "Several channels").
  core::SubspaceWeighting weighting = core::SubspaceWeighting::kMoesp;
  correction::WelchOptions welch;
  double coherence_threshold = 0.8;  // H1 bins trusted by the check (and kFrf's mask)
  // 0-70 Hz, 30 Hz roll-offs (L zero from 100 Hz, Q from 130 Hz), not the single-channel
  // campaign's 160 Hz: on the road simulators a drive change above 50-100 Hz moves the body's
  // 10-20 Hz (wheel-hop) acceleration more than the band it was computed for, and what the
  // references hold above 50 Hz the rig makes from the lower band's drive (docs/correction.md,
  // "What the wheel-hop error is": two-post body 2.78 -> 2.03 % after 5, the displacements
  // unchanged).
  correction::InverseOptions inverse = [] {
    correction::InverseOptions o;
    o.band_high_hz = 70.0;
    o.transition_hz = 30.0;
    o.q_transition_hz = 30.0;
    return o;
  }();
  correction::CouplingMode coupling = correction::CouplingMode::kFull;
  correction::MultiChannelOptions correction;
  // kSuperposed: after iteration 0 one replay of u_0 + e, e the identification noise (same
  // kind, band and shape, the reference's length, seed excitation.seed + 1) at peak
  // trajectory_level_m; every order is fitted to (e, y(u_0 + e) - y(u_0)) and checked against
  // that pair's H1, the identification run's model with them; the best inverse replaces the
  // session's before the first correction. Its replay uses noise stream noise_seed * 1000 + 500.
  MultiChannelTrajectory trajectory = MultiChannelTrajectory::kRest;
  double trajectory_level_m = 0.001;
  // Replay i uses the plant's noise stream noise_seed * 1000 + i (0: the identification run).
  std::uint64_t noise_seed = 1;
  // correction.model nonlinear: every drive from the inner solve on the vehicle model M
  // (vehicle_model.hpp), fitted to the identification run's every response channel first (and
  // with refit replays again after every replay, on the run and the replays so far); the
  // session above still decides (best kept, roll-back with gamma, divergence, stall), without
  // learning (its learned G would not be used), and inverts its linear model only inside the
  // inner solve. Not with trajectory superposed.
  VehicleModelOptions vehicle_model;
  bool Validate(std::string* error) const;
};

// One correction computed on the vehicle model (correction.model nonlinear).
struct ModelCorrectionRecord {
  int index = 0;      // the iteration whose drive it computed
  int base = -1;      // the iteration it started from (the best so far; -1: rest)
  double gain = 1.0;  // u = S(u_base + gain delta)
  // Per controlled channel, 100 ||y_b - M(S(u_b))|| / ||r|| over the evaluation window: the
  // mismatch the solve compensates (empty from rest).
  std::vector<double> mismatch_percent;
  int inner_runs = 0;                // simulations of M by the inner session
  double inner_worst_percent = 0.0;  // its best worst e_rel against r - y_b
  std::string inner_message;
  // refit replays: M's refit after the replay before (on the identification run and every
  // replay so far, from the factors the previous drive was solved on) that this drive was solved
  // on; unset for iteration 0 and without refit. A refit that fails keeps the factors it started
  // from (its report says why).
  std::optional<VehicleModelFit> refit;
};

struct MultiChannelCampaignResult {
  correction::SessionStatus status = correction::SessionStatus::kRunning;
  std::string message;
  std::vector<std::string> controlled;
  std::string model;  // "H1", "ss(8, moesp)", "ssest(8, moesp start)"
  correction::MatrixConvergenceReport convergence_check;
  // Every state-space order fitted and its convergence check ("ss(6, moesp): 0.14 at 164 Hz"),
  // then each low-band blend; with frf the one line of the H1.
  std::vector<std::string> candidates;
  // kSuperposed: the candidates fitted around the trajectory ("ss(8, moesp): 0.2 at 3 Hz", the
  // identification run's model last), or why no replay around the trajectory was made.
  std::vector<std::string> trajectory_candidates;
  bool trajectory_model = false;  // the session's corrections used the model around the trajectory
  std::vector<correction::MultiChannelRecord> iterations;
  std::vector<double> final_percent;  // e_rel per controlled channel of the best iteration
  double final_worst_percent = 0.0;
  Eigen::MatrixXd final_drive_m;  // N x n_d
  int replays = 0;                // including the identification run
  // The model identified (or given), as DIR/model.json holds it: the identification run's model
  // with its H1, check and candidates (the model around the trajectory is not kept there). Set
  // before OnModel.
  std::shared_ptr<const MultiChannelModel> model_data;
  bool model_given = false;  // RunMultiChannelCampaignWithModel: no identification run
  // correction.model nonlinear: the vehicle model's fit (log factors 0 and linearisations 0 when
  // not fitted), set before OnModel, and each correction solved on it in this run.
  std::optional<VehicleModelFit> vehicle_fit;
  std::vector<ModelCorrectionRecord> model_corrections;
};

// What a front end (`rigloop campaign`, services/cli/multi_channel_campaign_command.cpp) sees
// while the campaign runs: each replay once it is recorded and before the next drive is played,
// so it can be on disk first; and a stop request, asked before every correction replay. Every
// member has a do-nothing default. An exception thrown here ends the campaign with it.
class MultiChannelCampaignObserver {
 public:
  virtual ~MultiChannelCampaignObserver() = default;
  // The identification run: the drive (N_id x n_d, m) and the controlled channels' response.
  virtual void OnIdentification(const Eigen::MatrixXd& /*drive_m*/,
                                const Eigen::MatrixXd& /*response*/) {}
  // The model chosen (result.model, .candidates, .convergence_check set), before iteration 0.
  virtual void OnModel(const MultiChannelCampaignResult& /*so_far*/) {}
  // correction.model nonlinear: the vehicle model's fit, before OnModel (what a resumed campaign
  // takes instead of fitting again: MultiChannelResumePoint::vehicle_fit).
  virtual void OnVehicleModelFit(const VehicleModelFit& /*fit*/) {}
  // refit replays: a record M is fitted to again after every replay, with every response channel
  // (index -1: the identification run, before the fit; k: replay k, after OnIteration): what a
  // resumed campaign refits on (MultiChannelResumePoint::vehicle_records).
  virtual void OnVehicleRecord(int /*index*/, const VehicleFitRecord& /*record*/) {}
  // correction.model nonlinear: a drive solved on the vehicle model, after the iteration it
  // follows (OnIteration) and before the session state that holds it as the pending drive.
  virtual void OnModelCorrection(const ModelCorrectionRecord& /*record*/) {}
  // Iteration record.index: the drive played (N x n_d, m) and the controlled channels' response.
  virtual void OnIteration(const correction::MultiChannelRecord& /*record*/,
                           const Eigen::MatrixXd& /*drive_m*/,
                           const Eigen::MatrixXd& /*response*/) {}
  // The session as it stands (correction::SerializeMultiChannelState makes it a file): once it
  // starts (u_0 pending) and after every iteration, after OnIteration. What a resumed campaign
  // continues from (ResumeMultiChannelCampaign).
  virtual void OnSessionState(const correction::MultiChannelSessionState& /*state*/) {}
  // True ends the campaign before the next correction replay; the result's status is then
  // still kRunning (the front end's "stopped"), with the history and best drive so far.
  virtual bool StopRequested() { return false; }
  // The flag the state-space fits read inside their loops (core::StopFlag; null: a fit is never
  // stopped): set, it ends a fit under way within one block, and the campaign as StopRequested
  // does (stopped in the identification run's fit: no iteration, nothing to resume from).
  virtual const core::StopFlag* FitStopFlag() { return nullptr; }
};

// Where an interrupted campaign continues: its identification run as recorded (the drive and
// the controlled channels' response, bit for bit: the model is fitted again from them, and the
// same data give the same model) and its session's last saved state.
struct MultiChannelResumePoint {
  Eigen::MatrixXd identification_drive_m;   // N_id x n_d
  Eigen::MatrixXd identification_response;  // N_id x n_r, the controlled channels
  correction::MultiChannelSessionState state;
  // Set: the campaign was started with this model (RunMultiChannelCampaignWithModel) and
  // recorded no identification run; the identification members are then empty.
  std::shared_ptr<const MultiChannelModel> model;
  // correction.model nonlinear: the recorded fit of the vehicle model (its log factors applied to
  // the settings' start model, bit for bit); the fit is not run again.
  std::optional<VehicleModelFit> vehicle_fit;
  // The replay of iteration state.pending.index when it is on disk but the session state saved
  // after it is not (a process killed, or a stop in the solve on the vehicle model, between the
  // iteration's files and session_state.txt): its drive (N x n_d) and controlled channels' response
  // (N x n_r). The resumed campaign adopts it as the replay of the drive it plays next when that
  // drive is unsaved_drive_m bit for bit, instead of playing it again; empty when there is none.
  Eigen::MatrixXd unsaved_drive_m;
  Eigen::MatrixXd unsaved_response;
  // correction.model nonlinear: whether the state's pending drive is the solve's on the vehicle
  // model (model_corrections.csv records a correction of its index); false when a stop request
  // ended that solve (the state was saved with the session's own candidate): the resumed campaign
  // solves it again.
  bool pending_solved = true;
  // refit replays: the identification run and every replay of state.history as recorded (their
  // drives and every response channel, bit for bit), and the last refit a drive the state holds
  // was solved on (unset before the first: M is vehicle_fit's).
  std::vector<VehicleFitRecord> vehicle_records;
  std::optional<VehicleModelFit> vehicle_refit;
  // refit replays: the vehicle record of the unsaved replay (its drive and every response
  // channel), when it was written before the interruption. The refit needs every channel, so
  // with refit replays the unsaved replay is adopted only with this record, its drive the
  // unsaved drive and its controlled channels the unsaved response, bit for bit; without it the
  // drive is played again.
  std::optional<VehicleFitRecord> unsaved_vehicle_record;
};

// With kSuperposed, a u_0 + e that the per-channel safety pass refuses or the plant refuses is
// not played (or not used): the campaign goes on with the identification run's model and says
// why in trajectory_candidates.
// A correction drive the plant refuses (std::invalid_argument from Play, e.g. the road
// simulator's motion guard) is not played and ends the campaign: status kRefused, the message
// "iteration k: drive refused: <channel>: ...; best drive kept (...)", the best drive so far and
// the history as the result; replays counts only what was played.
// @throws std::invalid_argument, before anything is played, naming the problem: invalid
//         settings (the inverse's band against the plant's rate too), a controlled name the
//         plant does not have, a reference whose columns,
//         samples or rate do not fit (RequireUsableMultiChannelReference), an identification
//         drive refused (by the excitation's safety pass or by the plant), and with
//         correction.model nonlinear a vehicle model whose rate, drive or response channels are
//         not the plant's (RequireVehicleModelFits), a fitted one whose start cannot be
//         simulated on the identification drive (RequireVehicleModelSimulates), or a fit asked
//         of a campaign with a given model; std::runtime_error if the plant fails or answers
//         the wrong shape.
// correction.model nonlinear: the observer's stop request is asked before each simulation of the
// solve on the vehicle model too; one that ends a solve ends the campaign stopped, its state
// saved with the pending drive unsolved (MultiChannelResumePoint::pending_solved).
MultiChannelCampaignResult RunMultiChannelCampaign(
    rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& reference, double reference_rate_hz,
    const MultiChannelCampaignSettings& settings, MultiChannelCampaignObserver* observer = nullptr);

// The same campaign with a model given instead of identified (an earlier campaign's
// DIR/model.json): no identification replay, the inverse built from `model` exactly as the
// campaign that identified it built it (the same settings give the same drives bit for bit), its
// convergence check made against the model's own H1; result.replays counts the iterations only
// and result.candidates is empty. Fitting around the trajectory (kSuperposed) works as above,
// with `model` as the model from rest.
// @throws std::invalid_argument as RunMultiChannelCampaign does (but for the identification
//         drive, which is not played), and, before anything is played, if the model's rate,
//         drive or controlled channels, units or method are not the plant's and the settings'
//         (RequireModelFits).
MultiChannelCampaignResult RunMultiChannelCampaignWithModel(
    rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& reference, double reference_rate_hz,
    const MultiChannelModel& model, const MultiChannelCampaignSettings& settings,
    MultiChannelCampaignObserver* observer = nullptr);

// Continues an interrupted campaign of the same settings on the same rig: nothing of the
// identification run is played again; every candidate is fitted again from the recorded run
// (the same model, convergence check and candidates), the session continues from `resume.state`
// with that inverse, and the result is the uninterrupted campaign's (replays counting the
// identification run and every iteration recorded). The reference is the state's. The observer
// sees OnModel, then each new iteration as in RunMultiChannelCampaign (not OnIdentification).
// With resume.model set (a campaign started with a given model) that model is inverted again,
// checked as RunMultiChannelCampaignWithModel does.
// @throws std::invalid_argument as RunMultiChannelCampaign does, and if the recorded
//         identification drive is not the excitation these settings generate (bit for bit),
//         the response has not one column per controlled channel and its rows, the state's
//         channels are not the settings' and the plant's, (kSuperposed) the state is past
//         iteration 0: the model around the trajectory is not recorded, or (correction.model
//         nonlinear, fitted) resume.vehicle_fit is missing or of other parameters, or (refit
//         replays) resume.vehicle_records has not the run and every replay of the state.
MultiChannelCampaignResult ResumeMultiChannelCampaign(
    rig_sim::MultiChannelPlant& plant, const MultiChannelResumePoint& resume,
    const MultiChannelCampaignSettings& settings, MultiChannelCampaignObserver* observer = nullptr);

// The unit of each of the response channels `names` (rig_sim::UnitOf), in their order: what a
// reference, a model file or a request must state for the controlled channels.
// @throws std::invalid_argument naming a channel `channels` does not hold.
std::vector<std::string> UnitsOfChannels(const std::vector<std::string>& names,
                                         const std::vector<rig_sim::ResponseChannel>& channels);

}  // namespace rigloop::services
