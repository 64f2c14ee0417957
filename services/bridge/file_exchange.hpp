// The file-exchange protocol between `rigloop node bridge` and a rig controller that plays drive
// files and records response files (docs/bridge.md): the directory layout, the file names, the
// ticket that goes with each drive, and how both sides write and read the files. The bridge
// (FileExchangeRig) and the stand-in controller (StandinController) both use it, so the protocol
// is stated once. SI units in memory (m, N, Hz); drive and displacement files in mm (RPC III) or
// m (CSV, which has no units).
//
// One exchange directory DIR:
//   DIR/outbox/STEM.drv   a drive to play, with DIR/outbox/STEM.info (the ticket, written first)
//   DIR/inbox/STEM.rsp    its response; or DIR/inbox/STEM.refused (one line: why the controller
//                         did not play it)
//   DIR/done/             answered drives with their tickets and responses
//   DIR/refused/          drives whose response file was refused, with that file
//   DIR/withdrawn/        drives that got no answer within the timeout
//   DIR/tmp/bridge/, DIR/tmp/controller/  temporaries of each side: every file is written there
//                         and renamed into place, so a reader never sees half of one (one
//                         filesystem: rename is atomic)
// STEM = <campaign id>_i<iteration, 4 digits>_<first 8 hex digits of the drive checksum>; the
// CSV format names the files STEM_drive.csv and STEM_response.csv.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "core/rig_limits.hpp"
#include "services/messages/records.hpp"

namespace rigloop::services::bridge {

enum class ExchangeFormat { kRpc3, kCsv };
const char* ToString(ExchangeFormat format);  // "rpc3", "csv"
// @throws std::invalid_argument naming `text` if it is neither "rpc3" nor "csv".
ExchangeFormat ExchangeFormatFromString(std::string_view text);

// The paths of one exchange directory.
struct ExchangeLayout {
  explicit ExchangeLayout(const std::string& root);
  std::string root, outbox, inbox, done, refused, withdrawn, tmp;
  std::string bridge_tmp, controller_tmp;  // tmp/bridge, tmp/controller: each side its own
  // Creates every folder. @throws std::invalid_argument naming the folder if it cannot.
  void Create() const;
};

// "<campaign>_i<iteration>_<checksum>": the campaign id with every character outside
// [A-Za-z0-9.-] replaced by '_'.
std::string DriveStem(const std::string& campaign_id, std::uint32_t iteration,
                      std::uint64_t drive_checksum);
std::string DriveFileName(const std::string& stem, ExchangeFormat format);     // STEM.drv
std::string ResponseFileName(const std::string& stem, ExchangeFormat format);  // STEM.rsp
std::string TicketFileName(const std::string& stem);                           // STEM.info
std::string RefusalFileName(const std::string& stem);                          // STEM.refused
// The stem and format of a drive file's name (no folder), or false if it is not one.
bool ParseDriveFileName(const std::string& name, std::string* stem, ExchangeFormat* format);

// What goes with each drive: "key: value" lines, for the operator, the controller's automation
// and the stand-in controller (which replays the simulator's noise stream from it). A controller
// may ignore it; the drive file alone is the instruction.
struct DriveTicket {
  std::string stem;
  std::string rig_id;
  std::string campaign_id;
  std::uint32_t iteration = 0;
  std::string kind;  // identification, correction, verification
  std::uint64_t noise_stream = 0;
  double sample_rate_hz = 0.0;
  Eigen::Index samples = 0;
  std::uint64_t drive_checksum = 0;
  ExchangeFormat format = ExchangeFormat::kRpc3;

  double duration_s() const { return sample_rate_hz > 0 ? samples / sample_rate_hz : 0.0; }
  std::string Text() const;
  // @throws std::invalid_argument "SOURCE: ..." naming a missing or malformed key.
  static DriveTicket Parse(const std::string& text, const std::string& source);
};
DriveTicket MakeTicket(const DriveRecord& drive, ExchangeFormat format);

// Writes the ticket, then the drive (RPC III: one channel "drive" in mm, TIME_TYPE DRIVE,
// SHORT_INTEGER; CSV: t,drive in m), each through DIR/tmp/bridge and a rename into DIR/outbox.
// @throws std::runtime_error naming the file if it cannot be written.
void WriteExchangeDrive(const ExchangeLayout& layout, const DriveTicket& ticket,
                        const Eigen::VectorXd& drive_m);

struct ExchangeDrive {
  Eigen::VectorXd drive_m;
  double sample_rate_hz = 0.0;
};
// Reads a drive file: its channel "drive" (or its only channel), a length unit converted to m.
// @throws std::invalid_argument naming the file (unreadable, no rate, no such channel, a unit
//         that is not a length).
ExchangeDrive ReadExchangeDrive(const std::string& path);

// What a response must be to be used.
struct ResponseExpectation {
  double sample_rate_hz = 0.0;   // the rig's (and the drive's)
  Eigen::Index samples = 0;      // the drive's
  std::string displacement_channel = "displacement";  // name, or 1-based number
  std::string force_channel = "force";                // optional: used when present
  core::RigLimits limits;        // a displacement reaching limits.stroke_m is reported
};

struct ExchangeResponse {
  Eigen::VectorXd displacement_m;
  Eigen::VectorXd force_n;  // empty without a force channel
  bool stroke_limit_hit = false;  // |displacement| reached limits.stroke_m
};

// Reads and validates a response file: readable and whole (the parsers refuse truncated data
// and NaN/inf), the rig's sample rate (core::SameSampleRate; a CSV needs its t column), exactly
// the drive's sample count, the displacement channel present, in a length unit (RPC III; CSV is
// metres), the force channel (if any) in N or kN.
// @throws std::invalid_argument "response file PATH refused: WHAT" (one line).
ExchangeResponse ReadExchangeResponse(const std::string& path,
                                      const ResponseExpectation& expectation);

// Writes a response (RPC III: "displacement" in mm and "force" in N, TIME_TYPE RESPONSE,
// SHORT_INTEGER; CSV: t,displacement,force in m and N) through DIR/tmp/controller and a rename
// into DIR/inbox: what a controller does. `force_n` may be empty.
// @throws std::runtime_error naming the file if it cannot be written.
void WriteExchangeResponse(const ExchangeLayout& layout, const std::string& stem, ExchangeFormat format, double sample_rate_hz,
                           const Eigen::VectorXd& displacement_m, const Eigen::VectorXd& force_n);
// Writes DIR/inbox/STEM.refused (one line: why the controller did not play the drive), the same
// way. The bridge answers the drive rejected with that line.
void WriteExchangeRefusal(const ExchangeLayout& layout, const std::string& stem,
                          const std::string& reason);

// Renames `file` into `dir` under its own name, or NAME.1, NAME.2, ... if that is taken.
// Returns the new path. @throws std::runtime_error naming both if the rename fails.
std::string MoveInto(const std::string& file, const std::string& dir);

}  // namespace rigloop::services::bridge
