// `rigloop identify`: fits models of every family of the registry (core/model_family.hpp) to a
// measured data set and ranks them by validation fit (core/model_selection.hpp).
//   rigloop identify --data FILE.csv [--input COL] [--output COL] [--ts SECONDS]
//                    --model SPEC [--model SPEC ...] [--estimation A:B] [--validation A:B]
//                    [--detrend none|mean|linear] [--json FILE|-]
// Columns: by default the first column is the input and the second the output (a column named
// `t` is not counted: it gives Ts, which must then be uniform); --input takes a comma-separated
// list for several inputs. Ranges are 0-based half-open sample indices; without --validation
// the estimation data is also the validation data. Each segment is detrended on its own.
// Fit % and R^2 are scored from the initial state that fits each segment best (MATLAB compare's
// default; --initial-state zero scores from rest). Estimation itself starts from rest.
// Output: a table ranked by validation simulation fit on stdout (stderr with --json -) and the
// JSON document "rigloop.identify/1", written only after every model was fitted.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/io_data.hpp"
#include "services/cli/commands.hpp"
#include "core/model_family.hpp"
#include "core/model_selection.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/csv.hpp"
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
};

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(item);
  return out;
}

double SampleTime(const io::CsvTable& table, const std::optional<double>& ts_option) {
  if (ts_option) {
    if (!(*ts_option > 0.0) || !std::isfinite(*ts_option)) {
      throw std::invalid_argument("--ts must be a positive number of seconds");
    }
    return *ts_option;
  }
  if (!table.HasColumn("t")) return 1.0;
  const Eigen::VectorXd t = table.Column("t");
  if (t.size() < 2) return 1.0;
  const double ts = (t(t.size() - 1) - t(0)) / static_cast<double>(t.size() - 1);
  if (!(ts > 0.0)) throw std::invalid_argument(table.source + ": column 't' is not increasing");
  for (Eigen::Index i = 1; i < t.size(); ++i) {
    if (std::abs((t(i) - t(i - 1)) - ts) > 1e-6 * ts + 1e-12) {
      throw std::invalid_argument(table.source + ": column 't' is not uniformly sampled (row " +
                                  std::to_string(i + 1) + "); give --ts");
    }
  }
  return ts;
}

core::IoData LoadData(const IdentifyOptions& o, io::CsvTable& table_out) {
  table_out = io::ReadCsv(o.data);
  const io::CsvTable& table = table_out;
  std::vector<std::string> signals;
  for (const auto& c : table.columns) {
    if (c != "t") signals.push_back(c);
  }
  std::vector<std::string> inputs = o.input.empty() ? std::vector<std::string>{} : SplitList(o.input);
  std::vector<std::string> outputs =
      o.output.empty() ? std::vector<std::string>{} : SplitList(o.output);
  std::string output = outputs.empty() ? std::string() : outputs[0];
  if (inputs.empty()) {
    if (signals.empty()) throw std::invalid_argument(o.data + ": no signal columns");
    inputs.push_back(signals[0]);
  }
  if (output.empty()) {
    if (signals.size() < 2) {
      throw std::invalid_argument(o.data + ": needs an input and an output column (found " +
                                  std::to_string(signals.size()) + " signal columns)");
    }
    output = signals[1];
    outputs = {output};
  }
  for (const std::string& in : inputs) {
    for (const std::string& out : outputs) {
      if (in == out) {
        // Fitting a column to itself "converges" to a perfect, meaningless model.
        throw std::invalid_argument(o.data + ": column '" + in +
                                    "' is both an input and an output");
      }
    }
    if (in == "t") throw std::invalid_argument(o.data + ": the time column 't' cannot be an input");
  }
  for (const std::string& out : outputs) {
    if (out == "t") throw std::invalid_argument(o.data + ": the time column 't' cannot be an output");
  }
  Eigen::MatrixXd u(table.rows(), static_cast<Eigen::Index>(inputs.size()));
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    u.col(static_cast<Eigen::Index>(i)) = table.Column(inputs[i]);
  }
  Eigen::MatrixXd y(table.rows(), static_cast<Eigen::Index>(outputs.size()));
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    y.col(static_cast<Eigen::Index>(i)) = table.Column(outputs[i]);
  }
  return core::IoData(u, y, SampleTime(table, o.ts), inputs, outputs);
}

void WriteJson(std::ostream& out, const IdentifyOptions& o, const io::CsvTable& table,
               double ts, const core::ModelSelection& selection) {
  io::JsonWriter json(out);
  json.BeginObject();
  json.Field("schema", "rigloop.identify/1");
  json.Key("data").BeginObject();
  json.Field("file", o.data);
  json.Field("samples", static_cast<std::int64_t>(table.rows()));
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
  if (!o.json.empty() && o.json != "-") {
    // Found out before the fit, not after it (the file itself is written atomically at the end).
    const std::filesystem::path dir =
        std::filesystem::absolute(o.json).parent_path();
    if (!std::filesystem::is_directory(dir) || ::access(dir.c_str(), W_OK) != 0) {
      throw std::invalid_argument("--json " + o.json + ": cannot write into " + dir.string());
    }
  }
  io::CsvTable table;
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
  const core::IoData validation = all.Range(val_range).Detrended(detrend);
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
  cmd->add_option("--data", options->data, "CSV file with a header row")->required();
  cmd->add_option("--input", options->input,
                  "input column(s), comma-separated (default: the first non-t column)");
  cmd->add_option("--output", options->output, "output column (default: the second non-t column)");
  cmd->add_option("--ts", options->ts, "sample period in seconds (default: from column t, else 1)");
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
