#include "services/campaign/multi_channel_directory.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <tuple>
#include <utility>

#include "services/campaign/multi_channel_model_file.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/json_writer.hpp"
#include "services/io/time_history.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {
namespace {

// {"name": value, ...} for per-channel numbers.
void NamedNumbers(io::JsonWriter& json, const std::string& key,
                  const std::vector<std::string>& names, const std::vector<double>& values) {
  json.Key(key).BeginObject();
  for (std::size_t i = 0; i < names.size() && i < values.size(); ++i) {
    json.Field(names[i], values[i]);
  }
  json.EndObject();
}

std::string ErrorList(const std::vector<std::string>& names, const std::vector<double>& values) {
  std::ostringstream out;
  out << std::setprecision(4);
  for (std::size_t i = 0; i < names.size() && i < values.size(); ++i) {
    out << (i ? ", " : "") << names[i] << " " << values[i] << " %";
  }
  return out.str();
}

// A fit's progress line: "<what>: <report> (S simulations of W s); fitted factors name f, ...",
// the factors exp(x_j) at 4 digits.
std::string FitLine(const std::string& what, const VehicleModelFit& fit) {
  std::ostringstream line;
  line << what << ": " << fit.report << " (" << fit.simulations << " simulations of "
       << fit.window_s << " s); fitted factors" << std::setprecision(4);
  for (std::size_t j = 0; j < fit.parameters.size(); ++j) {
    line << (j ? ", " : " ") << fit.parameters[j] << " "
         << std::exp(fit.log_factors[static_cast<Eigen::Index>(j)]);
  }
  line << "\n";
  return line.str();
}

// DIR/vehicle_model_records/identification.csv (index -1) or NNN.csv (replay NNN).
std::string VehicleRecordFile(const std::string& dir, int index) {
  if (index < 0) return dir + "/vehicle_model_records/identification.csv";
  std::ostringstream stem;
  stem << dir << "/vehicle_model_records/" << std::setw(3) << std::setfill('0') << index << ".csv";
  return stem.str();
}

// DIR/iterations/NNN_vehicle_model_fit.txt: the refit drive NNN was solved on.
std::string RefitFile(const std::string& dir, int index) {
  std::ostringstream stem;
  stem << dir << "/iterations/" << std::setw(3) << std::setfill('0') << index
       << "_vehicle_model_fit.txt";
  return stem.str();
}

}  // namespace

CampaignOutcome OutcomeOf(const MultiChannelCampaignResult& result) {
  if (result.status == correction::SessionStatus::kRunning) return CampaignOutcome::kStopped;
  return OutcomeOf(result.status);
}

