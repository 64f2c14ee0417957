#include "services/bridge/standin_controller.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <spdlog/logger.h>

#include "rig_sim/plant.hpp"
#include "services/io/file_bytes.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::bridge {
namespace fs = std::filesystem;

namespace {

std::string Join(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

}  // namespace

bool StandinControllerOptions::Validate(std::string* error) const {
  std::string message;
  if (exchange_dir.empty()) {
    message = "--exchange: an exchange directory is required";
  } else if (delay.count() < 0) {
    message = "--delay must not be negative";
  } else if (poll.count() <= 0) {
    message = "poll interval must be positive";
  }
  if (error != nullptr) *error = message;
  return message.empty();
}

StandinController::StandinController(rig_sim::Plant& plant, StandinControllerOptions options,
                                     std::shared_ptr<spdlog::logger> log)
    : plant_(plant), options_(std::move(options)), layout_(options_.exchange_dir),
      log_(std::move(log)) {
  std::string error;
  if (!options_.Validate(&error)) throw std::invalid_argument(error);
  layout_.Create();
  std::error_code ignored;
  for (const auto& entry : fs::directory_iterator(layout_.controller_tmp, ignored)) {
    fs::remove_all(entry.path(), ignored);
  }
  log_->info("stand-in controller ready: rig '{}' at {} Hz, watching {}", plant_.rig_id(),
             plant_.sample_rate_hz(), layout_.outbox);
}

bool StandinController::Stopped() const { return stop_ || StopRequested(); }

void StandinController::Run() {
  while (!Stopped()) {
    if (!ServeOne()) std::this_thread::sleep_for(options_.poll);
  }
  log_->info("stand-in controller stopped after {} drive(s) played, {} refused", played_,
             refused_);
}

bool StandinController::ServeOne() {
  std::vector<std::pair<std::string, ExchangeFormat>> pending;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(layout_.outbox, error)) {
    std::string stem;
    ExchangeFormat format;
    if (!ParseDriveFileName(entry.path().filename().string(), &stem, &format)) continue;
    if (fs::exists(Join(layout_.inbox, ResponseFileName(stem, format)), error) ||
        fs::exists(Join(layout_.inbox, RefusalFileName(stem)), error)) {
      continue;  // answered; the bridge has not collected it yet
    }
    pending.emplace_back(stem, format);
  }
  if (pending.empty()) return false;
  std::sort(pending.begin(), pending.end());
  const auto& [stem, format] = pending.front();
  const std::string drive_path = Join(layout_.outbox, DriveFileName(stem, format));

  if (options_.delay.count() > 0) {
    log_->info("drive {} seen; playing it in {} ms", drive_path, options_.delay.count());
    const auto until = std::chrono::steady_clock::now() + options_.delay;
    while (std::chrono::steady_clock::now() < until && !Stopped()) {
      std::this_thread::sleep_for(std::min(options_.poll, options_.delay));
    }
    if (Stopped()) return false;
  }
  // The ticket carries the noise stream; without one (a drive written by hand) stream 0.
  rig_sim::PlayOptions play;
  const std::string ticket_path = Join(layout_.outbox, TicketFileName(stem));
  if (fs::exists(ticket_path, error)) {
    try {
      play.noise_stream = DriveTicket::Parse(io::ReadTextFile(ticket_path, "the ticket"), ticket_path).noise_stream;
    } catch (const std::invalid_argument& e) {
      log_->warn("ignoring the ticket: {}", e.what());
    }
  }
  std::string reason;
  try {
    const ExchangeDrive drive = ReadExchangeDrive(drive_path);
    if (!fs::exists(drive_path, error)) return false;  // withdrawn meanwhile
    log_->info("playing {} ({} samples, noise stream {})", drive_path, drive.drive_m.size(),
               play.noise_stream);
    const rig_sim::PlantResponse response =
        plant_.Play(drive.drive_m, drive.sample_rate_hz, play);
    if (!fs::exists(drive_path, error)) {
      log_->warn("{} was withdrawn while it played; its response is dropped", drive_path);
      return false;
    }
    WriteExchangeResponse(layout_, stem, format, drive.sample_rate_hz, response.displacement_m,
                          response.force_n);
    ++played_;
    log_->info("played {}: response {}", drive_path,
               Join(layout_.inbox, ResponseFileName(stem, format)));
    return true;
  } catch (const std::invalid_argument& e) {
    reason = e.what();
  }
  if (!fs::exists(drive_path, error)) return false;  // withdrawn while it was read
  WriteExchangeRefusal(layout_, stem, reason);
  ++refused_;
  log_->warn("refused {}: {}", drive_path, reason);
  return true;
}

}  // namespace rigloop::services::bridge
