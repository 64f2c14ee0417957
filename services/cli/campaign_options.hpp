// The options of `rigloop campaign`, shared by its single-channel path (campaign_command.cpp)
// and its multi-channel path on a road simulator (multi_channel_campaign_command.cpp).
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "services/cli/dds_options.hpp"

namespace rigloop::services {
class CampaignDirectoryLock;
}

namespace rigloop::services::cli {

struct CampaignCliOptions {
  std::string mode = "processes";
  std::string config_file;
  std::string reference_file;
  std::string reference_channel;
  std::string reference_units;
  std::string reference_format = "auto";
  std::string rig_file;
  std::string method;
  std::optional<double> tolerance_percent;
  std::optional<int> max_iterations;
  std::string out_dir;
  std::string rig_id;
  bool attach = false;
  std::string resume_dir;
  std::string model_file;  // --model: an earlier campaign's model.json, instead of identifying
  DdsCliOptions dds;
  // Given on the command line (not the defaults): a resumed campaign refuses any that differ.
  bool config_given = false;
  bool rig_given = false;
  // A road simulator's campaign runs in process unless --mode processes is given explicitly
  // (its rig node as a process; with --attach, the campaign in a running corrector).
  bool mode_given = false;
  bool reference_given = false;
};

// services::LockForFrontEnd on DIR, taken before the command writes anything there; a busy
// DIR is refused as a caller's mistake (std::invalid_argument: one line, exit 2) naming its
// holder.
std::unique_ptr<CampaignDirectoryLock> LockOrRefuse(const std::string& dir,
                                                    const std::string& holder, bool resuming);

// The campaign directory of a front end: made (io::MakeOutputDirectory) and locked (LockOrRefuse)
// before anything is written there, and what the command made removed again when the campaign
// is refused, so that a refusal leaves nothing the user did not have: DIR itself when this
// command made it, else the front end's lock file when it was not there before (a refused
// campaign left an empty DIR/.front_end.lock). Refused is what happens unless Keep() was called
// first: an exception before the campaign began, or Refuse().
class FrontEndDirectory {
 public:
  // @throws std::invalid_argument from MakeOutputDirectory or LockOrRefuse (nothing made stays).
  FrontEndDirectory(const std::string& dir, const std::string& holder, bool resuming);
  ~FrontEndDirectory();
  FrontEndDirectory(const FrontEndDirectory&) = delete;
  FrontEndDirectory& operator=(const FrontEndDirectory&) = delete;

  // The campaign has begun (something may be played): DIR stays whatever happens now.
  void Keep() { kept_ = true; }
  // Refused after all (an attached corrector refused the request's input): removes what this
  // command made and releases the lock, Keep() or not.
  void Refuse();

 private:
  std::string dir_;
  bool made_ = false;  // DIR did not exist before this command
  bool kept_ = false;
  std::unique_ptr<CampaignDirectoryLock> lock_;
};

// `rigloop campaign` on a road simulator (a rig YAML with model: two_post_halfcar or
// four_poster): the multi-channel campaign, in process, with its rig node as a process
// (--mode processes) or in a running corrector node (--mode processes --attach).
// `settings_yaml` is the settings file's text with the command line's overrides applied,
// `settings_source` names it in messages. Returns the exit code (as the single-channel
// campaign's for each outcome).
// @throws std::invalid_argument for bad input, before anything is played.
int RunMultiChannelCampaignCommand(const CampaignCliOptions& options,
                                   const std::string& settings_source,
                                   const std::string& settings_yaml);

}  // namespace rigloop::services::cli
