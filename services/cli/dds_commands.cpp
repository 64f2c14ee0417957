// `rigloop dds ping` / `rigloop dds echo`: a round trip of one drive file between two processes,
// to check a DDS profile (loopback, shared memory, lab network) before running a campaign.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/logger.h>

#include "services/cli/commands.hpp"
#include "services/cli/dds_options.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/logging.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {

namespace {
std::string Environment(const char* name) {
  const char* value = std::getenv(name);
  return value != nullptr ? value : "";
}
}  // namespace

std::string DdsCliOptions::EffectiveSecurityDir() const {
  return !security_dir.empty() ? security_dir : Environment("RIGLOOP_SECURITY_DIR");
}

std::string DdsCliOptions::EffectiveIdentity() const {
  if (!identity.empty()) return identity;
  const std::string from_environment = Environment("RIGLOOP_IDENTITY");
  return !from_environment.empty() ? from_environment : default_identity;
}

std::string DdsCliOptions::EffectivePartition() const {
  if (partition) return dds::TrimPartition(*partition);
  const std::string from_environment = dds::DefaultPartition();
  if (std::string error; !dds::ValidatePartition(from_environment, &error)) {
    throw std::invalid_argument("RIGLOOP_DDS_PARTITION: " + error);
  }
  return from_environment;
}

dds::ParticipantOptions DdsCliOptions::ToParticipantOptions(const std::string& name) const {
  dds::ParticipantOptions options;
  options.profile_file = profile_file;
  options.domain_id = domain_id;
  options.partition = EffectivePartition();
  options.name = name;
  options.security_dir = EffectiveSecurityDir();
  if (!options.security_dir.empty()) options.identity = EffectiveIdentity();
  return options;
}

void AddDdsOptions(CLI::App& command, DdsCliOptions& options, const std::string& default_identity) {
  options.default_identity = default_identity;
  command.add_option("--dds-profile", options.profile_file,
                     "Fast DDS XML transport profile (default: config/dds/loopback.xml)")
      ->check(CLI::ExistingFile);
  command.add_option("--dds-domain", options.domain_id, "DDS domain id")
      ->capture_default_str()
      ->check(CLI::Range(0, 232));
  command
      .add_option("--dds-partition", options.partition,
                  "DDS partition: only nodes in the same partition (and domain) see each other, to "
                  "separate concurrent runs on one domain (default: $RIGLOOP_DDS_PARTITION, else "
                  "the default partition; '' is the default partition)")
      ->check(
          [](const std::string& value) {
            std::string error;
            return dds::ValidatePartition(value, &error) ? std::string() : error;
          },
          "NAME");
  command.add_option("--security", options.security_dir,
                     "Secured lab: the credentials directory of `rigloop security init` "
                     "(default: $RIGLOOP_SECURITY_DIR; none: unsecured)");
  command.add_option("--identity", options.identity,
                     "Secured lab: this program's identity in that directory (default: "
                     "$RIGLOOP_IDENTITY, else " + default_identity + ")");
}

