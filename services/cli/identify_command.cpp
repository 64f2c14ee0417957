// `rigloop identify`: fits polynomial (and, through the model-family registry, other) models to
// a measured data set and ranks them by validation fit.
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

#include "core/fit_metrics.hpp"
#include "core/io_data.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/model_spec.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/csv.hpp"
#include "services/io/json_writer.hpp"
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

struct Scores {
  double simulation = 0.0;
  double prediction1 = 0.0;
  double r2_percent = 0.0;
  // Several outputs (ss:, ssest:): one entry per output; the scalars above are their means.
  Eigen::VectorXd simulation_per_output, prediction1_per_output, r2_per_output;
};

struct ModelRow {
  ModelSpec spec;
  FitResult fit;
  Scores estimation;
  Scores validation;
  core::InformationCriteria criteria;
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

Scores Score(const FittedModel& model, const core::IoData& data, bool estimate_state) {
  const Eigen::MatrixXd sim = model.SimulateOutputs(data, estimate_state);
  const Eigen::MatrixXd pred = model.PredictOutputs(data, estimate_state);
  const Eigen::Index ny = data.ny();
  Scores s;
  s.simulation_per_output.resize(ny);
  s.prediction1_per_output.resize(ny);
  s.r2_per_output.resize(ny);
  for (Eigen::Index j = 0; j < ny; ++j) {
    const Eigen::VectorXd y = data.outputs().col(j);
    s.simulation_per_output(j) = core::FitPercent(y, sim.col(j));
    s.prediction1_per_output(j) = core::FitPercent(y, pred.col(j));
    s.r2_per_output(j) = 100.0 * core::PaperRSquared(y, sim.col(j));
  }
  s.simulation = s.simulation_per_output.mean();
  s.prediction1 = s.prediction1_per_output.mean();
  s.r2_percent = s.r2_per_output.mean();
  return s;
}

void WriteScores(io::JsonWriter& json, const char* key, const Scores& s) {
  json.Key(key).BeginObject();
  if (s.simulation_per_output.size() > 1) {  // several outputs: one entry each
    json.Field("simulation", s.simulation_per_output);
    json.Field("prediction1", s.prediction1_per_output);
  } else {
    json.Field("simulation", s.simulation);
    json.Field("prediction1", s.prediction1);
  }
  json.EndObject();
}

std::vector<std::size_t> Ranking(const std::vector<ModelRow>& rows) {
  std::vector<std::size_t> order(rows.size());
  std::iota(order.begin(), order.end(), 0);
  auto key = [&rows](std::size_t i) {
    const double f = rows[i].validation.simulation;
    return std::isfinite(f) ? f : -std::numeric_limits<double>::infinity();
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return key(a) > key(b); });
  return order;
}

void WriteJson(std::ostream& out, const IdentifyOptions& o, const io::CsvTable& table,
               double ts, const std::vector<ModelRow>& rows, const std::vector<std::size_t>& rank) {
  io::JsonWriter json(out);
  json.BeginObject();
  json.Field("schema", "rigloop.identify/1");
  json.Key("data").BeginObject();
  json.Field("file", o.data);
  json.Field("samples", static_cast<std::int64_t>(table.rows()));
  json.Field("ts", ts);
  json.EndObject();
  json.Key("models").BeginArray();
  for (const ModelRow& r : rows) {
    json.BeginObject();
    json.Field("spec", r.spec.text);
    json.Field("structure", r.fit.model->Structure());
    r.fit.model->WriteJson(json);
    json.Field("noise_variance", r.fit.model->NoiseVariance());
    json.Field("loss", r.fit.summary.loss);
    json.Field("iterations", r.fit.summary.iterations);
    json.Field("status", core::ToString(r.fit.summary.status));
    json.Key("fit").BeginObject();
    WriteScores(json, "estimation", r.estimation);
    WriteScores(json, "validation", r.validation);
    json.EndObject();
    json.Key("r2_percent").BeginObject();
    if (r.estimation.r2_per_output.size() > 1) {
      json.Field("estimation", r.estimation.r2_per_output);
      json.Field("validation", r.validation.r2_per_output);
    } else {
      json.Field("estimation", r.estimation.r2_percent);
      json.Field("validation", r.validation.r2_percent);
    }
    json.EndObject();
    json.Field("aic", r.criteria.aic);
    json.Field("aicc", r.criteria.aicc);
    json.Field("bic", r.criteria.bic);
    json.Field("fpe", r.criteria.fpe);
    json.Field("wall_s", r.fit.summary.wall_s);
    json.EndObject();
  }
  json.EndArray();
  json.Key("ranking").BeginArray();
  for (std::size_t i : rank) json.Value(rows[i].spec.text);
  json.EndArray();
  json.EndObject();
  out << "\n";
}

