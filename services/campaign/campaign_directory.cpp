#include "services/campaign/campaign_directory.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <filesystem>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "services/campaign/reference_csv.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/time_history.hpp"
#include "services/io/csv.hpp"
#include "services/io/json_writer.hpp"

namespace rigloop::services {
namespace {

std::string Nnn(int index) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "%03d", index);
  return buffer;
}

std::string ReadAll(int fd) {
  std::string text;
  char buffer[256];
  ssize_t n;
  ::lseek(fd, 0, SEEK_SET);
  while ((n = ::read(fd, buffer, sizeof buffer)) > 0) text.append(buffer, static_cast<size_t>(n));
  while (!text.empty() && (text.back() == '\n' || text.back() == '\0')) text.pop_back();
  return text;
}

std::string CreateDirectories(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(dir) / "iterations", ec);
  if (ec) throw std::runtime_error("cannot create campaign directory " + dir + ": " + ec.message());
  return dir;
}

}  // namespace

std::string LockHolder(const std::string& campaign_id) {
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  return (campaign_id.empty() ? std::string() : "campaign " + campaign_id + ", ") + "pid " +
         std::to_string(::getpid()) + " on host " + host;
}

CampaignDirectoryLock::CampaignDirectoryLock(const std::string& dir, const std::string& holder,
                                             const std::string& file) {
  const std::string path = dir + "/" + file;
  path_ = path;
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  created_ = fd_ >= 0;
  if (fd_ < 0 && errno == EEXIST) fd_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    const std::string current = ReadAll(fd_);
    ::close(fd_);
    fd_ = -1;
    if (error != EWOULDBLOCK) {
      throw std::runtime_error("cannot lock " + path + ": " + std::strerror(error));
    }
    throw DirectoryInUse("campaign directory " + dir + " is being written by " +
                         (current.empty() ? std::string("another process") : current));
  }
  const std::string text = holder + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, text.data(), text.size(), 0) < 0) {
    // The lock holds without the note; only the message of a refused writer is poorer.
  }
}

void CampaignDirectoryLock::Discard() {
  if (fd_ < 0) return;
  // Unlinked while still held: a process that opened the file meanwhile finds it locked and
  // gives up (LOCK_NB), and the next one makes a new file.
  if (created_) ::unlink(path_.c_str());
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
  fd_ = -1;
}

CampaignDirectoryLock::~CampaignDirectoryLock() {
  if (fd_ < 0) return;
  // Empty the note before unlocking: a file without a holder is a free directory.
  if (::ftruncate(fd_, 0) != 0) {
  }
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

std::string CampaignDirectoryLock::Holder(const std::string& dir, const std::string& file) {
  const std::string path = dir + "/" + file;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};
  std::string holder;
  if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
    ::flock(fd, LOCK_UN);
  } else {
    holder = ReadAll(fd);
    if (holder.empty()) holder = "another process";
  }
  ::close(fd);
  return holder;
}

std::unique_ptr<CampaignDirectoryLock> LockForFrontEnd(const std::string& dir,
                                                       const std::string& holder) {
  auto lock = std::make_unique<CampaignDirectoryLock>(dir, holder, kFrontEndLockFile);
  // Checked once the front end's lock is held: from then on only this front end's own corrector
  // takes DIR/.lock.
  if (const std::string writer = CampaignDirectoryLock::Holder(dir); !writer.empty()) {
    lock->Discard();  // refused: no lock file of ours left behind
    throw DirectoryInUse("campaign directory " + dir + " is being written by " + writer);
  }
  return lock;
}

CampaignDirectory::CampaignDirectory(std::string dir, double sample_rate_hz, std::ostream* progress,
                                     const std::string& holder)
    : dir_(CreateDirectories(dir)), lock_(dir_, holder), fs_(sample_rate_hz), progress_(progress) {}

bool ResultMayOverwrite(const std::string& dir, CampaignOutcome outcome) {
  return outcome != CampaignOutcome::kFailed ||
         !std::filesystem::exists(dir + "/session_state.txt");
}

void CampaignDirectory::ShowSteps(bool live) {
  if (progress_ != nullptr) steps_ = std::make_unique<StepProgress>(*progress_, live);
}

void CampaignDirectory::OnStepBegin(const std::string& what, double expected_s) {
  if (steps_) steps_->Begin(what, expected_s);
}

void CampaignDirectory::OnStepEnd() {
  if (steps_) steps_->End();
}

