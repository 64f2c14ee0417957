#include "services/nodes/identifier_node.hpp"

#include <chrono>
#include <stdexcept>
#include <thread>

#include <spdlog/logger.h>

#include "services/campaign/local_identifier.hpp"
#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/identification_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {

struct IdentifierNode::Endpoints {
  explicit Endpoints(dds::Participant& participant)
      : requests(participant, dds::kIdentificationRequestTopic.topic,
                 dds::kIdentificationRequestTopic.reader_profile),
        models(participant, dds::kModelTopic.topic, dds::kModelTopic.writer_profile) {}

  dds::Reader<msg::IdentificationRequest, msg::IdentificationRequestPubSub> requests;
  dds::Writer<msg::ModelUpdate, msg::ModelUpdatePubSub> models;
};

IdentifierNode::IdentifierNode(dds::Participant& participant, std::shared_ptr<spdlog::logger> log)
    : endpoints_(std::make_unique<Endpoints>(participant)),
      fitter_(std::make_unique<LocalIdentifier>(&stop_)),
      log_(std::move(log)) {}

IdentifierNode::~IdentifierNode() = default;

void IdentifierNode::Stop() { stop_.store(true); }

void IdentifierNode::Run() {
  log_->info("identifier ready");
  // The fit runs on this thread, inside ServeOne: a signal reaches it through the node's flag.
  std::jthread relay([this](std::stop_token done) {
    while (!done.stop_requested() && !stop_.load()) {
      if (StopRequested()) stop_.store(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  while (!stop_.load()) ServeOne(std::chrono::milliseconds(200));
  log_->info("identifier stopped");
}

bool IdentifierNode::ServeOne(std::chrono::milliseconds timeout) {
  auto request = endpoints_->requests.Take(timeout);
  if (!request) return false;
  const auto key = std::make_tuple(request->rig_id(), request->campaign_id(),
                                   request->request_id());
  IdentificationOutcome outcome;
  if (auto cached = cache_.find(key); cached != cache_.end()) {
    log_->info("request {} of campaign {} again: answering from the cache",
               request->request_id(), request->campaign_id());
    outcome = cached->second;
  } else {
    try {
      const IdentificationJob job = FromMessage(*request);
      log_->info("fitting {} candidate(s) for rig {} campaign {} on {} samples",
                 job.candidates.size(), job.rig_id, job.campaign_id, job.input.size());
      const auto start = std::chrono::steady_clock::now();
      outcome = fitter_->Identify(job);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      log_->info("identified in {:.2f} s; chosen: {}", seconds,
                 outcome.chosen >= 0 ? outcome.models[outcome.chosen].spec : "none");
    } catch (const IdentificationStopped& e) {
      // Stopping: no answer (the campaign is stopping too, and a resumed one asks again).
      log_->info("identification stopped {}", e.what());
      return false;
    } catch (const MessageRejected& e) {
      log_->warn("rejected identification request: {}", e.what());
      outcome.error = e.what();
    } catch (const std::exception& e) {
      log_->warn("identification failed: {}", e.what());
      outcome.error = e.what();
    }
    // Keep one answer per rig: enough for re-sends, bounded memory.
    std::erase_if(cache_, [&key](const auto& entry) {
      return std::get<0>(entry.first) == std::get<0>(key);
    });
    cache_.emplace(key, outcome);
  }
  endpoints_->models.Write(ToMessage(outcome, request->rig_id(), request->campaign_id(),
                                     request->request_id()));
  return true;
}

}  // namespace rigloop::services
