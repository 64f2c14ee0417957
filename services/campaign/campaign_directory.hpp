// The campaign directory of `rigloop campaign` (and of the corrector node): every file written
// atomically (temporary file + rename), each iteration persisted before the next drive is played.
//   DIR/identification.csv          t, drive, response of the identification run
//   DIR/model.json                  the chosen model (rigloop.identify/1 model object, or FRF)
//   DIR/iterations/NNN_drive.csv    t, drive     (NNN = iteration index, 000 = u_0)
//   DIR/iterations/NNN_response.csv t, response
//   DIR/session_state.txt           correction::SerializeSessionState after each iteration
//   DIR/drive_final.csv             t, drive: the best drive
//   DIR/summary.json                schema rigloop.campaign/1
#pragma once

#include <iosfwd>
#include <optional>
#include <string>

#include "services/campaign/campaign.hpp"

namespace rigloop::services {

class CampaignDirectory final : public CampaignObserver {
 public:
  // Creates DIR and DIR/iterations. `progress` (may be null) gets one line per iteration.
  // @throws std::runtime_error if the directories cannot be created.
  CampaignDirectory(std::string dir, double sample_rate_hz, std::ostream* progress);

  void OnIdentificationRun(const Eigen::VectorXd& drive_m, const Eigen::VectorXd& response_m) override;
  void OnModel(const CampaignResult& partial) override;
  void OnIteration(const correction::PendingDrive& drive, const Eigen::VectorXd& response_m,
                   const correction::IterationRecord& record,
                   const correction::SessionState& state) override;
  // drive_final.csv (when there is one) and summary.json.
  void WriteResult(const CampaignResult& result);

  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  double fs_;
  std::ostream* progress_;
};

// The resume point persisted in `dir` (identification.csv and session_state.txt), or nullopt
// when the campaign there never got past its identification (then it must start again).
// @throws std::invalid_argument naming the file if one is there but malformed.
std::optional<ResumePoint> LoadResumePoint(const std::string& dir);

// The progress line of one iteration, the same in process and in processes mode:
// "iteration 3: e_rel 0.1800 %, peak error 0.210 mm, drive peak 22.218 mm[, clipped][, rolled back]"
std::string IterationProgressLine(int index, double rel_rms_error_percent, double peak_error_m,
                                  double drive_peak_m, bool clipped, bool rolled_back);

// summary.json's content (schema "rigloop.campaign/1").
std::string CampaignSummaryJson(const CampaignResult& result);

}  // namespace rigloop::services
