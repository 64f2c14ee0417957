// The campaign directory of a multi-channel campaign (`rigloop campaign` on a road simulator,
// docs/correction.md "Several channels from the command line"), the single-channel directory's
// counterpart: campaign.yaml, rig.yaml, reference.csv (named columns, SI), identification.csv
// (17 significant digits: a resumed campaign refits the same model from it), model.json (the
// model inverted, services/campaign/multi_channel_model_file; none in an older campaign),
// session_state.txt
// (correction::SerializeMultiChannelState, after every iteration), iterations/NNN_drive.csv and
// NNN_response.csv (17 digits: a resume adopts an iteration whose state was not saved,
// UnsavedMultiChannelReplay), history.csv, drive_final.csv, drive_final.drv (RPC III, TIME_TYPE DRIVE, mm)
// and summary.json (rigloop.multi_channel_campaign/1); with correction.model nonlinear also
// vehicle_model.yaml (the front end's copy of the model file), vehicle_model_fit.txt
// (SerializeVehicleModelFit) and model_corrections.csv (17 digits). Every file is written
// atomically, and each iteration is on disk (with its progress line and the session state) before
// the campaign plays the next drive: the directory is the campaign's observer.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <optional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "services/campaign/campaign_outcome.hpp"
#include "services/campaign/multi_channel_campaign.hpp"

namespace rigloop::services {

// What summary.json states besides the result.
struct MultiChannelSummaryContext {
  std::string rig_id;
  double sample_rate_hz = 0.0;
  std::vector<std::string> drives;          // n_d names, the drive columns' order
  std::vector<std::string> response_channels;  // every response channel of the rig, its order
  std::vector<double> noise_floor_percent;  // per controlled channel: noise rms / reference rms
  MultiChannelMethod method = MultiChannelMethod::kSubspace;
  correction::CouplingMode coupling = correction::CouplingMode::kFull;
  double tolerance_percent = 0.0;
  double wall_time_s = 0.0;
  // The campaign inverts a given model (--model, or a resumed campaign that was started with
  // one): summary.json's "model_given" says so even when the campaign ends before its model is
  // taken (a rig node that fails first).
  bool model_given = false;
  // The command's --reference and --model files, for what a stopped campaign tells to run to
  // continue when nothing was recorded to resume from ("" when not known).
  std::string reference_file;
  std::string model_file;
  // The options of `rigloop campaign` besides --resume DIR that continue it: "" in process
  // (and with the rig node as a process: the resume runs in process, the same result);
  // "--mode processes --attach" for a campaign run in a corrector node.
  std::string resume_options;
};

// The context of a campaign of `settings` on `plant` (its drive channels, the ones corrected)
// reproducing `reference` (N x settings.controlled.size()), whose controlled channels' noise
// is their noise_rms among `channels` (the whole rig's response channels).
MultiChannelSummaryContext MakeSummaryContext(const std::string& rig_id,
                                              const rig_sim::MultiChannelPlant& plant,
                                              const std::vector<rig_sim::ResponseChannel>& channels,
                                              const MultiChannelCampaignSettings& settings,
                                              const Eigen::MatrixXd& reference);

// The resume point of the campaign in `dir`: identification.csv's columns named `drives` and
// `controlled`, session_state.txt, the pending drive's unsaved replay
// (UnsavedMultiChannelReplay) and vehicle_model_fit.txt when there is one (with refit
// replays also vehicle_model_records/: the identification run and every replay the state holds,
// the unsaved replay's record when it is there, and the last iterations/NNN_vehicle_model_fit.txt
// up to its pending drive); std::nullopt if
// session_state.txt is not there (the campaign was interrupted before its model). A directory with
// model.json and no identification.csv (a campaign started with a given model) gives that model
// instead.
// @throws std::invalid_argument naming the file if one is unreadable, lacks a column or is
//         malformed.
std::optional<MultiChannelResumePoint> LoadMultiChannelResumePoint(
    const std::string& dir, const std::vector<std::string>& drives,
    const std::vector<std::string>& controlled);

// The drive (N x drives) and controlled channels' response (N x controlled) of iteration
// state.pending.index when `dir` holds them but not the state saved after them (a process killed,
// or a stop in the solve on the vehicle model, between iterations/NNN_*.csv and
// session_state.txt): both files there, read back whole (17 digits: the doubles written), the
// reference's length; else both empty (nothing played, or a half-written iteration: the drive is
// played again). Whether the drive is the one to play next is the resumed campaign's check.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> UnsavedMultiChannelReplay(
    const std::string& dir, const correction::MultiChannelSessionState& state,
    const std::vector<std::string>& drives, const std::vector<std::string>& controlled);

