// A stand-in for a rig controller on the file exchange (docs/bridge.md): it watches DIR/outbox,
// plays each pending drive on a rig_sim::Plant (the simulator the rig YAML describes) and writes
// the response to DIR/inbox, through DIR/tmp/controller and a rename. It proves the protocol end
// to end without a rig, and it is what a controller integrator imitates: a drive is pending while
// its file is in the outbox and neither its response nor its refusal is in the inbox; the noise
// stream comes from the drive's ticket (so the response is the one `rigloop node rig-sim` would
// give), and a drive the plant refuses gets DIR/inbox/STEM.refused with the plant's reason.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include <spdlog/fwd.h>

#include "services/bridge/file_exchange.hpp"

namespace rigloop::rig_sim {
class Plant;
}

namespace rigloop::services::bridge {

struct StandinControllerOptions {
  std::string exchange_dir;
  // Waited after a drive appears and before it is played (an operator, a real controller's
  // set-up); 0: at once.
  std::chrono::milliseconds delay{0};
  std::chrono::milliseconds poll{50};
  // False with a message naming the option when one is out of range.
  bool Validate(std::string* error) const;
};

class StandinController {
 public:
  // `plant` is not owned and must outlive the controller. Creates the exchange folders and
  // empties DIR/tmp/controller. @throws std::invalid_argument for invalid options.
  StandinController(rig_sim::Plant& plant, StandinControllerOptions options,
                    std::shared_ptr<spdlog::logger> log);

  // Plays pending drives until Stop() or SIGINT/SIGTERM.
  void Run();
  void Stop() { stop_ = true; }
  // Plays the first pending drive (by name) if there is one; true if it answered one.
  bool ServeOne();
  int played() const { return played_; }
  int refused() const { return refused_; }

 private:
  bool Stopped() const;
  rig_sim::Plant& plant_;
  StandinControllerOptions options_;
  ExchangeLayout layout_;
  std::shared_ptr<spdlog::logger> log_;
  std::atomic<bool> stop_{false};
  int played_ = 0;
  int refused_ = 0;
};

}  // namespace rigloop::services::bridge