std::string MultiChannelSummaryJson(const MultiChannelCampaignResult& r, CampaignOutcome outcome,
                                    const MultiChannelSummaryContext& c) {
  std::ostringstream out;
  io::JsonWriter json(out, 2);
  json.BeginObject();
  json.Field("schema", "rigloop.multi_channel_campaign/1");
  json.Field("status", ToString(outcome));
  json.Field("converged", outcome == CampaignOutcome::kConverged);
  json.Field("message", r.message);
  json.Field("rig_id", c.rig_id);
  json.Field("sample_rate_hz", c.sample_rate_hz);
  json.Field("drives", c.drives);
  json.Field("controlled", r.controlled);
  json.Field("method", ToString(c.method));
  json.Field("coupling", correction::ToString(c.coupling));
  json.Field("tolerance_percent", c.tolerance_percent);
  json.Field("model", r.model);
  json.Field("model_given", r.model_given || c.model_given);
  json.Field("candidates", r.candidates);
  json.Key("convergence_check").BeginObject();
  json.Field("ok", r.convergence_check.ok)
      .Field("max_factor", r.convergence_check.max_factor)
      .Field("worst_frequency_hz", r.convergence_check.worst_frequency_hz)
      .Field("checked_bins", static_cast<std::int64_t>(r.convergence_check.checked_bins))
      .Field("form", r.convergence_check.drive_space ? "drive space" : "error space")
      .Field("message", r.convergence_check.message);
  json.EndObject();
  json.Field("replays", r.replays);
  int best = -1;
  double best_worst = std::numeric_limits<double>::infinity();
  for (const auto& it : r.iterations) {
    if (!it.rolled_back && it.worst_percent < best_worst) {
      best_worst = it.worst_percent;
      best = it.index;
    }
  }
  json.Field("best_iteration", best);
  if (r.iterations.empty()) {
    json.Key("final_worst_percent").Null();
  } else {
    json.Field("final_worst_percent", r.final_worst_percent);
  }
  NamedNumbers(json, "final_percent", r.controlled, r.final_percent);
  NamedNumbers(json, "noise_floor_percent", r.controlled, c.noise_floor_percent);
  int rollbacks = 0;
  json.Key("iterations").BeginArray();
  for (const auto& it : r.iterations) {
    rollbacks += it.rolled_back ? 1 : 0;
    json.BeginObject();
    json.Field("index", it.index).Field("worst_percent", it.worst_percent);
    NamedNumbers(json, "rel_rms_error_percent", r.controlled, it.metrics.rel_rms_error_percent);
    NamedNumbers(json, "peak_error", r.controlled, it.metrics.peak_error);
    NamedNumbers(json, "drive_peak_m", c.drives, it.metrics.drive_peak_m);
    json.Field("gain", it.gain)
        .Field("clipped", it.clipped)
        .Field("rolled_back", it.rolled_back)
        .Field("note", it.note);
    json.EndObject();
  }
  json.EndArray();
  json.Field("rollbacks", rollbacks);
  if (r.vehicle_fit) {
    // correction.model nonlinear: the vehicle model's fit and each correction solved on it.
    const VehicleModelFit& f = *r.vehicle_fit;
    json.Key("vehicle_model").BeginObject();
    json.Field("fit_report", f.report)
        .Field("fit_window_s", f.window_s)
        .Field("fit_cost_before", f.initial_cost)
        .Field("fit_cost_after", f.final_cost)
        .Field("fit_linearisations", f.linearisations)
        .Field("fit_simulations", f.simulations);
    json.Key("fitted_factors").BeginObject();
    for (std::size_t j = 0; j < f.parameters.size(); ++j) {
      json.Field(f.parameters[j], std::exp(f.log_factors[static_cast<Eigen::Index>(j)]));
    }
    json.EndObject();
    json.Key("corrections").BeginArray();
    for (const ModelCorrectionRecord& m : r.model_corrections) {
      json.BeginObject();
      json.Field("index", m.index).Field("base", m.base).Field("gain", m.gain);
      NamedNumbers(json, "mismatch_percent", r.controlled, m.mismatch_percent);
      json.Field("inner_runs", m.inner_runs).Field("inner_worst_percent", m.inner_worst_percent);
      if (m.refit) {
        // refit replays: the model this drive was solved on.
        json.Key("refit").BeginObject();
        json.Field("report", m.refit->report)
            .Field("window_s", m.refit->window_s)
            .Field("cost_before", m.refit->initial_cost)
            .Field("cost_after", m.refit->final_cost)
            .Field("linearisations", m.refit->linearisations)
            .Field("simulations", m.refit->simulations);
        json.Key("fitted_factors").BeginObject();
        for (std::size_t j = 0; j < m.refit->parameters.size(); ++j) {
          json.Field(m.refit->parameters[j],
                     std::exp(m.refit->log_factors[static_cast<Eigen::Index>(j)]));
        }
        json.EndObject();
        json.EndObject();
      }
      json.EndObject();
    }
    json.EndArray();
    json.EndObject();
  }
  json.Key("wall_time_s").BeginObject().Field("total", c.wall_time_s).EndObject();
  json.EndObject();
  out << "\n";
  return out.str();
}

