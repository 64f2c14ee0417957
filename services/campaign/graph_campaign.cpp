#include "services/campaign/graph_campaign.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <thread>

#include <spdlog/logger.h>

#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/step_progress.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/file_bytes.hpp"
#include "services/stop_signal.hpp"
#include "services/supervisor.hpp"

namespace rigloop::services {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

std::vector<std::string> DdsArgs(const GraphCampaignOptions& options,
                                 const std::string& partition) {
  std::vector<std::string> args;
  if (!options.dds_profile.empty()) args.insert(args.end(), {"--dds-profile", options.dds_profile});
  args.insert(args.end(), {"--dds-domain", std::to_string(options.dds_domain)});
  args.insert(args.end(), {"--dds-partition", partition});
  if (!options.security_dir.empty()) args.insert(args.end(), {"--security", options.security_dir});
  return args;
}

void StartNodes(const GraphCampaignOptions& options, const std::string& partition,
                Supervisor& supervisor) {
  const std::string self =
      options.executable.empty() ? Supervisor::SelfExecutable() : options.executable;
  const std::string logs = options.out_dir + "/logs";
  fs::create_directories(logs);
  const auto dds = DdsArgs(options, partition);
  auto spec = [&](const std::string& name, std::vector<std::string> args) {
    ChildSpec child;
    child.name = name;
    child.argv = {self, "node", name};
    child.argv.insert(child.argv.end(), args.begin(), args.end());
    child.argv.insert(child.argv.end(), dds.begin(), dds.end());
    if (!options.security_dir.empty()) child.argv.insert(child.argv.end(), {"--identity", name});
    child.log_file = logs + "/" + name + ".log";
    return child;
  };
  supervisor.Start(spec("rig-sim", {"--rig", options.rig_file, "--rig-id", options.rig_id}));
  supervisor.Start(spec("identifier", {}));
  // Its own corrector runs only this campaign, never another one sent to the same rig id.
  supervisor.Start(spec("corrector", {"--rig-id", options.rig_id, "--campaign-id",
                                      options.campaign_id}));
}

void PrintProgress(const CampaignStatusRecord& status, std::ostream& progress) {
  if (!status.channels.empty()) {
    // A multi-channel campaign's iteration: every controlled channel's e_rel and the worst.
    progress << "campaign: iteration " << status.iteration << ": e_rel";
    for (std::size_t i = 0; i < status.channels.size(); ++i) {
      progress << (i == 0 ? " " : ", ") << status.channels[i] << " "
               << status.channel_rel_rms_error_percent[i] << " %";
    }
    progress << " (worst " << status.rel_rms_error_percent << " %)"
             << (status.rolled_back ? ", rolled back" : "")
             << (status.clipped ? ", drive scaled or clipped" : "") << "\n"
             << std::flush;
    return;
  }
  progress << IterationProgressLine(static_cast<int>(status.iteration),
                                    status.rel_rms_error_percent, status.peak_error,
                                    status.drive_peak, status.clipped, status.rolled_back)
           << std::flush;
}

}  // namespace

