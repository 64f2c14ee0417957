// Campaign requests sent straight to a running corrector node, as a front end on another host
// sends them (no `rigloop campaign` in between), and the final status each one gets back: the
// tests of what the corrector itself checks and writes. Real Fast DDS on the given profile and
// domain, in the test program's own partition.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

#include "services/dds/endpoint.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/campaign_codec.hpp"

namespace rigloop::testing {

class CorrectorRequests {
 public:
  CorrectorRequests(const std::string& profile_file, int domain)
      : participant_(Options(profile_file, domain)),
        requests_(participant_, services::dds::kCampaignRequestTopic.topic,
                  services::dds::kCampaignRequestTopic.writer_profile),
        statuses_(participant_, services::dds::kCampaignStatusTopic.topic,
                  services::dds::kCampaignStatusTopic.reader_profile) {}

  // Polls until a corrector's request reader is matched; fails the test after `within`.
  void WaitForCorrector(std::chrono::seconds within = std::chrono::seconds(120)) {
    const auto deadline = std::chrono::steady_clock::now() + within;
    while (requests_.matched() == 0 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_GT(requests_.matched(), 0u) << "no corrector matched the request topic";
  }

  // Sends `request` and returns its final status (finished), or fails the test and returns a
  // default status when none comes within `within`.
  services::CampaignStatusRecord Run(const services::CampaignRequestRecord& request,
                                     std::chrono::seconds within = std::chrono::seconds(120)) {
    requests_.Write(services::ToMessage(request));
    const auto deadline = std::chrono::steady_clock::now() + within;
    while (std::chrono::steady_clock::now() < deadline) {
      auto message = statuses_.Take(std::chrono::milliseconds(200));
      if (!message || message->campaign_id() != request.campaign_id) continue;
      services::CampaignStatusRecord status = services::FromMessage(*message);
      if (status.finished) return status;
    }
    ADD_FAILURE() << "no final status for " << request.campaign_id;
    return services::CampaignStatusRecord{};
  }

 private:
  static services::dds::ParticipantOptions Options(const std::string& profile_file, int domain) {
    services::dds::ParticipantOptions options;
    options.profile_file = profile_file;
    options.domain_id = domain;
    return options;
  }

  services::dds::Participant participant_;
  services::dds::Writer<msg::CampaignRequest, msg::CampaignRequestPubSub> requests_;
  services::dds::Reader<msg::CampaignStatus, msg::CampaignStatusPubSub> statuses_;
};

}  // namespace rigloop::testing