MultiChannelCampaignDirectory::MultiChannelCampaignDirectory(std::string dir,
                                                             MultiChannelSummaryContext context,
                                                             std::vector<std::string> controlled,
                                                             std::ostream* progress)
    : dir_(std::move(dir)),
      context_(std::move(context)),
      controlled_(std::move(controlled)),
      progress_(progress) {
  std::filesystem::create_directories(dir_ + "/iterations");
}

void MultiChannelCampaignDirectory::WriteColumns(const std::string& path,
                                                 const std::vector<std::string>& names,
                                                 const Eigen::MatrixXd& values,
                                                 int digits) const {
  io::TimeHistory h;
  h.sample_rate_hz = context_.sample_rate_hz;
  h.names = names;
  h.units.assign(names.size(), "");
  h.values = values;
  io::TimeHistoryWriteOptions csv;
  csv.format = io::TimeHistoryFormat::kCsv;
  csv.csv_digits = digits;
  io::WriteTimeHistory(path, h, csv);
}

void MultiChannelCampaignDirectory::WriteReference(const Eigen::MatrixXd& reference) const {
  WriteColumns(dir_ + "/reference.csv", controlled_, reference);
}

void MultiChannelCampaignDirectory::OnIdentification(const Eigen::MatrixXd& drive_m,
                                                     const Eigen::MatrixXd& response) {
  std::vector<std::string> names = context_.drives;
  names.insert(names.end(), controlled_.begin(), controlled_.end());
  Eigen::MatrixXd both(drive_m.rows(), drive_m.cols() + response.cols());
  both << drive_m, response;
  // 17 digits: a resumed campaign fits its model again from these very doubles.
  WriteColumns(dir_ + "/identification.csv", names, both, 17);
  if (progress_ != nullptr) {
    *progress_ << "campaign: identification run played (" << drive_m.rows() << " samples x "
               << drive_m.cols() << " drive channels)\n";
  }
}

void MultiChannelCampaignDirectory::OnModel(const MultiChannelCampaignResult& so_far) {
  model_ = so_far;
  if (so_far.model_data) {
    io::WriteFileAtomically(dir_ + "/model.json", MultiChannelModelJson(*so_far.model_data));
  }
  // What tells a resume that model.json is the campaign's given model, not its identified one
  // (every campaign writes model.json; only one started with --model has no identification run).
  if (so_far.model_given) {
    io::WriteFileAtomically(dir_ + "/model_given.txt",
                            std::string("started with a given model (--model): model.json is it; "
                                        "there is no identification run\n"));
  }
  if (progress_ == nullptr) return;
  for (const std::string& candidate : so_far.candidates) {
    *progress_ << "campaign: candidate " << candidate << "\n";
  }
  *progress_ << "campaign: model " << so_far.model << ", " << so_far.convergence_check.message
             << "\n";
}

void MultiChannelCampaignDirectory::OnVehicleModelFit(const VehicleModelFit& fit) {
  vehicle_fit_ = fit;
  io::WriteFileAtomically(dir_ + "/vehicle_model_fit.txt", SerializeVehicleModelFit(fit));
  // Each progress line is formatted on its own stream: the shared one's precision stays its own.
  if (progress_ != nullptr) *progress_ << FitLine("campaign: vehicle model", fit);
}

void MultiChannelCampaignDirectory::OnVehicleRecord(int index, const VehicleFitRecord& record) {
  std::filesystem::create_directories(dir_ + "/vehicle_model_records");
  if (static_cast<Eigen::Index>(context_.response_channels.size()) != record.measured.cols()) {
    throw std::invalid_argument("campaign directory: the summary context names " +
                                std::to_string(context_.response_channels.size()) +
                                " response channels, the record has " +
                                std::to_string(record.measured.cols()));
  }
  std::vector<std::string> names = context_.drives;
  names.insert(names.end(), context_.response_channels.begin(), context_.response_channels.end());
  Eigen::MatrixXd both(record.drive.rows(), record.drive.cols() + record.measured.cols());
  both << record.drive, record.measured;
  WriteColumns(VehicleRecordFile(dir_, index), names, both, 17);
}