void CampaignDirectory::OnIdentificationRun(const Eigen::VectorXd& drive_m,
                                            const Eigen::VectorXd& response_m) {
  WriteSignalCsv(dir_ + "/identification.csv", fs_, {"drive", "response"}, {&drive_m, &response_m});
  if (progress_ != nullptr) {
    *progress_ << "campaign: identification run played (" << drive_m.size() << " samples)\n";
  }
}

void CampaignDirectory::OnTrajectoryRun(const Eigen::VectorXd& excitation_m,
                                        const Eigen::VectorXd& response_change_m) {
  WriteSignalCsv(dir_ + "/trajectory.csv", fs_, {"excitation", "response_change"},
                 {&excitation_m, &response_change_m});
  if (progress_ != nullptr) {
    *progress_ << "campaign: replay after iteration 0 played (u_0 + e: around the trajectory, or for the harmonics)\n";
  }
}

void CampaignDirectory::OnBandChoice(const std::string& band_choice) {
  io::WriteFileAtomically(dir_ + "/band_choice.txt", band_choice + "\n");
}

void CampaignDirectory::OnModel(const CampaignResult& partial) {
  io::WriteFileAtomically(dir_ + "/model.json", partial.model_json + "\n");
  if (partial.model_response.size() > 0) {
    std::string text = "f_hz,re,im\n";
    char line[96];
    for (Eigen::Index k = 0; k < partial.model_response.size(); ++k) {
      std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g\n", partial.model_frequency_hz[k],
                    partial.model_response[k].real(), partial.model_response[k].imag());
      text += line;
    }
    io::WriteFileAtomically(dir_ + "/model_response.csv", text);
  }
  if (progress_ != nullptr) {
    *progress_ << "campaign: model " << partial.model_spec;
    if (partial.model_spec != "frf") *progress_ << " (validation fit " << partial.model_fit << " %)";
    *progress_ << "; " << partial.convergence_check.message << "\n";
    if (!partial.trajectory_choice.empty()) {
      *progress_ << "campaign: " << partial.trajectory_choice << "\n";
    }
  }
}

void CampaignDirectory::OnIteration(const correction::PendingDrive& drive,
                                    const Eigen::VectorXd& response_m,
                                    const correction::IterationRecord& record,
                                    const correction::SessionState& state) {
  const std::string stem = dir_ + "/iterations/" + Nnn(record.index);
  WriteSignalCsv(stem + "_drive.csv", fs_, {"drive"}, {&drive.drive_m});
  WriteSignalCsv(stem + "_response.csv", fs_, {"response"}, {&response_m});
  io::WriteFileAtomically(dir_ + "/session_state.txt", correction::SerializeSessionState(state));
  if (progress_ != nullptr) {
    *progress_ << IterationProgressLine(record.index, record.metrics.rel_rms_error_percent,
                                        record.metrics.peak_error_m, record.metrics.drive_peak_m,
                                        record.clipped, record.rolled_back)
               << std::flush;
  }
}

std::pair<Eigen::VectorXd, Eigen::VectorXd> UnsavedReplay(const std::string& dir,
                                                          const correction::SessionState& state) {
  if (state.status != correction::SessionStatus::kRunning) return {};
  const std::string stem = dir + "/iterations/" + Nnn(state.pending.index);
  if (!std::filesystem::exists(stem + "_drive.csv") ||
      !std::filesystem::exists(stem + "_response.csv")) {
    return {};  // not played, or half-written (each file is written whole, by a rename)
  }
  try {
    const io::CsvTable drive = io::ReadCsv(stem + "_drive.csv");
    Eigen::VectorXd u = drive.values.col(drive.ColumnIndex("drive"));
    const io::CsvTable response = io::ReadCsv(stem + "_response.csv");
    Eigen::VectorXd y = response.values.col(response.ColumnIndex("response"));
    if (u.size() != state.reference_m.size() || y.size() != u.size() || !y.allFinite()) return {};
    return {std::move(u), std::move(y)};
  } catch (const std::exception&) {
    return {};  // not readable as an iteration's files: the drive is played again
  }
}

