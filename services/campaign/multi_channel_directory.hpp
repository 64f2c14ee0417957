// The campaign directory of a multi-channel campaign (`rigloop campaign` on a road simulator,
// docs/correction.md "Several channels from the command line"), the single-channel directory's
// counterpart: campaign.yaml, rig.yaml, reference.csv (named columns, SI), identification.csv,
// iterations/NNN_drive.csv and NNN_response.csv, history.csv, drive_final.csv, drive_final.drv
// (RPC III, TIME_TYPE DRIVE, mm) and summary.json (rigloop.multi_channel_campaign/1). Every file
// is written atomically, and each iteration is on disk (with its progress line) before the
// campaign plays the next drive: the directory is the campaign's observer.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <ostream>
#include <string>
#include <vector>

#include "services/campaign/campaign_outcome.hpp"
#include "services/campaign/multi_channel_campaign.hpp"

namespace rigloop::services {

// What summary.json states besides the result.
struct MultiChannelSummaryContext {
  std::string rig_id;
  double sample_rate_hz = 0.0;
  std::vector<std::string> drives;          // n_d names, the drive columns' order
  std::vector<double> noise_floor_percent;  // per controlled channel: noise rms / reference rms
  MultiChannelMethod method = MultiChannelMethod::kSubspace;
  correction::CouplingMode coupling = correction::CouplingMode::kFull;
  double tolerance_percent = 0.0;
  double wall_time_s = 0.0;
};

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
  void OnIteration(const correction::MultiChannelRecord& record, const Eigen::MatrixXd& drive_m,
                   const Eigen::MatrixXd& response) override;
  bool StopRequested() override;

  // drive_final.csv / .drv (when there is a best drive) and summary.json; returns the outcome.
  CampaignOutcome WriteResult(const MultiChannelCampaignResult& result);

 private:
  void WriteColumns(const std::string& path, const std::vector<std::string>& names,
                    const Eigen::MatrixXd& values) const;

  std::string dir_;
  MultiChannelSummaryContext context_;
  std::vector<std::string> controlled_;
  std::ostream* progress_;
  std::vector<correction::MultiChannelRecord> history_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace rigloop::services