void MultiChannelCampaignDirectory::OnModelCorrection(const ModelCorrectionRecord& record) {
  model_corrections_.push_back(record);
  if (record.refit) {
    // The factors at 17 digits: a resumed campaign solves on them and refits from them.
    io::WriteFileAtomically(RefitFile(dir_, record.index), SerializeVehicleModelFit(*record.refit));
    if (progress_ != nullptr) {
      *progress_ << FitLine(
          "campaign: vehicle model refitted before drive " + std::to_string(record.index),
          *record.refit);
    }
  }
  WriteModelCorrections();
  if (progress_ == nullptr) return;
  std::ostringstream line;
  line << "campaign: drive " << record.index << " solved on the vehicle model from "
       << (record.base < 0 ? std::string("rest") : "iteration " + std::to_string(record.base))
       << " (gain " << std::setprecision(4) << record.gain << "; " << record.inner_runs
       << " model runs, inner worst e_rel " << record.inner_worst_percent << " %)";
  if (!record.mismatch_percent.empty()) {
    line << "; mismatch " << ErrorList(controlled_, record.mismatch_percent);
  }
  line << "\n";
  *progress_ << line.str();
}

void MultiChannelCampaignDirectory::WriteModelCorrections() const {
  io::WriteFileAtomically(dir_ + "/model_corrections.csv", [&](std::ostream& out) {
    out << "iteration,base,gain,inner_runs,inner_worst_percent";
    for (const std::string& name : controlled_) out << ",mismatch " << name;
    out << ",refit_cost_before,refit_cost_after\n";
    out.precision(17);
    for (const ModelCorrectionRecord& m : model_corrections_) {
      out << m.index << "," << m.base << "," << m.gain << "," << m.inner_runs << ","
          << m.inner_worst_percent;
      for (std::size_t i = 0; i < controlled_.size(); ++i) {
        out << ",";
        if (i < m.mismatch_percent.size()) out << m.mismatch_percent[i];
      }
      // refit replays: the refit's cost (its factors: iterations/NNN_vehicle_model_fit.txt).
      out << ",";
      if (m.refit) out << m.refit->initial_cost;
      out << ",";
      if (m.refit) out << m.refit->final_cost;
      out << "\n";
    }
  });
}

void MultiChannelCampaignDirectory::OnIteration(const correction::MultiChannelRecord& record,
                                                const Eigen::MatrixXd& drive_m,
                                                const Eigen::MatrixXd& response) {
  std::ostringstream stem;
  stem << dir_ << "/iterations/" << std::setw(3) << std::setfill('0') << record.index;
  // 17 digits: a resume that finds this iteration without its session state adopts these very
  // doubles as its replay (MultiChannelResumePoint::unsaved_response).
  WriteColumns(stem.str() + "_drive.csv", context_.drives, drive_m, 17);
  WriteColumns(stem.str() + "_response.csv", controlled_, response, 17);
  history_.push_back(record);
  io::WriteFileAtomically(dir_ + "/history.csv", [&](std::ostream& out) {
    out << "iteration,worst_percent,gain,rolled_back,clipped";
    for (const std::string& name : controlled_) out << "," << name;
    out << "\n";
    out.precision(12);
    for (const auto& it : history_) {
      out << it.index << "," << it.worst_percent << "," << it.gain << "," << it.rolled_back << ","
          << it.clipped;
      for (double e : it.metrics.rel_rms_error_percent) out << "," << e;
      out << "\n";
    }
  });
  if (progress_ != nullptr) {
    std::ostringstream line;
    line << "campaign: iteration " << record.index << ": e_rel "
         << ErrorList(controlled_, record.metrics.rel_rms_error_percent) << " (worst "
         << std::setprecision(4) << record.worst_percent << " %)"
         << (record.rolled_back ? ", rolled back" : "")
         << (record.clipped ? ", drive scaled or clipped" : "") << "\n";
    *progress_ << line.str();
  }
}

bool MultiChannelCampaignDirectory::StopRequested() { return services::StopRequested(); }
const core::StopFlag* MultiChannelCampaignDirectory::FitStopFlag() {
  return services::StopRequestFlag();
}