std::optional<ResumePoint> LoadResumePoint(const std::string& dir) {
  const std::string state_file = dir + "/session_state.txt";
  const std::string id_file = dir + "/identification.csv";
  const std::string model_file = dir + "/model.json";
  // A campaign started with --model has no identification run: its model.json is the model.
  const bool given_model = !std::filesystem::exists(id_file) && std::filesystem::exists(model_file);
  if (!std::filesystem::exists(state_file) || (!std::filesystem::exists(id_file) && !given_model)) {
    return std::nullopt;
  }
  ResumePoint point;
  if (given_model) {
    point.model = LoadSavedModel(model_file, 0.0);
  } else {
    const io::CsvTable table = io::ReadCsv(id_file);
    point.identification_drive_m = table.values.col(table.ColumnIndex("drive"));
    point.identification_response_m = table.values.col(table.ColumnIndex("response"));
  }
  std::ifstream in(state_file);
  std::stringstream text;
  text << in.rdbuf();
  try {
    point.state = correction::DeserializeSessionState(text.str());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(state_file + ": " + e.what());
  }
  std::tie(point.unsaved_drive_m, point.unsaved_response_m) = UnsavedReplay(dir, point.state);
  const std::string trajectory_file = dir + "/trajectory.csv";
  if (std::filesystem::exists(trajectory_file)) {
    const io::CsvTable table = io::ReadCsv(trajectory_file);
    point.trajectory_excitation_m = table.values.col(table.ColumnIndex("excitation"));
    point.trajectory_response_change_m = table.values.col(table.ColumnIndex("response_change"));
  }
  const std::string band_file = dir + "/band_choice.txt";
  if (std::filesystem::exists(band_file)) {
    std::ifstream band(band_file);
    std::getline(band, point.band_choice);
  }
  // The best iteration's response, for the summary's fatigue comparison (17 digits: exact).
  const std::string best =
      dir + "/iterations/" + Nnn(point.state.best_index) + "_response.csv";
  if (point.state.best_index >= 0 && std::filesystem::exists(best)) {
    const io::CsvTable response = io::ReadCsv(best);
    point.best_response_m = response.values.col(response.ColumnIndex("response"));
  }
  return point;
}

std::string IterationProgressLine(int index, double rel_rms_error_percent, double peak_error_m,
                                  double drive_peak_m, bool clipped, bool rolled_back) {
  char line[256];
  std::snprintf(line, sizeof line,
                "iteration %d: e_rel %.4f %%, peak error %.3f mm, drive peak %.3f mm%s%s\n", index,
                rel_rms_error_percent, peak_error_m * 1e3, drive_peak_m * 1e3,
                clipped ? ", clipped" : "", rolled_back ? ", rolled back" : "");
  return line;
}

