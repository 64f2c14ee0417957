#include "services/campaign/reference_csv.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/drive_check.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/csv.hpp"

namespace rigloop::services {
namespace {

std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r\"");
    const auto e = cell.find_last_not_of(" \t\r\"");
    cells.push_back(b == std::string::npos ? std::string() : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

bool ParseNumber(const std::string& cell, double* value) {
  if (cell.empty()) return false;
  char* end = nullptr;
  *value = std::strtod(cell.c_str(), &end);
  return end == cell.c_str() + cell.size();
}

}  // namespace

SignalCsv ReadReferenceCsv(const std::string& path, double expected_rate_hz) {
  auto fail = [&path](const std::string& why) {
    throw std::invalid_argument("reference " + path + ": " + why);
  };
  std::ifstream in(path);
  if (!in) fail("cannot open the file");
  std::string line;
  if (!std::getline(in, line)) fail("the file is empty (no header row)");
  if (line.rfind(io::kUtf8ByteOrderMark, 0) == 0) {
    fail("line 1: the file starts with a UTF-8 byte-order mark (EF BB BF); save it as UTF-8 "
         "without BOM");
  }
  const std::vector<std::string> header = SplitCells(line);
  if (header.empty() || header[0] != "t") fail("the first column must be 't' (seconds)");
  if (header.size() != 2) {
    fail("expected 2 columns (t and one value column), found " + std::to_string(header.size()));
  }
  SignalCsv out;
  out.column = header[1];
  std::vector<double> t, v;
  long line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = SplitCells(line);
    if (cells.size() != 2) {
      fail("line " + std::to_string(line_no) + " has " + std::to_string(cells.size()) +
           " cells, expected 2");
    }
    double tv = 0, vv = 0;
    if (!ParseNumber(cells[0], &tv) || !std::isfinite(tv)) {
      fail("line " + std::to_string(line_no) + ": t is not a finite number ('" + cells[0] + "')");
    }
    if (!ParseNumber(cells[1], &vv) || !std::isfinite(vv)) {
      fail("line " + std::to_string(line_no) + ": " + out.column + " is not a finite number ('" +
           cells[1] + "')");
    }
    t.push_back(tv);
    v.push_back(vv);
  }
  if (t.empty()) fail("no data rows");
  if (t.size() < 2) fail("only one data row; a reference needs at least 2");
  const double dt = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  if (!(dt > 0)) fail("t must increase");
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (std::abs((t[i] - t[i - 1]) - dt) > 1e-3 * dt + 1e-9) {
      fail("t is not uniformly sampled (line " + std::to_string(i + 2) + ")");
    }
  }
  out.sample_rate_hz = 1.0 / dt;
  out.start_s = t.front();
  if (expected_rate_hz > 0 && !core::SameSampleRate(out.sample_rate_hz, expected_rate_hz)) {
    std::ostringstream msg;
    msg << "sample rate " << out.sample_rate_hz << " Hz differs from the rig's " << expected_rate_hz
        << " Hz";
    fail(msg.str());
  }
  out.values = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  return out;
}

SignalCsv ReadReferenceFile(const std::string& path, double expected_rate_hz,
                            const ReferenceFileOptions& options) {
  const auto fail = [&path](const std::string& why) {
    throw std::invalid_argument("reference " + path + ": " + why);
  };
  if (io::ResolveFormat(options.format, path) == io::TimeHistoryFormat::kCsv) {
    SignalCsv csv = ReadReferenceCsv(path, expected_rate_hz);
    if (!options.units.empty()) {
      try {
        csv.values *= io::MetresPerLengthUnit(options.units);
      } catch (const std::invalid_argument& e) {
        fail(std::string("--units: ") + e.what());
      }
    }
    return csv;
  }
  io::TimeHistory h;
  try {
    h = io::ReadTimeHistory(path, io::TimeHistoryFormat::kRpc3);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("reference ") + e.what());
  }
  Eigen::Index channel = 0;
  if (options.channel.empty()) {
    if (h.channels() != 1) {
      fail("the file has " + std::to_string(h.channels()) + " channels (" + h.ChannelList() +
           "); name the one to reproduce with --reference-channel NAME|N");
    }
  } else {
    try {
      channel = h.Channel(options.channel);
    } catch (const std::invalid_argument&) {
      fail("no channel '" + options.channel + "' (channels: " + h.ChannelList() + ")");
    }
  }
  const std::string& name = h.names[static_cast<std::size_t>(channel)];
  const std::string unit = options.units.empty() ? h.units[static_cast<std::size_t>(channel)]
                                                 : options.units;
  double metres_per_unit = 1.0;
  try {
    metres_per_unit = io::MetresPerLengthUnit(unit);
  } catch (const std::invalid_argument&) {
    fail("channel '" + name + "' is in '" + unit +
         "', not a length unit the reference can be in (m, mm, cm, um, in, ft); give --units "
         "with the unit its values are in");
  }
  SignalCsv out;
  out.sample_rate_hz = h.sample_rate_hz;
  out.column = name;
  out.values = h.values.col(channel) * metres_per_unit;
  if (out.values.size() < 2) fail("only one sample; a reference needs at least 2");
  if (expected_rate_hz > 0 && !core::SameSampleRate(out.sample_rate_hz, expected_rate_hz)) {
    std::ostringstream msg;
    msg << "sample rate " << out.sample_rate_hz << " Hz (DELTA_T " << 1.0 / out.sample_rate_hz
        << " s) differs from the rig's " << expected_rate_hz << " Hz";
    fail(msg.str());
  }
  return out;
}

void WriteSignalCsv(const std::string& path, double sample_rate_hz,
                    const std::vector<std::string>& names,
                    const std::vector<const Eigen::VectorXd*>& columns, double start_s) {
  if (names.size() != columns.size() || columns.empty()) {
    throw std::invalid_argument("CSV " + path + ": one name per column required");
  }
  const Eigen::Index n = columns[0]->size();
  for (const Eigen::VectorXd* c : columns) {
    if (c->size() != n) throw std::invalid_argument("CSV " + path + ": columns differ in length");
  }
  if (!(sample_rate_hz > 0)) throw std::invalid_argument("CSV " + path + ": sample rate must be > 0");
  io::WriteFileAtomically(path, [&](std::ostream& out) {
    out << "t";
    for (const std::string& name : names) out << ',' << name;
    out << '\n';
    char buffer[64];
    for (Eigen::Index i = 0; i < n; ++i) {
      std::snprintf(buffer, sizeof buffer, "%.10f", start_s + static_cast<double>(i) / sample_rate_hz);
      out << buffer;
      for (const Eigen::VectorXd* c : columns) {
        std::snprintf(buffer, sizeof buffer, ",%.17g", (*c)[i]);
        out << buffer;
      }
      out << '\n';
    }
  });
}

}  // namespace rigloop::services