CampaignOutcome MultiChannelCampaignDirectory::WriteResult(
    const MultiChannelCampaignResult& result) {
  const CampaignOutcome outcome = OutcomeOf(result);
  MultiChannelCampaignResult r = result;
  if (outcome == CampaignOutcome::kStopped && r.message.empty()) {
    r.message = "stopped by a signal after " + std::to_string(r.iterations.size()) +
                " iteration(s); " +
                (r.final_drive_m.size() > 0
                     ? "the best drive so far is kept in drive_final.csv; "
                     : "no drive of the reference was played, so there is no drive_final.csv; ") +
                ContinueCommand();
  }
  if (r.final_drive_m.size() > 0) {
    WriteColumns(dir_ + "/drive_final.csv", context_.drives, r.final_drive_m);
    // The same drive as an RPC III drive file for the rig controller, in mm, one channel per
    // actuator, named as the drive channels.
    io::TimeHistory drive;
    drive.sample_rate_hz = context_.sample_rate_hz;
    drive.names = context_.drives;
    drive.units.assign(context_.drives.size(), "mm");
    drive.values = r.final_drive_m * 1e3;
    io::TimeHistoryWriteOptions rpc3;
    rpc3.format = io::TimeHistoryFormat::kRpc3;
    rpc3.rpc3.time_type = "DRIVE";
    io::WriteTimeHistory(dir_ + "/drive_final.drv", drive, rpc3);
  }
  // Resumed: the fit and the corrections solved before the interruption, as recorded.
  if (!r.vehicle_fit) r.vehicle_fit = vehicle_fit_;
  if (r.vehicle_fit) r.model_corrections = model_corrections_;
  MultiChannelSummaryContext context = context_;
  context.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  io::WriteFileAtomically(dir_ + "/summary.json", MultiChannelSummaryJson(r, outcome, context));
  return outcome;
}

std::string MultiChannelCampaignDirectory::ContinueCommand() const {
  namespace fs = std::filesystem;
  const std::string campaign =
      "rigloop campaign" + (context_.resume_options.empty() ? "" : " " + context_.resume_options);
  // Run in a corrector node: attached again, to a corrector that serves the rig.
  const std::string where = context_.resume_options.empty()
                                ? ""
                                : " (with this campaign's DDS options, a corrector serving the "
                                  "rig running)";
  if (fs::exists(dir_ + "/session_state.txt")) {
    return "continue with " + campaign + " --resume " + dir_ + where;
  }
  const std::string reference =
      "--reference " + (context_.reference_file.empty() ? "FILE" : context_.reference_file);
  if (fs::exists(dir_ + "/model_given.txt")) {
    return "nothing was recorded to resume from: start it again from its model.json with " +
           campaign + " --resume " + dir_ + " " + reference + where;
  }
  if (context_.model_given) {
    return "nothing was recorded to resume from: start it again in another directory with " +
           campaign + " --model " + (context_.model_file.empty() ? "FILE" : context_.model_file) +
           " " + reference + " --out NEW_DIR" + where;
  }
  return "nothing was recorded to resume from: start it again, from the identification run, "
         "with " + campaign + " --resume " + dir_ + " " + reference + where;
}

void MultiChannelCampaignDirectory::OnSessionState(
    const correction::MultiChannelSessionState& state) {
  io::WriteFileAtomically(dir_ + "/session_state.txt", correction::SerializeMultiChannelState(state));
}