std::string CampaignSummaryJson(const CampaignResult& r) {
  std::ostringstream out;
  io::JsonWriter json(out, 2);
  json.BeginObject();
  json.Field("schema", "rigloop.campaign/2");
  json.Field("status", ToString(r.outcome));
  json.Field("converged", r.outcome == CampaignOutcome::kConverged);
  json.Field("at_floor", r.outcome == CampaignOutcome::kAtFloor);
  json.Field("message", r.message);
  json.Field("method", ToString(r.method));
  json.Key("model").BeginObject().Field("spec", r.model_spec).Field("fit", r.model_fit).EndObject();
  json.Key("convergence_check")
      .BeginObject()
      .Field("ok", r.convergence_check.ok)
      .Field("max_factor", r.convergence_check.max_factor)
      .Field("worst_frequency_hz", r.convergence_check.worst_frequency_hz)
      .EndObject();
  json.Key("iterations").BeginArray();
  for (std::size_t j = 0; j < r.iterations.size(); ++j) {
    const correction::IterationRecord& it = r.iterations[j];
    json.BeginObject()
        .Field("index", it.index)
        .Field("rel_rms_error_percent", it.metrics.rel_rms_error_percent)
        .Field("peak_error", it.metrics.peak_error_m)
        .Field("drive_peak", it.metrics.drive_peak_m)
        .Field("clipped", it.clipped)
        .Field("rolled_back", it.rolled_back)
        .Field("within_scatter", it.within_scatter)
        .Field("repeat", it.repeat)
        .Field("gain", it.gain);
    // Added within /2: which replay this was (1 = the campaign's first, the identification run
    // included).
    if (j < r.iteration_replays.size()) json.Field("replay", r.iteration_replays[j]);
    json.EndObject();
  }
  json.EndArray();
  json.Field("rollbacks", r.rollbacks());
  json.Field("replays", r.replays);
  // Added within /2: the replay of the first kept iteration within correction.tolerance_percent,
  // the rig time reaching it took (null: not reached).
  json.Key("replays_to_tolerance");
  if (r.replays_to_tolerance > 0) {
    json.Value(r.replays_to_tolerance);
  } else {
    json.Null();
  }
  json.Field("final_rel_rms_error_percent", r.final_rel_rms_error_percent);
  // Added within /2: the kept drive's e_rel over all its replays and how much one replay
  // scatters (docs/correction.md, "Stopping at the floor").
  json.Field("kept_drive_replays", r.kept_drive_replays);
  json.Field("kept_drive_rel_rms_error_percent", r.kept_drive_rel_rms_error_percent);
  json.Field("replay_scatter_percent", r.replay_scatter_percent);
  json.Field("non_repeating_floor_percent", r.non_repeating_floor_percent);
  json.Field("noise_floor_percent", r.noise_floor_percent);
  // Beside it (added within /2, nothing renamed): where the floor comes from and the error's
  // ratio to it, null when it is not known.
  json.Field("noise_floor_source", r.noise_floor_source);
  json.Key("noise_floor_ratio");
  if (r.noise_floor_percent > 0) {
    json.Value(r.noise_floor_ratio());
  } else {
    json.Null();
  }
  // Added within /2: whether the band followed the error after iteration 0 and why
  // (inverse.harmonics; null when the rule did not apply).
  json.Key("band_choice");
  if (!r.band_choice.empty()) {
    json.Value(r.band_choice);
  } else {
    json.Null();
  }
  // Added within /2: which model the corrections invert and why (identification.trajectory,
  // auto resolved from the reference; null for the frf method). A resumed campaign decides it
  // again from the same settings and reference, so it states the same line.
  json.Key("trajectory_choice");
  if (!r.trajectory_choice.empty()) {
    json.Value(r.trajectory_choice);
  } else {
    json.Null();
  }
  // Added in rigloop.campaign/2 (every field of /1 kept as it was):
  json.Field("final_peak_error", r.final_peak_error_m);
  json.Key("candidates").BeginArray();
  for (std::size_t i = 0; i < r.identification.models.size(); ++i) {
    const CandidateResult& m = r.identification.models[i];
    json.BeginObject()
        .Field("spec", m.spec)
        .Field("status", m.status)
        .Field("fit_validation", m.fit_simulation_validation)
        .Field("fit_estimation", m.fit_simulation_estimation)
        .Field("chosen", static_cast<int>(i) == r.identification.chosen)
        .EndObject();
  }
  json.EndArray();
  json.Key("fatigue");
  if (r.fatigue) {
    const correction::FatigueComparison& f = *r.fatigue;
    json.BeginObject()
        .Field("basquin_slopes", Eigen::Vector3d(f.kSlopes[0], f.kSlopes[1], f.kSlopes[2]))
        .Field("damage_ratio", Eigen::Vector3d(f.damage_ratio[0], f.damage_ratio[1], f.damage_ratio[2]))
        .Field("reference_cycles", f.reference_cycles)
        .Field("response_cycles", f.response_cycles)
        .Field("reference_max_range", f.reference_max_range)
        .Field("response_max_range", f.response_max_range)
        .EndObject();
  } else {
    json.Null();
  }
  json.Field("wall_s", r.wall_s);
  json.Key("timing_s")
      .BeginObject()
      .Field("identification", r.identification_s)
      .Field("inversion", r.inversion_s)
      .Field("iteration_mean", r.iteration_mean_s)
      .EndObject();
  json.EndObject();
  out << "\n";
  return out.str();
}

bool CampaignDirectory::WriteResult(const CampaignResult& result) {
  if (!ResultMayOverwrite(dir_, result.outcome)) return false;
  if (result.final_drive_m.size() > 0) {
    WriteSignalCsv(dir_ + "/drive_final.csv", fs_, {"drive"}, {&result.final_drive_m});
    // The same drive as an RPC III drive file for the rig controller, in mm (SHORT_INTEGER: the
    // peak at 32752 counts, a 25 mm peak in steps of 0.8 um).
    io::TimeHistory drive;
    drive.sample_rate_hz = fs_;
    drive.names = {"drive"};
    drive.units = {"mm"};
    drive.values = result.final_drive_m * 1e3;
    io::TimeHistoryWriteOptions rpc3;
    rpc3.format = io::TimeHistoryFormat::kRpc3;
    rpc3.rpc3.time_type = "DRIVE";
    io::WriteTimeHistory(dir_ + "/drive_final.drv", drive, rpc3);
  }
  io::WriteFileAtomically(dir_ + "/summary.json", CampaignSummaryJson(result));
  return true;
}

}  // namespace rigloop::services