CampaignStatusRecord RunGraphCampaign(const GraphCampaignOptions& options, std::ostream& progress,
                                      std::shared_ptr<spdlog::logger> log) {
  auto ended = [&](CampaignOutcome outcome, const std::string& why) {
    CampaignStatusRecord status;
    status.rig_id = options.rig_id;
    status.campaign_id = options.campaign_id;
    status.finished = true;
    status.outcome = outcome;
    status.message = why;
    return status;
  };
  auto failed = [&](const std::string& why) { return ended(CampaignOutcome::kFailed, why); };
  fs::create_directories(options.out_dir);
  // Refused before any node starts: another corrector writes this directory.
  if (const std::string holder = CampaignDirectoryLock::Holder(options.out_dir); !holder.empty()) {
    return failed("campaign directory " + options.out_dir + " is being written by " + holder);
  }

  dds::ParticipantOptions participant_options;
  participant_options.profile_file = options.dds_profile;
  participant_options.domain_id = options.dds_domain;
  participant_options.partition = options.dds_partition;
  participant_options.name = "rigloop campaign";
  participant_options.security_dir = options.security_dir;
  if (!options.security_dir.empty()) participant_options.identity = options.identity;
  dds::Participant participant(participant_options);
  log->info("DDS: {} ({})", participant.profile_file(), participant.Where());
  if (!participant.identity().empty()) log->info("{}", participant.security_summary());
  dds::Writer<msg::CampaignRequest, msg::CampaignRequestPubSub> requests(
      participant, dds::kCampaignRequestTopic.topic, dds::kCampaignRequestTopic.writer_profile);
  dds::Reader<msg::CampaignStatus, msg::CampaignStatusPubSub> statuses(
      participant, dds::kCampaignStatusTopic.topic, dds::kCampaignStatusTopic.reader_profile);
  // The rig's claim (RigInfo::serving_campaign_id), TRANSIENT_LOCAL: the latest announcement of
  // every node of the rig id arrives with discovery.
  dds::Reader<msg::RigInfo, msg::RigInfoPubSub> rig_info(participant, dds::kRigInfoTopic.topic,
                                                         dds::kRigInfoTopic.reader_profile);
  std::map<std::string, std::string> claims;  // node id -> campaign it serves
  std::optional<RigInfoRecord> announced;     // the rig's latest RigInfo
  auto busy = [&]() -> std::string {
    while (auto message = rig_info.Take(milliseconds(0))) {
      if (message->rig_id() == options.rig_id) {
        claims[message->node_id()] = message->serving_campaign_id();
        try {
          announced = FromMessage(*message);
        } catch (const std::exception& e) {
          log->warn("ignored a rig info: {}", e.what());
        }
      }
    }
    for (const auto& [node, campaign] : claims) {
      if (!campaign.empty() && campaign != options.campaign_id) {
        return "rig '" + options.rig_id + "' is serving campaign " + campaign + " (node " + node +
               "): one campaign per rig at a time; wait for it to end, or choose another --rig-id";
      }
    }
    return {};
  };

  Supervisor supervisor;
  if (!options.attach) StartNodes(options, participant.partition(), supervisor);

  log->info("waiting for the corrector of rig {}", options.rig_id);
  const auto match_deadline = Clock::now() + options.corrector_timeout;
  const auto waiting = [&] {
    return requests.matched() == 0 || (options.check_rig && !announced);
  };
  while (waiting() && Clock::now() < match_deadline && !StopRequested()) {
    if (const std::string why = busy(); !why.empty()) return failed(why);
    for (const std::string& line : supervisor.RestartExited(options.max_restarts)) {
      log->warn("{}", line);
    }
    // A node that refused to start (a rig id already served) is not restarted: give up now.
    if (const std::string exited = supervisor.FirstExited(); !exited.empty()) {
      return failed("node down for good: " + exited);
    }
    std::this_thread::sleep_for(milliseconds(50));
  }
  if (StopRequested()) return ended(CampaignOutcome::kStopped, "interrupted");
  if (requests.matched() == 0) {
    const std::string exited = supervisor.FirstExited();
    throw std::runtime_error("no corrector node matched within " +
                             std::to_string(options.corrector_timeout.count() / 1000) + " s" +
                             (exited.empty() ? "" : ": " + exited));
  }
  // Discovery of a running rig node takes about as long as that of the corrector: look once
  // more before the request goes out.
  if (const std::string why = busy(); !why.empty()) return failed(why);
  if (options.check_rig) {
    if (!announced) {
      throw std::runtime_error("no rig node announced rig '" + options.rig_id + "' within " +
                               std::to_string(options.corrector_timeout.count() / 1000) + " s");
    }
    options.check_rig(*announced);
  }
  CampaignRequestRecord request;
  request.rig_id = options.rig_id;
  request.campaign_id = options.campaign_id;
  request.sample_rate_hz = options.sample_rate_hz;
  request.reference_m = options.reference_m;
  request.config_yaml = options.settings_yaml;
  request.output_dir = options.out_dir;
  request.resume = options.resume;
  request.model_json = options.model_json;
  request.settings_schema = options.settings_schema;
  request.reference_channels = options.reference_channels;
  request.reference_units = options.reference_units;
  request.reference = options.reference;
  request.rig_yaml = options.rig_yaml;
  requests.Write(ToMessage(request));
  log->info("campaign {} sent to the corrector", options.campaign_id);

  std::uint32_t printed_replays = 0;
  auto last_heard = Clock::now();
  // The steps as the statuses tell them; a replay is expected to take as long as the last one.
  std::unique_ptr<StepProgress> steps;
  if (options.show_steps) steps = std::make_unique<StepProgress>(progress, options.live_steps);
  std::string step;
  auto step_started = Clock::now();
  double replay_s = 0.0;
  const bool multi_channel = !options.settings_schema.empty();
  const double drive_s =
      static_cast<double>(multi_channel ? options.reference.rows() : options.reference_m.size()) /
      std::max(options.sample_rate_hz, 1.0);
  const auto begin_step = [&](const std::string& what, double expected_s) {
    if (!steps || what == step) return;
    step = what;
    step_started = Clock::now();
    steps->Begin(what, expected_s);
  };
  while (!StopRequested()) {
    for (const std::string& line : supervisor.RestartExited(options.max_restarts)) {
      log->warn("{}", line);
    }
    if (const std::string exited = supervisor.FirstExited(); !exited.empty()) {
      return failed("node down for good: " + exited);
    }
    if (const std::string why = busy(); !why.empty()) return failed(why);
    auto message = statuses.Take(milliseconds(200));
    if (!message) {
      if (Clock::now() - last_heard > options.status_timeout) {
        return failed("no campaign status for " +
                      std::to_string(options.status_timeout.count() / 1000) + " s");
      }
      continue;
    }
    if (message->rig_id() != options.rig_id || message->campaign_id() != options.campaign_id) {
      continue;  // another campaign on the domain (or an old status replayed)
    }
    last_heard = Clock::now();
    CampaignStatusRecord status;
    try {
      status = FromMessage(*message);
    } catch (const std::exception& e) {
      log->warn("ignored a campaign status: {}", e.what());
      continue;
    }
    // An iteration's status: after the identification run's (replays 1); a multi-channel
    // campaign's carry the channels' e_rel (its --model campaign has no identification run).
    const bool iteration =
        multi_channel ? !status.channel_rel_rms_error_percent.empty() : status.replays >= 2;
    if (!status.finished && status.phase == CampaignPhase::kIterating &&
        status.replays > printed_replays && iteration) {
      if (steps) {
        steps->End();
        if (step.rfind("replay", 0) == 0) {
          replay_s = std::chrono::duration<double>(Clock::now() - step_started).count();
        }
      }
      PrintProgress(status, progress);
      printed_replays = status.replays;
      step.clear();
      char what[96];
      std::snprintf(what, sizeof what, "replay of iteration %u (%.1f s drive)",
                    status.iteration + 1, drive_s);
      begin_step(what, replay_s);
    } else if (!status.finished && !status.message.empty()) {
      log->info("{}: {}", ToString(status.phase), status.message);
    }
    if (!status.finished && status.phase == CampaignPhase::kExciting) {
      begin_step("identification run", 0.0);
    } else if (!status.finished && status.phase == CampaignPhase::kIdentifying) {
      begin_step("fitting the candidates", 0.0);
    } else if (!status.finished && status.phase == CampaignPhase::kIterating && printed_replays == 0) {
      char what[96];
      std::snprintf(what, sizeof what, "replay of iteration 0 (%.1f s drive)", drive_s);
      begin_step(what, 0.0);
    }
    if (status.finished && steps) steps->End();
    if (status.finished) {
      // With --attach the corrector may write on another host: keep a local summary too (a
      // resumed campaign's over the stopped one's; a shared directory has it already).
      const std::string summary = options.out_dir + "/summary.json";
      if (!status.summary_json.empty() && ResultMayOverwrite(options.out_dir, status.outcome) &&
          (!fs::exists(summary) || io::ReadTextFile(summary, "summary") != status.summary_json)) {
        io::WriteFileAtomically(summary, status.summary_json);
      }
      return status;
    }
  }
  return ended(CampaignOutcome::kStopped, "interrupted");
}

}  // namespace rigloop::services