void MultiChannelCampaignDirectory::ContinueFrom(const MultiChannelResumePoint& resume) {
  history_ = resume.state.history;
  vehicle_fit_ = resume.vehicle_fit;
  model_corrections_.clear();
  const std::string file = dir_ + "/model_corrections.csv";
  if (!resume.vehicle_fit || !std::filesystem::exists(file)) return;
  // Only the corrections whose drives the saved state holds (played, or the pending one).
  const int pending = resume.state.history.empty() ? 0 : resume.state.history.back().index + 1;
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);  // the header
  // A file written before refit replays (2026-12-17) has no refit columns: nothing was refitted.
  const std::string refit_columns = ",refit_cost_before,refit_cost_after";
  const bool with_refit = line.size() >= refit_columns.size() &&
                          line.compare(line.size() - refit_columns.size(), refit_columns.size(),
                                       refit_columns) == 0;
  const std::size_t width = (with_refit ? 7 : 5) + controlled_.size();
  bool stale = false;
  int number = 1;
  // A field as written (17 digits), all of it a number; else the file and line are named.
  const auto value = [&](const std::string& field) {
    double x = 0.0;
    const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), x);
    if (field.empty() || error != std::errc() || end != field.data() + field.size()) {
      throw std::invalid_argument(file + ": line " + std::to_string(number) + ": '" + field +
                                  "' is not a number");
    }
    return x;
  };
  const auto integer = [&](const std::string& field) {
    const double x = value(field);
    if (!(std::abs(x) < 1e9) || x != std::trunc(x)) {
      throw std::invalid_argument(file + ": line " + std::to_string(number) + ": '" + field +
                                  "' is not an iteration count");
    }
    return static_cast<int>(x);
  };
  while (std::getline(in, line)) {
    ++number;
    std::vector<std::string> fields;
    std::stringstream split(line);
    for (std::string f; std::getline(split, f, ',');) fields.push_back(f);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    if (fields.size() != width) {
      throw std::invalid_argument(file + ": line " + std::to_string(number) + " has not " +
                                  std::to_string(width) + " fields");
    }
    ModelCorrectionRecord m;
    m.index = integer(fields[0]);
    m.base = integer(fields[1]);
    m.gain = value(fields[2]);
    m.inner_runs = integer(fields[3]);
    m.inner_worst_percent = value(fields[4]);
    for (std::size_t i = 5; i < 5 + controlled_.size(); ++i) {
      if (!fields[i].empty()) m.mismatch_percent.push_back(value(fields[i]));
    }
    const bool refitted = with_refit && !fields[width - 2].empty();
    if (refitted) {
      value(fields[width - 2]);
      value(fields[width - 1]);
    }
    if (m.index > pending) {
      stale = true;  // recorded after the saved state: made again
      continue;
    }
    if (refitted) {
      // The refit as recorded (its factors at 17 digits), not the costs' decimal form.
      const std::string refit_file = RefitFile(dir_, m.index);
      std::ifstream refit_in(refit_file);
      std::stringstream text;
      text << refit_in.rdbuf();
      if (!refit_in) throw std::invalid_argument(refit_file + ": cannot be read");
      try {
        m.refit = DeserializeVehicleModelFit(text.str());
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(refit_file + ": " + e.what());
      }
    }
    model_corrections_.push_back(m);
  }
  in.close();
  // The refit of the drive after the pending one is written just before its row: a kill between
  // the two leaves the file alone. Either is made again by the resumed campaign.
  std::filesystem::remove(RefitFile(dir_, pending + 1));
  if (stale) WriteModelCorrections();
}

MultiChannelSummaryContext MakeSummaryContext(const std::string& rig_id,
                                              const rig_sim::MultiChannelPlant& plant,
                                              const std::vector<rig_sim::ResponseChannel>& channels,
                                              const MultiChannelCampaignSettings& settings,
                                              const Eigen::MatrixXd& reference) {
  MultiChannelSummaryContext context;
  context.rig_id = rig_id;
  context.sample_rate_hz = plant.sample_rate_hz();
  for (const auto& d : plant.drive_channels()) context.drives.push_back(d.name);
  for (const auto& r : channels) context.response_channels.push_back(r.name);
  for (std::size_t i = 0; i < settings.controlled.size(); ++i) {
    for (const auto& r : channels) {
      if (r.name != settings.controlled[i]) continue;
      const auto column = reference.col(static_cast<Eigen::Index>(i));
      const double rms = column.size() == 0 ? 0.0
                                            : std::sqrt(column.squaredNorm() /
                                                        static_cast<double>(column.size()));
      context.noise_floor_percent.push_back(rms > 0 ? 100.0 * r.noise_rms / rms : 0.0);
    }
  }
  context.method = settings.method;
  context.coupling = settings.coupling;
  context.tolerance_percent = settings.correction.tolerance_percent;
  return context;
}

