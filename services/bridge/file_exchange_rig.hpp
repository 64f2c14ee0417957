// The rig behind `rigloop node bridge`: a RigPort that plays each drive on a real controller
// through the file exchange (services/bridge/file_exchange.hpp, docs/bridge.md). RigSimNode
// serves it exactly as it serves the simulator, so the bridge inherits the node's claims, its
// drive check and its answers; this class adds what files need:
//   - the drive is checked again (core::CheckDrive, from rest, at the rig's rate and limits)
//     before a byte is written: a drive beyond the limits never reaches the outbox;
//   - it is written to DIR/outbox (ticket first, each through DIR/tmp and a rename), the
//     instruction is logged, and the response is awaited in DIR/inbox, polling, until the
//     timeout or a stop;
//   - the response is validated (ReadExchangeResponse); a bad one is moved to DIR/refused and the
//     drive answered rejected with a message naming the file; none in time: the drive is moved
//     to DIR/withdrawn and answered rejected, naming the file it waited for;
//   - restart-safe and idempotent: a drive whose file is already in DIR/outbox (same campaign,
//     iteration and checksum: same name) is not written again but waited for, and one already
//     answered (DIR/done) is answered again from its recorded response.
// The files of one drive move from outbox/ (drive first, so a controller never sees a drive
// without its response and plays it twice) and inbox/ to done/ once it is answered.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include <spdlog/fwd.h>

#include "services/bridge/file_exchange.hpp"
#include "services/campaign/rig_port.hpp"

namespace rigloop::services::bridge {

struct FileExchangeRigOptions {
  std::string exchange_dir;
  ExchangeFormat format = ExchangeFormat::kRpc3;
  // Seconds to wait for a response file; 0: 20 s + 2 x the drive's duration, which stays below
  // the corrector's own response timeout (30 s + 3 x the duration, DdsRigPortOptions), so the
  // campaign hears the bridge's reason rather than its own re-sends.
  double response_timeout_s = 0.0;
  std::string displacement_channel = "displacement";  // name or 1-based number
  std::chrono::milliseconds poll{50};
  // False with a message naming the option when one is out of range.
  bool Validate(std::string* error) const;
};

class FileExchangeRig final : public RigPort {
 public:
  // `info`: the rig as announced (id, kind, rate, limits). Creates the exchange folders and
  // empties DIR/tmp/bridge (temporaries of an earlier run that died while writing).
  // @throws std::invalid_argument if the options or info are invalid or a folder cannot be made.
  FileExchangeRig(RigInfoRecord info, FileExchangeRigOptions options,
                  std::shared_ptr<spdlog::logger> log);

  const RigInfoRecord& info() const override { return info_; }
  // Files the drive and returns the validated response, or a rejected one naming why (beyond
  // the limits: nothing written; response refused or missing: the file named). A stop while it
  // waits returns rejected "stopped ..." (RigSimNode does not send that answer).
  ResponseRecord Play(const DriveRecord& drive) override;
  // Ends a wait in Play (from another thread or a signal handler's flag).
  void Stop() { stop_ = true; }

  int drives_written() const { return drives_written_; }
  const ExchangeLayout& layout() const { return layout_; }

 private:
  ResponseRecord Answer(const DriveRecord& drive, const DriveTicket& ticket,
                        const std::string& response_path);
  RigInfoRecord info_;
  FileExchangeRigOptions options_;
  ExchangeLayout layout_;
  std::shared_ptr<spdlog::logger> log_;
  std::atomic<bool> stop_{false};
  int drives_written_ = 0;
};

}  // namespace rigloop::services::bridge