void WriteTable(std::ostream& out, const std::vector<ModelRow>& rows,
                const std::vector<std::size_t>& rank) {
  char line[256];
  std::snprintf(line, sizeof line, "%-4s %-24s %10s %10s %9s %14s %14s %6s  %s\n", "rank", "spec",
                "fit_sim%", "fit_1step%", "R2%", "AIC", "BIC", "iter", "status");
  out << line;
  for (std::size_t k = 0; k < rank.size(); ++k) {
    const ModelRow& r = rows[rank[k]];
    std::snprintf(line, sizeof line, "%-4zu %-24s %10.2f %10.2f %9.2f %14.6g %14.6g %6d  %s\n",
                  k + 1, r.spec.text.c_str(), r.validation.simulation, r.validation.prediction1,
                  r.validation.r2_percent, r.criteria.aic, r.criteria.bic,
                  r.fit.summary.iterations, core::ToString(r.fit.summary.status).c_str());
    out << line;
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

  // Every spec is parsed and checked before anything is fitted.
  std::vector<ModelRow> rows;
  std::vector<const ModelFamily*> families;
  for (const std::string& text : o.models) {
    ModelSpec spec = ParseModelSpec(text);
    const ModelFamily& family = FindModelFamily(spec);
    if (estimation.ny() > 1 && !family.multi_output) {
      throw std::invalid_argument("model '" + spec.text + "' is single-output but --output names " +
                                  std::to_string(estimation.ny()) +
                                  " columns (several outputs: ss:, ssest:)");
    }
    family.check(spec, estimation);
    families.push_back(&family);
    rows.push_back(ModelRow{std::move(spec), {}, {}, {}, {}});
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ModelRow& r = rows[i];
    log->debug("fitting {} on {} samples", r.spec.text, estimation.samples());
    const auto start = std::chrono::steady_clock::now();
    r.fit = families[i]->fit(r.spec, estimation);
    r.fit.summary.wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    log->debug("{}: {}", r.spec.text, r.fit.summary.BriefReport());
    r.estimation = Score(*r.fit.model, estimation, estimate_state);
    r.validation = Score(*r.fit.model, validation, estimate_state);
    r.criteria = core::ComputeInformationCriteria(r.fit.summary.loss, estimation.samples(),
                                                  r.fit.model->NumParameters());
  }
  const std::vector<std::size_t> rank = Ranking(rows);

  std::ostringstream json;
  if (!o.json.empty()) WriteJson(json, o, table, all.ts(), rows, rank);
  const bool json_to_stdout = o.json == "-";
  WriteTable(json_to_stdout ? std::cerr : std::cout, rows, rank);
  if (json_to_stdout) {
    std::cout << json.str() << std::flush;
  } else if (!o.json.empty()) {
    io::WriteFileAtomically(o.json, json.str());
  }
  return 0;
}

}  // namespace

void RegisterIdentifyCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<IdentifyOptions>();
  CLI::App* cmd = root.add_subcommand(
      "identify", "Fit polynomial models (arx, armax, ararx, oe, bj, pem, iv4) to measured data "
                  "and rank them by validation fit");
  cmd->add_option("--data", options->data, "CSV file with a header row")->required();
  cmd->add_option("--input", options->input,
                  "input column(s), comma-separated (default: the first non-t column)");
  cmd->add_option("--output", options->output, "output column (default: the second non-t column)");
  cmd->add_option("--ts", options->ts, "sample period in seconds (default: from column t, else 1)");
  cmd->add_option("--model", options->models,
                  "model spec, repeatable: arx:na,nb,nk | armax:na,nb,nc,nk | ararx:na,nb,nd,nk | "
                  "oe:nb,nf,nk | bj:nb,nc,nd,nf,nk | pem:na,nb,nc,nd,nf,nk | iv4:na,nb,nk")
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
