// RigPort over DDS: drives go out on rigloop/drive, responses come back on rigloop/response,
// keyed by rig id. Faults are handled here, so the campaign logic never sees them:
// - a response that does not match the pending drive (another rig, campaign or iteration, a
//   drive checksum that differs, a sample that fails verification) is ignored and logged;
// - when the rig node dies (its liveliness is lost) or misses the response timeout, the port
//   waits for a rig node to match again and re-sends the same drive. Re-sending is idempotent:
//   the drive keeps its campaign id, iteration and noise stream, so a simulator answers with the
//   identical response.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <spdlog/logger.h>

#include "services/campaign/rig_port.hpp"

namespace rigloop::services {
namespace dds {
class Participant;
}

struct DdsRigPortOptions {
  std::string rig_id;
  std::chrono::milliseconds discovery_timeout{30000};  // for the rig node and its RigInfo
  // The response timeout of one play is base + factor x drive duration; a real rig needs at
  // least the drive's duration, the simulator a small fraction of it.
  std::chrono::milliseconds response_timeout_base{30000};
  double response_timeout_factor = 3.0;
  int max_sends = 6;  // the first send plus re-sends, per drive
  // Time to wait for a rig node to come back after it was lost, per re-send.
  std::chrono::milliseconds reconnect_timeout{60000};
};

class DdsRigPort : public RigPort {
 public:
  // Waits for the rig node of options.rig_id and its RigInfo.
  // @throws std::runtime_error if none appears within discovery_timeout.
  DdsRigPort(dds::Participant& participant, const DdsRigPortOptions& options,
             std::shared_ptr<spdlog::logger> log);
  ~DdsRigPort() override;

  const RigInfoRecord& info() const override { return info_; }
  ResponseRecord Play(const DriveRecord& drive) override;

  // Counters for tests and logs.
  int resends() const { return resends_; }
  int ignored() const { return ignored_; }

 private:
  struct Endpoints;
  std::unique_ptr<Endpoints> endpoints_;
  DdsRigPortOptions options_;
  std::shared_ptr<spdlog::logger> log_;
  RigInfoRecord info_;
  int resends_ = 0;
  int ignored_ = 0;
};

}  // namespace rigloop::services
