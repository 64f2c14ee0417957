// `rigloop convert`: a time history from CSV to RPC III or back (or RPC III to RPC III, to change
// the layout), keeping the channels' names, scaling values when their unit changes, and prints
// what it wrote.
//   rigloop convert IN OUT [--channels A,B,...] [--from auto|csv|rpc3] [--to auto|csv|rpc3]
//                   [--rate HZ] [--input-units U[,U...]] [--units U[,U...]]
//                   [--data-type short|float]
//                   [--byte-order little|big] [--time-type DRIVE|RESPONSE|...]
// Formats by extension (.rsp .drv .tim .rpc: RPC III) unless --from/--to name them. A CSV without
// a `t` column needs --rate. Values change unit by scaling, never by relabelling: each channel is
// scaled from its unit (RPC III UNITS, --input-units, or SI for a CSV, which names none) to the
// one --units gives (services/io/units.hpp); a unit of another quantity, or one rigloop does not
// know, is refused unless the names are equal (labelling a CSV's SI values, e.g. "V", still
// works). A CSV written holds SI values, as every reader takes a CSV to (an RPC III channel in mm
// becomes metres); --units naming a non-SI unit for a CSV is refused. RPC III written as SHORT_INTEGER (each channel's peak at 32752 counts;
// the quantisation error is printed) or FLOATING_POINT. OUT is written atomically, only after IN
// was read and checked.
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "services/cli/commands.hpp"
#include "services/io/output_path.hpp"
#include "services/io/time_history.hpp"
#include "services/io/units.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {
namespace {

struct ConvertOptions {
  std::string in, out;
  std::string channels;
  std::string from = "auto", to = "auto";
  std::optional<double> rate_hz;
  std::string units;
  std::string input_units;
  std::string data_type = "short";
  std::string byte_order = "little";
  std::string time_type = "RESPONSE";
};

int RunConvert(const ConvertOptions& o) {
  ExitAtOnceOnStop();  // nothing here polls a stop flag: SIGINT/SIGTERM end it at once
  io::RequireWritableFile("OUT", o.out);  // before IN is read
  const io::TimeHistoryFormat from = io::TimeHistoryFormatFromString(o.from);
  io::TimeHistoryWriteOptions write;
  write.format = io::ResolveFormat(io::TimeHistoryFormatFromString(o.to), o.out);
  if (o.data_type == "short") {
    write.rpc3.data_type = io::Rpc3DataType::kShortInteger;
  } else if (o.data_type == "float") {
    write.rpc3.data_type = io::Rpc3DataType::kFloatingPoint;
  } else {
    throw std::invalid_argument("--data-type " + o.data_type + ": expected short or float");
  }
  if (o.byte_order == "little") {
    write.rpc3.byte_order = io::Rpc3ByteOrder::kLittleEndian;
  } else if (o.byte_order == "big") {
    write.rpc3.byte_order = io::Rpc3ByteOrder::kBigEndian;
  } else {
    throw std::invalid_argument("--byte-order " + o.byte_order + ": expected little or big");
  }
  write.rpc3.time_type = o.time_type;

  const io::TimeHistory in = io::ReadTimeHistory(o.in, from);
  io::TimeHistory out;
  out.source = o.out;
  out.sample_rate_hz = in.sample_rate_hz;
  out.start_s = in.start_s;
  out.rpc3_records = in.rpc3_records;
  if (o.rate_hz) {
    if (!(*o.rate_hz > 0)) throw std::invalid_argument("--rate must be a positive number of Hz");
    if (in.sample_rate_hz > 0) {
      throw std::invalid_argument("--rate: " + o.in + " gives its own rate (" +
                                  std::to_string(in.sample_rate_hz) + " Hz)");
    }
    out.sample_rate_hz = *o.rate_hz;
  }
  if (!(out.sample_rate_hz > 0)) {
    throw std::invalid_argument(o.in + ": no 't' column: give the sample rate with --rate");
  }
  std::vector<Eigen::Index> picked;
  if (o.channels.empty()) {
    for (Eigen::Index c = 0; c < in.channels(); ++c) picked.push_back(c);
  } else {
    for (const std::string& name : SplitCommaList(o.channels)) picked.push_back(in.Channel(name));
  }
  // One unit for every channel, or one per channel; empty: none given.
  const auto per_channel = [&](const std::string& option, const std::string& text) {
    const std::vector<std::string> list = SplitCommaList(text);
    if (!list.empty() && list.size() != 1 && list.size() != picked.size()) {
      throw std::invalid_argument(option + ": give one unit for all channels or one per channel (" +
                                  std::to_string(picked.size()) + "), got " +
                                  std::to_string(list.size()));
    }
    return [list](std::size_t k) -> std::optional<std::string> {
      if (list.empty()) return std::nullopt;
      return list[list.size() == 1 ? 0 : k];
    };
  };
  const auto output_unit = per_channel("--units", o.units);
  const auto input_unit = per_channel("--input-units", o.input_units);
  const bool csv_out = write.format == io::TimeHistoryFormat::kCsv;
  std::vector<double> factors;
  std::vector<std::string> from_units;
  for (std::size_t k = 0; k < picked.size(); ++k) {
    const auto c = static_cast<std::size_t>(picked[k]);
    std::string from = in.units[c];
    if (const std::optional<std::string> given = input_unit(k)) {
      if (!from.empty() && from != *given) {
        throw std::invalid_argument("--input-units: channel '" + in.names[c] + "' of " + o.in +
                                    " says it is in '" + from + "', not '" + *given + "'");
      }
      from = *given;
    }
    // A CSV holds SI values (it cannot name a unit, and every reader takes it as SI).
    const std::optional<io::PhysicalUnit> known = io::FindPhysicalUnit(from);
    std::string to = output_unit(k).value_or(
        !csv_out || !known ? from : std::string(io::SiUnitOf(known->quantity)));
    if (csv_out) {
      const std::optional<io::PhysicalUnit> target = io::FindPhysicalUnit(to);
      if (target && target->si_per_unit != 1.0) {
        throw std::invalid_argument("--units " + to + ": a CSV holds SI values (" +
                                    std::string(io::SiUnitOf(target->quantity)) + " for " +
                                    std::string(io::ToString(target->quantity)) +
                                    "); write RPC III to keep '" + to + "'");
      }
    }
    factors.push_back(io::UnitConversionFactor(from, to, in.names[c]));  // before any writing
    from_units.push_back(from);
    out.names.push_back(in.names[c]);
    out.units.push_back(to);
  }
  out.values.resize(in.samples(), static_cast<Eigen::Index>(picked.size()));
  for (std::size_t k = 0; k < picked.size(); ++k) {
    out.values.col(static_cast<Eigen::Index>(k)) = in.values.col(picked[k]) * factors[k];
  }
  const io::Rpc3WriteReport report = io::WriteTimeHistory(o.out, out, write);

  const bool rpc3 = write.format == io::TimeHistoryFormat::kRpc3;
  std::printf("wrote %s (%s): %zu channels x %lld samples at %.10g Hz\n", o.out.c_str(),
              rpc3 ? (write.rpc3.data_type == io::Rpc3DataType::kShortInteger
                          ? "RPC III, SHORT_INTEGER"
                          : "RPC III, FLOATING_POINT")
                   : "CSV",
              picked.size(), static_cast<long long>(out.samples()), out.sample_rate_hz);
  for (std::size_t k = 0; k < picked.size(); ++k) {
    std::printf("  %zu %s [%s]", k + 1, out.names[k].c_str(),
                out.units[k].empty() ? "-" : out.units[k].c_str());
    if (factors[k] != 1.0) {
      std::printf(" (converted from %s, x %.10g)",
                  from_units[k].empty() ? "SI" : from_units[k].c_str(), factors[k]);
    }
    if (rpc3) {
      std::printf(": scale %.6g, max quantisation error %.3g", report.scale[k],
                  report.max_quantisation_error[k]);
    }
    std::printf("\n");
  }
  if (report.padded_samples > 0) {
    std::printf("  the last frame was filled with %lld samples holding the last value\n",
                static_cast<long long>(report.padded_samples));
  }
  return 0;
}

}  // namespace

void RegisterConvertCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<ConvertOptions>();
  CLI::App* cmd = root.add_subcommand(
      "convert", "Convert a time history between CSV and RPC III (.rsp .drv .tim .rpc), keeping "
                 "channel names, scaling values to the units asked for (a CSV holds SI values), "
                 "and print the channels written");
  cmd->add_option("IN", options->in, "input file")->required();
  cmd->add_option("OUT", options->out, "output file (written atomically)")->required();
  cmd->add_option("--channels", options->channels,
                  "channels to write, by name or 1-based number, comma-separated (default: all)");
  cmd->add_option("--from", options->from, "input format: auto (by extension), csv or rpc3")
      ->capture_default_str();
  cmd->add_option("--to", options->to, "output format: auto (by extension), csv or rpc3")
      ->capture_default_str();
  cmd->add_option("--rate", options->rate_hz, "sample rate in Hz of a CSV without a t column");
  cmd->add_option("--units", options->units,
                  "units of the channels written, one for all or one per channel, comma-separated; "
                  "values are converted from the input's units (a CSV's are SI unless "
                  "--input-units says otherwise): " + io::KnownPhysicalUnits() +
                  " (default: the input's)");
  cmd->add_option("--input-units", options->input_units,
                  "units of the input's channels when the file does not name them (a CSV), one "
                  "for all or one per channel (default: SI)");
  cmd->add_option("--data-type", options->data_type,
                  "RPC III values: short (int16, peak at 32752 counts) or float")
      ->capture_default_str();
  cmd->add_option("--byte-order", options->byte_order, "RPC III byte order: little or big")
      ->capture_default_str();
  cmd->add_option("--time-type", options->time_type, "RPC III TIME_TYPE (DRIVE, RESPONSE, ...)")
      ->capture_default_str();
  cmd->callback([options, &context] { context.exit_code = RunConvert(*options); });
}

}  // namespace rigloop::services::cli
