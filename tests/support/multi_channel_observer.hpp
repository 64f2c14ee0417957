// A multi-channel campaign's observer for the tests: writes the campaign directory (every call
// forwarded to it), keeps every iteration's drive, and asks the campaign to stop once iteration
// `stop_after` is recorded (never when < 0), as SIGINT does between two replays; or sets the fits'
// stop flag once the vehicle record of iteration `refit_stop_after` is written (correction.model
// nonlinear with refit replays: just before the refit on it), StopRequested left false; or, as a
// SIGKILL between iteration `kill_after`'s files and the session state saved after them, throws
// Killed where that state would be written (nothing more of the campaign runs).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/estimation_result.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_directory.hpp"

namespace rigloop::testing {

class DirectoryObserver final : public services::MultiChannelCampaignObserver {
 public:
  struct Killed {};
  DirectoryObserver(services::MultiChannelCampaignDirectory& directory, int stop_after,
                    int refit_stop_after = -1, int kill_after = -1)
      : directory_(directory),
        stop_after_(stop_after),
        refit_stop_after_(refit_stop_after),
        kill_after_(kill_after) {}
  void OnIdentification(const Eigen::MatrixXd& u, const Eigen::MatrixXd& y) override {
    directory_.OnIdentification(u, y);
  }
  void OnModel(const services::MultiChannelCampaignResult& so_far) override {
    directory_.OnModel(so_far);
  }
  void OnVehicleModelFit(const services::VehicleModelFit& fit) override {
    directory_.OnVehicleModelFit(fit);
  }
  void OnVehicleRecord(int index, const services::VehicleFitRecord& record) override {
    directory_.OnVehicleRecord(index, record);
    if (refit_stop_after_ >= 0 && index == refit_stop_after_) fit_stop_ = true;
  }
  void OnModelCorrection(const services::ModelCorrectionRecord& record) override {
    directory_.OnModelCorrection(record);
  }
  void OnIteration(const correction::MultiChannelRecord& record, const Eigen::MatrixXd& drive_m,
                   const Eigen::MatrixXd& response) override {
    directory_.OnIteration(record, drive_m, response);
    drives.push_back(drive_m);
    recorded_ = record.index;
  }
  void OnSessionState(const correction::MultiChannelSessionState& state) override {
    if (kill_after_ >= 0 && recorded_ == kill_after_) throw Killed{};
    directory_.OnSessionState(state);
  }
  bool StopRequested() override { return stop_after_ >= 0 && recorded_ >= stop_after_; }
  const core::StopFlag* FitStopFlag() override {
    return refit_stop_after_ >= 0 ? &fit_stop_ : nullptr;
  }

  std::vector<Eigen::MatrixXd> drives;  // iteration 0, 1, ... as played

 private:
  services::MultiChannelCampaignDirectory& directory_;
  int stop_after_;
  int refit_stop_after_;
  int kill_after_;
  core::StopFlag fit_stop_ = false;
  int recorded_ = -1;
};

// A campaign of `settings` on `plant` reproducing `reference`, written to `dir` (created,
// reference.csv first) through DirectoryObserver(stop_after, refit_stop_after), its result
// written as the command writes it. Returns the result and its outcome.
inline std::pair<services::MultiChannelCampaignResult, services::CampaignOutcome> RunInDirectory(
    rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& reference,
    const services::MultiChannelCampaignSettings& settings, const std::string& dir,
    const services::MultiChannelSummaryContext& context, int stop_after,
    int refit_stop_after = -1) {
  std::filesystem::create_directories(dir);
  services::MultiChannelCampaignDirectory directory(dir, context, settings.controlled, nullptr);
  directory.WriteReference(reference);
  DirectoryObserver observer(directory, stop_after, refit_stop_after);
  services::MultiChannelCampaignResult result = services::RunMultiChannelCampaign(
      plant, reference, plant.sample_rate_hz(), settings, &observer);
  const services::CampaignOutcome outcome = directory.WriteResult(result);
  return {std::move(result), outcome};
}

// The same campaign killed between iteration `kill_after`'s files and the session state saved
// after them (DirectoryObserver's kill mode): `dir` as a SIGKILL there leaves it.
inline void KillInDirectory(rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& reference,
                            const services::MultiChannelCampaignSettings& settings,
                            const std::string& dir,
                            const services::MultiChannelSummaryContext& context, int kill_after) {
  std::filesystem::create_directories(dir);
  services::MultiChannelCampaignDirectory directory(dir, context, settings.controlled, nullptr);
  directory.WriteReference(reference);
  DirectoryObserver observer(directory, -1, -1, kill_after);
  EXPECT_THROW(services::RunMultiChannelCampaign(plant, reference, plant.sample_rate_hz(), settings,
                                                 &observer),
               DirectoryObserver::Killed);
}

}  // namespace rigloop::testing
