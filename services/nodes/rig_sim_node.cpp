#include "services/nodes/rig_sim_node.hpp"

#include <stdexcept>

#include "core/drive_check.hpp"
#include "rig_sim/plant.hpp"
#include "services/campaign/rig_port.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {

struct RigSimNode::Endpoints {
  explicit Endpoints(dds::Participant& participant)
      : drives(participant, dds::kDriveTopic.topic, dds::kDriveTopic.reader_profile),
        responses(participant, dds::kResponseTopic.topic, dds::kResponseTopic.writer_profile),
        rig_info(participant, dds::kRigInfoTopic.topic, dds::kRigInfoTopic.writer_profile) {}

  dds::Reader<msg::DriveFile, msg::DriveFilePubSub> drives;
  dds::Writer<msg::Response, msg::ResponsePubSub> responses;
  dds::Writer<msg::RigInfo, msg::RigInfoPubSub> rig_info;
};

RigSimNode::RigSimNode(dds::Participant& participant, rig_sim::Plant& plant, std::string kind,
                       std::shared_ptr<spdlog::logger> log)
    : endpoints_(std::make_unique<Endpoints>(participant)), plant_(plant), log_(std::move(log)) {
  RigInfoRecord info;
  info.rig_id = plant.rig_id();
  info.kind = std::move(kind);
  info.sample_rate_hz = plant.sample_rate_hz();
  info.limits = plant.limits();
  endpoints_->rig_info.Write(ToMessage(info));
  log_->info("rig '{}' ({}) ready: {} Hz, stroke +/-{} m, velocity {} m/s", info.rig_id,
             info.kind, info.sample_rate_hz, info.limits.stroke_m, info.limits.velocity_m_s);
}

RigSimNode::~RigSimNode() = default;

void RigSimNode::Stop() { stop_ = true; }

void RigSimNode::Run() {
  while (!stop_ && !StopRequested()) ServeOne(std::chrono::milliseconds(200));
  log_->info("rig '{}' stopped after {} drive(s)", plant_.rig_id(), answered_);
}

bool RigSimNode::ServeOne(std::chrono::milliseconds timeout) {
  auto message = endpoints_->drives.Take(timeout);
  if (!message || message->rig_id() != plant_.rig_id()) return false;  // not for this rig
  ResponseRecord response;
  try {
    const DriveRecord drive = FromMessage(*message);
    // The one drive check (core::CheckDrive, from rest, at the plant's rate), before a single
    // sample is played: a drive that fails it is never started.
    const core::DriveVerdict verdict = core::CheckDrive(drive.drive_m, drive.sample_rate_hz,
                                                        plant_.sample_rate_hz(), plant_.limits());
    if (!verdict.accepted) {
      // Checked before a single sample is played: a drive beyond the limits is never started.
      response.rig_id = drive.rig_id;
      response.campaign_id = drive.campaign_id;
      response.iteration = drive.iteration;
      response.kind = drive.kind;
      response.sample_rate_hz = drive.sample_rate_hz;
      response.drive_checksum = message->checksum();
      response.rejected = true;
      response.error = "drive refused: " + verdict.message;
    } else {
      log_->info("playing drive {} of campaign {}", drive.iteration, drive.campaign_id);
      const auto start = std::chrono::steady_clock::now();
      response = PlayOnPlant(plant_, drive);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      log_->info("played drive {} of campaign {}: {} samples in {:.2f} s{}{}", drive.iteration,
                 drive.campaign_id, drive.drive_m.size(), seconds,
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
  if (response.rejected) log_->warn("rejected drive {}: {}", response.iteration, response.error);
  endpoints_->responses.Write(ToMessage(response));
  ++answered_;
  return true;
}

}  // namespace rigloop::services
