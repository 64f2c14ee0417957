#include "services/nodes/rig_sim_node.hpp"

#include <chrono>
#include <cstdio>
#include <stdexcept>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <spdlog/logger.h>

#include "rig_sim/multi_channel_plant.hpp"
#include "rig_sim/plant.hpp"
#include "services/campaign/rig_port.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/campaign_codec.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {

namespace {

std::string Hex(const unsigned char* bytes, std::size_t n) {
  std::string text;
  char pair[3];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(pair, sizeof pair, "%02x", bytes[i]);
    text += pair;
  }
  return text;
}

std::string WriterId(const eprosima::fastrtps::rtps::GUID_t& guid) {
  return Hex(guid.guidPrefix.value, sizeof guid.guidPrefix.value) + "." +
         Hex(guid.entityId.value, sizeof guid.entityId.value);
}

std::string Describe(const RigInfoRecord& node) {
  return "node " + (node.node_id.empty() ? std::string("(unnamed)") : node.node_id) + " (" +
         node.kind + ", " +
         (node.serving_campaign_id.empty() ? std::string("idle")
                                           : "serving campaign " + node.serving_campaign_id) +
         ")";
}

// Of two nodes announcing one rig id, the one that keeps it: a node serving a campaign, else
// the one that announced first (a node that states no time, such as `rigloop dds echo`, counts
// as the latest), else the smaller node id. Both nodes apply the same rule to the same two
// announcements, so exactly one of them yields.
bool KeepsTheRig(const RigInfoRecord& a, const RigInfoRecord& b) {
  const bool a_serves = !a.serving_campaign_id.empty();
  const bool b_serves = !b.serving_campaign_id.empty();
  if (a_serves != b_serves) return a_serves;
  const auto when = [](const RigInfoRecord& node) {
    return node.announced_ns == 0 ? ~std::uint64_t{0} : node.announced_ns;
  };
  if (when(a) != when(b)) return when(a) < when(b);
  return a.node_id < b.node_id;
}

}  // namespace

struct RigSimNode::Endpoints {
  explicit Endpoints(dds::Participant& participant)
      : drives(participant, dds::kDriveTopic.topic, dds::kDriveTopic.reader_profile),
        responses(participant, dds::kResponseTopic.topic, dds::kResponseTopic.writer_profile),
        rig_info(participant, dds::kRigInfoTopic.topic, dds::kRigInfoTopic.writer_profile),
        rivals(participant, dds::kRigInfoTopic.topic, dds::kRigInfoTopic.reader_profile),
        statuses(participant, dds::kCampaignStatusTopic.topic,
                 dds::kCampaignStatusTopic.reader_profile) {
    drives.WatchWriters();
  }

  dds::Reader<msg::DriveFile, msg::DriveFilePubSub> drives;
  dds::Writer<msg::Response, msg::ResponsePubSub> responses;
  dds::Writer<msg::RigInfo, msg::RigInfoPubSub> rig_info;
  dds::Reader<msg::RigInfo, msg::RigInfoPubSub> rivals;        // other nodes of this rig id
  dds::Reader<msg::CampaignStatus, msg::CampaignStatusPubSub> statuses;  // claims that end
};

RigSimNode::RigSimNode(dds::Participant& participant, rig_sim::Plant& plant, std::string kind,
                       std::shared_ptr<spdlog::logger> log, RigSimNodeOptions options)
    : RigSimNode(participant, std::make_unique<PlantRigPort>(plant, std::move(kind)), nullptr,
                 std::move(log), options) {}

RigSimNode::RigSimNode(dds::Participant& participant, rig_sim::MultiChannelPlant& plant,
                       std::string kind, std::shared_ptr<spdlog::logger> log,
                       RigSimNodeOptions options)
    : RigSimNode(participant,
                 std::make_unique<MultiChannelPlantRigPort>(plant, std::move(kind),
                                                            options.config_digest,
                                                            options.config_values),
                 nullptr, std::move(log), options) {}

RigSimNode::RigSimNode(dds::Participant& participant, RigPort& rig,
                       std::shared_ptr<spdlog::logger> log, RigSimNodeOptions options)
    : RigSimNode(participant, nullptr, &rig, std::move(log), options) {}

