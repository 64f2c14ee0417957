#include "services/campaign/dds_identifier_port.hpp"

#include <stdexcept>

#include <spdlog/logger.h>

#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/identification_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

struct DdsIdentifierPort::Endpoints {
  explicit Endpoints(dds::Participant& participant)
      : requests(participant, dds::kIdentificationRequestTopic.topic,
                 dds::kIdentificationRequestTopic.writer_profile),
        models(participant, dds::kModelTopic.topic, dds::kModelTopic.reader_profile) {}

  bool IdentifierPresent() const {
    return requests.matched() > 0 && models.present_writers() > 0;
  }

  dds::Writer<msg::IdentificationRequest, msg::IdentificationRequestPubSub> requests;
  dds::Reader<msg::ModelUpdate, msg::ModelUpdatePubSub> models;
};

DdsIdentifierPort::DdsIdentifierPort(dds::Participant& participant,
                                     const DdsIdentifierPortOptions& options,
                                     std::shared_ptr<spdlog::logger> log)
    : endpoints_(std::make_unique<Endpoints>(participant)), options_(options), log_(std::move(log)) {}

DdsIdentifierPort::~DdsIdentifierPort() = default;

IdentificationOutcome DdsIdentifierPort::Identify(const IdentificationJob& job) {
  const msg::IdentificationRequest request = ToMessage(job);
  for (int send = 0; send < options_.max_sends && !StopRequested(); ++send) {
    if (!dds::detail::PollUntil(
            [this] { return endpoints_->IdentifierPresent() || StopRequested(); },
            options_.discovery_timeout)) {
      log_->warn("no identifier node on the domain yet; still waiting");
      continue;
    }
    if (send > 0) log_->warn("re-sending identification request {}", job.request_id);
    const int readers_before = endpoints_->requests.total_matched();
    endpoints_->requests.Write(request);
    const auto deadline = Clock::now() + options_.response_timeout;
    bool rejoined = false;
    while (Clock::now() < deadline && !StopRequested()) {
      auto update = endpoints_->models.Take(milliseconds(200));
      // An identifier node that joined after the write (a restart after a crash mid-fit) never
      // saw the VOLATILE request: send it again at once. A liveliness blip is no reason: a busy
      // identifier on a loaded host may miss a lease and still answer; the model topic is
      // TRANSIENT_LOCAL and a re-sent request is answered from its cache.
      if (!update) {
        if (endpoints_->requests.total_matched() > readers_before) {
          log_->warn("an identifier node joined while request {} was being fitted (a restart?)",
                     job.request_id);
          rejoined = true;
          break;
        }
        continue;
      }
      if (update->rig_id() != job.rig_id || update->campaign_id() != job.campaign_id ||
          update->request_id() != job.request_id) {
        continue;  // another campaign's model, or an older one replayed by TRANSIENT_LOCAL
      }
      try {
        return FromMessage(*update);
      } catch (const MessageRejected& e) {
        log_->warn("ignored a model update that failed verification: {}", e.what());
      }
    }
    if (rejoined) continue;
  }
  if (StopRequested()) throw std::runtime_error("stopped while waiting for the identifier");
  throw std::runtime_error("no identifier node answered identification request " +
                           std::to_string(job.request_id) + " of campaign " + job.campaign_id);
}

}  // namespace rigloop::services
