// The campaign directory of `rigloop campaign` (and of the corrector node): every file written
// atomically (temporary file + rename), each iteration persisted before the next drive is played.
//   DIR/identification.csv          t, drive, response of the identification run
//   DIR/trajectory.csv              t, excitation, response_change of the replay around the
//                                   trajectory (identification.trajectory superposed)
//   DIR/band_choice.txt             the band's choice after iteration 0 (inverse.harmonics),
//                                   one line, when it was made
//   DIR/model.json                  the chosen model (rigloop.identify/1 model object, or FRF)
//   DIR/model_response.csv          f_hz, re, im: its G on the bins of the identification H1
//   DIR/reference.csv               t, reference: what the campaign reproduces (m)
//   DIR/iterations/NNN_drive.csv    t, drive     (NNN = iteration index, 000 = u_0)
//   DIR/iterations/NNN_response.csv t, response
//   DIR/session_state.txt           correction::SerializeSessionState after each iteration (every
//                                   iteration with its rolled_back flag: what a resume reads),
//                                   written after the iteration's files: a process killed between
//                                   them leaves a replay a resume adopts (UnsavedReplay)
//   DIR/drive_final.csv             t, drive: the best drive
//   DIR/drive_final.drv             the same drive as RPC III (TIME_TYPE DRIVE, mm)
//   DIR/summary.json                schema rigloop.campaign/2 (/1 plus final_peak_error,
//                                   candidates, fatigue)
//   DIR/report.html                 the campaign report (services/report), whatever the outcome
//   DIR/.lock                       held (flock) by the one process writing DIR; names it
//   DIR/.front_end.lock             held (flock) by the `rigloop campaign` running in DIR, from
//                                   before it writes anything there (LockForFrontEnd)
// A failed campaign never writes summary.json over a directory that can be resumed: the
// directory stays as the last recorded iteration left it.
#pragma once

#include <iosfwd>
#include <optional>
#include <stdexcept>
#include <memory>
#include <string>
#include <utility>

#include "services/campaign/campaign.hpp"
#include "services/campaign/step_progress.hpp"

namespace rigloop::services {

// Thrown when another process (or another lock in this one) writes the campaign directory.
class DirectoryInUse : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An exclusive lock on a campaign directory: flock(2) on DIR/.lock, held from construction to
// destruction, released by the kernel if the process dies. The file names the holder. (flock
// is per open file, so two locks in one process exclude each other too; over NFS it is only as
// good as the server's lock support.)
class CampaignDirectoryLock {
 public:
  // `holder` says who writes DIR ("campaign X, pid P on host H"); `file` is the lock file's name
  // in DIR (kFrontEndLockFile for the front end's).
  // @throws DirectoryInUse naming the holder; std::runtime_error if DIR/file cannot be opened.
  CampaignDirectoryLock(const std::string& dir, const std::string& holder,
                        const std::string& file = ".lock");
  ~CampaignDirectoryLock();
  CampaignDirectoryLock(const CampaignDirectoryLock&) = delete;
  CampaignDirectoryLock& operator=(const CampaignDirectoryLock&) = delete;

  // Who holds the lock DIR/file now, or "" if no one does.
  static std::string Holder(const std::string& dir, const std::string& file = ".lock");

  // Releases the lock now, and removes its file first if this lock made it: what a refused
  // campaign calls, so that it leaves nothing the user did not have. Idempotent.
  void Discard();

 private:
  std::string path_;
  bool created_ = false;  // DIR/file did not exist before this lock
  int fd_ = -1;
};

// The lock file of the `rigloop campaign` process that runs a campaign in DIR (its front end),
// beside DIR/.lock, the lock of the process that writes the iterations (the corrector node, or
// the front end itself in process): in processes mode these are two processes, and flock
// excludes two open files even in one process.
inline constexpr const char* kFrontEndLockFile = ".front_end.lock";

// Locks DIR for a campaign's front end before it writes anything there (campaign.yaml, rig.yaml,
// reference.csv), held until the returned lock is destroyed, at the command's end: a second
// campaign pointed at DIR meanwhile is refused before it writes a file, whether DIR's writer is
// this front end or its corrector. Also refused while DIR/.lock is held (a corrector still
// writing DIR: one left running by a killed --attach front end); the lock file it made for that
// is removed again. DIR must exist.
// @throws DirectoryInUse naming the holder.
std::unique_ptr<CampaignDirectoryLock> LockForFrontEnd(const std::string& dir,
                                                       const std::string& holder);

// "campaign C, pid P on host H": the holder text of this process for campaign C.
std::string LockHolder(const std::string& campaign_id);

class CampaignDirectory final : public CampaignObserver {
 public:
  // Creates DIR and DIR/iterations and locks DIR for `holder` (see CampaignDirectoryLock).
  // `progress` (may be null) gets one line per iteration.
  // @throws DirectoryInUse if another writer holds DIR; std::runtime_error if the directories
  //         cannot be created.
  CampaignDirectory(std::string dir, double sample_rate_hz, std::ostream* progress,
                    const std::string& holder = LockHolder(""));

