// IdentifierPort over DDS: the job goes out as an IdentificationRequest, the identifier node
// answers with a ModelUpdate. Updates for other campaigns or requests (the model topic is
// TRANSIENT_LOCAL, so old ones arrive too) are ignored; a lost identifier is waited for and
// the request re-sent (the node answers a repeated request from its cache).
#pragma once

#include <chrono>
#include <memory>

#include <spdlog/fwd.h>

#include "services/campaign/identifier_port.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

struct DdsIdentifierPortOptions {
  std::chrono::milliseconds discovery_timeout{30000};
  std::chrono::milliseconds response_timeout{300000};  // fitting 6 structures on 60 s of data
  int max_sends = 4;
};

class DdsIdentifierPort : public IdentifierPort {
 public:
  DdsIdentifierPort(dds::Participant& participant, const DdsIdentifierPortOptions& options,
                    std::shared_ptr<spdlog::logger> log);
  ~DdsIdentifierPort() override;
  // @throws std::runtime_error if no identifier answers.
  IdentificationOutcome Identify(const IdentificationJob& job) override;

 private:
  struct Endpoints;
  std::unique_ptr<Endpoints> endpoints_;
  DdsIdentifierPortOptions options_;
  std::shared_ptr<spdlog::logger> log_;
};

}  // namespace rigloop::services