// The campaign's outcome: the session's own end, or kStopped while it is still running.
CampaignOutcome OutcomeOf(const MultiChannelCampaignResult& result);

// summary.json's text.
std::string MultiChannelSummaryJson(const MultiChannelCampaignResult& result,
                                    CampaignOutcome outcome,
                                    const MultiChannelSummaryContext& context);

class MultiChannelCampaignDirectory final : public MultiChannelCampaignObserver {
 public:
  // `progress` (may be null) gets one line per step. The directory must exist.
  MultiChannelCampaignDirectory(std::string dir, MultiChannelSummaryContext context,
                                std::vector<std::string> controlled, std::ostream* progress);

  // reference.csv: t and one column per controlled channel.
  void WriteReference(const Eigen::MatrixXd& reference) const;

  void OnIdentification(const Eigen::MatrixXd& drive_m, const Eigen::MatrixXd& response) override;
  void OnModel(const MultiChannelCampaignResult& so_far) override;
  void OnVehicleModelFit(const VehicleModelFit& fit) override;
  void OnModelCorrection(const ModelCorrectionRecord& record) override;
  // vehicle_model_records/identification.csv or NNN.csv: t, the drives, every response channel
  // (17 digits: a resumed campaign refits on these very doubles).
  void OnVehicleRecord(int index, const VehicleFitRecord& record) override;
  void OnIteration(const correction::MultiChannelRecord& record, const Eigen::MatrixXd& drive_m,
                   const Eigen::MatrixXd& response) override;
  void OnSessionState(const correction::MultiChannelSessionState& state) override;
  bool StopRequested() override;
  const core::StopFlag* FitStopFlag() override;  // services::StopRequestFlag()
  // A resumed campaign: history.csv goes on from `resume`'s recorded iterations. A solve recorded
  // after the saved state (a kill between OnModelCorrection and OnSessionState: the drive after
  // the pending one) is dropped from model_corrections.csv with its refit file: it is made again,
  // and left there it would mark that drive solved once a later stop saved it unsolved.
  void ContinueFrom(const MultiChannelResumePoint& resume);

  // drive_final.csv / .drv (when there is a best drive) and summary.json; returns the outcome.
  // A stopped campaign's message says what to run to continue it (ContinueCommand).
  CampaignOutcome WriteResult(const MultiChannelCampaignResult& result);
  // What to run to continue the campaign after a stop, from what DIR holds now: `--resume DIR`
  // once session_state.txt is there; before it (stopped in the identification run or its fit)
  // nothing can be resumed and the campaign starts again: `--resume DIR --reference FILE`
  // replays the identification run (or takes the model.json a --model campaign recorded), and a
  // --model campaign stopped before it recorded its model is started again with --model.
  std::string ContinueCommand() const;
  // A campaign that could not go on (the rig node lost, RunMultiChannelCampaign threw; or a
  // stop request that ended a wait for the rig, `outcome` kStopped): summary.json with that
  // outcome, `message`, the model and the iterations recorded so far; no drive_final (the
  // iterations' drives are on disk).
  void WriteFailure(const std::string& message,
                    CampaignOutcome outcome = CampaignOutcome::kFailed);

 private:
  void WriteColumns(const std::string& path, const std::vector<std::string>& names,
                    const Eigen::MatrixXd& values, int digits = 12) const;
  // model_corrections.csv from model_corrections_.
  void WriteModelCorrections() const;

  std::string dir_;
  MultiChannelSummaryContext context_;
  std::vector<std::string> controlled_;
  std::ostream* progress_;
  std::vector<correction::MultiChannelRecord> history_;
  std::optional<VehicleModelFit> vehicle_fit_;
  std::vector<ModelCorrectionRecord> model_corrections_;  // with a resumed campaign's recorded
  MultiChannelCampaignResult model_;  // the model as OnModel saw it
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace rigloop::services