std::pair<Eigen::MatrixXd, Eigen::MatrixXd> UnsavedMultiChannelReplay(
    const std::string& dir, const correction::MultiChannelSessionState& state,
    const std::vector<std::string>& drives, const std::vector<std::string>& controlled) {
  if (state.status != correction::SessionStatus::kRunning) return {};
  std::ostringstream stem;
  stem << dir << "/iterations/" << std::setw(3) << std::setfill('0') << state.pending.index;
  const std::string drive_file = stem.str() + "_drive.csv";
  const std::string response_file = stem.str() + "_response.csv";
  // Not played, or half-written (each file is written whole, by a rename): played again.
  if (!std::filesystem::exists(drive_file) || !std::filesystem::exists(response_file)) return {};
  const auto columns = [&](const std::string& file, const std::vector<std::string>& names) {
    const io::TimeHistory h = io::ReadTimeHistory(file, io::TimeHistoryFormat::kCsv);
    Eigen::MatrixXd out(h.values.rows(), static_cast<Eigen::Index>(names.size()));
    for (std::size_t i = 0; i < names.size(); ++i) {
      const auto found = std::find(h.names.begin(), h.names.end(), names[i]);
      if (found == h.names.end()) throw std::invalid_argument(file + ": no column " + names[i]);
      out.col(static_cast<Eigen::Index>(i)) = h.values.col(found - h.names.begin());
    }
    return out;
  };
  try {
    Eigen::MatrixXd u = columns(drive_file, drives);
    Eigen::MatrixXd y = columns(response_file, controlled);
    if (u.rows() != state.reference.rows() || y.rows() != u.rows() || !y.allFinite()) return {};
    return {std::move(u), std::move(y)};
  } catch (const std::exception&) {
    return {};  // not readable as an iteration's files: the drive is played again
  }
}

