#include "services/campaign/dds_rig_port.hpp"

#include <stdexcept>

#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

struct DdsRigPort::Endpoints {
  explicit Endpoints(dds::Participant& participant)
      : drives(participant, dds::kDriveTopic.topic, dds::kDriveTopic.writer_profile),
        responses(participant, dds::kResponseTopic.topic, dds::kResponseTopic.reader_profile),
        rig_info(participant, dds::kRigInfoTopic.topic, dds::kRigInfoTopic.reader_profile) {}

  dds::Writer<msg::DriveFile, msg::DriveFilePubSub> drives;
  dds::Reader<msg::Response, msg::ResponsePubSub> responses;
  dds::Reader<msg::RigInfo, msg::RigInfoPubSub> rig_info;

  // A rig node is there to answer: it reads our drives and its response writer is alive.
  bool RigPresent() const { return drives.matched() > 0 && responses.present_writers() > 0; }

  // Since the previous call, a rig node died (liveliness lost) or a new one joined (it missed
  // the drive: drives are VOLATILE). A restart may do both within one lease period, so the
  // alive count alone cannot tell.
  bool RigChanged() {
    const int joined = drives.total_matched();
    const int writers = responses.matched();
    const bool changed = responses.WritersLostSinceLastCheck() > 0 || joined > known_readers ||
                         writers < known_writers;
    known_readers = joined;
    known_writers = writers;
    return changed;
  }

  int known_readers = 0;
  int known_writers = 0;
};

DdsRigPort::DdsRigPort(dds::Participant& participant, const DdsRigPortOptions& options,
                       std::shared_ptr<spdlog::logger> log)
    : endpoints_(std::make_unique<Endpoints>(participant)),
      options_(options),
      log_(std::move(log)) {
  const auto deadline = Clock::now() + options_.discovery_timeout;
  bool have_info = false;
  while (!have_info && Clock::now() < deadline && !StopRequested()) {
    auto message = endpoints_->rig_info.Take(milliseconds(200));
    if (!message || message->rig_id() != options_.rig_id) continue;
    try {
      info_ = FromMessage(*message);
      have_info = true;
    } catch (const MessageRejected& e) {
      log_->warn("ignored rig info: {}", e.what());
    }
  }
  if (!have_info) {
    throw std::runtime_error("no rig node announced rig '" + options_.rig_id + "' within " +
                             std::to_string(options_.discovery_timeout.count() / 1000) +
                             " s (is `rigloop node rig-sim --rig-id " + options_.rig_id +
                             "` running on the same DDS profile and domain?)");
  }
  const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
  dds::detail::PollUntil([this] { return endpoints_->RigPresent(); },
                         std::max(left, milliseconds(1000)));
  log_->info("rig '{}' ({}) at {} Hz, stroke +/-{} m, velocity {} m/s", info_.rig_id, info_.kind,
             info_.sample_rate_hz, info_.limits.stroke_m, info_.limits.velocity_m_s);
}

DdsRigPort::~DdsRigPort() = default;

ResponseRecord DdsRigPort::Play(const DriveRecord& drive) {
  const msg::DriveFile message = ToMessage(drive);
  const std::uint64_t checksum = message.checksum();
  const double duration_s = static_cast<double>(drive.drive_m.size()) / drive.sample_rate_hz;
  const auto timeout =
      options_.response_timeout_base +
      milliseconds(static_cast<long>(options_.response_timeout_factor * duration_s * 1000.0));

  for (int send = 0; send < options_.max_sends; ++send) {
    if (send > 0) {
      ++resends_;
      log_->warn("re-sending drive {} of campaign {} (attempt {} of {})", drive.iteration,
                 drive.campaign_id, send + 1, options_.max_sends);
    }
    if (!dds::detail::PollUntil([this] { return endpoints_->RigPresent() || StopRequested(); },
                                options_.reconnect_timeout)) {
      log_->warn("rig '{}' is not there; still waiting", options_.rig_id);
      continue;
    }
    if (StopRequested()) break;
    endpoints_->RigChanged();  // what happened before this send does not matter
    endpoints_->drives.Write(message);

    const auto deadline = Clock::now() + timeout;
    bool rig_lost = false;
    while (Clock::now() < deadline && !StopRequested()) {
      auto sample = endpoints_->responses.Take(milliseconds(200));
      if (!sample) {
        if (endpoints_->RigChanged() || !endpoints_->RigPresent()) {
          log_->warn("rig node of '{}' lost or restarted while it played drive {}",
                     options_.rig_id, drive.iteration);
          rig_lost = true;
          break;
        }
        continue;
      }
      if (sample->rig_id() != drive.rig_id || sample->campaign_id() != drive.campaign_id ||
          sample->iteration() != drive.iteration || sample->drive_checksum() != checksum) {
        ++ignored_;
        log_->info("ignored a stale or foreign response (rig {}, campaign {}, iteration {})",
                   sample->rig_id(), sample->campaign_id(), sample->iteration());
        continue;
      }
      try {
        ResponseRecord response = FromMessage(*sample);
        if (!response.rejected &&
            response.displacement_m.size() != drive.drive_m.size()) {
          throw MessageRejected("response has " + std::to_string(response.displacement_m.size()) +
                                " samples for a drive of " + std::to_string(drive.drive_m.size()));
        }
        return response;
      } catch (const MessageRejected& e) {
        ++ignored_;
        log_->warn("ignored a response that failed verification: {}", e.what());
      }
    }
    if (StopRequested()) break;
    if (!rig_lost) {
      log_->warn("no response to drive {} within {} s", drive.iteration, timeout.count() / 1000);
    }
  }
  if (StopRequested()) throw std::runtime_error("stopped while waiting for the rig");
  throw std::runtime_error("rig '" + options_.rig_id + "' gave no verified response to drive " +
                           std::to_string(drive.iteration) + " after " +
                           std::to_string(options_.max_sends) + " sends");
}

}  // namespace rigloop::services
