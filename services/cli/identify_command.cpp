// `rigloop identify`: fits models of every family of the registry (core/model_family.hpp) to a
// measured data set and ranks them by validation fit (core/model_selection.hpp).
//   rigloop identify --data FILE.csv|FILE.rsp [--format auto|csv|rpc3] [--input COL] [--output COL]
//                    [--ts SECONDS]
//                    --model SPEC [--model SPEC ...] [--estimation A:B] [--validation A:B]
//                    [--detrend none|mean|linear] [--json FILE|-]
// Columns (CSV) or channels (RPC III, named by DESC or number): by default the first is the input
// and the second the output (a CSV column named `t` is not counted: it gives Ts, which must then
// be uniform; RPC III gives DELTA_T); --input takes a comma-separated list for several inputs. Ranges are 0-based half-open sample indices; without --validation
// the estimation data is also the validation data. Each segment is detrended on its own.
// Fit % and R^2 are scored from the initial state that fits each segment best (MATLAB compare's
// default; --initial-state zero scores from rest). Estimation itself starts from rest.
// Output: a table ranked by validation simulation fit on stdout (stderr with --json -) and the
// JSON document "rigloop.identify/1", written only after every model was fitted.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/logger.h>

#include "core/io_data.hpp"
#include "services/cli/commands.hpp"
#include "core/model_family.hpp"
#include "core/model_selection.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/output_path.hpp"
#include "services/io/time_history.hpp"
#include "services/io/json_writer.hpp"
#include "services/io/model_json.hpp"
#include "services/logging.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {
namespace {

struct IdentifyOptions {
  std::string data;
  std::string input;
  std::string output;
  std::optional<double> ts;
  std::vector<std::string> models;
  std::string estimation;
  std::string validation;
  std::string detrend = "none";
  std::string initial_state = "estimate";
  std::string json;
  std::string format = "auto";
};

core::IoData LoadData(const IdentifyOptions& o, io::TimeHistory& history) {
  if (o.ts && (!(*o.ts > 0.0) || !std::isfinite(*o.ts))) {
    throw std::invalid_argument("--ts must be a positive number of seconds");
  }
  history = io::ReadTimeHistory(o.data, io::TimeHistoryFormatFromString(o.format), o.ts.has_value());
  const io::TimeHistory& h = history;
  std::vector<std::string> inputs = SplitCommaList(o.input);
  std::vector<std::string> outputs = SplitCommaList(o.output);
  if (inputs.empty()) inputs.push_back(h.names[0]);
  if (outputs.empty()) {
    if (h.channels() < 2) {
      throw std::invalid_argument(o.data + ": needs an input and an output column (found " +
                                  std::to_string(h.channels()) + " signal columns)");
    }
    outputs = {h.names[1]};
  }
  const auto resolve = [&](const std::string& name, const char* role) {
    if (name == "t" && !std::count(h.names.begin(), h.names.end(), "t")) {
      throw std::invalid_argument(o.data + ": the time column 't' cannot be an " + role);
    }
    return h.Channel(name);
  };
  std::vector<Eigen::Index> in_cols, out_cols;
  for (const std::string& name : inputs) in_cols.push_back(resolve(name, "input"));
  for (const std::string& name : outputs) out_cols.push_back(resolve(name, "output"));
  for (Eigen::Index i : in_cols) {
    for (Eigen::Index j : out_cols) {
      if (i == j) {
        // Fitting a column to itself "converges" to a perfect, meaningless model.
        throw std::invalid_argument(o.data + ": column '" + h.names[static_cast<std::size_t>(i)] +
                                    "' is both an input and an output");
      }
    }
  }
  Eigen::MatrixXd u(h.samples(), static_cast<Eigen::Index>(in_cols.size()));
  std::vector<std::string> in_names, out_names;
  for (std::size_t k = 0; k < in_cols.size(); ++k) {
    u.col(static_cast<Eigen::Index>(k)) = h.values.col(in_cols[k]);
    in_names.push_back(h.names[static_cast<std::size_t>(in_cols[k])]);
  }
  Eigen::MatrixXd y(h.samples(), static_cast<Eigen::Index>(out_cols.size()));
  for (std::size_t k = 0; k < out_cols.size(); ++k) {
    y.col(static_cast<Eigen::Index>(k)) = h.values.col(out_cols[k]);
    out_names.push_back(h.names[static_cast<std::size_t>(out_cols[k])]);
  }
  const double ts = o.ts ? *o.ts : (h.sample_rate_hz > 0 ? 1.0 / h.sample_rate_hz : 1.0);
  return core::IoData(std::move(u), std::move(y), ts, std::move(in_names), std::move(out_names));
}

void WriteJson(std::ostream& out, const IdentifyOptions& o, const io::TimeHistory& table,
               double ts, const core::ModelSelection& selection) {
  io::JsonWriter json(out);
  json.BeginObject();
  json.Field("schema", "rigloop.identify/1");
  json.Key("data").BeginObject();
  json.Field("file", o.data);
  json.Field("samples", static_cast<std::int64_t>(table.samples()));
  json.Field("ts", ts);
  json.EndObject();
  json.Key("models").BeginArray();
  for (const core::CandidateFit& c : selection.candidates) io::WriteCandidateJson(json, c);
  json.EndArray();
  json.Key("ranking").BeginArray();
  for (std::size_t i : selection.ranking) json.Value(selection.candidates[i].spec.text);
  json.EndArray();
  json.EndObject();
  out << "\n";
}

void WriteTable(std::ostream& out, const core::ModelSelection& selection) {
  char line[256];
  std::snprintf(line, sizeof line, "%-4s %-24s %10s %10s %9s %14s %14s %6s  %s\n", "rank", "spec",
                "fit_sim%", "fit_1step%", "R2%", "AIC", "BIC", "iter", "status");
  out << line;
  for (std::size_t k = 0; k < selection.ranking.size(); ++k) {
    const core::CandidateFit& c = selection.candidates[selection.ranking[k]];
    std::snprintf(line, sizeof line, "%-4zu %-24s %10.2f %10.2f %9.2f %14.6g %14.6g %6d  %s\n",
                  k + 1, c.spec.text.c_str(), c.validation.simulation, c.validation.prediction1,
                  c.validation.r2_percent, c.criteria.aic, c.criteria.bic, c.summary.iterations,
                  c.StatusText().c_str());
    out << line;
    if (c.failed) out << "     " << c.spec.text << ": " << c.failure << "\n";
  }
}

int RunIdentify(const IdentifyOptions& o) {
  ExitAtOnceOnStop();  // nothing here polls a stop flag: SIGINT/SIGTERM end it at once
  auto log = Logger("identify");
  // Found out before the fit, not after it (the file itself is written atomically at the end).
  if (!o.json.empty() && o.json != "-") io::RequireWritableFile("--json", o.json);
  io::TimeHistory table;
  const core::IoData all = LoadData(o, table);
  const core::Detrend detrend = core::DetrendFromString(o.detrend);
  if (o.initial_state != "estimate" && o.initial_state != "zero") {
    throw std::invalid_argument("unknown --initial-state '" + o.initial_state +
                                "' (expected estimate or zero)");
  }
  const bool estimate_state = o.initial_state == "estimate";
  const core::SampleRange est_range =
      o.estimation.empty() ? core::SampleRange{0, all.samples()}
                           : core::ParseSampleRange(o.estimation, all.samples());
  const core::SampleRange val_range =
      o.validation.empty() ? est_range : core::ParseSampleRange(o.validation, all.samples());
  const core::IoData estimation = all.Range(est_range).Detrended(detrend);
  // Without separate validation samples the validation data is the estimation data itself (one
  // copy fewer, and SelectModel scores each model once).
  const bool same_range = val_range.begin == est_range.begin && val_range.end == est_range.end;
  const std::optional<core::IoData> separate_validation =
      same_range ? std::nullopt : std::optional(all.Range(val_range).Detrended(detrend));
  const core::IoData& validation = same_range ? estimation : *separate_validation;
  estimation.RequireExcitation();
  validation.RequireExcitation();

  core::ModelSelectionOptions selection_options;
  selection_options.scoring = estimate_state ? core::InitialState::kEstimate : core::InitialState::kZero;
  selection_options.on_fitted = [&log](const core::CandidateFit& c) {
    log->debug("{}: {}", c.spec.text, c.failed ? c.failure : c.summary.BriefReport());
  };
  // Every spec is parsed and checked before anything is fitted (std::invalid_argument: exit 2).
  const core::ModelSelection selection =
      core::SelectModel(o.models, estimation, validation, selection_options);

  std::ostringstream json;
  if (!o.json.empty()) WriteJson(json, o, table, all.ts(), selection);
  const bool json_to_stdout = o.json == "-";
  WriteTable(json_to_stdout ? std::cerr : std::cout, selection);
  if (json_to_stdout) {
    std::cout << json.str() << std::flush;
  } else if (!o.json.empty()) {
    io::WriteFileAtomically(o.json, json.str());
  }
  if (selection.chosen < 0) {
    throw std::runtime_error("no model could be fitted (every candidate failed; see the table)");
  }
  return 0;
}

}  // namespace

void RegisterIdentifyCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<IdentifyOptions>();
  CLI::App* cmd = root.add_subcommand(
      "identify", "Fit models of any family (polynomial, state-space, Hammerstein-Wiener) to "
                  "measured data and rank them by validation fit");
  cmd->add_option("--data", options->data,
                  "data file: CSV with a header row, or RPC III (.rsp .drv .tim .rpc)")
      ->required();
  cmd->add_option("--format", options->format, "format of --data: auto (by extension), csv, rpc3")
      ->capture_default_str();
  cmd->add_option("--input", options->input,
                  "input channel(s) by name or 1-based number, comma-separated (default: the "
                  "first non-t column)");
  cmd->add_option("--output", options->output,
                  "output channel(s) (default: the second non-t column)");
  cmd->add_option("--ts", options->ts,
                  "sample period in seconds (default: column t or RPC III DELTA_T, else 1)");
  cmd->add_option("--model", options->models,
                  "model spec, repeatable: " + core::ModelFamilyUsages(" | "))
      ->required();
  cmd->add_option("--estimation", options->estimation,
                  "estimation samples A:B (0-based, half-open; default: all)");
  cmd->add_option("--validation", options->validation,
                  "validation samples A:B (default: the estimation samples)");
  cmd->add_option("--detrend", options->detrend, "none, mean or linear (per segment)")
      ->capture_default_str();
  cmd->add_option("--initial-state", options->initial_state,
                  "initial state of the fit scores: estimate (as MATLAB compare) or zero")
      ->capture_default_str();
  cmd->add_option("--json", options->json, "write the JSON result to FILE (atomically) or - for stdout");
  cmd->callback([options, &context] { context.exit_code = RunIdentify(*options); });
}

}  // namespace rigloop::services::cli