  // Also show each long step on `progress` (StepProgress): live, rewriting one line, when it is a
  // terminal; else one line per step. Without this call steps are not shown.
  void ShowSteps(bool live);

  void OnStepBegin(const std::string& what, double expected_s) override;
  void OnStepEnd() override;
  void OnIdentificationRun(const Eigen::VectorXd& drive_m, const Eigen::VectorXd& response_m) override;
  void OnTrajectoryRun(const Eigen::VectorXd& excitation_m,
                       const Eigen::VectorXd& response_change_m) override;
  void OnModel(const CampaignResult& partial) override;
  void OnBandChoice(const std::string& band_choice) override;
  void OnIteration(const correction::PendingDrive& drive, const Eigen::VectorXd& response_m,
                   const correction::IterationRecord& record,
                   const correction::SessionState& state) override;
  // drive_final.csv and .drv (when there is one) and summary.json; false (nothing written) for a failed
  // result over a directory that can be resumed (ResultMayOverwrite).
  bool WriteResult(const CampaignResult& result);

  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  CampaignDirectoryLock lock_;
  double fs_;
  std::ostream* progress_;
  std::unique_ptr<StepProgress> steps_;
};

// The resume point persisted in `dir` (identification.csv, trajectory.csv and band_choice.txt if
// there, session_state.txt, the best iteration's iterations/NNN_response.csv and the pending
// drive's unsaved replay, UnsavedReplay; for a campaign started with --model, which has no
// identification.csv, model.json instead), or nullopt when the campaign there never got past its
// identification (then it must start again).
// @throws std::invalid_argument naming the file if one is there but malformed.
std::optional<ResumePoint> LoadResumePoint(const std::string& dir);

// The drive and response of iteration state.pending.index when `dir` holds them but not the
// state saved after them (a process killed between iterations/NNN_*.csv and session_state.txt):
// both files there, read back whole (17 digits: the doubles written), the reference's length;
// else both empty (nothing played, or a half-written iteration: the drive is played again).
// Whether the drive is the one to play next is the resumed campaign's check.
std::pair<Eigen::VectorXd, Eigen::VectorXd> UnsavedReplay(const std::string& dir,
                                                          const correction::SessionState& state);

// Whether a result with `outcome` may be written over `dir`: anything but kFailed, and kFailed
// only while the directory holds no recorded iteration (session_state.txt). A failure or an
// interruption never replaces a resumable record with an empty one.
bool ResultMayOverwrite(const std::string& dir, CampaignOutcome outcome);

// The progress line of one iteration, the same in process and in processes mode:
// "iteration 3: e_rel 0.1800 %, peak error 0.210 mm, drive peak 22.218 mm[, clipped][, rolled back]"
std::string IterationProgressLine(int index, double rel_rms_error_percent, double peak_error_m,
                                  double drive_peak_m, bool clipped, bool rolled_back);

// summary.json's content (schema "rigloop.campaign/2"): "status" is ToString(outcome), "converged"
// whether that is kConverged, every iteration with its "rolled_back" flag and "rollbacks" their
// count; since /2 also "final_peak_error" (m, of the best iteration), "candidates" (spec,
// status, validation and estimation simulation fit %, chosen) and "fatigue" (the rainflow
// pseudo-damage ratios response/reference for "basquin_slopes" 3, 5, 10, cycle counts and the
// largest ranges in m; null when the best response is not in memory), "noise_floor_source"
// ("rig", "setting", "not known") and "noise_floor_ratio" (final e_rel / floor, null when the
// floor is not known), "band_choice" (CampaignResult::band_choice, null when the rule did not
// apply) and "trajectory_choice" (CampaignResult::trajectory_choice, null for the frf method).
std::string CampaignSummaryJson(const CampaignResult& result);

}  // namespace rigloop::services
