#include "services/bridge/file_exchange_rig.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <spdlog/logger.h>

#include "core/drive_check.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::bridge {
namespace fs = std::filesystem;

namespace {

std::string Join(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

// Moves `file` into `dir` if it is there; returns the new path, or "" if it was not there.
std::string MoveIfThere(const std::string& file, const std::string& dir) {
  std::error_code error;
  if (!fs::exists(file, error)) return "";
  return MoveInto(file, dir);
}

std::string FirstLine(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line.empty() ? std::string("(no reason given)") : line;
}

}  // namespace

bool FileExchangeRigOptions::Validate(std::string* error) const {
  std::string message;
  if (exchange_dir.empty()) {
    message = "--exchange: an exchange directory is required";
  } else if (!(response_timeout_s >= 0) || response_timeout_s > 7 * 24 * 3600.0) {
    message = "--response-timeout must be between 0 (automatic) and a week, not " +
              std::to_string(response_timeout_s);
  } else if (displacement_channel.empty()) {
    message = "--response-channel must name a channel";
  } else if (poll.count() <= 0) {
    message = "poll interval must be positive";
  }
  if (error != nullptr) *error = message;
  return message.empty();
}

FileExchangeRig::FileExchangeRig(RigInfoRecord info, FileExchangeRigOptions options,
                                 std::shared_ptr<spdlog::logger> log)
    : info_(std::move(info)),
      options_(std::move(options)),
      layout_(options_.exchange_dir),
      log_(std::move(log)) {
  std::string error;
  if (!options_.Validate(&error)) throw std::invalid_argument(error);
  if (!info_.limits.Validate(&error)) throw std::invalid_argument("rig limits: " + error);
  if (!(info_.sample_rate_hz > 0)) throw std::invalid_argument("rig sample rate must be positive");
  layout_.Create();
  std::error_code ignored;
  for (const auto& entry : fs::directory_iterator(layout_.bridge_tmp, ignored)) {
    fs::remove_all(entry.path(), ignored);
  }
  int pending = 0;
  for (const auto& entry : fs::directory_iterator(layout_.outbox, ignored)) {
    std::string stem;
    ExchangeFormat format;
    if (ParseDriveFileName(entry.path().filename().string(), &stem, &format)) ++pending;
  }
  if (pending > 0) {
    log_->info("{} drive file(s) pending in {} from an earlier run: each is waited for when its "
               "campaign sends it again, never written twice",
               pending, layout_.outbox);
  }
}

ResponseRecord FileExchangeRig::Play(const DriveRecord& drive) {
  ResponseRecord response = ResponseTo(drive);
  const auto reject = [&](const std::string& why) {
    response.rejected = true;
    response.error = why;
    return response;
  };
  // The one drive check, again, before anything is written: RigSimNode checked it already, but
  // this class writes files a controller plays, so it never relies on its caller for that.
  const core::DriveVerdict verdict =
      core::CheckDrive(drive.drive_m, drive.sample_rate_hz, info_.sample_rate_hz, info_.limits);
  if (!verdict.accepted) return reject("drive refused: " + verdict.message);

  const DriveTicket ticket = MakeTicket(drive, options_.format);
  const std::string drive_name = DriveFileName(ticket.stem, options_.format);
  const std::string response_name = ResponseFileName(ticket.stem, options_.format);
  const std::string done_response = Join(layout_.done, response_name);
  std::error_code error;
  if (fs::exists(done_response, error)) {
    log_->info("drive {} of campaign {} was answered before ({}): answering from that record, "
               "not written again",
               drive.iteration, drive.campaign_id, done_response);
    return Answer(drive, ticket, done_response);
  }

  const double timeout_s = options_.response_timeout_s > 0
                               ? options_.response_timeout_s
                               : 20.0 + 2.0 * ticket.duration_s();
  const std::string outbox_drive = Join(layout_.outbox, drive_name);
  const std::string inbox_response = Join(layout_.inbox, response_name);
  const std::string inbox_refusal = Join(layout_.inbox, RefusalFileName(ticket.stem));
  if (fs::exists(outbox_drive, error)) {
    log_->info("drive {} of campaign {} is pending as {} (from an earlier run): not written "
               "again; waiting up to {:.0f} s for {}",
               drive.iteration, drive.campaign_id, outbox_drive, timeout_s, inbox_response);
  } else {
    WriteExchangeDrive(layout_, ticket, drive.drive_m);
    ++drives_written_;
    log_->info("wrote drive file {}: drive {} of campaign {} ({}, {} samples at {} Hz, {:.2f} s). "
               "Controller: play it and record the response as {} (written elsewhere, then "
               "renamed), or write {} with the reason it was not played; waiting up to {:.0f} s",
               outbox_drive, drive.iteration, drive.campaign_id, ticket.kind, ticket.samples,
               ticket.sample_rate_hz, ticket.duration_s(), inbox_response, inbox_refusal,
               timeout_s);
  }

  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000.0));
  while (!fs::exists(inbox_response, error)) {
    if (fs::exists(inbox_refusal, error)) {
      const std::string reason = FirstLine(inbox_refusal);
      const std::string kept = MoveInto(inbox_refusal, layout_.refused);
      MoveIfThere(outbox_drive, layout_.refused);
      MoveIfThere(Join(layout_.outbox, TicketFileName(ticket.stem)), layout_.refused);
      log_->warn("the controller did not play {}: {} ({})", drive_name, reason, kept);
      return reject("the controller did not play drive file " + drive_name + ": " + reason);
    }
    if (stop_ || StopRequested()) {
      return reject("stopped while waiting for " + inbox_response);
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      const std::string moved = MoveIfThere(outbox_drive, layout_.withdrawn);
      MoveIfThere(Join(layout_.outbox, TicketFileName(ticket.stem)), layout_.withdrawn);
      std::ostringstream why;
      why << "no response file " << inbox_response << " within " << timeout_s
          << " s (--response-timeout); the drive file was withdrawn"
          << (moved.empty() ? std::string() : " to " + moved);
      log_->error("{}", why.str());
      return reject(why.str());
    }
    std::this_thread::sleep_for(options_.poll);
  }
  return Answer(drive, ticket, inbox_response);
}