RigSimNode::RigSimNode(dds::Participant& participant, std::unique_ptr<RigPort> owned,
                       RigPort* rig, std::shared_ptr<spdlog::logger> log,
                       RigSimNodeOptions options)
    : endpoints_(std::make_unique<Endpoints>(participant)),
      plant_port_(std::move(owned)),
      rig_(plant_port_ ? *plant_port_ : *rig),
      log_(std::move(log)) {
  info_ = rig_.info();
  info_.serving_campaign_id.clear();
  info_.announced_ns = 0;
  info_.node_id = dds::NodeId(participant.get()->guid().guidPrefix);
  // Before announcing: is the rig id already served on this domain?
  const auto deadline = std::chrono::steady_clock::now() + options.exclusive_check;
  while (std::chrono::steady_clock::now() < deadline && !StopRequested()) {
    auto message = endpoints_->rivals.Take(std::chrono::milliseconds(100));
    if (!message || message->rig_id() != info_.rig_id || message->node_id() == info_.node_id) {
      continue;
    }
    RigInfoRecord other;
    try {
      other = FromMessage(*message);
    } catch (const MessageRejected&) {
      other.rig_id = message->rig_id();
      other.kind = message->kind();
      other.node_id = message->node_id();
      other.serving_campaign_id = message->serving_campaign_id();
    }
    throw RigIdInUse("rig '" + info_.rig_id + "' is already served on this DDS domain by " +
                     Describe(other) + ": stop that node or choose another --rig-id");
  }
  if (StopRequested()) return;  // stopped while it looked: never announced, Run() returns
  info_.announced_ns = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now().time_since_epoch())
          .count());
  Announce();
  if (info_.multi_channel()) {
    log_->info("rig '{}' ({}) ready as node {}: {} Hz, {} drive channels, {} response channels",
               info_.rig_id, info_.kind, info_.node_id, info_.sample_rate_hz,
               info_.drive_channels.size(), info_.response_channels.size());
  } else {
    log_->info("rig '{}' ({}) ready as node {}: {} Hz, stroke +/-{} m, velocity {} m/s",
               info_.rig_id, info_.kind, info_.node_id, info_.sample_rate_hz,
               info_.limits.stroke_m, info_.limits.velocity_m_s);
  }
}

RigSimNode::~RigSimNode() = default;

void RigSimNode::Stop() { stop_ = true; }

void RigSimNode::Announce() { endpoints_->rig_info.Write(ToMessage(info_)); }

void RigSimNode::Run() {
  while (!stop_ && !StopRequested() && yielded_.empty()) ServeOne(std::chrono::milliseconds(200));
  log_->info("rig '{}' stopped after {} drive(s)", info_.rig_id, answered_);
  if (!yielded_.empty()) throw std::runtime_error(yielded_);
}

// A rival that started at the same time as this node (neither saw the other before announcing):
// the loser of KeepsTheRig stops serving.
void RigSimNode::WatchRivals() {
  while (auto message = endpoints_->rivals.Take(std::chrono::milliseconds(0))) {
    if (message->rig_id() != info_.rig_id || message->node_id() == info_.node_id) continue;
    RigInfoRecord other;
    other.node_id = message->node_id();
    other.kind = message->kind();
    other.announced_ns = message->announced_ns();
    other.serving_campaign_id = message->serving_campaign_id();
    if (KeepsTheRig(info_, other)) {
      log_->error("{} also announces rig '{}'; it must yield to this node", Describe(other),
                  info_.rig_id);
    } else if (yielded_.empty()) {
      yielded_ = "rig '" + info_.rig_id + "' is also served by " + Describe(other) +
                 ", which keeps it: this node stops";
      log_->error("{}", yielded_);
    }
  }
}

// The claim ends with its campaign (its final status), or when the claiming corrector is gone.
void RigSimNode::ReleaseEndedClaim() {
  std::string ended;
  while (auto status = endpoints_->statuses.Take(std::chrono::milliseconds(0))) {
    if (status->rig_id() == info_.rig_id && status->finished() &&
        status->campaign_id() == info_.serving_campaign_id) {
      ended = "campaign " + info_.serving_campaign_id + " ended";
    }
  }
  for (const auto& event : endpoints_->drives.WriterEvents()) {
    const std::string id = WriterId(event.writer);
    if (event.kind == dds::WriterEvent::kAlive) {
      lost_writers_.erase(id);
    } else {
      lost_writers_.insert(id);
    }
  }
  if (!claimant_.empty() && lost_writers_.count(claimant_) > 0) {
    ended = "the corrector of campaign " + info_.serving_campaign_id + " is gone";
  }
  if (ended.empty() || info_.serving_campaign_id.empty()) return;
  log_->info("rig '{}' released: {}", info_.rig_id, ended);
  info_.serving_campaign_id.clear();
  claimant_.clear();
  Announce();
}