std::optional<MultiChannelResumePoint> LoadMultiChannelResumePoint(
    const std::string& dir, const std::vector<std::string>& drives,
    const std::vector<std::string>& controlled) {
  const std::string state_file = dir + "/session_state.txt";
  if (!std::filesystem::exists(state_file)) return std::nullopt;
  MultiChannelResumePoint point;
  {
    std::ifstream in(state_file);
    std::stringstream text;
    text << in.rdbuf();
    if (!in) throw std::invalid_argument(state_file + ": cannot be read");
    try {
      point.state = correction::DeserializeMultiChannelState(text.str());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(state_file + ": " + e.what());
    }
  }
  std::tie(point.unsaved_drive_m, point.unsaved_response) =
      UnsavedMultiChannelReplay(dir, point.state, drives, controlled);
  const std::string fit_file = dir + "/vehicle_model_fit.txt";
  if (std::filesystem::exists(fit_file) &&
      point.state.status == correction::SessionStatus::kRunning) {
    // The solve of the pending drive is recorded once it was made (OnModelCorrection comes
    // before the state that holds its drive); ContinueFrom reads the file strictly.
    point.pending_solved = false;
    std::ifstream corrections(dir + "/model_corrections.csv");
    std::string line;
    std::getline(corrections, line);  // the header
    const std::string index = std::to_string(point.state.pending.index) + ",";
    while (std::getline(corrections, line)) {
      if (line.rfind(index, 0) == 0) point.pending_solved = true;
    }
  }
  if (std::filesystem::exists(fit_file)) {
    std::ifstream in(fit_file);
    std::stringstream text;
    text << in.rdbuf();
    try {
      point.vehicle_fit = DeserializeVehicleModelFit(text.str());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fit_file + ": " + e.what());
    }
  }
  const std::string id_file = dir + "/identification.csv";
  const std::string model_file = dir + "/model.json";
  // A campaign started with a given model has no identification run: its model.json is the
  // model (model_given.txt says so; an identified campaign's model.json is refitted from
  // identification.csv, whose absence is then an error).
  if (std::filesystem::exists(dir + "/model_given.txt")) {
    point.model =
        std::make_shared<const MultiChannelModel>(LoadMultiChannelModel(model_file, "--resume"));
    return point;
  }
  const io::TimeHistory h = io::ReadTimeHistory(id_file, io::TimeHistoryFormat::kCsv);
  const auto columns = [&](const std::vector<std::string>& names) {
    Eigen::MatrixXd out(h.values.rows(), static_cast<Eigen::Index>(names.size()));
    for (std::size_t i = 0; i < names.size(); ++i) {
      Eigen::Index found = -1;
      for (std::size_t c = 0; c < h.names.size(); ++c) {
        if (h.names[c] == names[i]) found = static_cast<Eigen::Index>(c);
      }
      if (found < 0) {
        throw std::invalid_argument(id_file + ": no column '" + names[i] + "'");
      }
      out.col(static_cast<Eigen::Index>(i)) = h.values.col(found);
    }
    return out;
  };
  point.identification_drive_m = columns(drives);
  point.identification_response = columns(controlled);
  // refit replays: the records M is refitted on and its last refit (none without them).
  if (!std::filesystem::exists(VehicleRecordFile(dir, -1))) return point;
  const auto record = [&](int index) {
    const std::string file = VehicleRecordFile(dir, index);
    if (!std::filesystem::exists(file)) {
      throw std::invalid_argument(file + ": missing (the vehicle model refits on every replay)");
    }
    const io::TimeHistory r = io::ReadTimeHistory(file, io::TimeHistoryFormat::kCsv);
    const auto n_d = static_cast<Eigen::Index>(drives.size());
    for (std::size_t c = 0; c < drives.size(); ++c) {
      if (c >= r.names.size() || r.names[c] != drives[c]) {
        throw std::invalid_argument(file + ": column " + std::to_string(c + 1) + " is not '" +
                                    drives[c] + "'");
      }
    }
    if (r.values.cols() <= n_d) throw std::invalid_argument(file + ": no response channel");
    return VehicleFitRecord{r.values.leftCols(n_d), r.values.rightCols(r.values.cols() - n_d), 1.0};
  };
  point.vehicle_records.push_back(record(-1));
  for (const correction::MultiChannelRecord& it : point.state.history) {
    point.vehicle_records.push_back(record(it.index));
  }
  // The unsaved replay's record, when the interruption came after it was written (whether it is
  // that replay's is the resumed campaign's check); a record that cannot be read is not adopted.
  if (point.unsaved_response.size() > 0 &&
      std::filesystem::exists(VehicleRecordFile(dir, point.state.pending.index))) {
    try {
      point.unsaved_vehicle_record = record(point.state.pending.index);
    } catch (const std::exception&) {
      point.unsaved_vehicle_record.reset();  // the drive is played again
    }
  }
  const int pending = point.state.history.empty() ? 0 : point.state.history.back().index + 1;
  for (int k = pending; k >= 1 && !point.vehicle_refit; --k) {
    const std::string file = RefitFile(dir, k);
    if (!std::filesystem::exists(file)) continue;
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    try {
      point.vehicle_refit = DeserializeVehicleModelFit(text.str());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(file + ": " + e.what());
    }
  }
  return point;
}

void MultiChannelCampaignDirectory::WriteFailure(const std::string& message,
                                                 CampaignOutcome outcome) {
  MultiChannelCampaignResult r = model_;
  r.status = correction::SessionStatus::kRunning;
  r.message = message;
  r.controlled = controlled_;
  r.iterations = history_;
  r.final_drive_m.resize(0, 0);
  MultiChannelSummaryContext context = context_;
  context.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  io::WriteFileAtomically(dir_ + "/summary.json",
                          MultiChannelSummaryJson(r, outcome, context));
}

}  // namespace rigloop::services