ResponseRecord FileExchangeRig::Answer(const DriveRecord& drive, const DriveTicket& ticket,
                                       const std::string& response_path) {
  ResponseRecord response = ResponseTo(drive, ticket.drive_checksum);
  ResponseExpectation expectation;
  expectation.sample_rate_hz = info_.sample_rate_hz;
  expectation.samples = drive.drive_m.size();
  expectation.displacement_channel = options_.displacement_channel;
  expectation.limits = info_.limits;
  const std::string outbox_drive =
      Join(layout_.outbox, DriveFileName(ticket.stem, options_.format));
  const std::string outbox_ticket = Join(layout_.outbox, TicketFileName(ticket.stem));
  const bool recorded = fs::path(response_path).parent_path() == fs::path(layout_.done);
  try {
    ExchangeResponse read = ReadExchangeResponse(response_path, expectation);
    response.displacement_m = std::move(read.displacement_m);
    response.force_n = std::move(read.force_n);
    response.stroke_limit_hit = read.stroke_limit_hit;
  } catch (const std::invalid_argument& e) {
    std::string where;
    if (!recorded) {
      // The drive first: a controller that sees no drive will not play it again.
      MoveIfThere(outbox_drive, layout_.refused);
      MoveIfThere(outbox_ticket, layout_.refused);
      where = " (moved to " + MoveInto(response_path, layout_.refused) + ")";
    }
    log_->error("{}{}", e.what(), where);
    response.rejected = true;
    response.error = e.what() + where;
    return response;
  }
  if (!recorded) {
    MoveIfThere(outbox_drive, layout_.done);
    MoveIfThere(outbox_ticket, layout_.done);
    const std::string kept = MoveInto(response_path, layout_.done);
    log_->info("response to drive {} of campaign {} accepted ({} samples{}), kept as {}",
               drive.iteration, drive.campaign_id, response.displacement_m.size(),
               response.stroke_limit_hit ? ", the stroke limit was reached" : "", kept);
  }
  return response;
}

}  // namespace rigloop::services::bridge
