#include "services/bridge/file_exchange.hpp"

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "core/drive_check.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/time_history.hpp"
#include "services/messages/drive_codec.hpp"

namespace rigloop::services::bridge {
namespace fs = std::filesystem;

namespace {

constexpr const char* kCsvDriveSuffix = "_drive.csv";
constexpr const char* kCsvResponseSuffix = "_response.csv";

bool EndsWith(const std::string& text, std::string_view suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Writes through `tmp_dir` (WriteFileAtomically there), then renames into `dir`.
void Publish(const std::string& tmp_path, const std::string& final_path) {
  if (std::rename(tmp_path.c_str(), final_path.c_str()) != 0) {
    const std::string error = std::strerror(errno);
    std::error_code ignored;
    fs::remove(tmp_path, ignored);
    throw std::runtime_error("cannot rename " + tmp_path + " to " + final_path + ": " + error);
  }
}

std::string Join(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

void WriteRecord(const std::string& tmp_path, const io::TimeHistory& history,
                 ExchangeFormat format, const char* time_type) {
  io::TimeHistoryWriteOptions options;
  options.format =
      format == ExchangeFormat::kRpc3 ? io::TimeHistoryFormat::kRpc3 : io::TimeHistoryFormat::kCsv;
  options.rpc3.time_type = time_type;
  io::WriteTimeHistory(tmp_path, history, options);
}

}  // namespace

const char* ToString(ExchangeFormat format) {
  return format == ExchangeFormat::kRpc3 ? "rpc3" : "csv";
}

ExchangeFormat ExchangeFormatFromString(std::string_view text) {
  if (text == "rpc3") return ExchangeFormat::kRpc3;
  if (text == "csv") return ExchangeFormat::kCsv;
  throw std::invalid_argument("unknown exchange format '" + std::string(text) + "' (rpc3, csv)");
}

ExchangeLayout::ExchangeLayout(const std::string& dir)
    : root(dir),
      outbox(Join(dir, "outbox")),
      inbox(Join(dir, "inbox")),
      done(Join(dir, "done")),
      refused(Join(dir, "refused")),
      withdrawn(Join(dir, "withdrawn")),
      tmp(Join(dir, "tmp")),
      bridge_tmp(Join(tmp, "bridge")),
      controller_tmp(Join(tmp, "controller")) {}

void ExchangeLayout::Create() const {
  for (const std::string* dir :
       {&outbox, &inbox, &done, &refused, &withdrawn, &tmp, &bridge_tmp, &controller_tmp}) {
    std::error_code error;
    fs::create_directories(*dir, error);
    if (error || !fs::is_directory(*dir)) {
      throw std::invalid_argument("exchange directory: cannot create " + *dir +
                                  (error ? ": " + error.message() : std::string()));
    }
  }
}

std::string DriveStem(const std::string& campaign_id, std::uint32_t iteration,
                      std::uint64_t drive_checksum) {
  std::string campaign = campaign_id.empty() ? std::string("campaign") : campaign_id;
  for (char& c : campaign) {
    const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                       c == '.' || c == '-';
    if (!plain) c = '_';
  }
  char tail[32];
  std::snprintf(tail, sizeof tail, "_i%04" PRIu32 "_%08" PRIx64, iteration,
                drive_checksum >> 32);
  return campaign + tail;
}

std::string DriveFileName(const std::string& stem, ExchangeFormat format) {
  return stem + (format == ExchangeFormat::kRpc3 ? ".drv" : kCsvDriveSuffix);
}

std::string ResponseFileName(const std::string& stem, ExchangeFormat format) {
  return stem + (format == ExchangeFormat::kRpc3 ? ".rsp" : kCsvResponseSuffix);
}

std::string TicketFileName(const std::string& stem) { return stem + ".info"; }
std::string RefusalFileName(const std::string& stem) { return stem + ".refused"; }

bool ParseDriveFileName(const std::string& name, std::string* stem, ExchangeFormat* format) {
  if (name.empty() || name.front() == '.') return false;
  if (EndsWith(name, ".drv") && name.size() > 4) {
    *stem = name.substr(0, name.size() - 4);
    *format = ExchangeFormat::kRpc3;
    return true;
  }
  const std::string_view csv = kCsvDriveSuffix;
  if (EndsWith(name, csv) && name.size() > csv.size()) {
    *stem = name.substr(0, name.size() - csv.size());
    *format = ExchangeFormat::kCsv;
    return true;
  }
  return false;
}

std::string DriveTicket::Text() const {
  std::ostringstream out;
  char checksum[24];
  std::snprintf(checksum, sizeof checksum, "%016" PRIx64, drive_checksum);
  out.precision(17);
  out << "# rigloop drive ticket: play " << DriveFileName(stem, format) << ", record "
      << ResponseFileName(stem, format) << " into inbox/ (docs/bridge.md)\n"
      << "stem: " << stem << "\n"
      << "rig_id: " << rig_id << "\n"
      << "campaign_id: " << campaign_id << "\n"
      << "iteration: " << iteration << "\n"
      << "kind: " << kind << "\n"
      << "noise_stream: " << noise_stream << "\n"
      << "sample_rate_hz: " << sample_rate_hz << "\n"
      << "samples: " << samples << "\n"
      << "duration_s: " << duration_s() << "\n"
      << "drive_checksum: " << checksum << "\n"
      << "format: " << ToString(format) << "\n"
      << "drive_file: " << DriveFileName(stem, format) << "\n"
      << "response_file: " << ResponseFileName(stem, format) << "\n";
  return out.str();
}

DriveTicket DriveTicket::Parse(const std::string& text, const std::string& source) {
  std::map<std::string, std::string> values;
  std::istringstream in(text);
  int line_number = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    const auto colon = line.find(": ");
    if (colon == std::string::npos) {
      throw std::invalid_argument(source + ":" + std::to_string(line_number) +
                                  ": not a 'key: value' line");
    }
    values[line.substr(0, colon)] = line.substr(colon + 2);
  }
  const auto get = [&](const char* key) -> const std::string& {
    const auto it = values.find(key);
    if (it == values.end()) throw std::invalid_argument(source + ": no '" + key + "'");
    return it->second;
  };
  const auto number = [&](const char* key, int base) {
    const std::string& value = get(key);
    char* end = nullptr;
    errno = 0;
    const unsigned long long parsed = std::strtoull(value.c_str(), &end, base);
    if (value.empty() || *end != '\0' || errno != 0) {
      throw std::invalid_argument(source + ": '" + key + "' is not a number: " + value);
    }
    return parsed;
  };
  DriveTicket ticket;
  ticket.stem = get("stem");
  ticket.rig_id = get("rig_id");
  ticket.campaign_id = get("campaign_id");
  ticket.iteration = static_cast<std::uint32_t>(number("iteration", 10));
  ticket.kind = get("kind");
  ticket.noise_stream = number("noise_stream", 10);
  ticket.samples = static_cast<Eigen::Index>(number("samples", 10));
  ticket.drive_checksum = number("drive_checksum", 16);
  ticket.format = ExchangeFormatFromString(get("format"));
  const std::string& rate = get("sample_rate_hz");
  char* end = nullptr;
  ticket.sample_rate_hz = std::strtod(rate.c_str(), &end);
  if (rate.empty() || *end != '\0' || !(ticket.sample_rate_hz > 0)) {
    throw std::invalid_argument(source + ": 'sample_rate_hz' is not a positive number: " + rate);
  }
  return ticket;
}

DriveTicket MakeTicket(const DriveRecord& drive, ExchangeFormat format) {
  DriveTicket ticket;
  ticket.drive_checksum = DriveChecksum(drive.drive_m);
  ticket.stem = DriveStem(drive.campaign_id, drive.iteration, ticket.drive_checksum);
  ticket.rig_id = drive.rig_id;
  ticket.campaign_id = drive.campaign_id;
  ticket.iteration = drive.iteration;
  ticket.kind = ToString(drive.kind);
  ticket.noise_stream = drive.noise_stream;
  ticket.sample_rate_hz = drive.sample_rate_hz;
  ticket.samples = drive.drive_m.size();
  ticket.format = format;
  return ticket;
}

void WriteExchangeDrive(const ExchangeLayout& layout, const DriveTicket& ticket,
                        const Eigen::VectorXd& drive_m) {
  const std::string ticket_name = TicketFileName(ticket.stem);
  io::WriteFileAtomically(Join(layout.bridge_tmp, ticket_name), ticket.Text());
  Publish(Join(layout.bridge_tmp, ticket_name), Join(layout.outbox, ticket_name));

  io::TimeHistory history;
  history.source = ticket.stem;
  history.sample_rate_hz = ticket.sample_rate_hz;
  history.names = {"drive"};
  const bool rpc3 = ticket.format == ExchangeFormat::kRpc3;
  history.units = {rpc3 ? "mm" : ""};
  history.values = drive_m * (rpc3 ? 1000.0 : 1.0);
  const std::string name = DriveFileName(ticket.stem, ticket.format);
  WriteRecord(Join(layout.bridge_tmp, name), history, ticket.format, "DRIVE");
  Publish(Join(layout.bridge_tmp, name), Join(layout.outbox, name));
}

ExchangeDrive ReadExchangeDrive(const std::string& path) {
  const io::TimeHistory history = io::ReadTimeHistory(path);
  if (!(history.sample_rate_hz > 0)) {
    throw std::invalid_argument(path + ": states no sample rate (a CSV needs its t column)");
  }
  Eigen::Index channel = 0;
  if (history.channels() != 1) channel = history.Channel("drive");
  const std::string unit = history.units.empty() ? std::string() : history.units[channel];
  ExchangeDrive drive;
  drive.sample_rate_hz = history.sample_rate_hz;
  drive.drive_m = history.values.col(channel) * (unit.empty() ? 1.0 : io::MetresPerLengthUnit(unit));
  return drive;
}

ExchangeResponse ReadExchangeResponse(const std::string& path,
                                      const ResponseExpectation& expectation) {
  const std::string refused = "response file " + path + " refused: ";
  io::TimeHistory history;
  try {
    history = io::ReadTimeHistory(path);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(refused + e.what());
  }
  const bool rpc3 = io::HasRpc3Extension(path);
  if (!(history.sample_rate_hz > 0)) {
    throw std::invalid_argument(refused + "it states no sample rate (a CSV needs its t column)");
  }
  if (!core::SameSampleRate(history.sample_rate_hz, expectation.sample_rate_hz)) {
    std::ostringstream text;
    text.precision(10);
    text << refused << "sample rate " << history.sample_rate_hz << " Hz, the rig's is "
         << expectation.sample_rate_hz << " Hz";
    throw std::invalid_argument(text.str());
  }
  if (history.samples() != expectation.samples) {
    throw std::invalid_argument(refused + std::to_string(history.samples()) +
                                " samples for a drive of " +
                                std::to_string(expectation.samples));
  }
  Eigen::Index displacement = 0;
  try {
    displacement = history.Channel(expectation.displacement_channel);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(refused + "no displacement channel '" +
                                expectation.displacement_channel + "' (channels: " +
                                history.ChannelList() + ")");
  }
  const auto unit_of = [&](Eigen::Index c) {
    return history.units.empty() ? std::string() : history.units[static_cast<std::size_t>(c)];
  };
  double metres_per_unit = 1.0;
  const std::string unit = unit_of(displacement);
  if (rpc3 || !unit.empty()) {
    try {
      metres_per_unit = io::MetresPerLengthUnit(unit);
    } catch (const std::invalid_argument&) {
      throw std::invalid_argument(refused + "displacement channel '" + history.names[displacement] +
                                  "' is in '" + unit + "', not a length unit (m, mm, cm, um, in, ft)");
    }
  }
  ExchangeResponse response;
  response.displacement_m = history.values.col(displacement) * metres_per_unit;
  for (Eigen::Index c = 0; c < history.channels(); ++c) {
    if (history.names[static_cast<std::size_t>(c)] != expectation.force_channel) continue;
    const std::string force_unit = unit_of(c);
    double newtons_per_unit = 1.0;
    if (force_unit == "kN") {
      newtons_per_unit = 1000.0;
    } else if (!(force_unit.empty() || force_unit == "N")) {
      throw std::invalid_argument(refused + "force channel '" + expectation.force_channel +
                                  "' is in '" + force_unit + "', not N or kN");
    }
    response.force_n = history.values.col(c) * newtons_per_unit;
  }
  // The parsers refuse NaN and inf already; a unit conversion cannot make one, but a response
  // that is not finite must never reach a campaign, whatever reads it.
  if (!response.displacement_m.allFinite() ||
      (response.force_n.size() > 0 && !response.force_n.allFinite())) {
    throw std::invalid_argument(refused + "it holds a NaN or infinite value");
  }
  response.stroke_limit_hit =
      response.displacement_m.size() > 0 &&
      response.displacement_m.cwiseAbs().maxCoeff() >= expectation.limits.stroke_m;
  return response;
}

void WriteExchangeResponse(const ExchangeLayout& layout, const std::string& stem,
                           ExchangeFormat format, double sample_rate_hz,
                           const Eigen::VectorXd& displacement_m, const Eigen::VectorXd& force_n) {
  const bool rpc3 = format == ExchangeFormat::kRpc3;
  const bool force = force_n.size() == displacement_m.size() && force_n.size() > 0;
  io::TimeHistory history;
  history.source = stem;
  history.sample_rate_hz = sample_rate_hz;
  history.names = {"displacement"};
  history.units = {rpc3 ? "mm" : ""};
  history.values.resize(displacement_m.size(), force ? 2 : 1);
  history.values.col(0) = displacement_m * (rpc3 ? 1000.0 : 1.0);
  if (force) {
    history.names.push_back("force");
    history.units.push_back(rpc3 ? "N" : "");
    history.values.col(1) = force_n;
  }
  const std::string name = ResponseFileName(stem, format);
  WriteRecord(Join(layout.controller_tmp, name), history, format, "RESPONSE");
  Publish(Join(layout.controller_tmp, name), Join(layout.inbox, name));
}

void WriteExchangeRefusal(const ExchangeLayout& layout, const std::string& stem,
                          const std::string& reason) {
  const std::string name = RefusalFileName(stem);
  std::string line = reason;
  for (char& c : line) c = c == '\n' ? ' ' : c;
  io::WriteFileAtomically(Join(layout.controller_tmp, name), line + "\n");
  Publish(Join(layout.controller_tmp, name), Join(layout.inbox, name));
}

std::string MoveInto(const std::string& file, const std::string& dir) {
  const std::string name = fs::path(file).filename().string();
  std::string target = Join(dir, name);
  for (int n = 1; fs::exists(target); ++n) target = Join(dir, name + "." + std::to_string(n));
  if (std::rename(file.c_str(), target.c_str()) != 0) {
    throw std::runtime_error("cannot move " + file + " to " + target + ": " +
                             std::strerror(errno));
  }
  return target;
}

}  // namespace rigloop::services::bridge