namespace {

using DriveWriter = dds::Writer<msg::DriveFile, msg::DriveFilePubSub>;
using DriveReader = dds::Reader<msg::DriveFile, msg::DriveFilePubSub>;
using ResponseWriter = dds::Writer<msg::Response, msg::ResponsePubSub>;
using ResponseReader = dds::Reader<msg::Response, msg::ResponsePubSub>;

struct PingOptions {
  DdsCliOptions dds;
  std::string rig_id = "echo";
  long samples = 1000000;
  double rate_hz = 1024.0;
  double timeout_s = 30.0;
  unsigned seed = 1;
  int repeat = 1;
};

struct EchoOptions {
  DdsCliOptions dds;
  std::string rig_id = "echo";
  int count = 1;
  std::optional<double> timeout_s;  // unset: 60 s, or no limit with --count 0
  double rate_hz = 1024.0;     // announced in RigInfo
  double delay_s = 0.0;        // "play time" before answering, to test faults mid-play
};

// Whole milliseconds of a timeout in s; inf (no limit) saturates at a year.
dds::Milliseconds ToMs(double seconds) {
  constexpr double kYear_s = 365.0 * 24 * 3600;
  return dds::Milliseconds(static_cast<long>(std::llround(std::min(seconds, kYear_s) * 1000.0)));
}

// @throws std::invalid_argument unless seconds is > 0 (inf: no limit).
void RequireTimeout(double seconds) {
  if (!(seconds > 0)) {  // also NaN
    std::ostringstream out;
    out << "--timeout must be a number of seconds > 0 (inf: no limit), not " << seconds;
    throw std::invalid_argument(out.str());
  }
}

// Sends `drive` and waits for its verified echo; returns the round-trip time in seconds.
double RoundTrip(const DriveRecord& drive, std::uint64_t checksum, const PingOptions& options,
                 DriveWriter& drives, ResponseReader& responses) {
  auto log = Logger("dds-ping");
  const auto start = std::chrono::steady_clock::now();
  drives.Write(ToMessage(drive));
  const auto deadline = start + ToMs(options.timeout_s);
  while (!StopRequested()) {
    const auto left =
        std::chrono::duration_cast<dds::Milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    auto message = responses.Take(left);
    if (!message) break;
    ResponseRecord response;
    try {
      response = FromMessage(*message);
    } catch (const MessageRejected& e) {
      log->warn("ignored response: {}", e.what());
      continue;
    }
    if (response.campaign_id != drive.campaign_id || response.drive_checksum != checksum) {
      log->warn("ignored a response to another drive (campaign {})", response.campaign_id);
      continue;
    }
    if (response.rejected) throw std::runtime_error("the echo node rejected the drive: " + response.error);
    if (response.displacement_m.size() != drive.drive_m.size() ||
        DriveChecksum(response.displacement_m) != checksum) {
      throw std::runtime_error("echoed samples differ from the drive that was sent");
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  throw std::runtime_error("no verified response within " + std::to_string(options.timeout_s) +
                           " s");
}

int RunPing(const PingOptions& options) {
  auto log = Logger("dds-ping");
  if (options.samples < 1) throw std::invalid_argument("--samples must be >= 1");
  RequireTimeout(options.timeout_s);
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop dds-ping"));
  if (!participant.identity().empty()) log->info("{}", participant.security_summary());
  DriveWriter drives(participant, dds::kDriveTopic.topic, dds::kDriveTopic.writer_profile);
  ResponseReader responses(participant, dds::kResponseTopic.topic,
                           dds::kResponseTopic.reader_profile);
  log->info("waiting for an echo node on {} ({})", participant.profile_file(), participant.Where());
  if (!drives.WaitForMatch(ToMs(options.timeout_s)) ||
      !responses.WaitForMatch(ToMs(options.timeout_s))) {
    throw std::runtime_error("no echo node matched within " + std::to_string(options.timeout_s) +
                             " s (is `rigloop dds echo` running with the same profile, domain and "
                             "partition?)");
  }

  DriveRecord drive;
  drive.rig_id = options.rig_id;
  drive.kind = DriveKind::kVerification;
  drive.sample_rate_hz = options.rate_hz;
  drive.drive_m.resize(options.samples);
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (long i = 0; i < options.samples; ++i) drive.drive_m[i] = noise(rng);
  const std::uint64_t checksum = DriveChecksum(drive.drive_m);
  const double megabytes = 8.0 * static_cast<double>(options.samples) / 1e6;

  std::vector<double> times;
  for (int run = 0; run < options.repeat && !StopRequested(); ++run) {
    drive.campaign_id = "ping-" + std::to_string(options.seed) + "-" + std::to_string(run);
    const double seconds = RoundTrip(drive, checksum, options, drives, responses);
    times.push_back(seconds);
    if (options.repeat > 1) {
      log->info("run {}: {:.3f} s", run + 1, seconds);
    }
  }
  if (times.size() != static_cast<std::size_t>(options.repeat)) {
    throw std::runtime_error("stopped before the last round trip");
  }
  std::sort(times.begin(), times.end());
  if (options.repeat == 1) {
    std::printf("round trip ok: %ld samples (%.1f MB each way) verified in %.3f s\n",
                options.samples, megabytes, times[0]);
  } else {
    std::printf(
        "round trip ok: %ld samples (%.1f MB each way) verified %d times: median %.3f s, "
        "min %.3f s, max %.3f s\n",
        options.samples, megabytes, options.repeat, times[times.size() / 2], times.front(),
        times.back());
  }
  return 0;
}

int RunEcho(const EchoOptions& options) {
  auto log = Logger("dds-echo");
  if (options.count < 0) {
    throw std::invalid_argument("--count must be >= 0 (0: until Ctrl-C), not " +
                                std::to_string(options.count));
  }
  const double timeout_s = options.timeout_s.value_or(
      options.count == 0 ? std::numeric_limits<double>::infinity() : 60.0);
  RequireTimeout(timeout_s);
  dds::Participant participant(options.dds.ToParticipantOptions("rigloop dds-echo"));
  if (!participant.identity().empty()) log->info("{}", participant.security_summary());
  DriveReader drives(participant, dds::kDriveTopic.topic, dds::kDriveTopic.reader_profile);
  ResponseWriter responses(participant, dds::kResponseTopic.topic,
                           dds::kResponseTopic.writer_profile);
  // Announce itself as a (perfect) rig, so campaign ports can use it as a stand-in.
  dds::Writer<msg::RigInfo, msg::RigInfoPubSub> rig_info(participant, dds::kRigInfoTopic.topic,
                                                          dds::kRigInfoTopic.writer_profile);
  RigInfoRecord info;
  info.rig_id = options.rig_id;
  info.kind = "echo";
  info.sample_rate_hz = options.rate_hz;
  rig_info.Write(ToMessage(info));
  log->info("echoing drives for rig '{}' on {} ({})", options.rig_id, participant.profile_file(),
            participant.Where());
  int answered = 0;
  const auto deadline = std::chrono::steady_clock::now() + ToMs(timeout_s);
  while (!StopRequested() && (options.count <= 0 || answered < options.count)) {
    if (std::chrono::steady_clock::now() >= deadline) {
      throw std::runtime_error("echo timed out after " + std::to_string(timeout_s) +
                               " s with " + std::to_string(answered) + " drive(s) answered");
    }
    auto message = drives.Take(dds::Milliseconds(200));
    if (!message) continue;
    if (message->rig_id() != options.rig_id) continue;  // another rig's drive
    log->info("received drive {} of campaign {}", message->iteration(), message->campaign_id());
    if (options.delay_s > 0) {
      const auto until = std::chrono::steady_clock::now() + ToMs(options.delay_s);
      while (!StopRequested() && std::chrono::steady_clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    ResponseRecord response;
    response.rig_id = message->rig_id();
    response.campaign_id = message->campaign_id();
    response.iteration = message->iteration();
    try {
      DriveRecord drive = FromMessage(*message);
      response.kind = drive.kind;
      response.sample_rate_hz = drive.sample_rate_hz;
      response.drive_checksum = message->checksum();
      response.displacement_m = std::move(drive.drive_m);
      log->info("echo {} samples of campaign {}", response.displacement_m.size(),
                response.campaign_id);
    } catch (const MessageRejected& e) {
      log->warn("rejected drive: {}", e.what());
      response.rejected = true;
      response.error = e.what();
    }
    responses.Write(ToMessage(response));
    ++answered;
  }
  // Let the reader receive the last (large) response before the participant goes away.
  responses.WaitForAcknowledgments(dds::Milliseconds(5000));
  return 0;
}

}  // namespace

void RegisterDdsCommands(CLI::App& root, CommandContext& context) {
  CLI::App* group = root.add_subcommand("dds", "Check a DDS profile with a drive-file round trip");
  group->require_subcommand(1);

  auto ping = std::make_shared<PingOptions>();
  CLI::App* ping_cmd =
      group->add_subcommand("ping", "Send one drive file to `rigloop dds echo` and verify it");
  AddDdsOptions(*ping_cmd, ping->dds, "ping");
  ping_cmd->add_option("--samples", ping->samples, "Samples in the drive")->capture_default_str();
  ping_cmd->add_option("--rig-id", ping->rig_id, "Rig id (DDS key)")->capture_default_str();
  ping_cmd->add_option("--timeout", ping->timeout_s, "Seconds to wait for the echo")
      ->capture_default_str();
  ping_cmd->add_option("--seed", ping->seed, "Seed of the random drive")
      ->check(SeedValidator(std::numeric_limits<unsigned>::max()))
      ->capture_default_str();
  ping_cmd->add_option("--repeat", ping->repeat, "Round trips to time (median, min, max)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  ping_cmd->callback([ping, &context] { context.exit_code = RunPing(*ping); });

  auto echo = std::make_shared<EchoOptions>();
  CLI::App* echo_cmd = group->add_subcommand("echo", "Answer drive files with their own samples");
  AddDdsOptions(*echo_cmd, echo->dds, "echo");
  echo_cmd->add_option("--count", echo->count, "Drives to answer before exiting (0: until Ctrl-C)")
      ->capture_default_str();
  echo_cmd->add_option("--rig-id", echo->rig_id, "Rig id (DDS key) to answer for")
      ->capture_default_str();
  echo_cmd->add_option("--timeout", echo->timeout_s,
                       "Seconds before giving up (default 60, no limit with --count 0; inf: no "
                       "limit)");
  echo_cmd->add_option("--rate", echo->rate_hz, "Sample rate announced in the rig info, Hz")
      ->capture_default_str();
  echo_cmd->add_option("--delay", echo->delay_s, "Seconds to wait before each answer")
      ->capture_default_str();
  echo_cmd->callback([echo, &context] { context.exit_code = RunEcho(*echo); });
}

}  // namespace rigloop::services::cli