bool RigSimNode::ServeOne(std::chrono::milliseconds timeout) {
  WatchRivals();
  auto taken = endpoints_->drives.TakeWithWriter(timeout);
  ReleaseEndedClaim();
  if (!yielded_.empty()) return false;
  if (!taken || taken->first.rig_id() != info_.rig_id) return false;  // not for this rig
  // Addressed to another node of this rig id (one this node rivals): not ours to play.
  if (!taken->first.node_id().empty() && taken->first.node_id() != info_.node_id) return false;
  const msg::DriveFile* message = &taken->first;
  const std::string writer = WriterId(taken->second);
  if (!info_.serving_campaign_id.empty() && message->campaign_id() != info_.serving_campaign_id &&
      writer != claimant_) {
    ResponseRecord busy;
    busy.rig_id = message->rig_id();
    busy.campaign_id = message->campaign_id();
    busy.iteration = message->iteration();
    busy.sample_rate_hz = message->sample_rate_hz();
    busy.drive_checksum = message->checksum();
    busy.rejected = true;
    busy.error = "rig '" + info_.rig_id + "' is serving campaign " + info_.serving_campaign_id +
                 " until it ends or is released";
    log_->warn("refused drive {} of campaign {}: serving campaign {}", busy.iteration,
               busy.campaign_id, info_.serving_campaign_id);
    endpoints_->responses.Write(ToMessage(busy));
    ++answered_;
    return true;
  }
  if (message->campaign_id() != info_.serving_campaign_id) {
    // A free rig, or the claiming corrector's next campaign (a corrector runs one at a time).
    info_.serving_campaign_id = message->campaign_id();
    log_->info("rig '{}' claimed by campaign {}", info_.rig_id, info_.serving_campaign_id);
    Announce();
  }
  claimant_ = writer;  // also a restarted corrector of the same campaign
  ResponseRecord response;
  try {
    const DriveRecord drive = FromMessage(*message);
    // The one drive check (DriveRefusal: core::CheckDrive from rest at the plant's rate, on
    // every channel of a multi-channel rig), before a single sample is played: a drive that
    // fails it is never started.
    const std::string refusal = DriveRefusal(drive, info_);
    if (!refusal.empty()) {
      // Checked before a single sample is played: a drive beyond the limits is never started.
      response.rig_id = drive.rig_id;
      response.campaign_id = drive.campaign_id;
      response.iteration = drive.iteration;
      response.kind = drive.kind;
      response.sample_rate_hz = drive.sample_rate_hz;
      response.drive_checksum = message->checksum();
      response.rejected = true;
      response.error = refusal;
    } else {
      log_->info("playing drive {} of campaign {}", drive.iteration, drive.campaign_id);
      const auto start = std::chrono::steady_clock::now();
      response = rig_.Play(drive);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      log_->info("played drive {} of campaign {}: {} samples in {:.2f} s{}{}", drive.iteration,
                 drive.campaign_id, drive.samples_per_channel(), seconds,
                 response.stroke_limit_hit ? ", end stop hit" : "",
                 response.valve_saturated ? ", valve saturated" : "");
    }
  } catch (const MessageRejected& e) {
    response.rig_id = message->rig_id();
    response.campaign_id = message->campaign_id();
    response.iteration = message->iteration();
    response.drive_checksum = message->checksum();
    response.rejected = true;
    response.error = e.what();
  }
  if (response.rejected && (stop_ || StopRequested())) {
    log_->info("stopped before drive {} of campaign {} was answered: {}", response.iteration,
               response.campaign_id, response.error);
    return false;
  }
  if (response.rejected) log_->warn("rejected drive {}: {}", response.iteration, response.error);
  endpoints_->responses.Write(ToMessage(response));
  ++answered_;
  return true;
}

}  // namespace rigloop::services
